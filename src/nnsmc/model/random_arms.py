"""A family of random serial arms nobody tuned for: `random_arm(seed, n_joints)`, the same arm for
the same (seed, n_joints), named `random-<n>j-<seed>` (docs/ROBOT.md, "Generated arms").

Ranges, drawn uniformly, those of research and industrial arms of 0.4-1.3 m reach (UR3/5/10, Panda,
iiwa, Kinova Gen3, PUMA 560; about 20 kg per metre of reach, motors included; the 300 arms of the
tests, seeds 0-299, weigh 6-26 kg):
- structure: joint 1 yaw (about the base z), joint 2 a shoulder pitch, joint 3 an elbow pitch, each
  further joint roll, pitch or yaw (2 : 2 : 1); every joint but the first tilted by up to 10 deg
  about a random direction, its sign random. At q = 0 every link frame is parallel to the base and
  the arm is stretched horizontally along +x.
- lengths: shoulder height 0.10-0.45 m; reach 0.4-1.3 m, split over links 2..n by weights
  0.5-1.5 times 0.6^(i - 2) (proximal links long, the wrist short), each link at least 0.04 m; the
  next joint offset sideways by -0.12..0.12 m (y) and -0.05..0.05 m (z); the tip likewise in z.
- masses: link i weighs lambda (L_i + 0.1 m) taper^(i - 1), lambda 6-20 kg/m, taper 0.6-0.9 (the
  0.1 m stands for the drive housing at the joint).
- inertias: each link a tube along its segment (robots.hollow_cylinder: outer radius 0.03-0.07 m,
  inner 0.7 of it) about its centre of mass, its principal axes turned by up to 15 deg (products of
  inertia); positive definite and within the triangle inequality by construction.
- centres of mass: 0.3-0.6 of the way along the segment, moved by -0.02..0.02 m on each axis.
- limits: positions -3.0..-1.8 rad to 1.8..3.0 rad (every joint's reference band then holds the
  paper's move from 0 to 1 rad); speeds 2.5-4.0 rad/s (above the 1.875 rad/s peak of that move).
- rated payload: 0.15-0.35 of the arm's mass (UR5 5 / 18.4 kg, Panda 3 / 18 kg, iiwa 7 / 22 kg).
- friction: Coulomb 0.01-0.05, viscous 0.005-0.03 s/rad, of the joint's peak torque on the sizing
  move without friction; no armature (a direct drive, as the paper's arm).

Torque limits (the sizing rule): limit_j = max(STATIC_MARGIN G_j, T_j / MOVE_SHARE), where G_j is the
worst static gravity torque of the links beyond joint j and the rated payload at the tip, the arm
stretched horizontally (each mass at its distance along the chain from joint j), and T_j the largest
|torque| of joint j, friction included, with the rated payload, over the sizing move: at poses 0..1
rad of every joint, each combination of no or peak speed (1.875 rad/s) and peak acceleration or
deceleration (5.77 rad/s^2), the peaks of the paper's quintic move of 1 rad in 1 s. So the `paper`
scenario's move takes at most 60 % of any limit, payload included, and payload sizing (80 % along
the reference) never finds the arm's own torque above its share.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .._validation import integer
from .dynamics import inverse_dynamics
from .robot import GRAVITY_M_S2, Joint, RigidBody, Robot
from .robots import Solid, hollow_cylinder, rigid_body

GENERATORS = ("random",)
MIN_JOINTS, MAX_JOINTS = 2, 7
TUNING_SEEDS = range(0, 1000)                                # the seeds tuning may read
HELD_OUT_SEEDS = range(1_000_000, 1_000_000 + 10_000)       # the seeds no tuning ever reads

STATIC_MARGIN = 1.5     # limit over the worst static gravity torque
MOVE_SHARE = 0.6        # the most of a limit the sizing move takes
SIZING_POSES = 21       # poses of the sizing move, 0..SIZING_MOVE_RAD
SIZING_MOVE_RAD = 1.0                   # the paper's move (sim/scenarios.py MOVE_RAD) ...
SIZING_SPEED_RAD_S = 15.0 / 8.0         # ... in 1 s: the quintic's peak speed 15/8 ...
SIZING_ACCEL_RAD_S2 = 10.0 / np.sqrt(3.0)   # ... and peak acceleration 10/sqrt(3)
AXES = {"roll": np.array([1.0, 0.0, 0.0]), "pitch": np.array([0.0, 1.0, 0.0]), "yaw": np.array([0.0, 0.0, 1.0])}


def random_arm(seed: int, n_joints: int | None = None) -> Robot:
    """The generated arm of `seed` (>= 0) with n_joints (2-7; None: drawn from the seed), module
    docstring for the ranges and the torque sizing rule."""
    seed = integer("seed", seed, low=0)
    if n_joints is None:
        n_joints = int(np.random.default_rng([seed]).integers(MIN_JOINTS, MAX_JOINTS, endpoint=True))
    n = integer("n_joints", n_joints, low=MIN_JOINTS, high=MAX_JOINTS)
    rng = np.random.default_rng([seed, n])
    segments = _segments(rng, n)
    links = [_link(rng, i, seg) for i, seg in enumerate(segments)]
    mass = sum(b.mass_kg for b in links)
    rated = float(rng.uniform(0.15, 0.35) * mass)
    origins = [np.zeros(3), *segments[:-1]]
    frames = [Joint(0.0, 0.0, 0.0, 1.0, float(rng.uniform(2.5, 4.0)),
                    (-float(rng.uniform(1.8, 3.0)), float(rng.uniform(1.8, 3.0))),
                    origin_m=tuple(origins[i]), axis=tuple(_axis(rng, i)), name=f"j{i + 1}") for i in range(n)]
    bare = Robot(tuple(links), tuple(frames), tuple(segments[-1]), name=f"random-{n}j-{seed}",
                 rated_payload_kg=rated)
    peak = _move_peaks(bare)
    coulomb, viscous = rng.uniform(0.01, 0.05, n) * peak, rng.uniform(0.005, 0.03, n) * peak
    rubbing = replace(bare, joints=tuple(replace(j, coulomb_Nm=float(c), viscous_Nms=float(v))
                                         for j, c, v in zip(frames, coulomb, viscous)))
    limits = np.maximum(STATIC_MARGIN * _stretched_gravity(rubbing, segments), _move_peaks(rubbing) / MOVE_SHARE)
    return replace(rubbing, joints=tuple(replace(j, torque_limit_Nm=float(t)) for j, t in zip(rubbing.joints, limits)))


def _segments(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Link i's segment in its frame: from its joint to the next joint's origin (the tip for link n)."""
    weights = rng.uniform(0.5, 1.5, n - 1) * 0.6 ** np.arange(n - 1)
    lengths = np.maximum(0.04, rng.uniform(0.4, 1.3) * weights / weights.sum())
    column = np.array([0.0, 0.0, rng.uniform(0.10, 0.45)])
    rest = [np.array([length, rng.uniform(-0.12, 0.12), rng.uniform(-0.05, 0.05)]) for length in lengths[:-1]]
    tip = np.array([lengths[-1], 0.0, rng.uniform(-0.05, 0.05)])
    return [column, *rest, tip]


def _rotation(rng: np.random.Generator, max_deg: float) -> np.ndarray:
    """A rotation by up to max_deg about a random direction (Rodrigues)."""
    k = rng.normal(size=3)
    k /= np.linalg.norm(k)
    angle = np.radians(rng.uniform(0.0, max_deg))
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross


def _axis(rng: np.random.Generator, i: int) -> np.ndarray:
    if i == 0:
        return AXES["yaw"]
    kind = "pitch" if i < 3 else rng.choice(["roll", "pitch", "yaw"], p=[0.4, 0.4, 0.2])
    axis = rng.choice([-1.0, 1.0]) * _rotation(rng, 10.0) @ AXES[kind]
    return axis / np.linalg.norm(axis)


def _link(rng: np.random.Generator, i: int, segment: np.ndarray) -> RigidBody:
    """Link i: a tube along its segment, its mass by the module's rule, its centre of mass on it."""
    length = float(np.linalg.norm(segment))
    mass = rng.uniform(6.0, 20.0) * (length + 0.1) * rng.uniform(0.6, 0.9) ** i
    outer = rng.uniform(0.03, 0.07)
    tube = hollow_cylinder(mass, outer, 0.7 * outer, length, np.zeros(3), "x")
    x = segment / length                                   # the tube's axis onto the segment, then a tilt
    y = np.cross([0.0, 0.0, 1.0], x) if abs(x[2]) < 0.9 else np.cross(x, [1.0, 0.0, 0.0])
    y /= np.linalg.norm(y)
    turn = _rotation(rng, 15.0) @ np.column_stack([x, y, np.cross(x, y)])
    com = rng.uniform(0.3, 0.6) * segment + rng.uniform(-0.02, 0.02, 3)
    return rigid_body([Solid(mass, com, turn @ tube.inertia_kgm2 @ turn.T)])


def _stretched_gravity(robot: Robot, segments: list[np.ndarray]) -> np.ndarray:
    """Per joint, g times the sum over the links beyond it and the rated payload of mass times its
    distance along the chain from the joint: the worst static gravity torque, arm stretched."""
    n = robot.n_joints
    reach = np.array([np.linalg.norm(s) for s in segments])
    torque = np.zeros(n)
    for j in range(n):
        for k in range(j, n):
            along = reach[j:k].sum()
            torque[j] += robot.links[k].mass_kg * (along + np.linalg.norm(robot.links[k].com_m))
        torque[j] += robot.rated_payload_kg * reach[j:].sum()
    return GRAVITY_M_S2 * torque


def _move_peaks(robot: Robot) -> np.ndarray:
    """Per joint, the largest |torque| over the sizing move (module docstring), rated payload held."""
    loaded = robot.with_payload(robot.rated_payload_kg)
    ones = np.ones(robot.n_joints)
    peaks = np.zeros(robot.n_joints)
    for s in np.linspace(0.0, SIZING_MOVE_RAD, SIZING_POSES):
        for speed in (0.0, SIZING_SPEED_RAD_S):
            for accel in (SIZING_ACCEL_RAD_S2, -SIZING_ACCEL_RAD_S2):
                tau = inverse_dynamics(loaded, s * ones, speed * ones, accel * ones)
                peaks = np.maximum(peaks, np.abs(tau))
    return peaks

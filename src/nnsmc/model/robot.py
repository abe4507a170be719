"""The robot's parameters: a frozen, validated description of a serial arm of n joints.

A chain of links 1..n on a fixed base; joint i moves link i relative to link i - 1 (the base for
i = 1). Each link has a frame: at q = 0 its origin lies at the joint's `origin_m` in the parent's
frame and its axes are the parent's turned by the joint's `rotation`; the joint turns (revolute)
or slides (prismatic) the link about or along `axis`, a unit vector in the link's own frame, through
its origin. The tip is a point of link n; a payload held there is merged into link n. Base frame z
up, SI units throughout. The built-in arms (robots.py) and the loaded ones (loading.py) are all this
one type; docs/ROBOT.md. Its parts (RigidBody, Payload, Joint, Geometry) are parts.py's.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np

from .._jit import kernel
from .._validation import checked, finite_float, positive_float, set_fields, tupled, vector
from ..errors import ConfigError
from .parts import (  # noqa: F401  (the parts of a Robot, imported from here too)
    IDENTITY_ROTATION,
    JOINT_KINDS,
    PRISMATIC,
    PUMA_AXES,
    PUMA_JOINT_NAMES,
    REVOLUTE,
    Geometry,
    Joint,
    Payload,
    RigidBody,
    inertia_tensor,
)

GRAVITY_M_S2 = 9.81
MAX_JOINTS = 12


class RobotArrays(NamedTuple):
    """The robot packed as arrays for the numerical kernels (payload merged into link n)."""

    joint_pos: np.ndarray   # (n, 3) origin of link i's frame in link i-1's at q = 0 (base for i = 0)
    joint_rot: np.ndarray   # (n, 3, 3) orientation of link i's frame in link i-1's at q = 0
    rotated: np.ndarray     # (n,) 1.0 where joint_rot is not the identity (the kernels skip the product)
    joint_axis: np.ndarray  # (n, 3) axis of joint i in its own link frame
    prismatic: np.ndarray   # (n,) 1.0 for a prismatic joint, 0.0 for a revolute one
    mass: np.ndarray        # (n,) kg
    com: np.ndarray         # (n, 3) centre of mass of link i in its frame, m
    inertia: np.ndarray     # (n, 3, 3) inertia of link i about its centre of mass, kg m^2
    rotor: np.ndarray       # (n,) armature of each joint, kg m^2
    viscous: np.ndarray     # (n,) N m s/rad
    coulomb: np.ndarray     # (n,) N m
    coulomb_eps: float      # rad/s, smoothing velocity of the Coulomb term
    gravity: np.ndarray     # (3,) gravity acceleration in the base frame, m/s^2
    tip: np.ndarray         # (3,) tip point in the link-n frame, m

    def packed(self) -> np.ndarray:
        """The fields in order, flattened into one array (33 n + 7,), for kernels called once a sample
        from Python: Numba types one array far faster than this namedtuple of fourteen."""
        return np.concatenate([np.ravel(field) for field in self])


class PackedRobot(NamedTuple):
    """A Robot as the kernels called once from Python take it (calls.py, Robot.packed)."""

    flat: np.ndarray            # RobotArrays.packed()
    like: tuple[float, ...]     # n zeros: the joint tuple that gives a kernel n
    n: int                      # the number of joints


@kernel
def unpacked(flat) -> RobotArrays:
    """RobotArrays.packed() inverted: the fields as views of `flat` (n = (len - 7) / 33 joints)."""
    n = (flat.shape[0] - 7) // 33
    e = 33 * n                              # the joints' fields end here
    return RobotArrays(flat[0:3 * n].reshape((n, 3)), flat[3 * n:12 * n].reshape((n, 3, 3)), flat[12 * n:13 * n],
                       flat[13 * n:16 * n].reshape((n, 3)), flat[16 * n:17 * n], flat[17 * n:18 * n],
                       flat[18 * n:21 * n].reshape((n, 3)), flat[21 * n:30 * n].reshape((n, 3, 3)),
                       flat[30 * n:31 * n], flat[31 * n:32 * n], flat[32 * n:e], flat[e], flat[e + 1:e + 4],
                       flat[e + 4:e + 7])


@dataclass(frozen=True)
class Robot:
    """The whole arm: n links and n joints, the tip point, the current tip payload and gravity.

    Parameters
    ----------
    links : sequence of RigidBody
        One body per joint, link i moved by joint i (1 to MAX_JOINTS = 12 of them).
    joints : sequence of Joint
        The joints from the base outwards, as many as links.
    tip_m : array_like, shape (3,)
        The tip point in link n's frame, m.
    payload : Payload, default Payload()
        The load held at the tip now (with_payload gives the arm with another).
    gravity_m_s2 : float, default 9.81
        Gravity's magnitude, m/s^2, >= 0, along -z of the base frame.
    coulomb_smoothing_rad_s : float, default 0.02
        The velocity of the Coulomb friction's tanh smoothing (Joint), rad/s, > 0.
    geometry : Geometry or None, default None
        PUMA-like arms only (3 joints): gives a closed-form inverse kinematics.
    name : str, default "custom"
        Which arm this is (a built-in name, or a loaded file's stem).
    source : str, default ""
        A loaded arm's file SHA-256; "" for an arm built in code.
    rated_payload_kg : float or None, default None
        The payload its maker rates it for, kg, > 0, where one is declared (it caps the scenarios'
        sized payloads).

    Raises
    ------
    ConfigError
        If the joints or links are not 1 to 12 Joint and RigidBody values of equal number, a value
        is out of its range, or geometry is given for an arm that is not 3-joint.
    """

    links: tuple[RigidBody, ...]
    joints: tuple[Joint, ...]
    tip_m: tuple[float, float, float]
    payload: Payload = field(default_factory=Payload)
    gravity_m_s2: float = GRAVITY_M_S2
    coulomb_smoothing_rad_s: float = 0.02
    geometry: Geometry | None = None
    name: str = "custom"
    source: str = ""
    rated_payload_kg: float | None = None

    def __post_init__(self) -> None:
        links, joints = tuple(self.links), tuple(self.joints)
        if not 1 <= len(joints) <= MAX_JOINTS or not all(isinstance(j, Joint) for j in joints):
            raise ConfigError(f"joints must be 1 to {MAX_JOINTS} Joint values, got {len(joints)}")
        if len(links) != len(joints) or not all(isinstance(b, RigidBody) for b in links):
            raise ConfigError(f"links must be one RigidBody per joint: got {len(links)} links for {len(joints)} joints")
        if not isinstance(self.payload, Payload):
            raise ConfigError("payload must be a Payload")
        if self.geometry is not None and (not isinstance(self.geometry, Geometry) or len(joints) != 3):
            raise ConfigError("geometry must be a Geometry, and only a 3-joint PUMA-like arm has one")
        set_fields(self, links=links, joints=joints)
        checked(self, "tip_m", tupled(vector), 3)
        checked(self, "gravity_m_s2", finite_float, low=0.0)
        checked(self, "coulomb_smoothing_rad_s", positive_float)
        if self.rated_payload_kg is not None:
            checked(self, "rated_payload_kg", positive_float)

    def __repr__(self) -> str:
        """One line: name, joints (their kinds, R or P, unless all revolute), tip, torque limits, and the
        payload and the source file's hash where there is one."""
        def g(values) -> str:
            return ", ".join(f"{v:.3g}" for v in values)

        kinds = "".join(j.kind[0].upper() for j in self.joints)
        parts = [f"{self.n_joints} joints" + ("" if set(kinds) == {"R"} else f" {kinds}"),
                 f"tip ({g(self.tip_m)}) m", f"torque limits ({g(self.torque_limits_Nm)}) N m"]
        if self.payload.mass_kg > 0.0:
            parts.append(f"payload {self.payload.mass_kg:.3g} kg")
        if self.source:
            parts.append(f"file sha256 {self.source[:8]}")
        return f"<Robot {self.name}: {', '.join(parts)}>"

    @property
    def n_joints(self) -> int:
        """The number of joints n."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Each joint's name, `joint<i>` (from 1) where it has none."""
        return tuple(j.name or f"joint{i + 1}" for i, j in enumerate(self.joints))

    def with_payload(self, payload: Payload | float) -> Robot:
        """The same arm holding another payload (a Payload or a point mass in kg)."""
        if not isinstance(payload, Payload):
            payload = Payload(mass_kg=payload)
        return replace(self, payload=payload)

    def scaled(self, *, mass: float = 1.0, friction: float = 1.0) -> Robot:
        """The same geometry with every link mass and inertia (and rotor inertia) multiplied by `mass`
        and every friction coefficient by `friction`: a plant that differs from a nominal model."""
        mass = positive_float("mass_scale", mass)
        friction = positive_float("friction_scale", friction)
        links = tuple(RigidBody(b.mass_kg * mass, b.com_m, tuple(mass * v for v in b.inertia_kgm2))
                      for b in self.links)
        joints = tuple(replace(j, rotor_inertia_kgm2=j.rotor_inertia_kgm2 * mass,
                               viscous_Nms=j.viscous_Nms * friction, coulomb_Nm=j.coulomb_Nm * friction)
                       for j in self.joints)
        return replace(self, links=links, joints=joints)

    def without_friction(self) -> Robot:
        """The same arm with all friction removed (for energy checks)."""
        joints = tuple(replace(j, viscous_Nms=0.0, coulomb_Nm=0.0) for j in self.joints)
        return replace(self, joints=joints)

    @property
    def torque_limits_Nm(self) -> np.ndarray:
        """(n,) motor torque limits."""
        return np.array([j.torque_limit_Nm for j in self.joints])

    @property
    def speed_limits_rad_s(self) -> np.ndarray:
        """(n,) joint speed limits."""
        return np.array([j.speed_limit_rad_s for j in self.joints])

    @property
    def position_limits_rad(self) -> np.ndarray:
        """(n, 2) joint position limits [low, high]."""
        return np.array([j.position_limits_rad for j in self.joints])

    @cached_property
    def arrays(self) -> RobotArrays:
        """Packed kernel inputs, with the payload merged into link n (parallel-axis theorem)."""
        mass = np.array([b.mass_kg for b in self.links])
        com = np.array([b.com_m for b in self.links])
        inertia = np.array([b.inertia_matrix for b in self.links])
        tip = np.array(self.tip_m)
        m_p = self.payload.mass_kg
        if m_p > 0.0:
            m_n, c_n = mass[-1], com[-1].copy()
            total = m_n + m_p
            c_new = (m_n * c_n + m_p * tip) / total
            inertia[-1] = (_shifted(inertia[-1], m_n, c_n - c_new)
                           + _shifted(inertia_tensor("payload", self.payload.inertia_kgm2), m_p, tip - c_new))
            mass[-1] = total
            com[-1] = c_new
        return RobotArrays(
            joint_pos=np.array([j.origin_m for j in self.joints]),
            joint_rot=np.array([j.rotation_matrix for j in self.joints]),
            rotated=np.array([0.0 if j.rotation == IDENTITY_ROTATION else 1.0 for j in self.joints]),
            joint_axis=np.array([j.axis for j in self.joints]),
            prismatic=np.array([1.0 if j.kind == PRISMATIC else 0.0 for j in self.joints]),
            mass=mass,
            com=com,
            inertia=inertia,
            rotor=np.array([j.rotor_inertia_kgm2 for j in self.joints]),
            viscous=np.array([j.viscous_Nms for j in self.joints]),
            coulomb=np.array([j.coulomb_Nm for j in self.joints]),
            coulomb_eps=self.coulomb_smoothing_rad_s,
            gravity=np.array([0.0, 0.0, -self.gravity_m_s2]),
            tip=tip,
        )

    @cached_property
    def packed(self) -> PackedRobot:
        """The arm as the public dynamics and kinematics functions pass it to their kernels
        (model/calls.py): `arrays` packed into one array, with n zeros and n. Made once,
        like `arrays` (a Robot is frozen: another payload is another Robot, with arrays of its own)."""
        n = self.n_joints
        return PackedRobot(self.arrays.packed(), (0.0,) * n, n)


def puma_like(geometry: Geometry, links: tuple[RigidBody, RigidBody, RigidBody],
              joints: tuple[Joint, Joint, Joint], *, name: str = "custom") -> Robot:
    """A 3-joint PUMA-like arm: `joints` (motor, friction, limits) placed by `geometry` on PUMA_AXES."""
    placed = tuple(replace(j, origin_m=origin, axis=axis, rotation=IDENTITY_ROTATION, kind=REVOLUTE,
                           name=j.name or default_name)
                   for j, origin, axis, default_name in zip(joints, geometry.joint_origins_m, PUMA_AXES,
                                                              PUMA_JOINT_NAMES))
    if len(links) != 3 or len(placed) != 3:
        raise ConfigError("a PUMA-like arm has 3 links and 3 joints")
    return Robot(links=links, joints=placed, tip_m=geometry.tip_m, geometry=geometry, name=name)


def _shifted(inertia_com: np.ndarray, mass: float, offset: np.ndarray) -> np.ndarray:
    """Inertia about a point displaced by -offset from the centre of mass (parallel-axis theorem)."""
    return inertia_com + mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))

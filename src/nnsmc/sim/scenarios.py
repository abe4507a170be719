"""Scenarios: what happens during a run (reference trajectory, payload changes, disturbances, duration).

Scenarios are registered by name; `scenario(name, robot=None, **options)` builds one for `robot` (the
default arm if None), which sizes what depends on the arm (start and goal poses, speeds, payloads,
the circle), rejecting unknown options. Events take effect at the first control sample at or after
their time. The poses of a robot of any number of joints come from one rule (reference_poses).
"""

from __future__ import annotations

import inspect
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from .. import _plugins
from .._validation import as_tuple, finite_float, integer, joint_vector, positive_float, reject_unknown, vector
from ..errors import ConfigError, NnsmcWarning
from ..model.robot import Payload, Robot
from ..model.robots import default_robot, is_paper_arm
from ..sampling import DEFAULT_SAMPLE_TIME_S
from ..schema import parameter_types
from .trajectory import JointSpline, PTPMove, TipCircle, TipPath, Trajectory, ptp_duration

JointValues = float | tuple[float, ...]    # one value for every joint, or one per joint
LIMIT_MARGIN = 0.1      # reference poses keep this fraction of each joint's range from its limits
MOVE_RAD = 1.0          # the paper's move: every joint by 1 rad
PTP_PAPER_ARM_PAYLOAD_KG = 5.0   # the ptp scenario's payload step on the paper's arm


@dataclass(frozen=True)
class PayloadChange:
    """At time_s the tip payload becomes `payload`."""

    time_s: float
    payload: Payload

    def __post_init__(self) -> None:
        object.__setattr__(self, "time_s", finite_float("payload change time_s", self.time_s, low=0.0))


@dataclass(frozen=True)
class Disturbance:
    """An external joint torque torque_Nm (n,) acting from start_s until end_s (not clipped)."""

    start_s: float
    end_s: float
    torque_Nm: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_s", finite_float("disturbance start_s", self.start_s, low=0.0))
        object.__setattr__(self, "end_s", finite_float("disturbance end_s", self.end_s, low=self.start_s))
        object.__setattr__(self, "torque_Nm", as_tuple(joint_vector("disturbance torque_Nm", self.torque_Nm)))


@dataclass(frozen=True)
class Phase:
    """A stretch of the run scored on its own: the PTP move, or the rest after one load change."""

    label: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs besides the robot, the controller and the plant."""

    name: str
    duration_s: float
    trajectory: Trajectory | JointSpline | TipCircle | TipPath
    initial_payload: Payload = field(default_factory=Payload)
    payload_changes: tuple[PayloadChange, ...] = ()
    disturbances: tuple[Disturbance, ...] = ()
    sample_time_s: float = DEFAULT_SAMPLE_TIME_S
    payload_rule: str = ""      # how the payload was sized (PayloadSize.rule), for the summary

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration_s", positive_float("duration_s", self.duration_s))
        object.__setattr__(self, "sample_time_s", positive_float("sample_time_s", self.sample_time_s))
        object.__setattr__(self, "payload_changes",
                           tuple(sorted(self.payload_changes, key=lambda c: c.time_s)))
        object.__setattr__(self, "disturbances", tuple(self.disturbances))
        last_event = max([self.trajectory.end_s]
                         + [c.time_s for c in self.payload_changes]
                         + [d.start_s for d in self.disturbances])
        samples = self.duration_s / self.sample_time_s
        if not math.isfinite(samples):
            raise ConfigError(f"duration_s / sample_time_s = {self.duration_s} / {self.sample_time_s} is too "
                              f"many samples to count")
        if abs(samples - round(samples)) > 1e-6:
            raise ConfigError(f"duration_s = {self.duration_s} s must be a whole number of sample periods "
                              f"({self.sample_time_s} s)")
        if self.duration_s <= last_event:
            raise ConfigError(f"duration_s = {self.duration_s} s must be longer than the scenario's last "
                              f"event at {last_event} s")

    @property
    def n_samples(self) -> int:
        """Number of control samples, t_k = k Ts for k = 0 .. n_samples - 1."""
        return int(round(self.duration_s / self.sample_time_s)) + 1

    @property
    def q0_rad(self) -> np.ndarray:
        return np.array(self.trajectory.q0_rad)

    @property
    def phases(self) -> tuple[Phase, ...]:
        """The motion phase from t = 0, then one phase per payload change, each up to the next."""
        starts = [("ptp", 0.0)] + [(f"load{i + 1}", c.time_s) for i, c in enumerate(self.payload_changes)]
        ends = [s for _, s in starts[1:]] + [self.duration_s]
        return tuple(Phase(label, start, end) for (label, start), end in zip(starts, ends))


def with_payload_scale(scen: Scenario, factor: float) -> Scenario:
    """The same scenario with every payload's mass and inertia multiplied by `factor` (> 0)."""
    factor = positive_float("payload_scale", factor)

    def scale(p: Payload) -> Payload:
        return Payload(p.mass_kg * factor, tuple(factor * v for v in p.inertia_kgm2))

    return replace(scen, initial_payload=scale(scen.initial_payload),
                   payload_changes=tuple(PayloadChange(c.time_s, scale(c.payload)) for c in scen.payload_changes))


ScenarioFactory = Callable[..., Scenario]
_REGISTRY: dict[str, ScenarioFactory] = {}


def register_scenario(name: str) -> Callable[[ScenarioFactory], ScenarioFactory]:
    """Decorator: register a factory `factory(robot, *, **options) -> Scenario` (the robot it is
    built for, then keyword-only options)."""
    def decorate(factory: ScenarioFactory) -> ScenarioFactory:
        _REGISTRY[name] = factory
        return factory
    return decorate


def _plugin(name: str, factory: object) -> ScenarioFactory:
    """The factory of a scenario plug-in (ConfigError if it is not callable)."""
    if not callable(factory):
        raise ConfigError(f"{factory!r} is not a scenario factory")
    return factory


def _load_plugins() -> None:
    _plugins.load(_plugins.SCENARIO_GROUP, _REGISTRY, _plugin)


def scenario_names() -> list[str]:
    _load_plugins()
    return sorted(_REGISTRY)


def scenario_factory(name: str) -> ScenarioFactory:
    """The registered factory of scenario `name` (its keyword-only parameters are the options)."""
    _load_plugins()
    if name not in _REGISTRY:
        raise ConfigError(f"unknown scenario {name!r}; known: {scenario_names()}")
    return _REGISTRY[name]


def scenario_table_types(name: str) -> dict[str, object]:
    """{key: type} of a [scenario] table of an experiment file naming scenario `name` (schema.check_table)."""
    return {"name": str, **parameter_types(scenario_factory(name))}


def scenario(name: str, robot: Robot | None = None, **options: object) -> Scenario:
    """Build the registered scenario `name` for `robot` (default_robot() if None) with the options."""
    factory = scenario_factory(name)
    allowed = [p for p in inspect.signature(factory).parameters if p != "robot"]
    reject_unknown("option", options, allowed, f" for scenario {name!r}")
    return factory(robot if robot is not None else default_robot(), **options)


def reference_poses(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """(start, goal) of the PTP move of every joint, for any robot: start is the zero pose moved
    inside [low + m, high - m] (m = LIMIT_MARGIN of each joint's range); goal moves every joint by
    MOVE_RAD, upwards where that stays inside the same band, else downwards (else to the band's far
    end). The 3-joint arms move from 0 to 1 rad, the paper's experiment."""
    limits = robot.position_limits_rad
    margin = LIMIT_MARGIN * (limits[:, 1] - limits[:, 0])
    low, high = limits[:, 0] + margin, limits[:, 1] - margin
    start = np.clip(0.0, low, high)
    up, down = start + MOVE_RAD, start - MOVE_RAD
    goal = np.where(up <= high, up, np.where(down >= low, down, np.where(high - start >= start - low, high, low)))
    return start, goal


def _joint_values(robot: Robot, name: str, value: JointValues | None, default: np.ndarray) -> np.ndarray:
    """A scenario option of one value per joint (a number: the same for every joint; None: default)."""
    return default.copy() if value is None else vector(name, value, robot.n_joints)


def _move(robot: Robot, start: np.ndarray, goal: np.ndarray, move_duration_s: float | None,
          speed_fraction: float) -> PTPMove:
    """The PTP move from rest at start to goal: over move_duration_s, or, if None, as fast as
    speed_fraction of the robot's joint speed limits allows."""
    if move_duration_s is None:
        fraction = finite_float("speed_fraction", speed_fraction, low=0.0, low_inclusive=False, high=1.0)
        move_duration_s = ptp_duration(start, goal, fraction * robot.speed_limits_rad_s)
    return PTPMove(0.0, move_duration_s, as_tuple(goal))


LOAD_TORQUES = ("payload", "total", "reference")
REFERENCE_SAMPLES = 400     # poses of the reference at which payload_along_reference checks the torques


@dataclass(frozen=True)
class PayloadSize:
    """A scenario's payload mass and the rule, in words, that gave it."""

    mass_kg: float
    rule: str


class MoveTooFast(ConfigError):
    """The arm's own torque along a reference's move exceeds the share a payload is sized to."""


def payload_along_reference(robot: Robot, trajectory: Trajectory, fraction: float, *,
                            rest_only: bool = False) -> float:
    """The largest tip point mass (kg) with which every joint's torque, the payload carried along the
    whole reference (gravity plus the move: M qdd + h + G + friction of Eq. 1, the arm's own part
    included; rest_only: at the rest at its end alone), stays within `fraction` of its motor's
    maximal torque. The torque is affine in the mass, tau_j(m) = tau0_j + m tau1_j, so each pose
    and joint bounds m in closed form. MoveTooFast if the arm's own torque already exceeds it."""
    from ..model.dynamics import inverse_dynamics

    fraction = finite_float("load_fraction", fraction, low=0.0, high=1.0)
    t = np.array([trajectory.end_s]) if rest_only else np.linspace(0.0, trajectory.end_s, REFERENCE_SAMPLES)
    poses = list(zip(*trajectory.sample(t)))
    bare, unit = robot.with_payload(0.0), robot.with_payload(1.0)
    own = np.array([inverse_dynamics(bare, *pose) for pose in poses])
    per_kg = np.array([inverse_dynamics(unit, *pose) for pose in poses]) - own
    limit = fraction * robot.torque_limits_Nm
    over = np.abs(own) > limit
    if over.any():
        k, j = np.argwhere(over)[0]
        raise MoveTooFast(f"the arm's own torque along the reference exceeds {fraction:g} of the limit of joint "
                          f"{robot.joint_names[j]} at t = {t[k]:.3f} s ({own[k, j]:.3g} of {limit[j] / fraction:.3g} N m)")
    loaded = np.abs(per_kg) > 0.0
    if not loaded.any():
        raise ConfigError("a tip payload exerts no torque on any joint along the reference")
    return float(np.min((limit - np.sign(per_kg) * own)[loaded] / np.abs(per_kg[loaded])))


def sized_payload(robot: Robot, trajectory: Trajectory, fraction: float, load_torque: str | None) -> PayloadSize:
    """The payload of a scenario for `robot`: on the paper's arm by the paper's reading
    (load_torque None: "total", at the goal pose, payload_for_load_fraction); on any other arm the
    largest that keeps every joint within `fraction` of its limit along the reference
    (payload_along_reference), capped by the arm's rated payload where it declares one."""
    if load_torque is None:
        load_torque = "total" if is_paper_arm(robot) else "reference"
    if load_torque not in LOAD_TORQUES:
        raise ConfigError(f"load_torque must be one of {list(LOAD_TORQUES)}, got {load_torque!r}")
    if load_torque != "reference":
        goal = np.array(trajectory.moves[-1].goal_rad) if trajectory.moves else trajectory.q0_rad
        mass = payload_for_load_fraction(robot, np.asarray(goal), fraction, load_torque)
        held = "the payload's and the arm's own" if load_torque == "total" else "the payload's own"
        reading = ", the paper's reading" if is_paper_arm(robot) else ""
        rule = (f"{held} gravity torque at the goal pose is {fraction:.0%} of the most loaded motor's maximal "
                f"torque (load_torque = {load_torque!r}{reading})")
    else:
        try:
            mass = payload_along_reference(robot, trajectory, fraction)
            where = "along the reference (gravity plus the move, the arm's own included)"
        except MoveTooFast as exc:     # a move as fast as the arm goes: the payload is sized at its rest
            mass = payload_along_reference(robot, trajectory, fraction, rest_only=True)
            where = f"at rest at the goal ({exc}, so the move is left out)"
        rule = (f"the largest payload with which every joint's torque {where} stays within {fraction:.0%} of its "
                f"limit (load_torque = 'reference')")
    rated = robot.rated_payload_kg
    if rated is not None and mass > rated:
        return PayloadSize(rated, f"the arm's rated payload, {rated:g} kg (the rule, {rule}, gives {mass:.3g} kg)")
    return PayloadSize(mass, rule)


def _given_payload(robot: Robot, payload_kg: float) -> PayloadSize:
    """A payload given as payload_kg: used as it is, with a warning if it exceeds the arm's rating."""
    rated = robot.rated_payload_kg
    if rated is not None and payload_kg > rated:
        warnings.warn(f"payload_kg = {payload_kg:g} kg exceeds the arm's rated payload of {rated:g} kg",
                      NnsmcWarning, stacklevel=3)
    return PayloadSize(payload_kg, "payload_kg given")


def payload_for_load_fraction(robot: Robot, q: np.ndarray, fraction: float, load_torque: str = "payload") -> float:
    """Tip point mass (kg) that loads the most loaded joint at pose q to `fraction` of its motor's
    maximal torque. load_torque "payload": the payload's own gravity torque is that fraction;
    "total": the payload's plus the arm's own gravity torque is (the paper's "80 % of the maximal
    torque on the robot tip" read either way, READING-NOTES 10)."""
    from ..model.dynamics import gravity_torque

    fraction = finite_float("load_fraction", fraction, low=0.0, high=1.0)
    if load_torque not in LOAD_TORQUES:
        raise ConfigError(f"load_torque must be one of {list(LOAD_TORQUES)}, got {load_torque!r}")
    arm = gravity_torque(robot.with_payload(0.0), q)
    per_kg = gravity_torque(robot.with_payload(1.0), q) - arm
    loaded = np.abs(per_kg) > 0.0
    if not np.any(loaded):
        raise ConfigError(f"a tip payload exerts no gravity torque at q = {q.tolist()}")
    own = np.sign(per_kg) * arm if load_torque == "total" else np.zeros(robot.n_joints)
    # s_j (G_arm_j + m g_j) = fraction * limit_j, s_j = sign(g_j): the smallest m over the joints
    masses = (fraction * robot.torque_limits_Nm - own)[loaded] / np.abs(per_kg[loaded])
    mass = float(np.min(masses))
    if mass < 0.0:
        raise ConfigError(f"the arm's own gravity at q = {q.tolist()} already exceeds {fraction:g} of a motor's "
                          f"maximal torque: no payload gives load_fraction = {fraction:g} with load_torque = 'total'")
    return mass


@register_scenario("ptp")
def _ptp(robot: Robot, *, start_rad: JointValues | None = None, goal_rad: JointValues | None = None,
         move_duration_s: float | None = 1.0, speed_fraction: float = 1.0, payload_kg: float | None = None,
         payload_time_s: float = 3.0, duration_s: float = 6.0,
         sample_time_s: float = DEFAULT_SAMPLE_TIME_S) -> Scenario:
    """PTP move of all joints from start_rad to goal_rad (default: reference_poses, 0 to 1 rad on the
    3-joint arms), then a payload step at rest: payload_kg, by default 5 kg on the paper's arm and on
    any other the payload sized_payload gives at 80 % (load_torque "reference")."""
    start, goal = (_joint_values(robot, name, value, default) for name, value, default
                   in zip(("start_rad", "goal_rad"), (start_rad, goal_rad), reference_poses(robot)))
    trajectory = Trajectory(as_tuple(start), (_move(robot, start, goal, move_duration_s, speed_fraction),))
    if payload_kg is None:
        load = (PayloadSize(PTP_PAPER_ARM_PAYLOAD_KG, "5 kg on the paper's arm") if is_paper_arm(robot)
                else sized_payload(robot, trajectory, 0.8, "reference"))
    else:
        load = _given_payload(robot, finite_float("payload_kg", payload_kg, low=0.0))
    return Scenario(
        name="ptp",
        duration_s=duration_s,
        trajectory=trajectory,
        payload_changes=(PayloadChange(payload_time_s, Payload(load.mass_kg)),),
        sample_time_s=sample_time_s,
        payload_rule=load.rule,
    )


@register_scenario("hold")
def _hold(robot: Robot, *, q_rad: JointValues | None = None, payload_kg: float = 0.0, payload_time_s: float = 0.0,
          duration_s: float = 2.0, sample_time_s: float = DEFAULT_SAMPLE_TIME_S) -> Scenario:
    """Hold the pose q_rad (default: the goal of reference_poses, 1 rad on the 3-joint arms; no
    motion); the payload is put on at payload_time_s (0: from the start)."""
    q = as_tuple(_joint_values(robot, "q_rad", q_rad, reference_poses(robot)[1]))
    payload_time_s = finite_float("payload_time_s", payload_time_s, low=0.0)
    load = Payload(payload_kg)
    at_start = payload_time_s == 0.0
    return Scenario(
        name="hold",
        duration_s=duration_s,
        trajectory=Trajectory(q),
        initial_payload=load if at_start else Payload(),
        payload_changes=() if at_start else (PayloadChange(payload_time_s, load),),
        sample_time_s=sample_time_s,
    )


@register_scenario("paper")
def _paper(robot: Robot, *, start_rad: JointValues | None = None, goal_rad: JointValues | None = None,
           move_duration_s: float | None = 1.0,
           speed_fraction: float = 1.0, load_fraction: float = 0.8, load_torque: str | None = None,
           payload_kg: float | None = None, first_change_s: float = 5.0, change_interval_s: float = 5.0,
           n_changes: int = 4, duration_s: float = 25.0,
           sample_time_s: float = DEFAULT_SAMPLE_TIME_S) -> Scenario:
    """Section 2 of the paper, for any robot: PTP of all joints from start_rad to goal_rad (default:
    reference_poses, 0 to 1 rad on the 3-joint arms), then at rest the payload is put on and taken
    off n_changes times. The payload mass defaults to sized_payload at load_fraction (80 %): on the
    paper's arm the most loaded motor's maximal torque at the goal pose, the payload's and the arm's
    own gravity together (load_torque "total", the reading the reading search chose,
    docs/RESULTS.md); on any other arm every joint along the reference ("reference"), capped by the
    arm's rated payload."""
    start, goal = (_joint_values(robot, name, value, default) for name, value, default
                   in zip(("start_rad", "goal_rad"), (start_rad, goal_rad), reference_poses(robot)))
    n_changes = integer("n_changes", n_changes, low=0)
    change_interval_s = positive_float("change_interval_s", change_interval_s)
    trajectory = Trajectory(as_tuple(start), (_move(robot, start, goal, move_duration_s, speed_fraction),))
    load = (sized_payload(robot, trajectory, load_fraction, load_torque) if payload_kg is None
            else _given_payload(robot, positive_float("payload_kg", payload_kg)))
    changes = tuple(PayloadChange(first_change_s + i * change_interval_s,
                                  Payload(load.mass_kg if i % 2 == 0 else 0.0)) for i in range(n_changes))
    return Scenario(
        name="paper",
        duration_s=duration_s,
        trajectory=trajectory,
        payload_changes=changes,
        sample_time_s=sample_time_s,
        payload_rule=load.rule,
    )


CIRCLE_RADII_M = (0.1, 0.05, 0.025)     # the default circle: the first radius the arm reaches all round


def paper_changes_before(duration_s: float) -> int:
    """How many of the `paper` scenario's payload changes (at its default times) come before
    duration_s: a run shortened to duration_s drops the others (reproduce and compare --duration)."""
    defaults = inspect.signature(_paper).parameters
    first, interval = defaults["first_change_s"].default, defaults["change_interval_s"].default
    before = math.ceil((positive_float("duration_s", duration_s) - first) / interval)
    return min(max(before, 0), defaults["n_changes"].default)


@register_scenario("circle")
def _circle(robot: Robot, *, radius_m: float | None = None, period_s: float = 2.0, laps: float = 2.0,
            centre_q_rad: JointValues | None = None,
            payload_kg: float = 0.0, duration_s: float = 7.0, sample_time_s: float = DEFAULT_SAMPLE_TIME_S) -> Scenario:
    """Tracking: the tip follows a vertical circle of radius_m, centred on the tip at joint angles
    centre_q_rad (default (1, 1, 1.5) rad on the PUMA-like arms, the goal of reference_poses on any
    other, where the inverse kinematics starts from it), in the vertical plane through the base z
    axis and that centre, from rest, for `laps` turns of period_s, with a constant tip payload (0 by
    default). The default radius is the first of CIRCLE_RADII_M that the arm reaches all round (0.1 m
    on every built-in arm but the Pelican, whose reference pose is 64 mm inside its reach: 0.05 m)."""
    default_centre = np.array([1.0, 1.0, 1.5]) if robot.geometry is not None else reference_poses(robot)[1]
    q_c = _joint_values(robot, "centre_q_rad", centre_q_rad, default_centre)
    from ..model.kinematics import tip_position

    centre = tip_position(robot, q_c)
    horizontal = np.hypot(centre[0], centre[1])
    if horizontal < 1e-9:
        raise ConfigError(f"the circle's centre {centre.tolist()} lies on the base z axis: choose centre_q_rad "
                          f"so that the tip is off the axis")
    radial = np.array([centre[0], centre[1], 0.0]) / horizontal
    radii = CIRCLE_RADII_M if radius_m is None else (radius_m,)
    for i, radius in enumerate(radii):
        try:
            circle = TipCircle(robot, as_tuple(centre), radius, u=as_tuple(radial), v=(0.0, 0.0, 1.0),
                               period_s=period_s, laps=laps, seed_q_rad=as_tuple(q_c))
            break
        except ConfigError as exc:
            if i == len(radii) - 1:
                if radius_m is not None:
                    raise
                raise ConfigError(f"the arm reaches no circle of the default radii {list(CIRCLE_RADII_M)} m "
                                  f"around the tip at centre_q_rad = {q_c.tolist()} ({exc}): choose "
                                  f"centre_q_rad or radius_m") from None
    return Scenario(name="circle", duration_s=duration_s, trajectory=circle,
                    initial_payload=Payload(payload_kg), sample_time_s=sample_time_s)


@register_scenario("waypoints")
def _waypoints(robot: Robot, *, times_s: list[float] | None = None, q_rad: list[list[float]] | None = None,
               tip_m: list[list[float]] | None = None, payload_kg: float = 0.0, payload_time_s: float = 0.0,
               duration_s: float | None = None, sample_time_s: float = DEFAULT_SAMPLE_TIME_S) -> Scenario:
    """A reference of your own: the spline through joint waypoints `q_rad` (JointSpline) or through
    tip waypoints `tip_m` in metres, base frame (TipPath, followed by the robot's inverse kinematics), reached at
    `times_s`; exactly one of the two. The run starts at rest at the first waypoint. A tip payload of
    payload_kg (0) is put on at payload_time_s (0: from the start); duration_s defaults to 1 s after
    the last waypoint."""
    if times_s is None or (q_rad is None) == (tip_m is None):
        raise ConfigError("scenario 'waypoints' needs times_s and exactly one of q_rad (joint waypoints) "
                          "and tip_m (tip waypoints)")
    trajectory = (JointSpline(times_s, q_rad) if q_rad is not None else TipPath(robot, times_s, tip_m))
    payload_time_s = finite_float("payload_time_s", payload_time_s, low=0.0)
    load = Payload(payload_kg)
    at_start = payload_time_s == 0.0
    return Scenario(
        name="waypoints",
        duration_s=trajectory.end_s + 1.0 if duration_s is None else duration_s,
        trajectory=trajectory,
        initial_payload=load if at_start else Payload(),
        payload_changes=() if at_start else (PayloadChange(payload_time_s, load),),
        sample_time_s=sample_time_s,
    )

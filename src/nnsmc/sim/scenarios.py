"""Scenarios: what happens during a run (reference trajectory, payload changes, disturbances, duration);
the registry and the built-in ones (their types: scenario_types.py; their payloads: payload_sizing.py).

Scenarios are registered by name; `scenario(name, robot=None, **options)` builds one for `robot` (the
default arm if None), which sizes what depends on the arm (start and goal poses, speeds, payloads,
the circle), rejecting unknown options. Events take effect at the first control sample at or after
their time. The poses of a robot of any number of joints come from one rule (reference_poses).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable

import numpy as np

from .. import _plugins
from .._validation import as_tuple, finite_float, integer, positive_float, reject_unknown, vector
from ..errors import ConfigError
from ..model.robot import Payload, Robot
from ..model.robots import default_robot, is_paper_arm
from ..sampling import DEFAULT_SAMPLE_TIME_S
from ..schema import parameter_types

# the scenario's types and the payload sizing, importable from here as before they had modules of their own
from .payload_sizing import LOAD_TORQUES as LOAD_TORQUES
from .payload_sizing import MoveTooFast as MoveTooFast
from .payload_sizing import PayloadSize, _given_payload, sized_payload
from .payload_sizing import payload_along_reference as payload_along_reference
from .payload_sizing import payload_for_load_fraction as payload_for_load_fraction
from .scenario_types import Disturbance as Disturbance
from .scenario_types import PayloadChange, Scenario
from .scenario_types import Phase as Phase
from .scenario_types import with_payload_scale as with_payload_scale
from .trajectory import JointSpline, PTPMove, TipCircle, TipPath, Trajectory, ptp_duration

JointValues = float | tuple[float, ...]    # one value for every joint, or one per joint
LIMIT_MARGIN = 0.1      # reference poses keep this fraction of each joint's range from its limits
MOVE_RAD = 1.0          # the paper's move: every joint by 1 rad
PTP_PAPER_ARM_PAYLOAD_KG = 5.0   # the ptp scenario's payload step on the paper's arm


ScenarioFactory = Callable[..., Scenario]
_REGISTRY: dict[str, ScenarioFactory] = {}


def register_scenario(name: str) -> Callable[[ScenarioFactory], ScenarioFactory]:
    """Register a scenario factory under `name` in this process (a decorator).

    A factory is `factory(robot, *, **options) -> Scenario`: the robot it is built for, then
    keyword-only options, which experiment files and `scenario(name, **options)` set.

    Parameters
    ----------
    name : str
        The name `scenario()`, `--scenario` and `[scenario] name` take.

    Returns
    -------
    callable
        The decorator: it registers the factory and returns it unchanged.
    """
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
    """The registered scenarios' names, built-ins and plug-ins.

    Returns
    -------
    list of str
        The names, sorted.
    """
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
    """Build a registered scenario for an arm.

    Parameters
    ----------
    name : str
        A registered scenario (scenario_names()): e.g. "paper" (the paper's PTP move and payload
        changes), "ptp", "hold", "circle", "waypoints".
    robot : Robot, optional
        The arm it is sized for (start and goal poses, payloads); default default_robot().
    **options
        The keyword-only parameters of the scenario's factory (docs/SIMULATION.md lists each
        scenario's options and units).

    Returns
    -------
    Scenario
        The scenario, built for that arm.

    Raises
    ------
    ConfigError
        If the name is not registered or an option is unknown or invalid.
    """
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

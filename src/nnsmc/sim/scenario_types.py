"""The Scenario and its events: payload changes and disturbances, the phases a run is scored by.

Events take effect at the first control sample at or after their time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .._validation import checked, finite_float, joint_vector, positive_float, set_fields, tupled
from ..errors import ConfigError
from ..model.robot import Payload
from ..sampling import DEFAULT_SAMPLE_TIME_S
from .trajectory import JointSpline, TipCircle, TipPath, Trajectory


@dataclass(frozen=True)
class PayloadChange:
    """A sudden change of the tip payload, the paper's load-change test (Section 2).

    Parameters
    ----------
    time_s : float
        When the payload changes, s, >= 0; it acts from the first control sample at or after it.
    payload : Payload
        The payload held at the tip from then on.

    Raises
    ------
    ConfigError
        If time_s is negative or not finite.
    """

    time_s: float
    payload: Payload

    def __post_init__(self) -> None:
        checked(self, "time_s", finite_float, label="payload change time_s", low=0.0)


@dataclass(frozen=True)
class Disturbance:
    """An external joint torque acting over an interval, on top of the motors' (not clipped by their
    limits): the disturbance T_d of Eq. (1).

    Parameters
    ----------
    start_s : float
        When it begins, s, >= 0.
    end_s : float
        When it ends, s, >= start_s.
    torque_Nm : array_like, shape (n,)
        The torque on each joint, N m (N for a prismatic joint).

    Raises
    ------
    ConfigError
        If a time is negative, not finite or out of order, or a torque is not finite.
    """

    start_s: float
    end_s: float
    torque_Nm: tuple[float, ...]

    def __post_init__(self) -> None:
        checked(self, "start_s", finite_float, label="disturbance start_s", low=0.0)
        checked(self, "end_s", finite_float, label="disturbance end_s", low=self.start_s)
        checked(self, "torque_Nm", tupled(joint_vector), label="disturbance torque_Nm")


@dataclass(frozen=True)
class Phase:
    """A stretch of the run scored on its own: the PTP move, or the rest after one load change."""

    label: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs besides the robot, the controller and the plant: the reference, the
    payloads and their changes, disturbances and the control period.

    Usually built by `scenario(name, robot, **options)` from a registered factory.

    Parameters
    ----------
    name : str
        The scenario's name, as the summaries show it.
    duration_s : float
        Simulated time, s, > 0: a whole number of sample periods, longer than the last event.
    trajectory : Trajectory, JointSpline, TipCircle or TipPath
        The reference q_ref(t), qd_ref(t), qdd_ref(t) and its start pose.
    initial_payload : Payload, default Payload()
        The payload held at the tip from t = 0.
    payload_changes : sequence of PayloadChange, default ()
        Sudden payload changes, kept in time order.
    disturbances : sequence of Disturbance, default ()
        External joint torques over intervals.
    sample_time_s : float, default DEFAULT_SAMPLE_TIME_S (0.002)
        The control period Ts, s, > 0 (the paper's 2 ms).
    payload_rule : str, default ""
        How the payload was sized for the arm (PayloadSize.rule), for the summary.

    Raises
    ------
    ConfigError
        If the duration or period is not positive, is not a whole number of periods, or does not
        outlast the last event.
    """

    name: str
    duration_s: float
    trajectory: Trajectory | JointSpline | TipCircle | TipPath
    initial_payload: Payload = field(default_factory=Payload)
    payload_changes: tuple[PayloadChange, ...] = ()
    disturbances: tuple[Disturbance, ...] = ()
    sample_time_s: float = DEFAULT_SAMPLE_TIME_S
    payload_rule: str = ""      # how the payload was sized (PayloadSize.rule), for the summary

    def __post_init__(self) -> None:
        checked(self, "duration_s", positive_float)
        checked(self, "sample_time_s", positive_float)
        set_fields(self, payload_changes=tuple(sorted(self.payload_changes, key=lambda c: c.time_s)),
                   disturbances=tuple(self.disturbances))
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

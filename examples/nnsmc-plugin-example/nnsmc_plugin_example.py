"""An nnsmc plug-in: a controller, a scenario and a plant defined outside nnsmc, on its public API only."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import nnsmc


@dataclass(frozen=True)
class PIDOptions:
    """Gains per joint: kp (N m/rad), ki (N m/(rad s)), kd (N m s/rad)."""

    kp: tuple[float, float, float] = (2500.0, 2500.0, 900.0)
    ki: tuple[float, float, float] = (2000.0, 2000.0, 700.0)
    kd: tuple[float, float, float] = (120.0, 100.0, 30.0)

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 3 or min(value) < 0.0:
                raise nnsmc.ConfigError(f"{name} must be 3 numbers >= 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)


class PIDController(nnsmc.Controller):
    """PID on each joint plus the nominal gravity torque: tau = Kp e + Ki int(e) + Kd e_dot + G_hat(q)."""

    name = "pid"
    Options = PIDOptions
    tuned_options = ("kp", "ki", "kd")       # what `nnsmc tune` searches

    def __init__(self, robot, options, **kwargs) -> None:
        super().__init__(robot, options, **kwargs)
        self.kp, self.ki, self.kd = (np.array(options.kp), np.array(options.ki), np.array(options.kd))
        self.reset()

    def _reset(self) -> None:
        self.integral = np.zeros(3)

    def _step(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        error = q_ref - q
        self.integral += error * self.sample_time_s
        return (self.kp * error + self.ki * self.integral + self.kd * (qd_ref - qd)
                + nnsmc.gravity_torque(self.robot, q))


def there_and_back(robot: nnsmc.Robot, *, goal_rad: float = 0.5, move_s: float = 1.0, pause_s: float = 1.0,
                   duration_s: float = 4.0, sample_time_s: float = 0.002) -> nnsmc.Scenario:
    """All joints to goal_rad and back to 0 (two quintic moves with a pause), no payload; the same for
    every robot it is built for."""
    goal = (goal_rad,) * 3
    moves = (nnsmc.PTPMove(0.0, move_s, goal), nnsmc.PTPMove(move_s + pause_s, move_s, (0.0, 0.0, 0.0)))
    return nnsmc.Scenario(name="there_and_back", duration_s=duration_s,
                          trajectory=nnsmc.Trajectory((0.0, 0.0, 0.0), moves), sample_time_s=sample_time_s)


class DelayedTorquePlant(nnsmc.AnalyticPlant):
    """The analytic plant behind a drive that applies each torque one sample late (a transport delay
    of one period): over the sample after k it applies the torque commanded at k - 1 (zero at first).
    It declares no compiled engine, so the loop runs it in Python."""

    name = "delayed"
    options = {"substeps": int}

    def reset(self, q0, qd0) -> None:
        super().reset(q0, qd0)
        self.held = np.zeros(self.robot.n_joints)

    def advance(self, tau_Nm, duration_s, external_Nm=None) -> None:
        applied, self.held = self.held, np.array(tau_Nm, dtype=float)
        super().advance(applied, duration_s, external_Nm)

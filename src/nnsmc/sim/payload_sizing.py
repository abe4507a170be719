"""The payload of a scenario sized to the arm: a load fraction of its motors' torques at a pose
(the paper's reading) or along the whole reference (any other arm), capped by its rated payload.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .._validation import finite_float
from ..errors import ConfigError, NnsmcWarning
from ..model.robot import Robot
from ..model.robots import is_paper_arm
from .trajectory import Trajectory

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
                          f"{robot.joint_names[j]} at t = {t[k]:.3f} s "
                          f"({own[k, j]:.3g} of {limit[j] / fraction:.3g} N m)")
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

"""The `calls` anchor: nnsmc's public dynamics and kinematics functions called from Python with NumPy
arrays, against Pinocchio's equivalents on the arm exported with `to_mjcf` and read by Pinocchio's MJCF
parser (`mass_matrix` / `crba`, `bias_torque` / `rnea` at zero acceleration, `gravity_torque` /
`computeGeneralizedGravity`, `inverse_dynamics` / `rnea` with an acceleration (nnsmc's adds the
friction torque, which Pinocchio's arm has not), `forward_dynamics` / `aba`, `tip_position` /
`framesForwardKinematics` and the tip frame, `tip_jacobian` / `computeFrameJacobian`, world-aligned);
optionally an earlier revision's function too, timed in the same alternation.

Each call is timed in blocks of CALLS calls, the sides alternated `rounds` times; the median block
gives a call's time, and the ratio is nnsmc's time over the anchor's (above 1: nnsmc is slower). The
largest difference of the two sides' results is given beside each call (the same arm, the same state).
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import numpy as np
import pinocchio as pin

import nnsmc  # the calls as a user makes them: nnsmc.mass_matrix, 1-2 % slower than the module's own name

from ...model.mjcf import to_mjcf
from ...model.robot import Robot
from .timing import alternated, wall

CALLS = 2000


def _calls(fn) -> None:
    for _ in range(CALLS):
        fn()


def paired(sides: dict, rounds: int) -> dict[str, float]:
    """Median time of a call of each of `sides` (name: callable), s, in blocks of CALLS calls alternated
    `rounds` times (after one warm-up each)."""
    for fn in sides.values():
        fn()
    return {name: t / CALLS for name, t in
            alternated({name: lambda fn=fn: wall(lambda: _calls(fn)) for name, fn in sides.items()}, rounds).items()}


def pinocchio_of(robot: Robot, folder: Path):
    """Pinocchio's model, data and tip frame of `robot`, read from its MJCF file written in `folder`."""
    path = folder / f"{robot.name}.xml"
    path.write_text(to_mjcf(robot))
    model = pin.buildModelFromMJCF(str(path))
    return model, model.createData(), model.getFrameId("tip")


def calls(robot: Robot, folder: Path, rounds: int, before: ModuleType | None = None) -> list[dict]:
    """A row per function for one arm (`before`: an earlier revision's package, timed too)."""
    model, data, tip = pinocchio_of(robot, folder)
    rng = np.random.default_rng(0)
    low, high = robot.position_limits_rad.T
    q, qd = rng.uniform(low, high), rng.uniform(-1, 1, robot.n_joints)
    tau = nnsmc.gravity_torque(robot, q)
    qdd = rng.uniform(-1, 1, robot.n_joints)
    zero = np.zeros(robot.n_joints)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def tip_pin():
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[tip].translation.copy()

    def jac_pin():
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobian(model, data, tip, frame)[:3].copy()

    pairs = {
        "mass_matrix / crba": (lambda: nnsmc.mass_matrix(robot, q), lambda: pin.crba(model, data, q)),
        "bias_torque / rnea": (lambda: nnsmc.bias_torque(robot, q, qd), lambda: pin.rnea(model, data, q, qd, zero)),
        "gravity_torque / computeGeneralizedGravity": (lambda: nnsmc.gravity_torque(robot, q),
                                                       lambda: pin.computeGeneralizedGravity(model, data, q)),
        "inverse_dynamics / rnea": (lambda: nnsmc.inverse_dynamics(robot, q, qd, qdd),
                                    lambda: pin.rnea(model, data, q, qd, qdd)),
        "forward_dynamics / aba": (lambda: nnsmc.forward_dynamics(robot, q, qd, tau),
                                   lambda: pin.aba(model, data, q, qd, tau)),
        "tip_position / framesForwardKinematics": (lambda: nnsmc.tip_position(robot, q), tip_pin),
        "tip_jacobian / computeFrameJacobian": (lambda: nnsmc.tip_jacobian(robot, q), jac_pin),
    }
    frictionless = robot.without_friction()      # Pinocchio's rnea and aba know no friction
    compare = {"bias_torque / rnea": lambda: nnsmc.bias_torque(frictionless, q, qd),
               "inverse_dynamics / rnea": lambda: nnsmc.inverse_dynamics(frictionless, q, qd, qdd),
               "forward_dynamics / aba": lambda: nnsmc.forward_dynamics(frictionless, q, qd, tau)}
    if before is not None:
        old = before.builtin_robot(robot.name)
        functions = {name.split(" / ")[0]: getattr(before, name.split(" / ")[0]) for name in pairs}
        arguments = {"mass_matrix": (q,), "bias_torque": (q, qd), "gravity_torque": (q,), "tip_position": (q,),
                     "inverse_dynamics": (q, qd, qdd), "forward_dynamics": (q, qd, tau), "tip_jacobian": (q,)}
    symmetric = {"mass_matrix / crba": lambda m: np.triu(m) + np.triu(m, 1).T}   # crba fills the upper part
    rows = []
    for name, (ours, anchor) in pairs.items():
        sides = {"ours": ours, "anchor": anchor}
        if before is not None:
            function, args = functions[name.split(" / ")[0]], arguments[name.split(" / ")[0]]
            sides["before"] = lambda: function(old, *args)
        times = paired(sides, rounds)
        theirs = symmetric.get(name, np.asarray)(np.array(anchor()))
        difference = float(np.max(np.abs(np.asarray(compare.get(name, ours)()) - theirs)))
        row = {"arm": robot.name, "call": name, "nnsmc_us": 1e6 * times["ours"], "anchor_us": 1e6 * times["anchor"],
               "ratio": times["ours"] / times["anchor"], "max_difference": difference}
        if before is not None:
            row |= {"before_us": 1e6 * times["before"], "before_ratio": times["before"] / times["anchor"],
                    "same_as_before": bool(np.array_equal(ours(), sides["before"]()))}
        rows.append(row)
    return rows

"""Checking a Robot against MuJoCo and Pinocchio, both built from the robot's file by their own
parsers (loading.py's compile_file and pinocchio_model): M(q), the bias h + g and the gravity torque
at seeded random states. load_robot (robots.py) runs it on every file it loads unless check=False.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from pathlib import Path

import mujoco
import numpy as np

from ..errors import ConfigError, NnsmcWarning
from .dynamics import bias_torque, gravity_torque, mass_matrix
from .file_engines import _source_path, compile_file, pinocchio_model
from .loading import _freeze_values
from .robot import Robot

CHECK_RTOL = 1e-8          # relative to the norm of the quantity compared
CHECK_ATOL = 1e-12         # N m (kg m^2 for M): floor for quantities that vanish (no gravity)
CHECK_STATES = 4

_Engine = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _mujoco_engine(model: mujoco.MjModel, names: tuple[str, ...], freeze: Mapping[str, float]) -> _Engine:
    """(q, qd) -> M, bias (h + g), gravity torque over the robot's joints, by MuJoCo."""
    data = mujoco.MjData(model)
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
    qadr, dadr = model.jnt_qposadr[ids], model.jnt_dofadr[ids]
    for n, v in freeze.items():
        data.qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]] = v
    full = np.zeros((model.nv, model.nv))

    def evaluate(q: np.ndarray, qd: np.ndarray):
        data.qpos[qadr], data.qvel[:] = q, 0.0
        mujoco.mj_forward(model, data)
        gravity = data.qfrc_bias[dadr].copy()
        data.qvel[dadr] = qd
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)
        return full[np.ix_(dadr, dadr)].copy(), data.qfrc_bias[dadr].copy(), gravity

    return evaluate


def _pinocchio_engine(path: Path, robot: Robot, freeze: Mapping[str, float],
                      gravity: np.ndarray) -> _Engine | str:
    """The same by Pinocchio built from the file itself, or the reason it cannot check the robot (its
    model lacks one of the joints, e.g. a body on several frozen joints). The armature is set from the
    robot (Pinocchio's parsers differ on it): this engine checks the rigid-body model, MuJoCo's checks
    the armature."""
    import pinocchio as pin

    model = pinocchio_model(path)
    ids = {n: model.getJointId(n) for n in (*robot.joint_names, *freeze)}
    missing = [n for n, i in ids.items() if i >= model.njoints or model.joints[i].nv != 1]
    if missing:
        return f"Pinocchio's model of {path.name} has no 1-dof joints named {missing}"
    model.gravity.linear = gravity
    armature = np.zeros(model.nv)
    vidx = [model.joints[ids[n]].idx_v for n in robot.joint_names]
    armature[vidx] = [j.rotor_inertia_kgm2 for j in robot.joints]
    model.armature = armature
    data = model.createData()

    def configuration(values: Mapping[str, float]) -> np.ndarray:
        q = pin.neutral(model)
        for n, v in values.items():
            joint = model.joints[ids[n]]
            q[joint.idx_q:joint.idx_q + joint.nq] = (np.cos(v), np.sin(v)) if joint.nq == 2 else v
        return q

    def evaluate(q: np.ndarray, qd: np.ndarray):
        x = configuration({**freeze, **dict(zip(robot.joint_names, q))})
        v = np.zeros(model.nv)
        v[vidx] = qd
        mass = pin.crba(model, data, x)
        mass = np.triu(mass) + np.triu(mass, 1).T
        bias = pin.rnea(model, data, x, v, np.zeros(model.nv))[vidx]
        return mass[np.ix_(vidx, vidx)], bias.copy(), pin.computeGeneralizedGravity(model, data, x)[vidx].copy()

    return evaluate


def verify_against_engines(robot: Robot, path: str | Path, *, freeze: Mapping[str, float] | None = None,
                           n_states: int = CHECK_STATES, seed: int = 0, rtol: float = CHECK_RTOL) -> dict[str, float]:
    """Compare a robot's M(q), bias h + g and gravity torque with MuJoCo's and Pinocchio's.

    MuJoCo's (mj_fullM, qfrc_bias) and Pinocchio's (crba, rnea, computeGeneralizedGravity), both built
    from the file, at n_states seeded random states inside the joint limits (|qd| up to the speed
    limits; frozen joints at `freeze`). A row i fails when |ours_i - theirs_i| > rtol |theirs| +
    CHECK_ATOL (norms over the whole quantity). Pinocchio is skipped, with an NnsmcWarning giving the
    reason, where its model lacks one of the robot's joints.

    Parameters
    ----------
    robot : Robot
        The arm loaded from the file.
    path : str or Path
        The MJCF (.xml) or URDF (.urdf) file it was loaded from.
    freeze : mapping of str to float, optional
        {joint name: value, rad (m for a prismatic joint)} of the joints held still when it was loaded.
    n_states : int, default CHECK_STATES (4)
        How many random states each engine is compared at.
    seed : int, default 0
        Seed of the random states.
    rtol : float, default CHECK_RTOL (1e-8)
        Relative tolerance, to the norm of the quantity compared.

    Returns
    -------
    dict of str to float
        The largest relative difference by "engine quantity" (e.g. "Pinocchio M(q)").

    Raises
    ------
    ConfigError
        Naming the quantity, the joint, the engine and the state, where a row fails; naming the
        engine, where one refuses the file.
    """
    path = _source_path(path)
    model = compile_file(path)
    frozen = _freeze_values(model, path, freeze)
    engines: dict[str, _Engine | str] = {
        "MuJoCo": _mujoco_engine(model, robot.joint_names, frozen),
        "Pinocchio": _pinocchio_engine(path, robot, frozen, model.opt.gravity.copy()),
    }
    rng = np.random.default_rng(seed)
    limits = robot.position_limits_rad
    worst: dict[str, float] = {}
    for engine, evaluate in engines.items():
        if isinstance(evaluate, str):
            warnings.warn(NnsmcWarning(f"{evaluate}: the loaded robot is checked against MuJoCo alone"),
                          stacklevel=2)
            continue
        for _ in range(n_states):
            q = rng.uniform(limits[:, 0], limits[:, 1])
            qd = rng.uniform(-1.0, 1.0, robot.n_joints) * robot.speed_limits_rad_s
            ours = (mass_matrix(robot, q), bias_torque(robot, q, qd), gravity_torque(robot, q))
            for quantity, a, b in zip(("M(q)", "bias h+g", "gravity torque"), ours, evaluate(q, qd)):
                scale = float(np.linalg.norm(b))
                rows = np.linalg.norm((a - b).reshape(robot.n_joints, -1), axis=1)
                key = f"{engine} {quantity}"
                worst[key] = max(worst.get(key, 0.0), float(rows.max()) / max(scale, CHECK_ATOL))
                bad = np.flatnonzero(rows > rtol * scale + CHECK_ATOL)
                if bad.size:
                    i = int(bad[np.argmax(rows[bad])])
                    raise ConfigError(
                        f"{path.name}: {quantity} row {robot.joint_names[i]!r} differs from {engine}'s by "
                        f"{rows[i] / max(scale, CHECK_ATOL):.1e} relative at q = {np.round(q, 4).tolist()}, "
                        f"qd = {np.round(qd, 4).tolist()}: the loaded model is not the file's")
    return worst

"""The joints of a loaded robot file (loading.py): each Joint's friction, rotor inertia, axis and
limits from MuJoCo's model, the torque limit the tightest bound of the joint's actuators, the speed
limit from the MJCF's numeric or the URDF's <limit velocity>, and the documented defaults (with an
NnsmcWarning naming the joints) where the file gives none.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from ..errors import ConfigError, NnsmcWarning
from .file_engines import _KINDS, _joint_name, pinocchio_model
from .robot import PRISMATIC, REVOLUTE, Joint

DEFAULT_TORQUE_LIMIT_NM = 100.0
DEFAULT_SPEED_LIMIT = {REVOLUTE: 2.0 * np.pi, PRISMATIC: 1.0}
DEFAULT_POSITION_LIMITS = {REVOLUTE: (-np.pi, np.pi), PRISMATIC: (-1.0, 1.0)}
SPEED_LIMIT_NUMERIC = "speed_limit_rad_s"


def _torque_limit(model: mujoco.MjModel, j: int) -> float | None:
    """The tightest bound on the joint's actuator force: actuatorfrcrange, the forcerange of any
    actuator on it, ctrlrange * gear * gain of a motor on it (None if nothing bounds it)."""
    bounds = []
    if model.jnt_actfrclimited[j]:
        bounds.append(model.jnt_actfrcrange[j])
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_trnid[a, 0] != j:
            continue
        if model.actuator_forcelimited[a]:
            bounds.append(model.actuator_forcerange[a])
        motor = (model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
                 and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
                 and model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE)
        if motor and model.actuator_ctrllimited[a]:
            bounds.append(model.actuator_ctrlrange[a] * abs(model.actuator_gear[a, 0] * model.actuator_gainprm[a, 0]))
    return min((float(min(-lo, hi)) for lo, hi in bounds), default=None)


def _speed_limits(model: mujoco.MjModel, path: Path) -> dict[int, float]:
    """Speed limit by joint id, from the MJCF's numeric or the URDF's <limit velocity>."""
    n = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, SPEED_LIMIT_NUMERIC)
    if n >= 0:
        data = model.numeric_data[model.numeric_adr[n]:model.numeric_adr[n] + model.numeric_size[n]]
        if len(data) != model.njnt:
            raise ConfigError(f"{path.name}: numeric {SPEED_LIMIT_NUMERIC!r} has {len(data)} values; the "
                              f"file has {model.njnt} joints (one value each, in file order)")
        return {j: float(v) for j, v in enumerate(data)}
    if path.suffix.lower() != ".urdf":
        return {}
    pin_model = pinocchio_model(path)
    limits = {}
    for j in range(model.njnt):
        i = pin_model.getJointId(_joint_name(model, j))
        if i < pin_model.njoints and pin_model.joints[i].nv == 1:
            v = float(pin_model.velocityLimit[pin_model.joints[i].idx_v])
            if np.isfinite(v) and v > 0.0:
                limits[j] = v
    return limits


def file_joints(model: mujoco.MjModel, path: Path, joint_ids: Sequence[int],
                placement: Sequence[tuple[np.ndarray, np.ndarray]]) -> tuple[Joint, ...]:
    """The Joint of each of the model's joints `joint_ids` (base to tip), its link frame placed by
    `placement` (rotation, origin) in the previous one's at q = 0."""
    speeds = _speed_limits(model, path)
    joints, defaults = [], {"torque": [], "speed": [], "position": []}
    for j, (rot, pos) in zip(joint_ids, placement):
        name, kind, dof = _joint_name(model, j), _KINDS[int(model.jnt_type[j])], model.jnt_dofadr[j]
        torque = _torque_limit(model, j)
        if torque is None:
            torque = DEFAULT_TORQUE_LIMIT_NM
            defaults["torque"].append(name)
        if j not in speeds:
            defaults["speed"].append(name)
        if not model.jnt_limited[j]:
            defaults["position"].append(name)
        try:
            joints.append(Joint(
                rotor_inertia_kgm2=model.dof_armature[dof], viscous_Nms=model.dof_damping[dof],
                coulomb_Nm=model.dof_frictionloss[dof], torque_limit_Nm=torque,
                speed_limit_rad_s=speeds.get(j, DEFAULT_SPEED_LIMIT[kind]),
                position_limits_rad=tuple(model.jnt_range[j]) if model.jnt_limited[j]
                else DEFAULT_POSITION_LIMITS[kind],
                origin_m=tuple(pos), axis=tuple(model.jnt_axis[j]), rotation=tuple(rot.ravel()),
                kind=kind, name=name))
        except ConfigError as error:
            raise ConfigError(f"{path.name}: joint {name!r}: {error}") from None
    for what, names in defaults.items():
        if names:
            warnings.warn(NnsmcWarning(f"{path.name}: no {what} limit for joints {names}: the documented "
                                       f"default is used (nnsmc.model.loading)"), stacklevel=4)
    return tuple(joints)

"""Reading a robot file: the checks before any engine sees it, MuJoCo's compiled model and
Pinocchio's, each engine's refusal or printed output turned into a ConfigError or an NnsmcWarning
naming the file; the MuJoCo model's names and joint kinds (loading.py turns the model into a Robot).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from .._engine_output import captured
from ..errors import ConfigError, NnsmcWarning
from .robot import PRISMATIC, REVOLUTE

ROBOT_FILE_SUFFIXES = (".xml", ".urdf")     # MJCF, URDF: the files load_file reads

_J = mujoco.mjtJoint
_KINDS = {int(_J.mjJNT_HINGE): REVOLUTE, int(_J.mjJNT_SLIDE): PRISMATIC}


def _source_path(source: str | Path) -> Path:
    path = Path(source)
    if path.suffix.lower() not in ROBOT_FILE_SUFFIXES:
        raise ConfigError(f"robot file {str(source)!r} is neither an MJCF (.xml) nor a URDF (.urdf) file")
    if not path.is_file():
        raise ConfigError(f"robot file {str(path)!r} does not exist")
    try:
        path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path.name}: not UTF-8 text (byte {error.start} is "
                          f"{error.object[error.start]:#04x}); a robot file is UTF-8 XML") from None
    return path


def _engine_read(path: Path, engine: str, read: Callable[[], Any]) -> Any:
    """read()'s model, the engine's printed output caught: ConfigError naming the file, with the
    engine's message (or read()'s own ConfigError) and what the engine printed, if it is refused;
    an NnsmcWarning with what the engine printed if it is read."""
    with captured() as printed:
        try:
            model, failure = read(), None
        except ConfigError as error:                    # read()'s own check of what the engine read
            model, failure = None, str(error)
        except (ValueError, RuntimeError) as error:     # MuJoCo's and Pinocchio's refusals
            model, failure = None, f"{path.name}: {engine} cannot read it: {' '.join(str(error).split())}"
    if failure is not None:
        said = f" ({engine} printed: {printed.brief()})" if printed.text and printed.text not in failure else ""
        raise ConfigError(failure + said)
    if printed.text:
        warnings.warn(NnsmcWarning(f"{path.name}: {engine} printed: {printed.brief()}"), stacklevel=4)
    return model


def compile_file(path: Path) -> mujoco.MjModel:
    """MuJoCo's model of the file (URDF: static bodies kept apart, geometry dropped). A negative
    mass or inertia is refused here: MuJoCo's compiler would set it to 0 on a body without a joint."""
    def read() -> mujoco.MjModel:
        spec = mujoco.MjSpec.from_file(str(path))
        for body in spec.bodies:
            for what, value in (("mass", body.mass), ("principal inertia", np.asarray(body.inertia).tolist())):
                if not np.all(np.asarray(value) >= 0.0):
                    raise ConfigError(f"{path.name}: body {body.name!r} has {what} {value}; it must be >= 0")
        if path.suffix.lower() == ".urdf":
            spec.compiler.fusestatic = False
            for geom in list(spec.geoms):
                spec.delete(geom)
            for mesh in list(spec.meshes):
                spec.delete(mesh)
        return spec.compile()
    return _engine_read(path, "MuJoCo", read)


def pinocchio_model(path: Path):
    """Pinocchio's model of the file, built by its own parser (urdfdom for a URDF)."""
    import pinocchio as pin

    build = pin.buildModelFromUrdf if path.suffix.lower() == ".urdf" else pin.buildModelFromMJCF
    return _engine_read(path, "Pinocchio", lambda: build(str(path)))


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int, fallback: str) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"{fallback}{i}"


def _body(model: mujoco.MjModel, b: int) -> str:
    return _name(model, mujoco.mjtObj.mjOBJ_BODY, b, "body")


def _joint_name(model: mujoco.MjModel, j: int) -> str:
    return _name(model, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")

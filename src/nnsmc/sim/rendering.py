"""Frames of an arm at a pose through MuJoCo's offscreen renderer (the Gymnasium environment's
`render_mode="rgb_array"`), headless by default.

The OpenGL context is MuJoCo's own for the backend MUJOCO_GL names (`egl`, `osmesa`, `glfw`), or EGL
when it is unset: EGL renders without a display through the system's Mesa (Debian: libegl1,
libegl-mesa0, libgl1-mesa-dri, libopengl0; `.ci/run` installs them). The context is chosen here, not
by `mujoco.Renderer`, because `mujoco.Renderer` takes the backend MUJOCO_GL named when MuJoCo was
first imported, which is before any environment is made.
"""

from __future__ import annotations

import importlib
import os

import mujoco
import numpy as np

from ..model.mjcf import to_mjcf
from ..model.robot import Robot

BACKENDS = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw", "glx": "mujoco.glfw"}
DEFAULT_BACKEND = "egl"     # headless
SYSTEM_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0"     # EGL through Mesa, Debian's names


def _gl_context(width: int, height: int):
    """A current OpenGL context of MUJOCO_GL's backend (EGL if unset) for a width x height frame."""
    backend = os.environ.get("MUJOCO_GL", "").strip().lower() or DEFAULT_BACKEND
    if backend not in BACKENDS:
        raise RuntimeError(f"MUJOCO_GL={backend!r} cannot render offscreen; use one of {sorted(BACKENDS)}")
    try:
        context = importlib.import_module(BACKENDS[backend]).GLContext(width, height)
    except (ImportError, OSError, RuntimeError, AttributeError) as exc:
        raise RuntimeError(f"no OpenGL context for MUJOCO_GL={backend} ({exc}); headless rendering needs "
                           f"EGL through Mesa (Debian: apt-get install {SYSTEM_PACKAGES})") from None
    context.make_current()
    return context


class ArmRenderer:
    """RGB frames (height, width, 3) uint8 of `robot` at joint angles q, seen from a fixed free camera
    that takes in the whole reach of the arm."""

    def __init__(self, robot: Robot, width: int = 480, height: int = 360) -> None:
        self.width, self.height = width, height
        self._model = mujoco.MjModel.from_xml_string(to_mjcf(robot))
        self._model.vis.global_.offwidth = max(width, self._model.vis.global_.offwidth)
        self._model.vis.global_.offheight = max(height, self._model.vis.global_.offheight)
        self._model.geom_rgba[:] = (0.9, 0.5, 0.15, 1.0)      # the links, orange on black
        self._model.vis.headlight.ambient[:] = 0.35
        self._model.vis.headlight.diffuse[:] = 0.75
        self._data = mujoco.MjData(self._model)
        self._context = _gl_context(width, height)
        self._scene = mujoco.MjvScene(self._model, maxgeom=1000)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(self._model, self._camera)
        reach = float(np.sum([np.linalg.norm(j.origin_m) for j in robot.joints]) + np.linalg.norm(robot.tip_m))
        self._camera.lookat[:] = (0.0, 0.0, 0.3 * reach)
        self._camera.distance = 2.2 * reach
        self._camera.azimuth, self._camera.elevation = 135.0, -20.0
        self._mjr = mujoco.MjrContext(self._model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        self._viewport = mujoco.MjrRect(0, 0, width, height)

    def frame(self, q: np.ndarray) -> np.ndarray:
        """The arm at joint angles q (n,), a fresh (height, width, 3) uint8 array."""
        self._data.qpos[:] = q
        mujoco.mj_kinematics(self._model, self._data)
        self._context.make_current()
        mujoco.mjv_updateScene(self._model, self._data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        mujoco.mjr_render(self._viewport, self._scene, self._mjr)
        pixels = np.empty((self.height, self.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(pixels, None, self._viewport, self._mjr)
        return np.flipud(pixels).copy()        # OpenGL's rows run bottom-up

    def close(self) -> None:
        """Free the OpenGL resources (idempotent)."""
        if self._context is not None:
            self._context.make_current()
            self._mjr.free()
            self._context.free()
            self._context = None

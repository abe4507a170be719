"""Loading a robot from a description file: an MJCF (.xml) or URDF (.urdf) file, read by MuJoCo's
compiler and turned into a Robot (robot.py). load_robot (robots.py) checks it against MuJoCo and
Pinocchio (verification.py) before returning it.

The file's bodies form a tree. A body on one hinge or slide joint that is not frozen starts a link;
every other body (no joint, or only frozen ones, held at their values) is merged into the link it
hangs on: total mass, centre of mass and inertia about it (parallel-axis theorem, I = sum_k R_k I_k
R_k^T + m_k (|r_k|^2 1 - r_k r_k^T)). So a side branch of fixed bodies (a counterweight, a tool, a
URDF link behind a fixed joint) becomes part of its link, and the links must form one chain from the
base; bodies fixed to the world are the base and carry no dynamics. MuJoCo places a joint at `pos`
in its body; the link's frame is the body's frame moved to that point (axes unchanged), so the joint
turns the link about its own origin. q is MuJoCo's qpos (a joint's `ref` is honoured).

Refused, with a ConfigError naming the file and the element: a file that is not UTF-8 or that MuJoCo
or Pinocchio refuses (their messages and printed output in the error, none on the terminal), more
than one root body (a link whose joint is missing), a negative mass or inertia, free and ball joints, a body on
several joints (unless all are frozen), two moving branches, equality constraints (loops; a joint coupling such as a
URDF <mimic> is accepted once every joint it couples is frozen), gravity not along -z, no joint left, more joints than
a Robot holds.

Conventions (docs/ROBOT.md):
- torque limit: the tightest of the joint's actuatorfrcrange (URDF <limit effort> arrives as this),
  the forcerange of an actuator on it, and ctrlrange * gear * gain of a motor on it; absent:
  DEFAULT_TORQUE_LIMIT_NM (N for a slide).
- speed limit: the MJCF's <numeric name="speed_limit_rad_s"> (one value per joint of the file, in
  file order), else the URDF's <limit velocity> (as Pinocchio reads it), else DEFAULT_SPEED_LIMIT
  (rad/s, or m/s for a slide).
- position limits: the joint's range; an unlimited joint gets DEFAULT_POSITION_LIMITS.
  A default in use is announced by an NnsmcWarning naming the joints.
- viscous friction = damping, Coulomb friction = frictionloss, rotor inertia = armature.
- URDF: MuJoCo's fusing of static bodies is turned off (compiler fusestatic), so links behind fixed
  joints keep their names and can be the tip; all geometry (visual and collision meshes) is dropped
  before compiling: the dynamics need only the <inertial> elements, and missing meshes do not matter.
- the code: reading the file by the engines in file_engines.py, the joints' limits and their
  defaults in file_joints.py, the tree of bodies turned into a chain of links here.
- the check: verification.verify_against_engines; Pinocchio is skipped (with an NnsmcWarning saying
  why) where its model lacks one of the joints (e.g. a body on several joints).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from .._validation import finite_float
from ..errors import ConfigError
from .file_engines import _KINDS, _body, _joint_name, _name, _source_path, compile_file
from .file_engines import ROBOT_FILE_SUFFIXES as ROBOT_FILE_SUFFIXES
from .file_engines import pinocchio_model as pinocchio_model
from .file_joints import DEFAULT_POSITION_LIMITS as DEFAULT_POSITION_LIMITS
from .file_joints import DEFAULT_SPEED_LIMIT as DEFAULT_SPEED_LIMIT
from .file_joints import DEFAULT_TORQUE_LIMIT_NM as DEFAULT_TORQUE_LIMIT_NM
from .file_joints import file_joints
from .robot import MAX_JOINTS, PRISMATIC, RigidBody, Robot

_REFUSED = {int(mujoco.mjtJoint.mjJNT_FREE): "a free joint (floating base)",
            int(mujoco.mjtJoint.mjJNT_BALL): "a ball joint"}


class _Pose(NamedTuple):
    """A frame in another: rotation (3, 3) and origin (3,); x_outer = rot @ x_inner + pos."""

    rot: np.ndarray
    pos: np.ndarray

    def __matmul__(self, other: _Pose) -> _Pose:
        return _Pose(self.rot @ other.rot, self.rot @ other.pos + self.pos)

    def point(self, x: np.ndarray) -> np.ndarray:
        return self.rot @ x + self.pos


_IDENTITY = _Pose(np.eye(3), np.zeros(3))


def _quat_mat(quat: np.ndarray) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out.reshape(3, 3)


def _motion(kind: str, axis: np.ndarray, q: float) -> _Pose:
    """The joint's own motion by q: a turn about axis, or a slide along it, through the origin."""
    if kind == PRISMATIC:
        return _Pose(np.eye(3), q * axis)
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, axis, q)
    return _Pose(_quat_mat(quat), np.zeros(3))


def _shift(x: np.ndarray) -> _Pose:
    return _Pose(np.eye(3), np.asarray(x, dtype=float))


def _refuse_unsupported(model: mujoco.MjModel, path: Path, freeze: Mapping[str, float]) -> None:
    """Several root bodies (a link whose joint is missing), floating bases, ball joints, bodies with
    several joints and equality constraints (closed loops, or couplings such as a URDF <mimic> unless
    every joint they couple is frozen)."""
    roots = [_body(model, b) for b in range(1, model.nbody) if model.body_parentid[b] == 0]
    if len(roots) > 1:
        raise ConfigError(f"{path.name}: {len(roots)} root links {roots} (bodies on the world); a robot file "
                          f"describes one serial chain from one base: is a joint missing, or a link attached "
                          f"to nothing?")
    for j in range(model.njnt):
        if int(model.jnt_type[j]) in _REFUSED:
            raise ConfigError(f"{path.name}: joint {_joint_name(model, j)!r} of body "
                              f"{_body(model, model.jnt_bodyid[j])!r} is {_REFUSED[int(model.jnt_type[j])]}; "
                              f"only a fixed-base serial chain of hinge and slide joints is supported")
    for b in range(1, model.nbody):
        names = [_joint_name(model, j) for j in _body_joints(model, b)]
        if len(names) > 1 and not set(names) <= set(freeze):
            raise ConfigError(f"{path.name}: body {_body(model, b)!r} has {len(names)} joints {names}; a link "
                              f"moves on one joint (freeze them all to hold the body still: {_how_to_freeze(names)})")
    for e in np.flatnonzero(model.eq_active0):
        name = _name(model, mujoco.mjtObj.mjOBJ_EQUALITY, e, "equality")
        if model.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
            raise ConfigError(f"{path.name}: equality constraint {name!r} closes a loop; only open serial "
                              f"chains are supported")
        coupled = [_joint_name(model, j) for j in (model.eq_obj1id[e], model.eq_obj2id[e]) if j >= 0]
        if not set(coupled) <= set(freeze):
            raise ConfigError(f"{path.name}: equality constraint {name!r} couples joints {coupled} (a URDF "
                              f"<mimic>?); freeze them to load the rest of the chain: {_how_to_freeze(coupled)}")


def _how_to_freeze(joints: list[str]) -> str:
    """How a user holds `joints` still, for the refusals that ask for it."""
    values = ",".join(f"{j}=0" for j in joints)
    return f"--freeze {values} on the command line, freeze = {{ {', '.join(f'{j} = 0.0' for j in joints)} }} in [robot]"


def _body_joints(model: mujoco.MjModel, b: int) -> range:
    return range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])


def _joint_motion(model: mujoco.MjModel, j: int, q: float) -> _Pose:
    """The body's frame moved by joint j at q (MuJoCo's qpos: the body sits as written at q = ref),
    about or along the axis through the joint's pos."""
    jpos = model.jnt_pos[j].copy()
    moved = _motion(_KINDS[int(model.jnt_type[j])], model.jnt_axis[j].copy(), q - model.qpos0[model.jnt_qposadr[j]])
    return _shift(jpos) @ moved @ _shift(-jpos)


class _Chain(NamedTuple):
    """The file's bodies grouped into links 1..n (0 = the base)."""

    joints: list[int]          # joint id of each link, base to tip
    placement: list[_Pose]     # each link frame in the previous one's at q = 0
    link: np.ndarray           # (nbody,) the link each body belongs to
    frame: list[_Pose]         # (nbody,) each body's MuJoCo frame in its link's frame at q = 0


def _chain(model: mujoco.MjModel, path: Path, freeze: Mapping[str, float]) -> _Chain:
    """Moving bodies start a link; the others (no joint, or only frozen ones) join their parent's."""
    link = np.zeros(model.nbody, dtype=int)
    frame, joints, placement = [_IDENTITY], [], []
    for b in range(1, model.nbody):
        parent = model.body_parentid[b]
        in_link = frame[parent] @ _Pose(_quat_mat(model.body_quat[b]), model.body_pos[b].copy())
        body_joints = _body_joints(model, b)
        if all(_joint_name(model, j) in freeze for j in body_joints):    # a fixed body (or held still)
            for j in body_joints:
                in_link = in_link @ _joint_motion(model, j, freeze[_joint_name(model, j)])
            link[b] = link[parent]
            frame.append(in_link)
            continue
        (j,) = body_joints
        name, jpos = _joint_name(model, j), model.jnt_pos[j].copy()
        k = link[parent]
        if k != len(joints):
            holder = _body(model, model.jnt_bodyid[joints[k - 1]]) if k else "world"
            raise ConfigError(f"{path.name}: body {holder!r} carries two moving branches (joints "
                              f"{_joint_name(model, joints[k])!r} and {name!r}); only a serial chain is "
                              f"supported (freeze one branch's joints to merge it into its parent: "
                              f"{_how_to_freeze([name])})")
        joints.append(j)
        placement.append(in_link @ _joint_motion(model, j, 0.0) @ _shift(jpos))
        link[b] = len(joints)
        frame.append(_shift(-jpos))
    if not joints:
        raise ConfigError(f"{path.name}: no hinge or slide joint left to control"
                          + (f" (frozen: {sorted(freeze)})" if freeze else ""))
    if len(joints) > MAX_JOINTS:
        raise ConfigError(f"{path.name}: {len(joints)} moving joints; a robot has at most {MAX_JOINTS} (freeze "
                          f"the others)")
    return _Chain(joints, placement, link, frame)


def _links(model: mujoco.MjModel, path: Path, chain: _Chain) -> tuple[RigidBody, ...]:
    """Each link's bodies merged: mass, centre of mass and inertia about it, in the link frame."""
    links = []
    for k, j in enumerate(chain.joints, start=1):
        members = np.flatnonzero(chain.link == k)
        mass = model.body_mass[members]
        total = float(mass.sum())
        centres = [chain.frame[b].point(model.body_ipos[b]) for b in members]
        com = sum(m * c for m, c in zip(mass, centres)) / total if total > 0.0 else np.zeros(3)
        inertia = np.zeros((3, 3))
        for b, m, c in zip(members, mass, centres):
            rot = chain.frame[b].rot @ _quat_mat(model.body_iquat[b])
            r = c - com
            inertia += rot @ np.diag(model.body_inertia[b]) @ rot.T + m * (r @ r * np.eye(3) - np.outer(r, r))
        try:
            links.append(RigidBody(total, tuple(com), (inertia[0, 0], inertia[1, 1], inertia[2, 2],
                                                       inertia[0, 1], inertia[0, 2], inertia[1, 2])))
        except ConfigError as error:
            raise ConfigError(f"{path.name}: link of joint {_joint_name(model, j)!r} (bodies "
                              f"{[_body(model, b) for b in members]}): {error}") from None
    return tuple(links)


def _tip(model: mujoco.MjModel, path: Path, chain: _Chain, tip: str | None) -> np.ndarray:
    """The tip in the last link's frame: a site's or a body's origin (default: site "tip", else the
    last body of the last link)."""
    last = len(chain.joints)
    on_last = [b for b in range(model.nbody) if chain.link[b] == last]
    sites = [s for s in range(model.nsite) if chain.link[model.site_bodyid[s]] == last]
    site_names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, s): s for s in sites}
    body_names = {_body(model, b): b for b in on_last}
    if tip is None:
        if "tip" in site_names:
            tip = "tip"
        else:
            return chain.frame[on_last[-1]].pos.copy()
    if tip in site_names:
        s = site_names[tip]
        return chain.frame[model.site_bodyid[s]].point(model.site_pos[s])
    if tip in body_names:
        return chain.frame[body_names[tip]].pos.copy()
    candidates = sorted(n for n in (*site_names, *body_names) if n)
    anywhere = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tip) >= 0
                or mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tip) >= 0)
    where = " is not on the last link" if anywhere else " is no body, link or site"
    raise ConfigError(f"{path.name}: tip {tip!r}{where}; candidates on the last link: {candidates} "
                      f"(--tip NAME on the command line, tip = ... in [robot])")


def _gravity(model: mujoco.MjModel, path: Path) -> float:
    g = model.opt.gravity
    if g[0] != 0.0 or g[1] != 0.0 or g[2] > 0.0:
        raise ConfigError(f"{path.name}: gravity {g.tolist()} is not along -z (the base frame's down)")
    return float(-g[2])


def _freeze_values(model: mujoco.MjModel, path: Path, freeze: Mapping[str, float] | None) -> dict[str, float]:
    freeze = dict(freeze or {})
    names = [_joint_name(model, j) for j in range(model.njnt)]
    unknown = sorted(set(freeze) - set(names))
    if unknown:
        raise ConfigError(f"{path.name}: cannot freeze unknown joints {unknown}; joints: {names}")
    return {name: finite_float(f"{path.name}: freeze[{name!r}]", v) for name, v in freeze.items()}


def load_file(source: str | Path, *, tip: str | None = None, freeze: Mapping[str, float] | None = None) -> Robot:
    """The Robot of an MJCF (.xml) or URDF (.urdf) file, unchecked (robots.load_robot resolves a
    built-in name or a file, checks its arguments' types and runs verification.py on it).

    tip: a body, site or URDF link (also one behind a fixed joint) on the last link whose origin is
    the tip; default the site "tip", else the origin of the last body of the last link.
    freeze: {joint name: value (rad or m)} of joints held still; their bodies join the parent link.
    The result's name is the file's stem, its source the file's SHA-256.
    """
    path = _source_path(source)
    model = compile_file(path)
    frozen = _freeze_values(model, path, freeze)
    _refuse_unsupported(model, path, frozen)
    chain = _chain(model, path, frozen)
    tip_m = tuple(_tip(model, path, chain, tip))
    links, joints = _links(model, path, chain), file_joints(model, path, chain.joints, chain.placement)
    gravity = _gravity(model, path)
    try:
        return Robot(links=links, joints=joints, tip_m=tip_m, gravity_m_s2=gravity,
                     name=path.stem, source=hashlib.sha256(path.read_bytes()).hexdigest())
    except ConfigError as error:
        raise ConfigError(f"{path.name}: {error}") from None

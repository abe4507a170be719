"""The robot's parameters: a frozen, validated description of the 3-DOF direct-drive PUMA-like arm.

Conventions (see docs/ROBOT.md): base frame z up; every link frame has its origin on its joint axis
and is parallel to the base frame at q = 0, where the arm is stretched horizontally along +x.
Joint 1 (waist) turns about +z, joint 2 (shoulder) about -y (positive lifts the upper arm), joint 3
(elbow) about +y (positive lowers the forearm relative to the upper arm). SI units throughout.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np

from ._validation import as_tuple, finite_float, positive_float, vector
from .errors import ConfigError

N_JOINTS = 3
GRAVITY_M_S2 = 9.81


def _inertia_matrix(name: str, values: object) -> np.ndarray:
    """(ixx, iyy, izz, ixy, ixz, iyz) -> symmetric (3, 3), checked to be a physical inertia tensor."""
    v = vector(name, values, 6)
    inertia = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
    eig = np.linalg.eigvalsh(inertia)
    if np.any(eig < 0):
        raise ConfigError(f"{name} must be positive semi-definite, got eigenvalues {eig.tolist()}")
    a, b, c = eig
    tol = 1e-12 * max(1.0, float(c))
    if a + b < c - tol:
        raise ConfigError(f"{name} violates the triangle inequality of principal moments "
                          f"({a:.4g} + {b:.4g} < {c:.4g}): not a physical rigid body")
    return inertia


@dataclass(frozen=True)
class RigidBody:
    """Inertial properties of one link, in that link's frame.

    mass_kg > 0; com_m (3,) the centre of mass; inertia_kgm2 = (ixx, iyy, izz, ixy, ixz, iyz) about
    the centre of mass, positive definite and satisfying the triangle inequality.
    """

    mass_kg: float
    com_m: tuple[float, float, float]
    inertia_kgm2: tuple[float, float, float, float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass_kg", positive_float("mass_kg", self.mass_kg))
        object.__setattr__(self, "com_m", as_tuple(vector("com_m", self.com_m, 3)))
        inertia = _inertia_matrix("inertia_kgm2", self.inertia_kgm2)
        if np.any(np.linalg.eigvalsh(inertia) <= 0):
            raise ConfigError("inertia_kgm2 of a link must be positive definite")
        object.__setattr__(self, "inertia_kgm2", as_tuple(vector("inertia_kgm2", self.inertia_kgm2, 6)))

    @property
    def inertia_matrix(self) -> np.ndarray:
        """(3, 3) inertia tensor about the centre of mass, kg m^2."""
        return _inertia_matrix("inertia_kgm2", self.inertia_kgm2)


@dataclass(frozen=True)
class Payload:
    """A load held at the tip: mass_kg >= 0, optional inertia about its own centre (at the tip),
    axes of the forearm (link 3) frame, (ixx, iyy, izz, ixy, ixz, iyz) in kg m^2."""

    mass_kg: float = 0.0
    inertia_kgm2: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass_kg", finite_float("payload mass_kg", self.mass_kg, low=0.0))
        inertia = _inertia_matrix("payload inertia_kgm2", self.inertia_kgm2)
        if self.mass_kg == 0.0 and np.any(inertia != 0.0):
            raise ConfigError("payload inertia_kgm2 must be zero when mass_kg is 0 (a massless body has "
                              "no inertia)")
        object.__setattr__(self, "inertia_kgm2",
                           as_tuple(vector("payload inertia_kgm2", self.inertia_kgm2, 6)))


@dataclass(frozen=True)
class Joint:
    """One direct-drive joint: rotor inertia about its axis (armature), friction, motor limits.

    Friction torque, Eq. (1) term F: viscous_Nms * qd + coulomb_Nm * tanh(qd / coulomb_smoothing_rad_s).
    """

    rotor_inertia_kgm2: float
    viscous_Nms: float
    coulomb_Nm: float
    torque_limit_Nm: float
    speed_limit_rad_s: float
    position_limits_rad: tuple[float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotor_inertia_kgm2",
                           finite_float("rotor_inertia_kgm2", self.rotor_inertia_kgm2, low=0.0))
        object.__setattr__(self, "viscous_Nms", finite_float("viscous_Nms", self.viscous_Nms, low=0.0))
        object.__setattr__(self, "coulomb_Nm", finite_float("coulomb_Nm", self.coulomb_Nm, low=0.0))
        object.__setattr__(self, "torque_limit_Nm", positive_float("torque_limit_Nm", self.torque_limit_Nm))
        object.__setattr__(self, "speed_limit_rad_s",
                           positive_float("speed_limit_rad_s", self.speed_limit_rad_s))
        lo, hi = vector("position_limits_rad", self.position_limits_rad, 2)
        if not lo < hi:
            raise ConfigError(f"position_limits_rad must satisfy low < high, got ({lo}, {hi})")
        object.__setattr__(self, "position_limits_rad", (float(lo), float(hi)))


@dataclass(frozen=True)
class Geometry:
    """PUMA-like link geometry in metres (the names follow the Puma560 DH parameters).

    shoulder_height_m: shoulder axis above the base origin (on the waist axis);
    upper_arm_m (a2): shoulder to elbow along the upper arm;
    shoulder_offset_m (d3): lateral (y) offset of the elbow from the shoulder;
    forearm_m (d4): elbow to tip along the forearm;
    forearm_offset_m (a3): tip offset perpendicular to the forearm, in the arm's plane.
    """

    shoulder_height_m: float = 0.6604
    upper_arm_m: float = 0.4318
    shoulder_offset_m: float = 0.15005
    forearm_m: float = 0.4318
    forearm_offset_m: float = 0.0203

    def __post_init__(self) -> None:
        for name in ("shoulder_height_m", "shoulder_offset_m", "forearm_offset_m"):
            object.__setattr__(self, name, finite_float(name, getattr(self, name)))
        for name in ("upper_arm_m", "forearm_m"):
            object.__setattr__(self, name, positive_float(name, getattr(self, name)))


JOINT_AXES = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])


class RobotArrays(NamedTuple):
    """The robot packed as arrays for the numerical kernels (payload merged into link 3)."""

    joint_pos: np.ndarray   # (3, 3) origin of joint i in the frame of link i-1 (base for i = 0)
    joint_axis: np.ndarray  # (3, 3) axis of joint i in its own link frame
    mass: np.ndarray        # (3,) kg
    com: np.ndarray         # (3, 3) centre of mass of link i in its frame, m
    inertia: np.ndarray     # (3, 3, 3) inertia of link i about its centre of mass, kg m^2
    rotor: np.ndarray       # (3,) rotor inertia about each joint axis, kg m^2
    viscous: np.ndarray     # (3,) N m s/rad
    coulomb: np.ndarray     # (3,) N m
    coulomb_eps: float      # rad/s, smoothing velocity of the Coulomb term
    gravity: np.ndarray     # (3,) gravity acceleration in the base frame, m/s^2
    tip: np.ndarray         # (3,) tip point in the link-3 frame, m


@dataclass(frozen=True)
class Robot:
    """The whole arm: geometry, three links, three joints, the current tip payload, and gravity."""

    geometry: Geometry
    links: tuple[RigidBody, RigidBody, RigidBody]
    joints: tuple[Joint, Joint, Joint]
    payload: Payload = field(default_factory=Payload)
    gravity_m_s2: float = GRAVITY_M_S2
    coulomb_smoothing_rad_s: float = 0.02

    def __post_init__(self) -> None:
        if len(self.links) != N_JOINTS or not all(isinstance(b, RigidBody) for b in self.links):
            raise ConfigError(f"links must be {N_JOINTS} RigidBody values")
        if len(self.joints) != N_JOINTS or not all(isinstance(j, Joint) for j in self.joints):
            raise ConfigError(f"joints must be {N_JOINTS} Joint values")
        if not isinstance(self.payload, Payload):
            raise ConfigError("payload must be a Payload")
        object.__setattr__(self, "links", tuple(self.links))
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "gravity_m_s2", finite_float("gravity_m_s2", self.gravity_m_s2, low=0.0))
        object.__setattr__(self, "coulomb_smoothing_rad_s",
                           positive_float("coulomb_smoothing_rad_s", self.coulomb_smoothing_rad_s))

    def with_payload(self, payload: Payload | float) -> Robot:
        """The same arm holding another payload (a Payload or a point mass in kg)."""
        if not isinstance(payload, Payload):
            payload = Payload(mass_kg=payload)
        return replace(self, payload=payload)

    def scaled(self, *, mass: float = 1.0, friction: float = 1.0) -> Robot:
        """The same geometry with every link mass and inertia (and rotor inertia) multiplied by `mass`
        and every friction coefficient by `friction`: a plant that differs from a nominal model."""
        mass = positive_float("mass_scale", mass)
        friction = positive_float("friction_scale", friction)
        links = tuple(RigidBody(b.mass_kg * mass, b.com_m, tuple(mass * v for v in b.inertia_kgm2))
                      for b in self.links)
        joints = tuple(replace(j, rotor_inertia_kgm2=j.rotor_inertia_kgm2 * mass,
                               viscous_Nms=j.viscous_Nms * friction, coulomb_Nm=j.coulomb_Nm * friction)
                       for j in self.joints)
        return replace(self, links=links, joints=joints)

    def without_friction(self) -> Robot:
        """The same arm with all friction removed (for energy checks)."""
        joints = tuple(replace(j, viscous_Nms=0.0, coulomb_Nm=0.0) for j in self.joints)
        return replace(self, joints=joints)

    @property
    def torque_limits_Nm(self) -> np.ndarray:
        """(3,) motor torque limits."""
        return np.array([j.torque_limit_Nm for j in self.joints])

    @property
    def speed_limits_rad_s(self) -> np.ndarray:
        """(3,) joint speed limits."""
        return np.array([j.speed_limit_rad_s for j in self.joints])

    @property
    def position_limits_rad(self) -> np.ndarray:
        """(3, 2) joint position limits [low, high]."""
        return np.array([j.position_limits_rad for j in self.joints])

    @property
    def tip_offset_m(self) -> np.ndarray:
        """(3,) the tip point in the forearm (link 3) frame."""
        g = self.geometry
        return np.array([g.forearm_m, 0.0, g.forearm_offset_m])

    @cached_property
    def arrays(self) -> RobotArrays:
        """Packed kernel inputs, with the payload merged into link 3 (parallel-axis theorem)."""
        g = self.geometry
        joint_pos = np.array([[0.0, 0.0, 0.0],
                              [0.0, 0.0, g.shoulder_height_m],
                              [g.upper_arm_m, g.shoulder_offset_m, 0.0]])
        mass = np.array([b.mass_kg for b in self.links])
        com = np.array([b.com_m for b in self.links])
        inertia = np.array([b.inertia_matrix for b in self.links])
        tip = self.tip_offset_m
        m_p = self.payload.mass_kg
        if m_p > 0.0:
            m3 = mass[2]
            c3 = com[2]
            total = m3 + m_p
            c_new = (m3 * c3 + m_p * tip) / total
            inertia[2] = (_shifted(inertia[2], m3, c3 - c_new)
                          + _shifted(_inertia_matrix("payload", self.payload.inertia_kgm2), m_p, tip - c_new))
            mass[2] = total
            com[2] = c_new
        return RobotArrays(
            joint_pos=joint_pos,
            joint_axis=JOINT_AXES.copy(),
            mass=mass,
            com=com,
            inertia=inertia,
            rotor=np.array([j.rotor_inertia_kgm2 for j in self.joints]),
            viscous=np.array([j.viscous_Nms for j in self.joints]),
            coulomb=np.array([j.coulomb_Nm for j in self.joints]),
            coulomb_eps=self.coulomb_smoothing_rad_s,
            gravity=np.array([0.0, 0.0, -self.gravity_m_s2]),
            tip=tip,
        )


def _shifted(inertia_com: np.ndarray, mass: float, offset: np.ndarray) -> np.ndarray:
    """Inertia about a point displaced by -offset from the centre of mass (parallel-axis theorem)."""
    return inertia_com + mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))

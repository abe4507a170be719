"""The parts a robot is made of: a link's rigid body, the tip payload, a joint (its motor, friction,
limits and place in the chain) and the PUMA-like geometry of the 3-joint built-ins; robot.py puts
them together into a Robot (docs/ROBOT.md). SI units throughout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_tuple, checked, finite_float, positive_float, set_fields, tupled, vector
from ..errors import ConfigError

REVOLUTE, PRISMATIC = "revolute", "prismatic"
JOINT_KINDS = (REVOLUTE, PRISMATIC)
IDENTITY_ROTATION = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def inertia_tensor(name: str, values: object) -> np.ndarray:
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

    Parameters
    ----------
    mass_kg : float
        The link's mass, kg, > 0.
    com_m : array_like, shape (3,)
        The centre of mass in the link's frame, m.
    inertia_kgm2 : array_like, shape (6,)
        (ixx, iyy, izz, ixy, ixz, iyz) about the centre of mass, axes of the link's frame, kg m^2:
        positive definite and satisfying the triangle inequality of principal moments.

    Raises
    ------
    ConfigError
        If a value is not finite, mass_kg is not positive, or the inertia is not a physical rigid body's.
    """

    mass_kg: float
    com_m: tuple[float, float, float]
    inertia_kgm2: tuple[float, float, float, float, float, float]

    def __post_init__(self) -> None:
        checked(self, "mass_kg", positive_float)
        checked(self, "com_m", tupled(vector), 3)
        inertia = inertia_tensor("inertia_kgm2", self.inertia_kgm2)
        if np.any(np.linalg.eigvalsh(inertia) <= 0):
            raise ConfigError("inertia_kgm2 of a link must be positive definite")
        checked(self, "inertia_kgm2", tupled(vector), 6)

    @property
    def inertia_matrix(self) -> np.ndarray:
        """(3, 3) inertia tensor about the centre of mass, kg m^2."""
        return inertia_tensor("inertia_kgm2", self.inertia_kgm2)


@dataclass(frozen=True)
class Payload:
    """A load held at the tip, its centre of mass at the tip point; merged into the last link.

    Parameters
    ----------
    mass_kg : float, default 0.0
        The load's mass, kg, >= 0.
    inertia_kgm2 : array_like, shape (6,), default zeros
        (ixx, iyy, izz, ixy, ixz, iyz) about its own centre (the tip), axes of the last link's frame,
        kg m^2: positive semi-definite, and zero when mass_kg is 0.

    Raises
    ------
    ConfigError
        If mass_kg is negative or not finite, or the inertia is not physical or belongs to no mass.
    """

    mass_kg: float = 0.0
    inertia_kgm2: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        checked(self, "mass_kg", finite_float, label="payload mass_kg", low=0.0)
        inertia = inertia_tensor("payload inertia_kgm2", self.inertia_kgm2)
        if self.mass_kg == 0.0 and np.any(inertia != 0.0):
            raise ConfigError("payload inertia_kgm2 must be zero when mass_kg is 0 (a massless body has "
                              "no inertia)")
        checked(self, "inertia_kgm2", tupled(vector), 6, label="payload inertia_kgm2")


@dataclass(frozen=True)
class Joint:
    """One joint: its motor and friction, its limits, and where it sits in the chain.

    Friction torque, Eq. (1) term F: viscous_Nms * qd + coulomb_Nm * tanh(qd / coulomb_smoothing_rad_s)
    (the smoothing velocity is the Robot's). For a prismatic joint read m for rad, N for N m and kg
    for kg m^2.

    Parameters
    ----------
    rotor_inertia_kgm2 : float
        Armature on the joint's own acceleration, kg m^2, >= 0: a geared motor's reflected rotor;
        zero for a direct drive whose rotor is part of the link.
    viscous_Nms : float
        Viscous friction coefficient, N m s/rad, >= 0.
    coulomb_Nm : float
        Coulomb friction torque, N m, >= 0.
    torque_limit_Nm : float
        The motor's torque limit (either sign), N m, > 0.
    speed_limit_rad_s : float
        The joint's speed limit, rad/s, > 0.
    position_limits_rad : array_like, shape (2,)
        (low, high) position limits, rad, low < high.
    origin_m : array_like, shape (3,), default (0, 0, 0)
        The link frame's origin in the parent's frame at q = 0, m.
    axis : array_like, shape (3,), default (0, 0, 1)
        The joint's axis, a unit vector in the link frame.
    rotation : array_like, shape (9,) or (3, 3), default the identity
        The link frame's orientation in the parent's at q = 0, row-major, a proper rotation.
    kind : {"revolute", "prismatic"}, default "revolute"
        Whether the joint turns the link about `axis` or slides it along `axis`.
    name : str, default ""
        The joint's name ("" reads as `joint<i>`, Robot.joint_names).

    Raises
    ------
    ConfigError
        If a value is out of its range or not finite, the axis not a unit vector, the rotation not a
        proper rotation, or the kind unknown.
    """

    rotor_inertia_kgm2: float
    viscous_Nms: float
    coulomb_Nm: float
    torque_limit_Nm: float
    speed_limit_rad_s: float
    position_limits_rad: tuple[float, float]
    origin_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    rotation: tuple[float, ...] = IDENTITY_ROTATION
    kind: str = REVOLUTE
    name: str = ""

    def __post_init__(self) -> None:
        for name in ("rotor_inertia_kgm2", "viscous_Nms", "coulomb_Nm"):
            checked(self, name, finite_float, low=0.0)
        for name in ("torque_limit_Nm", "speed_limit_rad_s"):
            checked(self, name, positive_float)
        lo, hi = vector("position_limits_rad", self.position_limits_rad, 2)
        if not lo < hi:
            raise ConfigError(f"position_limits_rad must satisfy low < high, got ({lo}, {hi})")
        set_fields(self, position_limits_rad=(float(lo), float(hi)))
        checked(self, "origin_m", tupled(vector), 3)
        axis = vector("axis", self.axis, 3)
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1.0) > 1e-9:
            raise ConfigError(f"axis must be a unit vector, got {axis.tolist()} (norm {norm:.6g})")
        set_fields(self, axis=as_tuple(axis / norm))
        rot = vector("rotation", np.ravel(np.asarray(self.rotation, dtype=object)).tolist(), 9).reshape(3, 3)
        if not (np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) and np.linalg.det(rot) > 0.0):
            raise ConfigError(f"rotation must be a proper rotation matrix (orthonormal, det +1), got "
                              f"{rot.tolist()}")
        set_fields(self, rotation=as_tuple(rot.ravel()))
        if self.kind not in JOINT_KINDS:
            raise ConfigError(f"kind must be one of {list(JOINT_KINDS)}, got {self.kind!r}")
        if not isinstance(self.name, str):
            raise ConfigError(f"name must be a string, got {self.name!r}")

    @property
    def rotation_matrix(self) -> np.ndarray:
        """(3, 3) orientation of the link frame in the parent's at q = 0."""
        return np.array(self.rotation).reshape(3, 3)


@dataclass(frozen=True)
class Geometry:
    """PUMA-like link geometry (the names follow the Puma560 DH parameters), for the 3-joint arms of
    robots.py, which it places (puma_like) and gives a closed-form inverse kinematics.

    Parameters
    ----------
    shoulder_height_m : float, default 0.6604
        The shoulder axis above the base origin (on the waist axis), m.
    upper_arm_m : float, default 0.4318
        a2: shoulder to elbow along the upper arm, m, > 0.
    shoulder_offset_m : float, default 0.15005
        d3: lateral (y) offset of the elbow from the shoulder, m.
    forearm_m : float, default 0.4318
        d4: elbow to tip along the forearm, m, > 0.
    forearm_offset_m : float, default 0.0203
        a3: tip offset perpendicular to the forearm, in the arm's plane, m.

    Raises
    ------
    ConfigError
        If a length is not finite, or upper_arm_m or forearm_m is not positive.
    """

    shoulder_height_m: float = 0.6604
    upper_arm_m: float = 0.4318
    shoulder_offset_m: float = 0.15005
    forearm_m: float = 0.4318
    forearm_offset_m: float = 0.0203

    def __post_init__(self) -> None:
        for name in ("shoulder_height_m", "shoulder_offset_m", "forearm_offset_m"):
            checked(self, name, finite_float)
        for name in ("upper_arm_m", "forearm_m"):
            checked(self, name, positive_float)

    @property
    def joint_origins_m(self) -> tuple[tuple[float, float, float], ...]:
        """Waist at the base origin, shoulder on the waist axis, elbow at the end of the upper arm."""
        return ((0.0, 0.0, 0.0), (0.0, 0.0, self.shoulder_height_m),
                (self.upper_arm_m, self.shoulder_offset_m, 0.0))

    @property
    def tip_m(self) -> tuple[float, float, float]:
        """The tip in the forearm frame."""
        return (self.forearm_m, 0.0, self.forearm_offset_m)


# PUMA-like axes: the waist about +z, the shoulder about -y (positive lifts the upper arm), the
# elbow about +y (positive lowers the forearm); every link frame parallel to the base at q = 0, where
# the arm is stretched horizontally along +x.
PUMA_AXES = ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (0.0, 1.0, 0.0))
PUMA_JOINT_NAMES = ("waist", "shoulder", "elbow")

"""The built-in arms, by name: the direct-drive arm of the paper's class (the default), the arm
derived from the Puma560's first three links, the 2-joint direct-drive Pelican and the 7-joint
Franka Emika Panda (docs/ROBOT.md gives every number's source). The last two are MJCF files written
by the project from published tables (data/robots/), read by the loader (loading.py). load_robot
resolves a source, a built-in name or a robot file, into a Robot.

The direct-drive arm is assembled from solids (aluminium tubes, a tool flange, the motors' stators
and rotors), each placed in its link's frame and merged with the parallel-axis theorem. In a direct
drive each motor sits at its joint: its stator is a solid of the proximal link, its rotor a solid of
the distal link, so the rotor's inertia moves with that link (couplings included) and no armature
term is needed.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from importlib.resources import as_file, files
from pathlib import Path

import numpy as np

from .._validation import str_mapping, typed
from ..errors import ConfigError
from .loading import ROBOT_FILE_SUFFIXES, load_file
from .robot import Geometry, Joint, RigidBody, Robot, puma_like
from .verification import verify_against_engines

ALUMINIUM_KG_M3 = 2700.0
REV = 2.0 * np.pi
_AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}


@dataclass(frozen=True)
class Solid:
    """A rigid part in a link frame: mass_kg, centre com_m (3,), inertia (3, 3) about the centre."""

    mass_kg: float
    com_m: np.ndarray
    inertia_kgm2: np.ndarray


def hollow_cylinder(mass_kg: float, outer_radius_m: float, inner_radius_m: float, length_m: float,
                    centre_m, axis: str) -> Solid:
    """A thick-walled cylinder along `axis` ("x", "y" or "z"):
    I_axial = m (ro^2 + ri^2) / 2, I_transverse = m (3 (ro^2 + ri^2) + L^2) / 12."""
    a = _AXES[axis]
    r2 = outer_radius_m ** 2 + inner_radius_m ** 2
    axial = mass_kg * r2 / 2.0
    transverse = mass_kg * (3.0 * r2 + length_m ** 2) / 12.0
    inertia = transverse * (np.eye(3) - np.outer(a, a)) + axial * np.outer(a, a)
    return Solid(mass_kg, np.asarray(centre_m, dtype=float), inertia)


def aluminium_tube(outer_diameter_m: float, wall_m: float, start_m, axis: str, length_m: float) -> Solid:
    """An aluminium tube from start_m along +axis."""
    ro = outer_diameter_m / 2.0
    ri = ro - wall_m
    mass = ALUMINIUM_KG_M3 * np.pi * (ro ** 2 - ri ** 2) * length_m
    return hollow_cylinder(mass, ro, ri, length_m, np.asarray(start_m, dtype=float) + _AXES[axis] * length_m / 2, axis)


def aluminium_disc(diameter_m: float, thickness_m: float, centre_m, axis: str) -> Solid:
    """A solid aluminium disc (a flange) with its face normal along `axis`."""
    r = diameter_m / 2.0
    mass = ALUMINIUM_KG_M3 * np.pi * r ** 2 * thickness_m
    return hollow_cylinder(mass, r, 0.0, thickness_m, centre_m, axis)


@dataclass(frozen=True)
class DirectDriveMotor:
    """A direct-drive motor of the paper's catalogue class, sized from its peak torque (docs/ROBOT.md):

    mass = T / TORQUE_PER_KG; outer diameter D = D_REF (T / T_REF)^(1/3) (torque ~ D^2 L with L ~ D);
    axial length 0.6 D; the rotor (ROTOR_FRACTION of the mass) a thin ring at radius 0.35 D, the stator
    the rest, a thick cylinder between 0.35 D and D / 2.
    """

    peak_torque_Nm: float

    TORQUE_PER_KG = 7.5         # N m of peak torque per kg of motor
    D_REF, T_REF = 0.16, 60.0   # m, N m
    ROTOR_FRACTION = 0.3

    @property
    def mass_kg(self) -> float:
        return self.peak_torque_Nm / self.TORQUE_PER_KG

    @property
    def diameter_m(self) -> float:
        return self.D_REF * (self.peak_torque_Nm / self.T_REF) ** (1.0 / 3.0)

    @property
    def rotor_inertia_kgm2(self) -> float:
        """Rotor inertia about the motor axis: m_r (0.35 D)^2."""
        return self.ROTOR_FRACTION * self.mass_kg * (0.35 * self.diameter_m) ** 2

    def stator(self, centre_m, axis: str) -> Solid:
        d = self.diameter_m
        return hollow_cylinder((1.0 - self.ROTOR_FRACTION) * self.mass_kg, d / 2.0, 0.35 * d, 0.6 * d, centre_m, axis)

    def rotor(self, centre_m, axis: str) -> Solid:
        d = self.diameter_m
        return hollow_cylinder(self.ROTOR_FRACTION * self.mass_kg, 0.35 * d, 0.35 * d, 0.6 * d, centre_m, axis)


def rigid_body(solids: list[Solid]) -> RigidBody:
    """The solids merged into one link body: total mass, centre of mass, inertia about it."""
    mass = sum(s.mass_kg for s in solids)
    com = sum(s.mass_kg * s.com_m for s in solids) / mass
    inertia = np.zeros((3, 3))
    for s in solids:
        r = s.com_m - com
        inertia += s.inertia_kgm2 + s.mass_kg * (r @ r * np.eye(3) - np.outer(r, r))
    return RigidBody(mass, tuple(com), (inertia[0, 0], inertia[1, 1], inertia[2, 2],
                                        inertia[0, 1], inertia[0, 2], inertia[1, 2]))


# The paper's motors (Section 2): waist, shoulder, elbow.
PAPER_MOTORS = (DirectDriveMotor(220.0), DirectDriveMotor(160.0), DirectDriveMotor(60.0))


def direct_drive_arm() -> Robot:
    """The default arm: the paper's direct-drive PUMA-like arm, aluminium tubes on the paper's motors,
    each motor's stator on the proximal link and rotor on the distal link (docs/ROBOT.md)."""
    g = Geometry()
    waist, shoulder, elbow = PAPER_MOTORS
    shoulder_at = np.array([0.0, 0.0, g.shoulder_height_m])           # link-1 frame
    elbow_at = np.array([g.upper_arm_m, g.shoulder_offset_m, 0.0])     # link-2 frame
    column = [aluminium_tube(0.20, 0.006, (0.0, 0.0, 0.0), "z", g.shoulder_height_m),
              waist.rotor((0.0, 0.0, 0.6 * waist.diameter_m / 2), "z"),
              shoulder.stator(shoulder_at, "y")]
    upper_arm = [aluminium_tube(0.10, 0.005, (0.0, 0.0, 0.0), "x", g.upper_arm_m),
                 aluminium_tube(0.08, 0.004, (g.upper_arm_m, 0.0, 0.0), "y", g.shoulder_offset_m),
                 shoulder.rotor((0.0, 0.0, 0.0), "y"),
                 elbow.stator(elbow_at, "y")]
    forearm = [aluminium_tube(0.08, 0.004, (0.0, 0.0, 0.0), "x", g.forearm_m),
               aluminium_disc(0.12, 0.03, (g.forearm_m, 0.0, g.forearm_offset_m), "x"),
               elbow.rotor((0.0, 0.0, 0.0), "y")]
    return puma_like(
        g,
        (rigid_body(column), rigid_body(upper_arm), rigid_body(forearm)),
        (
            Joint(0.0, 2.0, 3.0, waist.peak_torque_Nm, 1.0 * REV, (-2.8, 2.8)),
            Joint(0.0, 1.5, 2.0, shoulder.peak_torque_Nm, 1.5 * REV, (-1.6, 2.6)),
            Joint(0.0, 0.5, 1.0, elbow.peak_torque_Nm, 2.0 * REV, (-2.6, 2.6)),
        ),
        name="direct-drive",
    )


def puma560_arm() -> Robot:
    """The Puma560's links 1-3 (Corke & Armstrong-Helouvry 1994) re-expressed in this package's frames,
    with direct-drive rotors as armature and the paper's motor limits (docs/ROBOT.md)."""
    return puma_like(
        Geometry(),
        (
            # Waist column: Puma560 gives only I_zz = 0.35; a 10 kg aluminium column on the axis.
            RigidBody(10.0, (0.0, 0.0, 0.3), (0.25, 0.25, 0.35, 0.0, 0.0, 0.0)),
            # Upper arm: Puma560 link 2, m = 17.4 kg, r = (-0.3638, 0.006, 0.2275) from the elbow.
            RigidBody(17.4, (0.068, 0.2275, 0.006), (0.13, 0.539, 0.524, 0.0, 0.0, 0.0)),
            # Forearm: Puma560 link 3, m = 4.8 kg, r = (-0.0203, -0.0141, 0.070) in DH frame 3; its
            # published I_yy = 0.086 breaks the triangle inequality, so 0.076 is used (docs/ROBOT.md).
            RigidBody(4.8, (0.070, -0.0141, 0.0), (0.0125, 0.076, 0.066, 0.0, 0.0, 0.0)),
        ),
        (
            Joint(0.10, 2.0, 3.0, 220.0, 1.0 * REV, (-2.8, 2.8)),
            Joint(0.06, 1.5, 2.0, 160.0, 1.5 * REV, (-1.6, 2.6)),
            Joint(0.02, 0.5, 1.0, 60.0, 2.0 * REV, (-2.6, 2.6)),
        ),
        name="puma560",
    )


def random_chain(n: int, seed: int = 0) -> Robot:
    """A fixed random revolute arm of n joints, the same for the same (n, seed), for measuring and
    testing across joint counts (benchmarks/joints.py, tests/test_chains.py): links of 1-4 kg (boxes
    of 0.05-0.3 m), joints 0.1-0.3 m apart about random axes, torque limits 200/i N m, +-2.8 rad."""
    rng = np.random.default_rng([seed, n])
    links, joints = [], []
    for i in range(n):
        mass = rng.uniform(1.0, 4.0)
        dims = rng.uniform(0.05, 0.3, 3)
        principal = mass / 12.0 * (dims @ dims - dims ** 2)
        links.append(RigidBody(mass, tuple(rng.uniform(-0.1, 0.1, 3)), (*principal, 0.0, 0.0, 0.0)))
        axis = rng.normal(size=3)
        origin = rng.uniform(0.1, 0.3) * axis[[1, 2, 0]] / np.linalg.norm(axis)
        joints.append(Joint(0.01, 1.0, 0.5, 200.0 / (i + 1), REV, (-2.8, 2.8), origin_m=tuple(origin),
                            axis=tuple(axis / np.linalg.norm(axis)), name=f"j{i + 1}"))
    return Robot(tuple(links), tuple(joints), (0.2, 0.0, 0.0), name=f"chain{n}")


def _robot_file(name: str, rated_payload_kg: float | None = None) -> Callable[[], Robot]:
    """The built-in arm of the package's file data/robots/<name>.xml (checked against MuJoCo and
    Pinocchio by the test suite, not at every load), with its maker's payload rating if it has one."""
    def load() -> Robot:
        with as_file(files("nnsmc") / "data" / "robots" / f"{name}.xml") as path:
            return replace(load_file(path), rated_payload_kg=rated_payload_kg)
    return load


_BUILTIN: dict[str, Callable[[], Robot]] = {"direct-drive": direct_drive_arm, "puma560": puma560_arm,
                                            "pelican": _robot_file("pelican"),
                                            "panda": _robot_file("panda", rated_payload_kg=3.0),  # the makers'
                                            "ur5": _robot_file("ur5", rated_payload_kg=5.0),       # datasheets
                                            "fr3": _robot_file("fr3", rated_payload_kg=2.24)}   # 3 kg less its hand
DEFAULT_ROBOT = "direct-drive"
PAPER_ARM = "direct-drive"      # the arm of the paper's experiment: its scenarios keep the paper's reading


def is_paper_arm(robot: Robot) -> bool:
    """True for the built-in arm of the paper's experiment (not a file of the same name)."""
    return robot.name == PAPER_ARM and not robot.source


def robot_names() -> list[str]:
    """The names of the built-in arms, the default first.

    Returns
    -------
    list of str
        The names builtin_robot and load_robot take, "direct-drive" (the default) first.
    """
    return list(_BUILTIN)


def builtin_robot(name: str) -> Robot:
    """The built-in arm of a name.

    Parameters
    ----------
    name : str
        One of robot_names().

    Returns
    -------
    Robot
        The arm, without payload (docs/ROBOT.md gives its numbers' sources).

    Raises
    ------
    ConfigError
        If name is not a built-in arm's.
    """
    if name not in _BUILTIN:
        raise ConfigError(f"unknown robot {name!r}; known: {robot_names()}")
    return _BUILTIN[name]()


def default_robot() -> Robot:
    """The documented default arm (docs/ROBOT.md): the direct-drive arm of the paper's experiment.

    Returns
    -------
    Robot
        builtin_robot("direct-drive").
    """
    return builtin_robot(DEFAULT_ROBOT)


def load_robot(source: str | os.PathLike, *, tip: str | None = None, freeze: Mapping[str, float] | None = None,
               check: bool = True) -> Robot:
    """The Robot of a built-in name or of an MJCF (.xml) or URDF (.urdf) file (loading.load_file).

    Parameters
    ----------
    source : str or os.PathLike
        A built-in arm's name (robot_names()) or the path of an MJCF (.xml) or URDF (.urdf) file.
    tip : str, optional
        A file's body, site or URDF link (also one behind a fixed joint) on the last link whose origin
        is the tip; default the site "tip", else the origin of the last body of the last link.
        Ignored for a built-in arm.
    freeze : mapping of str to float, optional
        {joint name: value, rad (m for a prismatic joint)} of a file's joints held still (a gripper's
        fingers); their bodies join the parent link. Ignored for a built-in arm.
    check : bool, default True
        Run verify_against_engines on a file's robot before returning it.

    Returns
    -------
    Robot
        The arm; a file's is named after the file's stem, its source the file's SHA-256.

    Raises
    ------
    ConfigError
        If an argument has the wrong type, source is neither a built-in name nor an existing MJCF or
        URDF file, the file cannot be read as an arm, or (check) the engines disagree with it.
    """
    typed("source", source, (str, os.PathLike), "a built-in arm's name or a path to an MJCF or URDF file")
    freeze = str_mapping("freeze", freeze)
    if tip is not None:
        typed("tip", tip, str, "the name of a body, link or site")
    typed("check", check, bool, "True or False")
    if isinstance(source, str) and source in robot_names():
        return builtin_robot(source)
    if Path(source).suffix.lower() not in ROBOT_FILE_SUFFIXES:
        raise ConfigError(f"unknown robot {str(source)!r}: neither a built-in arm {robot_names()} nor a "
                          f"path to an MJCF (.xml) or URDF (.urdf) file")
    robot = load_file(source, tip=tip, freeze=freeze)
    if check:
        verify_against_engines(robot, source, freeze=freeze)
    return robot

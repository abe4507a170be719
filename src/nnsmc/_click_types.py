"""Command-line parameter types shared by the package's commands (cli/, realtime/controller_process.py)."""

from __future__ import annotations

import math
from pathlib import Path

import click

from .model.loading import ROBOT_FILE_SUFFIXES
from .model.robots import robot_names


class RobotSource(click.ParamType):
    """--robot NAME|FILE: a built-in arm's name, or the path of an MJCF (.xml) or URDF (.urdf) file
    (loaded and checked when the run is prepared)."""

    name = "NAME|FILE"

    def convert(self, value, param, ctx) -> str:
        value = str(value)
        if value in robot_names():
            return value
        path = Path(value)
        if path.suffix.lower() not in ROBOT_FILE_SUFFIXES:
            self.fail(f"{value!r} is neither a built-in robot ({', '.join(robot_names())}) nor an MJCF (.xml) or "
                      f"URDF (.urdf) file", param, ctx)
        if not path.is_file():
            self.fail(f"no robot file at {value}", param, ctx)
        return str(path.resolve())


ROBOT_SOURCE = RobotSource()


class PlantName(click.ParamType):
    """--plant NAME: a registered plant (sim/plants.py: "analytic", "mujoco" and plug-ins)."""

    name = "NAME"

    def convert(self, value, param, ctx) -> str:
        from .sim.plants import plant_names

        if value not in plant_names():
            self.fail(f"unknown plant {value!r}; known: {', '.join(plant_names())}", param, ctx)
        return value


PLANT_NAME = PlantName()


class JointValues(click.ParamType):
    """--freeze JOINT=VALUE[,JOINT=VALUE...]: joints of a robot file held still at these values (rad, or m
    for a prismatic joint), e.g. a gripper's fingers; {} for an empty text."""

    name = "JOINT=VALUE,..."

    def convert(self, value, param, ctx) -> dict[str, float]:
        if isinstance(value, dict):
            return value
        values: dict[str, float] = {}
        for item in filter(None, (part.strip() for part in str(value).split(","))):
            joint, _, number = item.partition("=")
            try:
                x = float(number)
            except ValueError:
                x = math.nan
            if not joint.strip() or not math.isfinite(x):
                self.fail(f"{item!r} is not JOINT=VALUE with a finite number", param, ctx)
            values[joint.strip()] = x
        return values


JOINT_VALUES = JointValues()


def robot_options(default: str | None):
    """--robot NAME|FILE, --tip BODY|SITE and --freeze JOINT=VALUE,...: the arm of a command (its
    function takes robot, tip and freeze; robot_table makes them a [robot] table)."""
    def decorate(command):
        command = click.option("--freeze", type=JOINT_VALUES, default=None,
                               help="Joints of a robot file held still at these values (rad or m), e.g. a "
                                    "gripper's fingers.")(command)
        command = click.option("--tip", default=None, metavar="BODY|SITE",
                               help="The body or site of a robot file's last link that is the tip (default: "
                                    "a site named 'tip', else the last body).")(command)
        return click.option("--robot", type=ROBOT_SOURCE, default=default, show_default=default is not None,
                            help="A built-in arm or an MJCF/URDF file (docs/ROBOT.md, "
                                 "docs/BRING-YOUR-OWN-ARM.md).")(command)
    return decorate

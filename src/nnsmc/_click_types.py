"""Command-line parameter types shared by the package's commands (cli.py, realtime/controller_process.py)."""

from __future__ import annotations

from pathlib import Path

import click

from .model.robots import ROBOT_FILE_SUFFIXES, robot_names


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

"""The anchor sections run in order on some arms, into one report (plain data): which sections there
are, which of them this installation can run, and the measurement itself."""

from __future__ import annotations

import os
import platform
import tempfile
import time
from collections.abc import Callable
from importlib.util import find_spec
from pathlib import Path
from types import ModuleType
from typing import Any

import mujoco
import pinocchio as pin

from ...errors import ConfigError
from ...model.robot import Robot
from ...model.robots import builtin_robot
from .calls import CALLS, calls
from .loop import accuracy, closed_loop

SECTIONS = ("calls", "loop", "accuracy", "torch", "gym")
# the sections of the `bench` extra, and the modules each imports
EXTRA = {"torch": ("torch",), "gym": ("gymnasium", "imageio")}
INSTALL = "pip install 'nnsmc[bench]'"
TORCH_STEPS = 1000      # the steps over which the PyTorch step's torques are compared
GYM_STEPS = 2000


def parse_sections(text: str) -> list[str]:
    """The sections of a comma-separated list, in SECTIONS' order; ConfigError names an unknown one."""
    asked = [s.strip() for s in text.split(",") if s.strip()]
    if unknown := sorted(set(asked) - set(SECTIONS)):
        raise ConfigError(f"unknown anchor sections {unknown}: choose from {', '.join(SECTIONS)}")
    if not asked:
        raise ConfigError(f"no anchor section given: choose from {', '.join(SECTIONS)}")
    return [s for s in SECTIONS if s in asked]


def runnable(sections: list[str], *, asked: bool) -> tuple[list[str], str | None]:
    """The sections this installation can run, and a one-line note of those skipped for want of the
    `bench` extra (None if none); `asked`: the sections were named, so a missing extra is a ConfigError."""
    missing = [s for s in sections if any(find_spec(module) is None for module in EXTRA.get(s, ()))]
    if missing and asked:
        raise ConfigError(f"the anchor sections {', '.join(missing)} need PyTorch and Gymnasium's MuJoCo "
                          f"environments, from the [bench] extra: {INSTALL}")
    note = f"anchors: {', '.join(missing)} skipped, they need the [bench] extra ({INSTALL})" if missing else None
    return [s for s in sections if s not in missing], note


def header(rounds: int) -> dict[str, Any]:
    """When, where and with what the anchors are measured."""
    return {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(), "rounds": rounds,
            "calls_per_block": CALLS, "pinocchio": pin.__version__, "mujoco": mujoco.__version__,
            "load_average": os.getloadavg()}


def run_anchors(robots: list[Robot], sections: list[str], rounds: int, *, before: ModuleType | None = None,
                progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The report of `sections` (of SECTIONS): calls, loop and accuracy on each of `robots`, the PyTorch
    step on the direct-drive arm, the Gymnasium environments; `rounds` alternations of the calls, the
    PyTorch step and the environments (the loop: max(3, rounds // 2)); `before` an earlier revision's
    package whose calls are timed too; progress(f"anchors: {section}") as each section begins."""
    begin = progress if progress is not None else (lambda stage: None)
    report = header(rounds)
    with tempfile.TemporaryDirectory() as folder:
        here = Path(folder)
        if "calls" in sections:
            begin("anchors: calls")
            report["calls"] = [row for robot in robots for row in calls(robot, here, rounds, before)]
        if "loop" in sections:
            begin("anchors: loop")
            report["closed_loop"] = [closed_loop(robot, here, max(3, rounds // 2)) for robot in robots]
        if "accuracy" in sections:
            begin("anchors: accuracy")
            report["accuracy"] = [accuracy(robot, here) for robot in robots]
    if "torch" in sections:
        from .pytorch import compare

        begin("anchors: torch")
        report["torch"] = [compare(builtin_robot("direct-drive"), name, TORCH_STEPS, rounds)
                           for name in ("cnnsmc", "dnnsmc")]
    if "gym" in sections:
        from .environments import compare as compare_environments

        begin("anchors: gym")
        report["gym"] = compare_environments(GYM_STEPS, rounds)
    return report

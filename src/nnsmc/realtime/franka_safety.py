"""Before a Franka moves: a host that is not a loopback address is a real robot, which is driven only
after the same drive completed against the simulated FR3 (check_real_robot) and a person confirmed,
the stop button named (confirm_real_robot); docs/FRANKA.md, "Safety".
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from ..errors import ConfigError
from .franka_config import TORQUE_RATE_NM_S, DriveConfig, is_loopback


def check_real_robot(config: DriveConfig, sim_record: Path | None) -> None:
    """A host that is not loopback is a real robot: refuse unless `sim_record` (a drive's folder) shows
    the same controller, options, seed and scenario completed against a simulated FR3."""
    if config.loopback:
        return
    if config.torque_rate_Nm_s is None or config.torque_rate_Nm_s > TORQUE_RATE_NM_S:
        raise ConfigError(f"a real robot takes a torque rate limit of at most {TORQUE_RATE_NM_S:g} N m/s (the FR3's), "
                          f"got {config.torque_rate_Nm_s or 'none'}")
    if sim_record is None:
        raise ConfigError(f"{config.host} is not a loopback address: a real robot. Drive the simulated FR3 first "
                          f"(docs/FRANKA.md) and pass its output folder with --sim-record")
    try:
        timing = json.loads((sim_record / "timing.json").read_text())
        summary = json.loads((sim_record / "summary.json").read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"--sim-record {sim_record} holds no drive's record: {exc}") from None
    entry = summary["controllers"].get(config.controller, {})
    wanted = {"name": config.scenario, "duration_s": config.duration_s, **config.scenario_options}
    done = entry.get("config", {})
    same = (done.get("scenario") == wanted and done.get("seed") == config.seed and is_loopback(timing.get("host", ""))
            and done.get("torque_rate_Nm_s") == config.torque_rate_Nm_s)
    if not same or timing.get("status") != "completed":
        raise ConfigError(f"--sim-record {sim_record} is not a completed simulated drive of {config.controller} "
                          f"through {wanted} with seed {config.seed} and a torque rate limit of "
                          f"{config.torque_rate_Nm_s:g} N m/s")


STOP_BUTTON = ("the external enabling / emergency stop device wired to the robot's X4 socket: keep your hand on "
               "it for the whole run; pressing it stops the arm")


def confirm_real_robot(config: DriveConfig, yes: bool, ask: Callable[[str], bool]) -> None:
    """Before a real robot moves: say so, name the stop button, and wait for ask(question) to be true
    unless `yes`; ConfigError if it is not."""
    if config.loopback:
        return
    question = (f"{config.host} is not a loopback address: this drives a REAL robot ({config.controller}, scenario "
                f"{config.scenario}). Clear its workspace; the stop button is {STOP_BUTTON}. Move the robot?")
    if not yes and not ask(question):
        raise ConfigError("not confirmed: the robot did not move")

"""Controllers and scenarios registered by other packages, through entry points (docs/PLUGINS.md).

A package declares `[project.entry-points."nnsmc.controllers"] NAME = "module:ControllerClass"` (a
Controller subclass whose `name` is NAME) or `[project.entry-points."nnsmc.scenarios"] NAME =
"module:factory"` (keyword-only options, returns a Scenario). They are loaded the first time a
registry is asked for its names or for one entry, in every process (sweep and tuning workers too).
A plug-in that fails to load is skipped with a warning naming it.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

CONTROLLER_GROUP = "nnsmc.controllers"
SCENARIO_GROUP = "nnsmc.scenarios"
_loaded: set[str] = set()


def load(group: str, register: Callable[[str, Any], None]) -> None:
    """Register every entry point of `group` once per process (register(name, loaded object))."""
    if group in _loaded:
        return
    _loaded.add(group)          # before loading: a plug-in may ask the registry while it is imported
    for point in entry_points(group=group):
        try:
            register(point.name, point.load())
        except Exception as exc:  # noqa: BLE001 - one broken plug-in must not take the others down
            warnings.warn(f"nnsmc plug-in {point.name!r} ({point.value}, group {group}) was not loaded: "
                          f"{type(exc).__name__}: {exc}", stacklevel=2)

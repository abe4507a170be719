"""Controllers, scenarios and plants registered by other packages, through entry points (docs/PLUGINS.md).

A package declares `[project.entry-points."nnsmc.controllers"] NAME = "module:ControllerClass"` (a
Controller subclass whose `name` is NAME) or `[project.entry-points."nnsmc.scenarios"] NAME =
"module:factory"` (keyword-only options, returns a Scenario) or `[project.entry-points."nnsmc.plants"]
NAME = "module:PlantClass"` (a Plant subclass whose `name` is NAME). They are loaded the first time a
registry is asked for its names or for one entry, in every process (sweep and tuning workers too).

A plug-in cannot impersonate: one whose name is taken (by a built-in, or by another plug-in, when
both are refused) is not even imported, and what an import does to the registry besides adding its
own name is undone. Each refusal, and a plug-in that fails to import in any way (SystemExit
included), is a warning naming the packages; the others still load. Ctrl-C still stops the command.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from collections.abc import Callable
from importlib.metadata import EntryPoint, entry_points
from typing import Any

CONTROLLER_GROUP = "nnsmc.controllers"
SCENARIO_GROUP = "nnsmc.scenarios"
PLANT_GROUP = "nnsmc.plants"
_loaded: set[str] = set()


def load(group: str, registry: dict[str, Any], check: Callable[[str, Any], Any]) -> None:
    """Add every entry point of `group` to `registry` once per process, as check(name, loaded object)
    returns it (check raises to refuse it)."""
    if group in _loaded:
        return
    _loaded.add(group)          # before loading: a plug-in may ask the registry while it is imported
    by_name: dict[str, list[EntryPoint]] = defaultdict(list)
    for point in entry_points(group=group):
        by_name[point.name].append(point)
    for name, points in by_name.items():
        if name in registry:
            _warn(f"nnsmc plug-in {_origin(points[0])} was not loaded: {name!r} is already registered by "
                  f"package {_package(registry[name])}")
        elif len(points) > 1:
            _warn(f"nnsmc plug-ins named {name!r} were not loaded, as two plug-ins cannot share a name: "
                  + ", ".join(_origin(p) for p in points))
        else:
            _load_one(points[0], registry, check)


def _load_one(point: EntryPoint, registry: dict[str, Any], check: Callable[[str, Any], Any]) -> None:
    """registry[point.name] = check(name, point.load()), keeping the registry as it was otherwise."""
    before = dict(registry)
    try:
        entry = check(point.name, point.load())
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # noqa: BLE001 - SystemExit too: one broken plug-in must not end the command
        entry = None
        _warn(f"nnsmc plug-in {_origin(point)} was not loaded: {type(exc).__name__}: {exc}")
    after = dict(before) if entry is None else dict(before, **{point.name: entry})
    changed = sorted(n for n in set(registry) | set(before)
                     if registry.get(n) is not after.get(n) and registry.get(n) is not before.get(n))
    if changed:
        _warn(f"nnsmc plug-in {_origin(point)} changed the registry's entries {changed} while it was imported; "
              f"undone")
    registry.clear()
    registry.update(after)


def _origin(point: EntryPoint) -> str:
    """'NAME' of package DIST (module:object)."""
    dist = getattr(getattr(point, "dist", None), "name", None) or "unknown"
    return f"{point.name!r} of package {dist} ({point.value})"


def _package(entry: Any) -> str:
    """The top-level package of a registered class or function, or of a lazy "module:object" entry
    ('nnsmc' for a built-in)."""
    module = entry.partition(":")[0] if isinstance(entry, str) else getattr(entry, "__module__", None)
    return (module or "unknown").split(".")[0]


def _warn(message: str) -> None:
    warnings.warn(message, stacklevel=4)

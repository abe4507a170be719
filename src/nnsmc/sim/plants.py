"""Registered plants, as controllers and scenarios are: the built-ins "analytic" and "mujoco", plants
registered from Python (register_plant) and plug-ins of the `nnsmc.plants` entry-point group
(docs/PLUGINS.md). A built-in is a lazy "module:Class" entry, as Gymnasium registers environments, so
that naming a plant imports that plant's module alone.
"""

from __future__ import annotations

import importlib
from typing import Any

from .. import _plugins
from .._validation import reject_unknown
from ..errors import ConfigError
from ..model.robot import Robot
from .plant import Plant

_REGISTRY: dict[str, str | type[Plant]] = {
    "analytic": "nnsmc.sim.plant:AnalyticPlant",
    "mujoco": "nnsmc.sim.mujoco_plant:MuJoCoPlant",
}


def _checked(name: str, cls: Any) -> type[Plant]:
    if not (isinstance(cls, type) and issubclass(cls, Plant)):
        raise ConfigError(f"plant {name!r} is {cls!r}, not a subclass of nnsmc.Plant")
    if getattr(cls, "name", None) != name:
        raise ConfigError(f"plant class {cls.__name__} is registered as {name!r} but its name is "
                          f"{getattr(cls, 'name', None)!r}")
    return cls


def register_plant(cls: type[Plant]) -> type[Plant]:
    """Register a Plant subclass under its `name` in this process (usable as a class decorator).

    Parameters
    ----------
    cls : type
        A Plant subclass; its `name` attribute is the name it is registered under (an earlier plant of
        that name is replaced).

    Returns
    -------
    type
        `cls` itself, registered.

    Raises
    ------
    ConfigError
        If cls is not a Plant subclass or has no name.
    """
    _REGISTRY[_checked(getattr(cls, "name", ""), cls).name] = cls
    return cls


def _load_plugins() -> None:
    _plugins.load(_plugins.PLANT_GROUP, _REGISTRY, _checked)


def plant_names() -> list[str]:
    """The names of the registered plants, plug-ins (the nnsmc.plants entry points) included.

    Returns
    -------
    list of str
        The names `--plant` and an experiment's [plant] name take: "analytic", "mujoco", then those
        registered and the plug-ins.
    """
    _load_plugins()
    return list(_REGISTRY)


def plant_class(name: str) -> type[Plant]:
    """The class of the plant `name`, imported on first use."""
    _load_plugins()
    if name not in _REGISTRY:
        raise ConfigError(f"unknown plant {name!r}; known: {list(_REGISTRY)}")
    entry = _REGISTRY[name]
    if isinstance(entry, str):
        module, _, attribute = entry.partition(":")
        entry = _REGISTRY[name] = _checked(name, getattr(importlib.import_module(module), attribute))
    return entry


def plant_options(name: str) -> dict[str, type]:
    """{option: type} that the plant `name` takes (its build keywords)."""
    return dict(plant_class(name).options)


def make_plant(name: str, robot: Robot, sample_time_s: float, **options: Any) -> Plant:
    """The plant `name` on the true arm `robot`, for a loop sampled every sample_time_s."""
    cls = plant_class(name)
    reject_unknown("option", options, cls.options, f" for plant {name!r}")
    return cls.build(robot, sample_time_s, **options)

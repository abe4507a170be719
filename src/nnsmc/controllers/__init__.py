"""Registered controllers; importing this package registers them all."""

from . import pd  # noqa: F401  (registers "pd")
from .base import Controller, controller_names, controller_options, make_controller, register_controller

__all__ = ["Controller", "controller_names", "controller_options", "make_controller", "register_controller"]

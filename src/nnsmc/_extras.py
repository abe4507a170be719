"""Optional dependencies: a feature that needs an extra says which one when it is not installed."""

from __future__ import annotations

from importlib.util import find_spec

from .errors import ConfigError


def require(module: str, extra: str, feature: str) -> None:
    """Raise ConfigError naming the extra to install when `module` cannot be imported."""
    if find_spec(module) is None:
        raise ConfigError(f"{feature} needs {module}, from the [{extra}] extra: pip install 'nnsmc[{extra}]'")

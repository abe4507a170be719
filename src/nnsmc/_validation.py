"""Small validators used where values enter the package; each raises ConfigError naming the field."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .errors import ConfigError


def finite_float(name: str, value: object, *, low: float | None = None, high: float | None = None,
                 low_inclusive: bool = True) -> float:
    """Return `value` as a finite float inside [low, high] (or (low, high] if not low_inclusive)."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be finite, got {x}")
    if low is not None and (x < low or (x == low and not low_inclusive)):
        bound = ">=" if low_inclusive else ">"
        raise ConfigError(f"{name} must be {bound} {low}, got {x}")
    if high is not None and x > high:
        raise ConfigError(f"{name} must be <= {high}, got {x}")
    return x


def integer(name: str, value: object, *, low: int) -> int:
    """Return `value` (an int or NumPy integer, not a bool) as an int >= low."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        bound = "a non-negative integer" if low == 0 else f"an integer >= {low}"
        raise ConfigError(f"{name} must be {bound}, got {value!r}")
    return int(value)


def reject_unknown(kind: str, given: Iterable[str], allowed: Iterable[str], where: str = "") -> None:
    """Raise ConfigError naming the entries of `given` not in `allowed` (and the allowed ones):
    "unknown {kind}(s) [...]{where}; allowed: [...]"."""
    allowed = list(allowed)
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown {kind}(s) {unknown}{where}; allowed: {allowed}")


def positive_float(name: str, value: object) -> float:
    """Return `value` as a finite float > 0."""
    return finite_float(name, value, low=0.0, low_inclusive=False)


def vector(name: str, value: object, length: int, *, positive: bool = False,
           nonnegative: bool = False) -> np.ndarray:
    """Return `value` as a finite float64 array of shape (length,); a scalar is broadcast."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a sequence of {length} numbers, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(length, float(arr))
    if arr.shape != (length,):
        raise ConfigError(f"{name} must have {length} elements, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    if positive and np.any(arr <= 0):
        raise ConfigError(f"{name} must be > 0 element-wise, got {arr.tolist()}")
    if nonnegative and np.any(arr < 0):
        raise ConfigError(f"{name} must be >= 0 element-wise, got {arr.tolist()}")
    return arr


def state_vector(name: str, value: object) -> np.ndarray:
    """A joint-space vector of shape (3,) (no broadcasting of scalars)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,):
        raise ConfigError(f"{name} must have shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def as_tuple(values: Iterable[float]) -> tuple[float, ...]:
    """Plain-float tuple for storage in frozen dataclasses."""
    return tuple(float(v) for v in values)


def read_toml(path: Path, kind: str) -> dict:
    """The table of a TOML file; ConfigError naming the file if it is missing or not TOML."""
    if not path.is_file():
        raise ConfigError(f"no {kind} at {path}")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None

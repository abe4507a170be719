"""Small validators used where values enter the package; each raises ConfigError naming the field."""

from __future__ import annotations

import math
import numbers
import os
import tomllib
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError
from .schema import INT64_MAX


def finite_float(name: str, value: object, *, low: float | None = None, high: float | None = None,
                 low_inclusive: bool = True) -> float:
    """Return `value` (a number, not a string or a boolean) as a finite float inside [low, high]
    (or (low, high] if not low_inclusive)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.ndarray)) \
            or np.ndim(value) != 0 or np.asarray(value).dtype.kind not in "iuf":
        raise ConfigError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except OverflowError:
        raise ConfigError(f"{name} must be finite, got {value!r}") from None
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be finite, got {x}")
    if low is not None and (x < low or (x == low and not low_inclusive)):
        bound = ">=" if low_inclusive else ">"
        raise ConfigError(f"{name} must be {bound} {low}, got {x}")
    if high is not None and x > high:
        raise ConfigError(f"{name} must be <= {high}, got {x}")
    return x


def integer(name: str, value: object, *, low: int, high: int = INT64_MAX) -> int:
    """Return `value` (an int or NumPy integer, not a bool) as an int in [low, high]; the default
    high is the largest 64-bit integer, which every table writer (Parquet, CSV, JSON) keeps."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        bound = "a non-negative integer" if low == 0 else f"an integer >= {low}"
        raise ConfigError(f"{name} must be {bound}, got {value!r}")
    if value > high:
        raise ConfigError(f"{name} must be at most {high}, got {value!r}")
    return int(value)


def typed(name: str, value: object, kind: type | tuple[type, ...], what: str) -> Any:
    """Return `value` if it is a `kind` and not a bool (unless bool is the kind); else ConfigError
    "{name} must be {what}"."""
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        raise ConfigError(f"{name} must be {what}, got {value!r}")
    return value


def file_path(name: str, value: object) -> Path:
    """Return `value`, a str or os.PathLike, as a Path."""
    return Path(typed(name, value, (str, os.PathLike), "a path"))


def str_mapping(name: str, value: object) -> dict[str, Any]:
    """Return `value` (None: empty) as a dict if it is a mapping whose keys are strings."""
    value = {} if value is None else value
    if not isinstance(value, Mapping) or not all(isinstance(key, str) for key in value):
        raise ConfigError(f"{name} must be a mapping of names to values, got {value!r}")
    return dict(value)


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
        arr = np.asarray(value)
        if arr.dtype.kind not in "iuf":     # no strings, booleans or nested objects read as numbers
            raise TypeError
        arr = arr.astype(np.float64)
    except (TypeError, ValueError, OverflowError):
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


def per_joint(name: str, value: object, n: int, *, positive: bool = False) -> np.ndarray:
    """A per-joint option of an arm of n joints: n numbers, or one for every joint (broadcast)."""
    try:
        shape = np.shape(value)
    except (TypeError, ValueError):
        shape = ()
    if len(shape) == 1 and shape[0] != n:
        raise ConfigError(f"{name} must have {n} elements (one per joint of the arm), got {shape[0]}")
    return vector(name, value, n, positive=positive)


def state_vector(name: str, value: object, n: int) -> np.ndarray:
    """A joint-space vector of shape (n,) (no broadcasting of scalars)."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":
        raise ConfigError(f"{name} must be {n} numbers, got {value!r}")
    arr = arr.astype(np.float64)
    if arr.shape != (n,):
        raise ConfigError(f"{name} must have shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def joint_vector(name: str, value: object) -> np.ndarray:
    """A joint-space vector of any length n >= 1 (the arm's, checked where the arm is known)."""
    arr = np.asarray(value)
    if arr.ndim != 1 or len(arr) == 0:
        raise ConfigError(f"{name} must be a list of joint values (one per joint), got {value!r}")
    return state_vector(name, arr, len(arr))


def as_tuple(values: Iterable[float]) -> tuple[float, ...]:
    """Plain-float tuple for storage in frozen dataclasses."""
    return tuple(float(v) for v in values)


def tupled(check: Callable[..., Iterable[float]]) -> Callable[..., tuple[float, ...]]:
    """`check` (vector, joint_vector, per_joint) giving its values as a plain-float tuple (as_tuple)."""
    def check_as_tuple(name: str, value: object, *args: Any, **limits: Any) -> tuple[float, ...]:
        return as_tuple(check(name, value, *args, **limits))
    return check_as_tuple


def set_fields(obj: object, **values: Any) -> None:
    """Set fields of the frozen dataclass `obj` to normalized values, from its __post_init__."""
    for name, value in values.items():
        object.__setattr__(obj, name, value)


def checked(obj: object, name: str, check: Callable[..., Any], *args: Any, label: str | None = None,
            **limits: Any) -> Any:
    """Set field `name` of the frozen dataclass `obj` (from its __post_init__) to check(label, value,
    *args, **limits), `label` (the name in the error) defaulting to the field's name; return it."""
    value = check(name if label is None else label, getattr(obj, name), *args, **limits)
    object.__setattr__(obj, name, value)
    return value


def read_toml(path: Path, kind: str) -> dict:
    """The table of a TOML file; ConfigError naming the file if it is missing or not TOML."""
    if not path.is_file():
        raise ConfigError(f"no {kind} at {path}")
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise ConfigError(f"cannot read the {kind} {path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path} is not UTF-8 text (byte {exc.start}): a {kind} is TOML in UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None


def available_memory_bytes() -> int:
    """Memory this machine can still give (Linux MemAvailable; else the physical memory)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def require_memory(what: str, nbytes: float) -> None:
    """Raise ConfigError if `what` would need more memory than is available (checked before allocating)."""
    available = available_memory_bytes()
    if nbytes > available:
        raise ConfigError(f"{what} needs about {_size(nbytes)} of memory, more than the {_size(available)} "
                          f"available here")


def _size(nbytes: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if nbytes < 1000 or unit == "PB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1000
    raise AssertionError("unreachable")

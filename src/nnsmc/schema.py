"""The types of the values in a configuration file, checked when the file is read.

Every key of every table has one type, taken from a single declaration: a field of an Options
dataclass, a keyword parameter of a registered factory, or an entry of a plain {key: type} map.
`check_table` rejects unknown keys and any value whose type is not the declared one, naming the
table and the key, so that a string is never read as a number, a boolean never as a number, and a
string never as a switch. Ranges stay with the code that uses the value (_validation.py).

Types understood (TOML has no null: an optional value is simply left out):
    bool     true or false                     str      a string
    int      an integer of 64 bits, not a boolean
    float    a finite number (integer or float), not a boolean
    tuple[float, float, float]   a list of 3 finite numbers, or one for all three
    tuple[float, ...]   a list of finite numbers (one per joint of the arm, checked where the arm is known), or one
    list[X]  a list whose elements are each an X (list[list[float]]: a list of lists of numbers)
    dict[str, float]    a table of finite numbers by name ([robot] freeze: joint = value)
    X | None, X | Y              any of the members
Any other declared type (a plug-in's, or none at all) is not checked here but by the code using it;
every built-in declaration is of the kinds above (tests/test_fuzz.py checks this).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import types
import typing
from collections.abc import Callable
from typing import Any

from .errors import ConfigError

INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1


def option_types(options_type: type) -> dict[str, Any]:
    """{field: type} of an Options dataclass (Any where a plug-in declares none)."""
    hints = _hints(options_type)
    return {f.name: hints.get(f.name, Any) for f in dataclasses.fields(options_type)}


def parameter_types(factory: Callable[..., Any]) -> dict[str, Any]:
    """{keyword-only parameter: type} of a factory (its positional parameters are not options)."""
    hints = _hints(factory)
    return {name: hints.get(name, Any) for name, p in inspect.signature(factory).parameters.items()
            if p.kind is inspect.Parameter.KEYWORD_ONLY}


def _hints(declaration: Any) -> dict[str, Any]:
    try:
        return typing.get_type_hints(declaration)
    except Exception:  # noqa: BLE001 - a plug-in's annotations may not resolve: its values go unchecked
        return {}


def describe(annotation: Any) -> str:
    """What a value of this type looks like in a file, for messages."""
    members = _members(annotation)
    if members is not None:
        return " or ".join(describe(m) for m in members if m is not type(None))
    if annotation is bool:
        return "true or false"
    if annotation is int:
        return "an integer (64-bit)"
    if annotation is float:
        return "a finite number"
    if annotation is str:
        return "a string"
    if typing.get_origin(annotation) is tuple:
        if _any_length(annotation):
            return "a list of finite numbers, one per joint (or one for all)"
        return f"a list of {len(typing.get_args(annotation))} finite numbers (or one)"
    if typing.get_origin(annotation) is list:
        return f"a list, each element {describe(typing.get_args(annotation)[0])}"
    if _number_table(annotation):
        return "a table of finite numbers by name"
    raise TypeError(f"no file type for {annotation!r}")


def matches(value: Any, annotation: Any) -> bool:
    """True when `value` (as read from TOML, or given as plain Python data) has the declared type."""
    if not understood(annotation):
        return True
    members = _members(annotation)
    if members is not None:
        return any(matches(value, m) for m in members)
    if annotation is type(None):
        return value is None
    if annotation is bool:
        return isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool) and INT64_MIN <= value <= INT64_MAX
    if annotation is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if annotation is str:
        return isinstance(value, str)
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is list:
        return isinstance(value, list) and all(matches(v, args[0]) for v in value)
    if _number_table(annotation):
        return isinstance(value, dict) and all(isinstance(k, str) and matches(v, float) for k, v in value.items())
    if matches(value, float):      # tuple[float, ...], the last kind understood
        return True
    if _any_length(annotation):
        return isinstance(value, (list, tuple)) and len(value) > 0 and all(matches(v, float) for v in value)
    return (isinstance(value, (list, tuple)) and len(value) == len(args)
            and all(matches(v, a) for v, a in zip(value, args)))


def understood(annotation: Any) -> bool:
    """True for the types above; any other (Any, or a plug-in's own) is left to the code using it."""
    members = _members(annotation)
    if members is not None:
        return all(understood(m) for m in members)
    if annotation in (bool, int, float, str, type(None)):
        return True
    if typing.get_origin(annotation) is list:
        return understood(typing.get_args(annotation)[0])
    if _number_table(annotation):
        return True
    return typing.get_origin(annotation) is tuple and (_any_length(annotation)
                                                       or all(a is float for a in typing.get_args(annotation)))


def _number_table(annotation: Any) -> bool:
    """True for dict[str, float]."""
    return typing.get_origin(annotation) is dict and typing.get_args(annotation) == (str, float)


def _any_length(annotation: Any) -> bool:
    """True for tuple[float, ...]."""
    return typing.get_origin(annotation) is tuple and typing.get_args(annotation) == (float, Ellipsis)


def _members(annotation: Any) -> tuple | None:
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return typing.get_args(annotation)
    return None


def check_table(table: str, values: Any, keys: dict[str, Any], source: str) -> None:
    """Raise ConfigError unless `values` is a table whose keys are among `keys` and whose values
    have the declared types; the message names the file, the table and the key."""
    where = f"[{table}] in {source}" if table else source
    if not isinstance(values, dict):
        raise ConfigError(f"{where} must be a table, got {values!r}")
    unknown = sorted(set(values) - set(keys))
    if unknown:
        raise ConfigError(f"unknown option(s) {unknown} in {where}; allowed: {list(keys)}")
    for key, value in values.items():
        if not matches(value, keys[key]):
            raise ConfigError(f"{key} in {where} must be {describe(keys[key])}, got {value!r}")

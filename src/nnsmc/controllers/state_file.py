"""A controller's state in a file: what `Controller.save_state` writes and `load_state` reads.

An .npz archive, nothing pickled (docs/CONTROLLERS.md, "Saving and restoring a learned state"):

    meta       JSON text: {"format": "nnsmc-controller-state", "format_version": 1, "robot": name,
               "n_joints": n, "controller": the saver's describe() (name, seed, sample time, options)}
    <name>     float64, one array per entry of the controller's state (its weights and filters)
    held       (n + 1,) the last torque returned [N m], then the number of samples rejected (_screen.py)

A load is refused (ConfigError naming the file) unless the file is of this format, every meta field
of its type, its controller name, joint count, the options that give the arrays their meaning (the
controller's `state_options`), and the names and shapes of its arrays match the controller loading
it (all judged before an array is read), every value is finite and the count of rejected samples is
a non-negative integer.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._archive import Archive
from .._atomic import replacing
from .._validation import file_path, integer, positive_float, typed
from ..errors import ConfigError

FORMAT = "nnsmc-controller-state"
FORMAT_VERSION = 1
HELD = "held"


def write(path: str | Path, meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> Path:
    """Write meta and arrays to `path` (.npz appended if missing); returns the path written."""
    path = file_path("path", path)
    if path.suffix != ".npz":
        path = path.with_suffix(path.suffix + ".npz")
    header = dict(meta, format=FORMAT, format_version=FORMAT_VERSION)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with replacing(path, "wb") as file:      # whole or not at all, as every file nnsmc writes
            np.savez(file, meta=np.array(json.dumps(header, allow_nan=False)), **arrays)
    except OSError as exc:
        raise ConfigError(f"cannot write the controller state to {path}: {exc.strerror or exc}") from None
    return path


def read(path: str | Path, expected_meta: Mapping[str, Any], state_options: tuple[str, ...],
         expected_shapes: Mapping[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """The arrays of the state file at `path` for the controller loading it (expected_meta as `write`
    gets it, its state_options, the shapes of its arrays, `held` included); ConfigError naming the
    file and the first difference. The meta and the arrays' shapes and types are checked from the
    archive's directory and headers before an array is read (_archive.py)."""
    path = file_path("path", path)
    if not path.is_file():
        raise ConfigError(f"no controller state file at {path}")
    with Archive(path, "nnsmc controller state") as archive:
        if "meta" not in archive.names:
            raise ConfigError(f"{path} is not an nnsmc controller state file")
        meta = _checked_meta(path, archive.json("meta"))
        _check_meta(path, meta, expected_meta, state_options)
        if archive.names != {"meta", *expected_shapes}:
            raise ConfigError(f"{path} holds the arrays {sorted(archive.names - {'meta'})}; controller "
                              f"{expected_meta['controller']['name']!r} has {sorted(expected_shapes)}")
        for name, shape in expected_shapes.items():
            member = archive.member(name)
            if member.shape != shape or member.dtype != np.float64:
                raise ConfigError(f"{path}: array {name} has shape {member.shape} and type {member.dtype}, "
                                  f"expected float64 of shape {shape}")
        arrays = archive.read(expected_shapes)
    for name, values in arrays.items():
        if not np.isfinite(values).all():
            raise ConfigError(f"{path}: array {name} holds non-finite values")
    rejected = arrays[HELD][-1]
    if rejected < 0 or rejected != np.floor(rejected):
        raise ConfigError(f"{path}: the last entry of {HELD}, the count of rejected samples, must be a "
                          f"non-negative integer, got {rejected}")
    return arrays


def _checked_meta(path: Path, meta: Any) -> dict[str, Any]:
    """`meta` if it is the metadata of this format, every field of its type (ConfigError naming it)."""
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ConfigError(f"{path} is not an nnsmc controller state file")
    version = meta.get("format_version")
    if isinstance(version, bool) or version != FORMAT_VERSION:
        raise ConfigError(f"{path} has format_version {version!r}; this nnsmc reads version {FORMAT_VERSION}")
    field = f"{path}: meta field"
    typed(f"{field} robot", meta.get("robot"), str, "text")
    integer(f"{field} n_joints", meta.get("n_joints"), low=1)
    controller = typed(f"{field} controller", meta.get("controller"), dict, "a JSON object")
    typed(f"{field} controller.name", controller.get("name"), str, "text")
    integer(f"{field} controller.seed", controller.get("seed"), low=0)
    positive_float(f"{field} controller.sample_time_s", controller.get("sample_time_s"))
    typed(f"{field} controller.options", controller.get("options"), dict, "a JSON object")
    return meta


def _check_meta(path: Path, meta: Mapping[str, Any], expected_meta: Mapping[str, Any],
                state_options: tuple[str, ...]) -> None:
    """ConfigError naming the first difference of controller, joint count or state_options."""
    saved, own = meta["controller"], expected_meta["controller"]
    if saved["name"] != own["name"]:
        raise ConfigError(f"{path} holds the state of controller {saved['name']!r}, not {own['name']!r}")
    if meta["n_joints"] != expected_meta["n_joints"]:
        raise ConfigError(f"{path} holds the state of a {meta['n_joints']}-joint arm; this controller's arm "
                          f"has {expected_meta['n_joints']} joints")
    for name in state_options:
        theirs, ours = saved["options"].get(name), own["options"][name]
        if theirs != ours:
            raise ConfigError(f"{path} was saved with option {name} = {theirs!r}; this controller has {ours!r} "
                              f"(the state's arrays mean something else under another {name})")

"""The record of one run and its file format.

A result is saved as one NumPy ``.npz`` archive: every time series is an array named as the attribute
below (time along axis 0), and ``meta`` holds a JSON string with the run's metadata (controller,
scenario, phases, plant, sensor, status). See docs/RESULTS-FORMAT.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._archive import Archive, Member
from .._atomic import replacing
from .._validation import file_path
from ..errors import ConfigError

COMPONENTS = {"q_ref": "joint", "qd_ref": "joint", "qdd_ref": "joint", "q": "joint", "qd": "joint",
              "q_meas": "joint", "qd_meas": "joint", "tau_cmd": "joint", "tau": "joint", "tip_ref": "axis",
              "tip": "axis"}       # the (N, n) joint and (N, 3) tip series and what their columns are
AXES = ("x", "y", "z")     # the tip series' columns; a joint series' are the joints "1".."n"
SERIES = ("t", "q_ref", "qd_ref", "qdd_ref", "q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau",
          "payload_kg", "tip_ref", "tip", "tip_error")
SCALAR_SERIES = ("t", "payload_kg", "tip_error")
FORMAT_VERSION = 1
UNITS = {"q_ref": "rad", "qd_ref": "rad/s", "qdd_ref": "rad/s^2", "q": "rad", "qd": "rad/s", "q_meas": "rad",
         "qd_meas": "rad/s", "tau_cmd": "N m", "tau": "N m", "payload_kg": "kg", "tip_ref": "m", "tip": "m",
         "tip_error": "m"}


@dataclass
class Result:
    """Time series of a run, k = 0 .. N-1 at t[k] = k Ts, for an arm of n joints.

    simulate returns one, load reads one that save wrote (docs/RESULTS-FORMAT.md). For a prismatic
    joint read m for rad and N for N m.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times, s.
    q_ref : ndarray, shape (N, n)
        Reference joint values, rad.
    qd_ref : ndarray, shape (N, n)
        Reference joint velocities, rad/s.
    qdd_ref : ndarray, shape (N, n)
        Reference joint accelerations, rad/s^2.
    q : ndarray, shape (N, n)
        True joint values, rad.
    qd : ndarray, shape (N, n)
        True joint velocities, rad/s.
    q_meas : ndarray, shape (N, n)
        The joint values the controller saw (the sensor's), rad.
    qd_meas : ndarray, shape (N, n)
        The joint velocities the controller saw (estimated), rad/s.
    tau_cmd : ndarray, shape (N, n)
        The controller's output, N m.
    tau : ndarray, shape (N, n)
        The torque applied over [t_k, t_k+1) after clipping to the motor limits (without
        disturbance), N m.
    payload_kg : ndarray, shape (N,)
        The payload's mass at each sample, kg.
    tip_ref : ndarray, shape (N, 3)
        The desired tip position, base frame, m.
    tip : ndarray, shape (N, 3)
        The true tip position, base frame, m.
    tip_error : ndarray, shape (N,)
        The tip error of Eq. (40), the distance ||tip_ref - tip||, m.
    meta : dict, default {}
        The run's metadata, JSON-compatible: controller, scenario, phases, plant, sensor, status,
        sample_time_s.
    """

    t: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_meas: np.ndarray
    qd_meas: np.ndarray
    tau_cmd: np.ndarray
    tau: np.ndarray
    payload_kg: np.ndarray
    tip_ref: np.ndarray
    tip: np.ndarray
    tip_error: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        """True when the run reached the scenario's end."""
        return self.meta.get("status") == "completed"

    @property
    def sample_time_s(self) -> float:
        """The run's sample time Ts, s (from meta)."""
        return float(self.meta["sample_time_s"])

    def __repr__(self) -> str:
        meta = self.meta
        plant = meta.get("plant")
        plant = plant.get("name", "analytic") if isinstance(plant, dict) else plant
        error_mm = 1e3 * self.tip_error[np.isfinite(self.tip_error)]
        span = f"{len(self.t)} samples to t = {self.t[-1]:g} s" if len(self.t) else "no samples"
        errors = (f", peak tip error {error_mm.max():.3g} mm, final {error_mm[-1]:.3g} mm"
                  if error_mm.size else "")
        return (f"<Result {meta.get('controller', {}).get('name', '?')} on scenario "
                f"{meta.get('scenario', {}).get('name', '?')}, robot {meta.get('robot', 'default')}, "
                f"plant {plant}: {meta.get('status', '?')}, {span}{errors}>")

    def plot(self, kind: str = "tip_error", *, ax=None, **options):
        """Draw the run with nnsmc.analysis.plotting ("tip_error": plot_tip_error; "joints": plot_joints, 3 x 3
        axes) into `ax` or a new figure; returns the matplotlib Figure."""
        # plotting imports this module: a cycle kept on purpose (tests/test_layout.py), imported here
        # so that matplotlib loads only when a figure is drawn, never with the core (as python-control)
        from . import plotting

        kinds = {"tip_error": plotting.plot_tip_error, "joints": plotting.plot_joints}
        if kind not in kinds:
            raise ConfigError(f"plot kind must be one of {list(kinds)}, got {kind!r}")
        return kinds[kind](self, ax=ax, **options)

    def to_pandas(self):
        """A tidy long table: one row per sample, signal and component (`t`, `signal`, `component`
        — joint "1".."n", axis "x".."z", or "" for a scalar series — and `value`); the metadata is
        in `.attrs["meta"]`."""
        import pandas as pd

        n = len(self.t)
        labels_of = {"joint": self._joint_labels(), "axis": AXES}
        parts = []
        for name in SERIES[1:]:
            values = getattr(self, name)
            labels = labels_of[COMPONENTS[name]] if name in COMPONENTS else ("",)
            columns = values.reshape(n, len(labels))
            for i, label in enumerate(labels):
                parts.append(pd.DataFrame({"t": self.t, "signal": name, "component": label,
                                           "value": columns[:, i]}))
        frame = pd.concat(parts, ignore_index=True)
        frame["signal"] = frame["signal"].astype("category")
        frame["component"] = frame["component"].astype("category")
        frame.attrs["meta"] = self.meta
        return frame

    def to_xarray(self):
        """An xarray Dataset over `time` (joint series along `joint`, tip positions along `axis`);
        the metadata as JSON text in `.attrs["meta"]` (so the Dataset writes to netCDF). Needs xarray."""
        try:
            import xarray as xr
        except ImportError:
            raise ConfigError("to_xarray needs xarray: pip install xarray") from None
        data = {name: ((("time", COMPONENTS[name]) if name in COMPONENTS else ("time",)), getattr(self, name))
                for name in SERIES[1:]}
        coords = {"time": ("time", self.t, {"units": "s"}), "joint": list(self._joint_labels()), "axis": list(AXES)}
        dataset = xr.Dataset(data, coords=coords, attrs={"meta": json.dumps(self.meta)})
        for name, unit in UNITS.items():
            dataset[name].attrs["units"] = unit
        return dataset

    def _joint_labels(self) -> tuple[str, ...]:
        return tuple(str(j + 1) for j in range(self.q.shape[1]))

    def save(self, path: str | Path) -> Path:
        """Write the result to `path` (.npz appended if missing); returns the path written."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {name: getattr(self, name) for name in SERIES}
        meta = dict(self.meta, format_version=FORMAT_VERSION)
        with replacing(path, "wb") as file:
            np.savez_compressed(file, meta=np.array(json.dumps(meta)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a result written by save(); ConfigError naming the file if it is not one (damaged,
        of a newer format, or with series of inconsistent shapes). Nothing is ever unpickled."""
        path = file_path("path", path)
        if not path.is_file():
            raise ConfigError(f"no result file at {path}")
        with Archive(path, "nnsmc result") as archive:
            missing = [n for n in SERIES + ("meta",) if n not in archive.names]
            if missing:
                raise ConfigError(f"{path} is not an nnsmc result: missing {missing}")
            meta = archive.json("meta")
            _check_loaded(path, {name: archive.member(name) for name in SERIES}, meta)
            return cls(**archive.read(SERIES), meta=meta)


def _check_loaded(path: Path, arrays: dict[str, Member], meta: Any) -> None:
    """The format version, and every series as its header declares it (before it is read): real
    numbers, N samples along axis 0, as many columns in every joint series as q has (one or more),
    3 in the tip's."""
    if not isinstance(meta, dict):
        raise ConfigError(f"{path}: its metadata is not a JSON object")
    version = meta.get("format_version")
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= FORMAT_VERSION:
        raise ConfigError(f"{path} has format_version {version!r}; this nnsmc reads versions 1 to {FORMAT_VERSION}"
                          f" (a newer file needs a newer nnsmc)")
    n = arrays["t"].shape[0] if len(arrays["t"].shape) == 1 else -1
    q = arrays["q"].shape
    joints = q[1] if len(q) == 2 and q[1] >= 1 else 1
    for name, values in arrays.items():
        expected = (n,) if name in SCALAR_SERIES else (n, 3) if COMPONENTS[name] == "axis" else (n, joints)
        if values.shape != expected or values.dtype.kind not in "iuf":
            raise ConfigError(f"{path}: series {name} has shape {values.shape} and type {values.dtype}, expected "
                              f"real numbers of shape {expected} (t has {n} samples)")

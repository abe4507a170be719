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

from .errors import ConfigError

SERIES = ("t", "q_ref", "qd_ref", "qdd_ref", "q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau",
          "payload_kg", "tip_ref", "tip", "tip_error")
FORMAT_VERSION = 1


@dataclass
class Result:
    """Time series of a run, k = 0 .. N-1 at t[k] = k Ts.

    t (N,) s; q_ref, qd_ref, qdd_ref (N, 3) reference; q, qd (N, 3) true state; q_meas, qd_meas (N, 3)
    what the controller saw; tau_cmd (N, 3) controller output and tau (N, 3) torque applied over
    [t_k, t_k+1) after clipping (without disturbance); payload_kg (N,); tip_ref, tip (N, 3) desired and
    true tip position, m, base frame; tip_error (N,) m, Eq. (40).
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
        return float(self.meta["sample_time_s"])

    def save(self, path: str | Path) -> Path:
        """Write the result to `path` (.npz appended if missing); returns the path written."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {name: getattr(self, name) for name in SERIES}
        meta = dict(self.meta, format_version=FORMAT_VERSION)
        np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a result written by save()."""
        path = Path(path)
        if not path.exists():
            raise ConfigError(f"no result file at {path}")
        with np.load(path, allow_pickle=False) as data:
            missing = [n for n in SERIES + ("meta",) if n not in data.files]
            if missing:
                raise ConfigError(f"{path} is not an nnsmc result: missing {missing}")
            arrays = {name: data[name] for name in SERIES}
            meta = json.loads(str(data["meta"]))
        return cls(**arrays, meta=meta)

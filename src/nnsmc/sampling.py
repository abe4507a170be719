"""Sampled signals: the control period, and the derivative estimators a real controller uses instead
of true velocity and acceleration (a first-order low-pass filtered backward difference, kept as
explicit state). Shared by the sensors (sim/) and the controllers, which import nothing from the
simulation."""

from __future__ import annotations

import math

import numpy as np

from ._validation import finite_float, positive_float

DEFAULT_SAMPLE_TIME_S = 0.002
"""The control period: the paper's 2 ms sample time (Section 2), the default of every controller and
scenario."""


def lowpass_gain(cutoff_hz: float | None, sample_time_s: float) -> float:
    """Smoothing factor a of y_k = y_{k-1} + a (x_k - y_{k-1}) for a first-order low-pass with the
    given cutoff (None or inf: a = 1, no filtering); discretised by matching the time constant."""
    if cutoff_hz is None or math.isinf(cutoff_hz):
        return 1.0
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return sample_time_s / (sample_time_s + tau)


def filtered_difference(x, x_prev, y_prev, gain: float, sample_time_s: float):
    """One step of the filtered backward difference: returns the new derivative estimate."""
    raw = (x - x_prev) / sample_time_s
    return y_prev + gain * (raw - y_prev)


class FilteredDifferentiator:
    """Estimates dx/dt of a sampled vector signal: backward difference, then a first-order low-pass.

    cutoff_hz None means the raw backward difference. The first sample returns `initial` (zeros of
    the signal's shape unless given).
    """

    def __init__(self, sample_time_s: float, cutoff_hz: float | None) -> None:
        self.sample_time_s = positive_float("sample_time_s", sample_time_s)
        if cutoff_hz is not None:
            cutoff_hz = finite_float("cutoff_hz", cutoff_hz, low=0.0, low_inclusive=False)
        self.cutoff_hz = cutoff_hz
        self.gain = lowpass_gain(cutoff_hz, self.sample_time_s)
        self.reset()

    def reset(self, initial: np.ndarray | None = None) -> None:
        self._x_prev: np.ndarray | None = None
        self._y = None if initial is None else np.array(initial, dtype=np.float64)

    def update(self, x: np.ndarray) -> np.ndarray:
        """Feed the sample x (n,) and return the current derivative estimate (a copy)."""
        if self._y is None:
            self._y = np.zeros(np.shape(x))
        if self._x_prev is not None:
            self._y = filtered_difference(x, self._x_prev, self._y, self.gain, self.sample_time_s)
        self._x_prev = np.array(x, dtype=np.float64)
        return self._y.copy()

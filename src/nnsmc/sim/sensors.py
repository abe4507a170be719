"""What the controller is allowed to see: quantized (and optionally noisy) encoder angles and a
velocity estimated from them. The "ideal" mode passes the true state through, for debugging only.

The model is one set of kernels (quantisation, filtered difference), used by `Sensor` in the
Python loop and called directly by the compiled MuJoCo loop."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from .._validation import checked, finite_float, positive_float
from ..errors import ConfigError
from ..sampling import lowpass_gain

SENSOR_MODES = ("encoder", "ideal")


@dataclass(frozen=True)
class SensorConfig:
    """What the controller sees: encoder angles and the velocity estimated from them.

    Parameters
    ----------
    mode : {"encoder", "ideal"}, default "encoder"
        "encoder": quantized (and optionally noisy) angles and a filtered difference of them;
        "ideal": the true state passed through, for debugging only.
    counts_per_rev : float, default 655360.0
        Encoder resolution, counts per revolution (2 pi rad), > 0.
    noise_counts : float, default 0.0
        Standard deviation of the Gaussian noise added before quantization, counts, >= 0.
    velocity_cutoff_hz : float or None, default 200.0
        Low-pass cutoff of the velocity estimator, Hz, > 0 (None: raw backward difference).

    Raises
    ------
    ConfigError
        If the mode is unknown or a number is out of its range.
    """

    mode: str = "encoder"
    counts_per_rev: float = 655360.0
    noise_counts: float = 0.0
    velocity_cutoff_hz: float | None = 200.0

    def __post_init__(self) -> None:
        if self.mode not in SENSOR_MODES:
            raise ConfigError(f"sensor mode must be one of {list(SENSOR_MODES)}, got {self.mode!r}")
        checked(self, "counts_per_rev", positive_float)
        checked(self, "noise_counts", finite_float, low=0.0)
        if self.velocity_cutoff_hz is not None:
            checked(self, "velocity_cutoff_hz", positive_float)

    @property
    def resolution_rad(self) -> float:
        """One encoder count in radians."""
        return 2.0 * math.pi / self.counts_per_rev


@kernel
def _quantise(q_true, noise, noisy: bool, resolution: float, q_meas) -> None:
    """q_meas = round(q_true / resolution (+ noise, in counts, if noisy)) resolution, rad."""
    for j in range(q_true.shape[0]):
        counts = q_true[j] / resolution
        if noisy:
            counts = counts + noise[j]
        q_meas[j] = np.rint(counts) * resolution


@kernel
def _differentiate(q_meas, gain: float, sample_time_s: float, state, qd_est) -> None:
    """The velocity estimate qd_est from q_meas: backward difference, then y += gain (raw - y) (the
    low-pass of sampling.py); state (2 n + 1,): the previous q_meas, the estimate y, and 1 once a
    sample was seen (the first sample returns y = 0)."""
    n = q_meas.shape[0]
    seen = state[2 * n] > 0.0
    for j in range(n):
        if seen:
            raw = (q_meas[j] - state[j]) / sample_time_s
            state[n + j] = state[n + j] + gain * (raw - state[n + j])
        state[j] = q_meas[j]
        qd_est[j] = state[n + j]
    state[2 * n] = 1.0


@kernel
def measure_into(q_true, qd_true, ideal: bool, noise, noisy: bool, resolution: float, gain: float,
                 sample_time_s: float, state, q_meas, qd_est) -> None:
    """One sample of the sensor model (Sensor.measure) written into q_meas, qd_est; `noise` the
    sample's encoder noise in counts; for the compiled loops and Sensor itself."""
    if ideal:
        q_meas[:] = q_true
        qd_est[:] = qd_true
    else:
        _quantise(q_true, noise, noisy, resolution, q_meas)
        _differentiate(q_meas, gain, sample_time_s, state, qd_est)


class Sensor:
    """Turns the plant's true state (n,) into the measurement (q_meas, qd_est) for the controller; n,
    the number of joints, is taken from the first measurement after a reset."""

    def __init__(self, config: SensorConfig, sample_time_s: float, seed: int = 0) -> None:
        self.config = config
        self.sample_time_s = positive_float("sample_time_s", sample_time_s)
        self.velocity_gain = lowpass_gain(config.velocity_cutoff_hz, self.sample_time_s)
        self.noisy = config.noise_counts > 0.0        # the encoder draws noise
        self._seed = seed
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Back to the first sample, the noise seeded anew (by `seed`, when given, from now on)."""
        if seed is not None:
            self._seed = seed
        # the noise's generator is made at the first draw: the Gymnasium environment resets often, and
        # making a generator costs about as much as one of its steps
        self._rng: np.random.Generator | None = None
        self._state: np.ndarray | None = None

    def _generator(self) -> np.random.Generator:
        """The encoder noise's generator as seeded at the last reset."""
        return np.random.default_rng([self._seed, 0x5E45])

    def filter_state(self, n_joints: int) -> np.ndarray:
        """The velocity estimator's state for n_joints (see _differentiate; zeros after a reset)."""
        if self._state is None or self._state.shape[0] != 2 * n_joints + 1:
            self._state = np.zeros(2 * n_joints + 1)
        return self._state

    def noise_sequence(self, n_samples: int, n_joints: int) -> np.ndarray:
        """(n_samples, n_joints) encoder noise in counts, the same values `encoder` draws sample by
        sample from a fresh reset (zeros without noise); for the compiled loops."""
        if self.config.mode != "encoder" or not self.noisy:
            return np.zeros((n_samples, n_joints))
        return self._generator().normal(0.0, self.config.noise_counts, size=(n_samples, n_joints))

    def _draw(self, n_joints: int) -> np.ndarray:
        if not self.noisy:
            return np.zeros(n_joints)
        if self._rng is None:
            self._rng = self._generator()
        return self._rng.normal(0.0, self.config.noise_counts, size=n_joints)

    def encoder(self, q_true: np.ndarray) -> np.ndarray:
        """Quantized (and noisy) angles, rad."""
        q_true = np.asarray(q_true, dtype=np.float64)
        q_meas = np.empty(q_true.shape[0])
        _quantise(q_true, self._draw(q_true.shape[0]), self.noisy, self.config.resolution_rad, q_meas)
        return q_meas

    def measure(self, q_true: np.ndarray, qd_true: np.ndarray,
                period_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(q_meas, qd_est) at this sample; period_s, the time since the previous measurement (None:
        the sample time), is what the velocity estimate divides by and filters over: a real-time run
        whose clock skipped a period passes the period measured (realtime/franka.py)."""
        q_true, qd_true = np.asarray(q_true, dtype=np.float64), np.asarray(qd_true, dtype=np.float64)
        n = q_true.shape[0]
        q_meas, qd_est = np.empty(n), np.empty(n)
        ideal = self.config.mode == "ideal"
        if period_s is None or period_s == self.sample_time_s:
            period_s, gain = self.sample_time_s, self.velocity_gain
        else:
            gain = lowpass_gain(self.config.velocity_cutoff_hz, period_s)
        measure_into(q_true, qd_true, ideal, np.zeros(0) if ideal else self._draw(n), self.noisy,
                     self.config.resolution_rad, gain, period_s, self.filter_state(n), q_meas, qd_est)
        return q_meas, qd_est

"""Encoders, noise, the velocity estimator and the ideal pass-through mode."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _helpers import joint_angles
from hypothesis import given
from hypothesis import strategies as st

import nnsmc
from nnsmc.sampling import FilteredDifferentiator, lowpass_gain
from nnsmc.sim.sensors import Sensor

TS = 0.002


@given(q=joint_angles(), counts=st.sampled_from([1000.0, 4096.0, 655360.0]))
def test_encoder_quantizes_to_the_resolution(q, counts):
    config = nnsmc.SensorConfig(counts_per_rev=counts)
    assert config.resolution_rad == pytest.approx(2 * math.pi / counts, rel=1e-15)
    q_meas = Sensor(config, TS).encoder(q)
    ticks = q_meas / config.resolution_rad
    np.testing.assert_allclose(ticks, np.round(ticks), rtol=0, atol=1e-6)
    assert np.all(np.abs(q_meas - q) <= 0.5 * config.resolution_rad * (1 + 1e-9))


def test_coarse_encoder_known_values():
    sensor = Sensor(nnsmc.SensorConfig(counts_per_rev=8), TS)   # 45 degree steps
    step = math.pi / 4
    np.testing.assert_allclose(sensor.encoder(np.array([0.1, 0.5, -1.0])), [0.0, step, -step])


def test_noise_is_reproducible_per_seed_and_has_the_configured_size():
    config = nnsmc.SensorConfig(noise_counts=5.0)
    q = np.array([0.3, -0.2, 1.0])
    run = lambda s: np.array([s.encoder(q) for _ in range(2000)])  # noqa: E731
    a, b, c = Sensor(config, TS, seed=7), Sensor(config, TS, seed=7), Sensor(config, TS, seed=8)
    first = run(a)
    np.testing.assert_array_equal(first, run(b))
    assert not np.array_equal(first, run(c))
    a.reset()
    np.testing.assert_array_equal(first, run(a))  # reset restarts the noise sequence
    counts = (first - q) / config.resolution_rad
    assert np.std(counts) == pytest.approx(np.sqrt(5.0 ** 2 + 1 / 12), rel=0.05)
    assert abs(np.mean(counts)) < 0.5


def test_no_noise_by_default():
    sensor = Sensor(nnsmc.SensorConfig(), TS, seed=1)
    q = np.array([0.3, -0.2, 1.0])
    first = sensor.encoder(q)
    assert all(np.array_equal(first, sensor.encoder(q)) for _ in range(20))


def test_velocity_estimator_converges_to_a_ramps_slope():
    slope = np.array([0.5, -1.2, 3.0])
    est = FilteredDifferentiator(TS, 200.0)
    outs = [est.update(np.array([0.1, 0.2, 0.3]) + slope * k * TS) for k in range(200)]
    np.testing.assert_array_equal(outs[0], np.zeros(3))   # the first sample returns the initial value
    np.testing.assert_allclose(outs[-1], slope, rtol=1e-12)
    # first-order low-pass: after the first difference the error shrinks by (1 - a) each sample
    gain = lowpass_gain(200.0, TS)
    assert gain == pytest.approx(TS / (TS + 1 / (2 * math.pi * 200.0)))
    np.testing.assert_allclose(outs[2], slope * (1 - (1 - gain) ** 2), rtol=1e-9)


def test_raw_difference_without_cutoff():
    est = FilteredDifferentiator(TS, None)
    assert est.gain == 1.0
    est.update(np.zeros(3))
    np.testing.assert_allclose(est.update(np.array([0.002, 0.004, -0.002])), [1.0, 2.0, -1.0])


def test_sensor_velocity_from_quantized_ramp():
    config = nnsmc.SensorConfig()
    sensor = Sensor(config, TS)
    slope = np.array([0.5, -1.2, 3.0])
    est = np.array([sensor.measure(slope * k * TS, slope)[1] for k in range(600)])
    # quantization bounds the raw difference error by one count per sample
    bound = config.resolution_rad / TS
    assert np.all(np.abs(est[100:] - slope) <= bound)
    np.testing.assert_allclose(est[100:].mean(axis=0), slope, rtol=0, atol=0.05 * bound)


def test_a_skipped_period_is_differenced_over_the_period_measured():
    """A real-time clock that skips a sample (the Franka driver's lost periods): q moved for two periods;
    differenced over one, the estimate jumps by the slope (filtered); over the two measured, it stays."""
    config = nnsmc.SensorConfig(velocity_cutoff_hz=None)
    slope = np.array([0.5, -1.2, 3.0])
    times = [k * TS for k in range(50)] + [51 * TS + k * TS for k in range(50)]      # sample 50 skipped
    told, untold = Sensor(config, TS), Sensor(config, TS)
    bound = config.resolution_rad / TS
    previous = None
    for t in times:
        period = None if previous is None else t - previous
        est = told.measure(slope * t, slope, period)[1]
        jumped = untold.measure(slope * t, slope)[1]
        if previous is not None:
            assert np.all(np.abs(est - slope) <= bound / round(period / TS))
        if previous is not None and period > 1.5 * TS:
            assert np.all(np.abs(jumped - 2 * slope) <= bound)
        previous = t


def test_ideal_mode_passes_through():
    sensor = Sensor(nnsmc.SensorConfig(mode="ideal", noise_counts=10.0), TS)
    q = np.array([0.123456789, -1.0, 2.0])
    qd = np.array([1.0, 2.0, 3.0])
    q_m, qd_m = sensor.measure(q, qd)
    np.testing.assert_array_equal(q_m, q)
    np.testing.assert_array_equal(qd_m, qd)
    q_m[0] = 5.0
    assert q[0] == 0.123456789  # copies, not views


def test_sensor_config_validation():
    with pytest.raises(nnsmc.ConfigError, match="mode"):
        nnsmc.SensorConfig(mode="laser")
    with pytest.raises(nnsmc.ConfigError, match="counts_per_rev"):
        nnsmc.SensorConfig(counts_per_rev=0)
    with pytest.raises(nnsmc.ConfigError, match="noise_counts"):
        nnsmc.SensorConfig(noise_counts=-1)
    with pytest.raises(nnsmc.ConfigError, match="velocity_cutoff_hz"):
        nnsmc.SensorConfig(velocity_cutoff_hz=0.0)


def test_noise_sequence_is_what_the_encoder_draws_sample_by_sample():
    from nnsmc.sim.sensors import Sensor

    config = nnsmc.SensorConfig(noise_counts=2.0, counts_per_rev=4096.0)
    sensor = Sensor(config, 0.002, seed=5)
    sequence = sensor.noise_sequence(50, 3)
    res = config.resolution_rad
    q = np.array([0.1234, -0.5, 0.77])
    for k in range(50):
        np.testing.assert_array_equal(sensor.encoder(q), np.round(q / res + sequence[k]) * res)
    assert np.all(Sensor(nnsmc.SensorConfig(), 0.002).noise_sequence(4, 3) == 0.0)

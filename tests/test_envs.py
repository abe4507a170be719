"""The Gymnasium environment: Gymnasium's own checker, the same run as `simulate` when the registered
CNNSMC drives it, the loop's stop rules as `terminated`, the scenario's end as `truncated`."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

gym = pytest.importorskip("gymnasium")

import nnsmc  # noqa: E402
from nnsmc import envs  # noqa: E402

SHORT = {"n_changes": 1, "duration_s": 6.0}


def _drive(env, controller, seed=0):
    obs, info = env.reset(seed=seed)
    controller.reset()
    infos = [info]
    while True:
        obs, reward, terminated, truncated, info = env.step(controller.step(*obs))
        infos.append(info)
        if terminated or truncated:
            return terminated, truncated, infos


def test_the_environment_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("nnsmc.envs:nnsmc/ArmPayload-v0", scenario_options=SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)      # advice on unbounded and unnormalized boxes
        check_env(env.unwrapped, skip_render_check=True)
    limits = nnsmc.default_robot().torque_limits_Nm
    np.testing.assert_array_equal(env.action_space.high, limits)
    assert env.observation_space.shape == (len(envs.OBSERVED), 3)
    assert envs.OBSERVED == ("q", "qd", "q_ref", "qd_ref", "qdd_ref")


@pytest.mark.parametrize("sensor", [nnsmc.SensorConfig(), nnsmc.SensorConfig(noise_counts=2.0)])
def test_cnnsmc_driving_the_environment_gives_the_run_simulate_gives(sensor):
    robot = nnsmc.default_robot()
    env = envs.ArmPayloadEnv("paper", SHORT, sensor=sensor)
    controller = nnsmc.make_controller("cnnsmc", robot)
    env.reset(seed=5)                                  # an episode before, stopped by a stop rule: nothing of it is left
    while not env.step(robot.torque_limits_Nm)[2]:
        pass
    terminated, truncated, infos = _drive(env, controller, seed=3)
    assert truncated and not terminated
    episode = env.result()
    for engine in ("python", "compiled"):
        reference = nnsmc.simulate(robot, controller, env.scenario, sensor=sensor, seed=3, engine=engine)
        for name in ("q", "qd", "q_meas", "qd_meas", "tip_error", "payload_kg"):
            np.testing.assert_array_equal(getattr(episode, name), getattr(reference, name), err_msg=name)
        np.testing.assert_array_equal(episode.tau[:-1], reference.tau[:-1])   # the last is never applied
    assert {info["payload_kg"] for info in infos} == {0.0, env.scenario.payload_changes[0].payload.mass_kg}


def test_a_stop_rule_terminates_and_the_reward_is_the_tip_error_less_the_torque_penalty():
    env = envs.ArmPayloadEnv("hold", {"duration_s": 1.0}, torque_penalty=2.0)
    obs, _ = env.reset(seed=0)
    limits = env.robot.torque_limits_Nm
    obs, reward, terminated, truncated, _ = env.step(np.zeros(3))
    assert not terminated and not truncated
    error_mm = 1e3 * env._loop.tip_error_m
    assert reward == pytest.approx(-error_mm)
    _, reward, _, _, _ = env.step(0.5 * limits)
    assert reward == pytest.approx(-1e3 * env._loop.tip_error_m - 2.0 * 3 * 0.25)
    for _ in range(500):
        obs, _, terminated, truncated, info = env.step(limits)     # full torque: the arm leaves its limits
        if terminated:
            break
    assert terminated and not truncated and "stopped at" in info["message"]
    episode = env.result()
    assert episode.meta["status"] == "aborted"
    last = len(episode.t) - 2           # the sample before the stop, the last one measured
    assert np.isfinite(episode.q_meas[last]).all() and np.isnan(episode.q_meas[last + 1]).all()
    np.testing.assert_array_equal(obs, [episode.q_meas[last], episode.qd_meas[last], episode.q_ref[last],
                                        episode.qd_ref[last], episode.qdd_ref[last]])
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))


def test_reset_with_a_seed_repeats_the_sensor_noise():
    env = envs.ArmPayloadEnv("hold", {"duration_s": 0.5}, sensor=nnsmc.SensorConfig(noise_counts=5.0))
    first = [env.reset(seed=7)[0][0]] + [env.step(np.zeros(3))[0][0] for _ in range(5)]
    again = [env.reset(seed=7)[0][0]] + [env.step(np.zeros(3))[0][0] for _ in range(5)]
    other = [env.reset(seed=8)[0][0]] + [env.step(np.zeros(3))[0][0] for _ in range(5)]
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)


def test_an_action_of_any_array_form_steps_as_the_same_float64_torques():
    """The step calls the compiled plant's machine code without Numba's type checks (_jit.entry): the
    action is made a C-contiguous float64 (3,) array first, whatever form it came in."""
    torques = np.array([[40.0, -25.0, 10.0], [-60.0, 30.0, 5.0], [20.0, 20.0, -20.0]])
    forms = {"float64": lambda t: t, "list": lambda t: t.tolist(), "int": lambda t: t.astype(np.int64),
             "float32": lambda t: t.astype(np.float32), "strided": lambda t: np.repeat(t, 2)[::2],
             "row": lambda t: t.reshape(1, 3), "fortran column": lambda t: np.asfortranarray(t.reshape(3, 1))}
    runs = {}
    for name, form in forms.items():
        env = envs.ArmPayloadEnv("hold", {"duration_s": 0.1})
        env.reset(seed=0)
        runs[name] = [env.step(form(t))[:2] for t in torques]
    for name, steps in runs.items():
        for (obs, reward), (ref_obs, ref_reward) in zip(steps, runs["float64"]):
            assert reward == ref_reward, name
            np.testing.assert_array_equal(obs, ref_obs, err_msg=name)
    assert runs["float64"][0][1] != runs["float64"][1][1]


NUMERIC_OPTIONS = {"torque_penalty": "finite_nonnegative", "max_tip_error_m": "positive", "plant_substeps": "count"}
NOT_A_NUMBER = st.one_of(st.sampled_from([float("nan"), float("inf"), -float("inf"), np.nan, True, False, None,
                                          np.True_, 1j, "1", "nan", b"1", [1.0], (2,), {}, np.zeros(2)]),
                         st.text(max_size=5), st.floats(allow_nan=True).filter(lambda x: not np.isfinite(x)))
OUT_OF_RANGE = {"finite_nonnegative": st.floats(max_value=-1e-300, allow_infinity=False),
                "positive": st.floats(max_value=0.0, allow_infinity=False),
                "count": st.one_of(st.integers(max_value=0), st.floats(allow_nan=False, allow_infinity=False))}


@given(data=st.data())
def test_every_numeric_option_refuses_non_finite_boolean_text_and_out_of_range_values(data):
    option = data.draw(st.sampled_from(sorted(NUMERIC_OPTIONS)))
    value = data.draw(st.one_of(NOT_A_NUMBER, OUT_OF_RANGE[NUMERIC_OPTIONS[option]]))
    with pytest.raises(nnsmc.ConfigError, match=rf"^{option} must be"):
        envs.ArmPayloadEnv("hold", {"duration_s": 1.0}, **{option: value})


@pytest.mark.parametrize("argument, value", [("scenario", 3), ("scenario", None), ("scenario_options", ["duration_s"]),
                                              ("robot", "direct-drive"), ("sensor", {"mode": "ideal"})])
def test_the_other_arguments_are_of_their_type(argument, value):
    with pytest.raises(nnsmc.ConfigError, match=rf"^{argument} must be"):
        envs.ArmPayloadEnv(**{"scenario": "hold", argument: value})


def test_a_nan_divergence_bound_is_refused_so_the_divergence_stop_always_fires():
    with pytest.raises(nnsmc.ConfigError, match="max_tip_error_m must be finite, got nan"):
        envs.ArmPayloadEnv("hold", max_tip_error_m=float("nan"))
    env = envs.ArmPayloadEnv("hold", {"duration_s": 1.0}, max_tip_error_m=1e-9, torque_penalty=np.float64(0.5))
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(env.robot.torque_limits_Nm)
    assert terminated and "diverged" in info["message"] and env.torque_penalty == 0.5

"""The Gymnasium environment: Gymnasium's own checker, the same run as `simulate` when the registered
CNNSMC drives it, the loop's stop rules as `terminated`, the scenario's end as `truncated`."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

gym = pytest.importorskip("gymnasium")

import nnsmc  # noqa: E402
from nnsmc import envs  # noqa: E402

SHORT = {"n_changes": 1, "duration_s": 6.0}
CONTROLLER_LAYOUT = {"observation": "rows", "action": "torque"}     # what a controller reads and commands


def _drive(env, controller, seed=0):
    obs, info = env.reset(seed=seed)
    controller.reset()
    infos = [info]
    while True:
        obs, reward, terminated, truncated, info = env.step(controller.step(*obs))
        infos.append(info)
        if terminated or truncated:
            return terminated, truncated, infos


CHECKED = {"default": {}, "tip error observed": {"tip_error_observed": True}, "panda": {"robot": "panda"},
           "rgb_array": {"render_mode": "rgb_array"}}


@pytest.mark.parametrize("options", CHECKED.values(), ids=CHECKED.keys())
def test_gymnasiums_and_stable_baselines3s_checkers_pass_without_a_warning(options, monkeypatch):
    from gymnasium.utils.env_checker import check_env

    monkeypatch.setenv("MUJOCO_GL", "egl")
    env = gym.make("nnsmc/ArmPayload-v0", scenario_options=SHORT, **options)
    render = "render_mode" not in options       # the checkers render when there is a render mode
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=render)
    assert [str(w.message) for w in caught] == []
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(env.unwrapped, warn=True, skip_render_check=render)
    assert [str(w.message) for w in caught] == []


def test_the_controllers_layout_passes_gymnasiums_checker_with_its_advice_on_boxes_only():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("nnsmc/ArmPayload-v0", scenario_options=SHORT, **CONTROLLER_LAYOUT)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    advice = [str(w.message) for w in caught]
    assert len(advice) == 3 and all("normalized space" in a or "infinity" in a for a in advice), advice


def test_the_spaces_of_both_layouts():
    limits = nnsmc.default_robot().torque_limits_Nm
    learner = gym.make("nnsmc/ArmPayload-v0", scenario_options=SHORT, tip_error_observed=True)
    assert learner.action_space == gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    assert learner.observation_space.shape == (len(envs.OBSERVED) * 3 + 1,)
    assert learner.observation_space.dtype == np.float32 and learner.observation_space.is_bounded()
    np.testing.assert_array_equal(learner.observation_space.high[-1], np.float32(250.0))    # max_tip_error_m in mm
    rows = gym.make("nnsmc/ArmPayload-v0", scenario_options=SHORT, **CONTROLLER_LAYOUT)
    np.testing.assert_array_equal(rows.action_space.high, limits)
    assert rows.observation_space.shape == (len(envs.OBSERVED), 3)
    assert envs.OBSERVED == ("q", "qd", "q_ref", "qd_ref", "qdd_ref")


def test_the_vector_observation_is_the_rows_flattened_and_a_normalized_action_scales_the_torque_limits():
    """The default layout steps the same plant as the controllers' layout: action a is a * limits N m,
    the vector is the rows joint after joint as float32, then the tip error in mm."""
    learner = envs.ArmPayloadEnv("paper", SHORT, tip_error_observed=True)
    rows = envs.ArmPayloadEnv("paper", SHORT, **CONTROLLER_LAYOUT)
    limits = rows.robot.torque_limits_Nm
    vector, _ = learner.reset(seed=1)
    matrix, _ = rows.reset(seed=1)
    actions = np.random.default_rng(0).uniform(-0.6, 0.6, (40, 3)).astype(np.float32)
    for a in actions:
        np.testing.assert_array_equal(vector[:-1], matrix.ravel().astype(np.float32))
        assert vector[-1] == np.float32(1e3 * learner._loop.tip_error_m)
        vector, reward, *_ = learner.step(a)
        matrix, reward_rows, *_ = rows.step(a.astype(np.float64) * limits)
        assert reward == reward_rows
    assert vector.dtype == np.float32 and learner.observation_space.contains(vector)
    np.testing.assert_array_equal(learner.result().tau[:-1], rows.result().tau[:-1])
    assert not np.array_equal(actions[0], actions[1])


def test_a_vector_observation_is_clipped_to_its_box_when_the_arm_leaves_its_range():
    env = envs.ArmPayloadEnv("hold", {"duration_s": 1.0}, tip_error_observed=True, max_tip_error_m=10.0)
    env.reset(seed=0)
    terminated = False
    while not terminated:
        obs, _, terminated, truncated, info = env.step(np.ones(3, np.float32))
        assert env.observation_space.contains(obs) and not truncated
    assert "position limits" in info["message"]


def test_a_stop_penalty_is_charged_once_at_the_stop():
    plain = envs.ArmPayloadEnv("hold", {"duration_s": 1.0})
    charged = envs.ArmPayloadEnv("hold", {"duration_s": 1.0}, stop_penalty=500.0)
    for env in (plain, charged):
        env.reset(seed=0)
    while True:
        _, reward, terminated, _, _ = plain.step(np.ones(3))
        _, reward_charged, _, _, _ = charged.step(np.ones(3))
        if terminated:
            assert reward_charged == reward - 500.0
            break
        assert reward_charged == reward


def test_the_robot_by_name_or_file_the_scenario_by_name_or_experiment_file(tmp_path):
    panda = gym.make("nnsmc/ArmPayload-v0", robot="panda", scenario="hold", scenario_options={"duration_s": 0.1})
    obs, _ = panda.reset(seed=0)
    assert panda.unwrapped.robot.n_joints == 7 and obs.shape == (35,) and panda.action_space.shape == (7,)
    arm_file = Path(nnsmc.__file__).parent / "data" / "robots" / "pelican.xml"     # the built-in arm's MJCF
    from_file = envs.ArmPayloadEnv("hold", {"duration_s": 0.1}, robot=arm_file)
    assert from_file.robot.n_joints == 2 and from_file.action_space.shape == (2,)
    experiment = tmp_path / "experiment.toml"
    experiment.write_text('controller = "pd"\n[scenario]\nname = "paper"\nn_changes = 1\nduration_s = 7.0\n')
    env = envs.ArmPayloadEnv(str(experiment), {"duration_s": 6.0})     # the options override the file's
    expected = nnsmc.scenario("paper", n_changes=1, duration_s=6.0)
    assert env.scenario.duration_s == 6.0 and env.scenario.payload_changes == expected.payload_changes
    assert envs.ArmPayloadEnv(experiment).scenario.duration_s == 7.0
    with pytest.raises(nnsmc.ConfigError, match="unknown robot 'nope'"):
        envs.ArmPayloadEnv("hold", robot="nope")
    with pytest.raises(nnsmc.ConfigError, match="tip and freeze apply to the arm of a robot file"):
        envs.ArmPayloadEnv("hold", robot=nnsmc.default_robot(), tip="link3")
    (tmp_path / "bare.toml").write_text('controller = "pd"\n')
    with pytest.raises(nnsmc.ConfigError, match="has no \\[scenario\\] table"):
        envs.ArmPayloadEnv(tmp_path / "bare.toml")
    (tmp_path / "typo.toml").write_text('[scenario]\nname = "paper"\nn_chnages = 1\n')
    with pytest.raises(nnsmc.ConfigError, match="n_chnages"):
        envs.ArmPayloadEnv(tmp_path / "typo.toml")


def test_a_mass_mismatched_plant_is_the_run_simulate_gives_on_that_arm():
    from nnsmc.sim.mismatch import true_robot

    env = envs.ArmPayloadEnv("paper", SHORT, mismatch={"mass_scale": 1.3, "payload_scale": 2.0}, **CONTROLLER_LAYOUT)
    controller = nnsmc.make_controller("cnnsmc", env.robot)
    _drive(env, controller, seed=2)
    plant = true_robot(env.robot, {"mass_scale": 1.3})
    assert plant.links[0].mass_kg == pytest.approx(1.3 * env.robot.links[0].mass_kg)
    assert env.scenario.payload_changes[0].payload.mass_kg == pytest.approx(
        2.0 * nnsmc.scenario("paper", **SHORT).payload_changes[0].payload.mass_kg)
    reference = nnsmc.simulate(plant, controller, env.scenario, seed=2)
    np.testing.assert_array_equal(env.result().q, reference.q)
    with pytest.raises(nnsmc.ConfigError, match="unknown mismatch key"):
        envs.ArmPayloadEnv("hold", mismatch={"mass": 1.3})


def test_a_frame_is_not_blank_and_the_arms_pixels_follow_the_arm(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    env = envs.ArmPayloadEnv("paper", SHORT, render_mode="rgb_array", **CONTROLLER_LAYOUT)
    with pytest.raises(RuntimeError, match="reset"):
        env.render()
    obs, _ = env.reset(seed=0)
    first = env.render()
    assert first.shape == (envs.RENDER_SIZE[1], envs.RENDER_SIZE[0], 3) and first.dtype == np.uint8
    arm = np.any(first != first[0, 0], axis=2)         # pixels unlike the background's corner
    assert first.std() > 5.0 and 0.005 < arm.mean() < 0.5
    np.testing.assert_array_equal(env.render(), first)     # the same pose, the same frame
    controller = nnsmc.make_controller("pd", env.robot)
    for _ in range(600):                                   # PD through the PTP move, 1.2 s of its 1 s move
        obs, *_ = env.step(controller.step(*obs))
    assert np.all(obs[0] > 0.9)                            # every joint turned by about 1 rad
    moved = env.render()
    assert np.any(moved != moved[0, 0], axis=2).mean() > 0.005
    assert np.mean(np.any(moved != first, axis=2)) > 0.005     # the arm's pixels moved with it
    env.close()
    assert envs.ArmPayloadEnv("hold").render() is None      # no render mode: Gymnasium's None


@pytest.mark.parametrize("sensor", [nnsmc.SensorConfig(), nnsmc.SensorConfig(noise_counts=2.0)])
def test_cnnsmc_driving_the_environment_gives_the_run_simulate_gives(sensor):
    robot = nnsmc.default_robot()
    env = envs.ArmPayloadEnv("paper", SHORT, sensor=sensor, **CONTROLLER_LAYOUT)
    controller = nnsmc.make_controller("cnnsmc", robot)
    env.reset(seed=5)                      # an episode before, stopped by a stop rule: nothing of it is left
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
    env = envs.ArmPayloadEnv("hold", {"duration_s": 1.0}, torque_penalty=2.0, **CONTROLLER_LAYOUT)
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
    env = envs.ArmPayloadEnv("hold", {"duration_s": 0.5}, sensor=nnsmc.SensorConfig(noise_counts=5.0),
                             **CONTROLLER_LAYOUT)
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
        env = envs.ArmPayloadEnv("hold", {"duration_s": 0.1}, **CONTROLLER_LAYOUT)
        env.reset(seed=0)
        runs[name] = [env.step(form(t))[:2] for t in torques]
    for name, steps in runs.items():
        for (obs, reward), (ref_obs, ref_reward) in zip(steps, runs["float64"]):
            assert reward == ref_reward, name
            np.testing.assert_array_equal(obs, ref_obs, err_msg=name)
    assert runs["float64"][0][1] != runs["float64"][1][1]


NUMERIC_OPTIONS = {"torque_penalty": "finite_nonnegative", "stop_penalty": "finite_nonnegative",
                   "max_tip_error_m": "positive", "plant_substeps": "count"}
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
                                              ("robot", 3), ("sensor", {"mode": "ideal"}), ("observation", "flat"),
                                              ("action", "Nm"), ("tip_error_observed", 1), ("mismatch", [1.2]),
                                              ("render_mode", "human")])
def test_the_other_arguments_are_of_their_type(argument, value):
    with pytest.raises(nnsmc.ConfigError, match=rf"^{argument} must be"):
        envs.ArmPayloadEnv(**{"scenario": "hold", argument: value})


def test_a_nan_divergence_bound_is_refused_so_the_divergence_stop_always_fires():
    with pytest.raises(nnsmc.ConfigError, match="max_tip_error_m must be finite, got nan"):
        envs.ArmPayloadEnv("hold", max_tip_error_m=float("nan"))
    env = envs.ArmPayloadEnv("hold", {"duration_s": 1.0}, max_tip_error_m=1e-9, torque_penalty=np.float64(0.5),
                             **CONTROLLER_LAYOUT)
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(env.robot.torque_limits_Nm)
    assert terminated and "diverged" in info["message"] and env.torque_penalty == 0.5


def test_a_fresh_interpreter_makes_the_environment_by_its_id_without_importing_nnsmc_itself():
    """Gymnasium 1.x loads no plug-ins: `import nnsmc` registers the id, and the id with the module
    prefix, "nnsmc:nnsmc/ArmPayload-v0", has Gymnasium import nnsmc first."""
    import subprocess
    import sys

    code = ("import gymnasium as gym, sys\n"
            "assert 'nnsmc' not in sys.modules\n"
            "env = gym.make('nnsmc:nnsmc/ArmPayload-v0', scenario='hold', scenario_options={'duration_s': 0.1})\n"
            "again = gym.make('nnsmc/ArmPayload-v0', robot='pelican', scenario='hold')\n"
            "print(env.spec.id, env.observation_space.shape, again.action_space.shape)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["nnsmc/ArmPayload-v0", "(15,)", "(2,)"]

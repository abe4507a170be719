"""The generated arms (model/random_arms.py): valid, deterministic, usable by the scenarios and as an
experiment's or a sweep's [robot]; the plant's unmodelled armature; the held-out seeds."""

from __future__ import annotations

import numpy as np
import pytest

import nnsmc
from nnsmc.errors import ConfigError
from nnsmc.model.dynamics import mass_matrix
from nnsmc.model.random_arms import HELD_OUT_SEEDS, MAX_JOINTS, MIN_JOINTS, TUNING_SEEDS, random_arm
from nnsmc.studies.configuration import ExperimentConfig, Prepared
from nnsmc.studies.sweeps.spec import Sweep, experiment_for

pytestmark = pytest.mark.slow  # hundreds of generated arms

ARMS = [(seed, MIN_JOINTS + seed % (MAX_JOINTS - MIN_JOINTS + 1)) for seed in range(300)]


def test_three_hundred_arms_build_with_a_paper_scenario_and_a_positive_definite_mass_matrix():
    rng = np.random.default_rng(0)
    for seed, n in ARMS:
        arm = random_arm(seed, n)
        assert arm.name == f"random-{n}j-{seed}" and arm.n_joints == n
        scen = nnsmc.scenario("paper", arm)            # poses inside limits, payload sized: no raise
        assert 0.0 < scen.payload_changes[0].payload.mass_kg <= arm.rated_payload_kg
        for _ in range(2):
            M = mass_matrix(arm, rng.uniform(*arm.position_limits_rad.T))
            assert np.allclose(M, M.T) and np.linalg.eigvalsh(M).min() > 0.0, arm.name


def test_an_arm_is_a_function_of_its_seed_and_joint_count():
    assert random_arm(17, 4) == random_arm(17, 4)
    assert random_arm(17, 4) != random_arm(18, 4)
    counts = {random_arm(seed).n_joints for seed in range(40)}
    assert counts <= set(range(MIN_JOINTS, MAX_JOINTS + 1)) and len(counts) >= 4
    assert random_arm(5) == random_arm(5, random_arm(5).n_joints)


def test_the_torque_limits_cover_the_paper_move_with_the_rated_payload():
    """The sizing rule: the paper's move with the rated payload takes at most 60 % of any limit, so the
    payload sizing (80 % along the reference) gives at least the rated payload."""
    from nnsmc.sim.scenarios import payload_along_reference

    for seed, n in ARMS[:30]:
        arm = random_arm(seed, n)
        trajectory = nnsmc.scenario("paper", arm).trajectory
        assert payload_along_reference(arm, trajectory, 0.8) >= arm.rated_payload_kg


@pytest.mark.parametrize("seed, n_joints, word", [(-1, 3, "seed"), (True, 3, "seed"), (1, 1, "n_joints"),
                                                  (1, 8, "n_joints"), (1, 3.0, "n_joints")])
def test_bad_arguments_are_refused_by_name(seed, n_joints, word):
    with pytest.raises(ConfigError, match=word):
        random_arm(seed, n_joints)


def _config(robot: dict, plant: dict | None = None) -> ExperimentConfig:
    return ExperimentConfig.from_dict({"controller": "pd", "robot": robot, "plant": plant or {},
                                       "scenario": {"name": "paper", "duration_s": 1.5, "n_changes": 0}})


def test_a_generated_arm_is_an_experiments_robot():
    prepared = Prepared(_config({"generator": "random", "seed": 5, "n_joints": 3}))
    assert prepared.robot == random_arm(5, 3)
    assert Prepared(_config({"generator": "random", "seed": 5})).robot == random_arm(5)


@pytest.mark.parametrize("robot, key", [
    ({"generator": "lattice", "seed": 1}, "generator"),
    ({"generator": "random", "seed": 1, "n_joints": 8}, "n_joints"),
    ({"generator": "random", "seed": 1, "n_joints": 1}, "n_joints"),
    ({"generator": "random", "seed": -3}, "seed"),
    ({"generator": "random", "seed": "3"}, "seed"),
    ({"generator": "random"}, "seed"),
    ({"generator": "random", "seed": 1, "name": "panda"}, "name"),
    ({"generator": "random", "seed": 1, "file": "arm.urdf"}, "file"),
    ({"seed": 1}, "generator"),
])
def test_a_bad_generated_robot_table_is_one_line_naming_the_key(robot, key):
    with pytest.raises(ConfigError) as error:
        _config(robot)
    assert key in str(error.value) and "\n" not in str(error.value)


def test_a_sweep_varies_the_generated_arm_by_its_seed():
    sweep = Sweep.from_dict({"base": {"controller": "pd", "robot": {"generator": "random", "seed": 0}},
                             "grid": {"robot.seed": [1_000_000, 1_000_001], "robot.n_joints": [2, 7]}})
    robots = [experiment_for(sweep.base, run.values)[0].robot for run in sweep.runs()]
    assert robots[0] == {"generator": "random", "seed": 1_000_000, "n_joints": 2}
    assert len({(r["seed"], r["n_joints"]) for r in robots}) == 4


def test_unmodelled_armature_grows_the_plants_mass_matrix_diagonal_only():
    prepared = Prepared(_config({"generator": "random", "seed": 5, "n_joints": 4}, {"armature_ratio": 0.5}))
    q = np.array([0.3, 0.5, -0.2, 0.1])
    nominal, plant = mass_matrix(prepared.robot, q), mass_matrix(prepared.plant_robot, q)
    armature = 0.5 * np.diag(mass_matrix(prepared.robot, np.zeros(4)))
    np.testing.assert_allclose(plant, nominal + np.diag(armature), atol=1e-12)
    assert np.array_equal(nominal, mass_matrix(random_arm(5, 4), q))      # the nominal model does not know it
    with pytest.raises(ConfigError, match="armature_ratio"):
        Prepared(_config({"generator": "random", "seed": 5}, {"armature_ratio": -0.1}))


def test_the_held_out_seeds_are_apart_from_the_tuning_seeds():
    assert not set(TUNING_SEEDS) & set(HELD_OUT_SEEDS) and len(HELD_OUT_SEEDS) >= 200


def test_pd_holds_a_few_generated_arms_through_a_short_move():
    for seed in (1_000_000, 1_000_001):
        result = Prepared(_config({"generator": "random", "seed": seed, "n_joints": 3})).run()
        assert np.all(np.isfinite(result.tip_error))
        assert np.linalg.norm(result.tip_error[-1]) < 0.05         # metres: PD with gravity compensation at rest


def test_tuning_refuses_a_held_out_arm_before_any_run(tmp_path):
    from _helpers import Serial

    from nnsmc.studies import tuning

    held_out = {"generator": "random", "seed": HELD_OUT_SEEDS.start + 3}
    executor, log = Serial(), tmp_path / "pd.jsonl"
    with pytest.raises(ConfigError, match=r"\[robot\] seed 1000003 is a held-out seed"):
        tuning.tune("pd", executor, tuning.Procedure(seeds=(0,), samples=1, starts=1, budget=1), robot=held_out,
                    log=log)
    assert executor.executed == 0 and not log.exists()
    result = tuning.TuningResult("pd", {}, 1.0, {}, 1.0, robot=held_out)
    with pytest.raises(ConfigError, match="held-out"):
        tuning.check(result, executor, seeds=[5])       # nor scores a tuning's check on one
    tuned_on = {"generator": "random", "seed": TUNING_SEEDS.stop - 1}
    assert tuning.base_experiment("pd", tuned_on)["robot"] == tuned_on


def test_the_random_arms_study_runs_every_controller_on_200_held_out_arms_with_shared_draws():
    from pathlib import Path

    from nnsmc.controllers import controller_names

    runs = Sweep.from_toml(Path(__file__).resolve().parents[1] / "examples" / "study-random-arms.toml").runs()
    arms = {run.values["robot.seed"] for run in runs}
    assert len(arms) >= 200 and arms <= set(HELD_OUT_SEEDS)
    draws = {}
    for run in runs:        # each draw (arm and mismatch) is run by every controller
        draws.setdefault(tuple(sorted((k, v) for k, v in run.values.items() if k != "controller")), set()).add(
            run.values["controller"])
    assert all(controllers == set(controller_names()) for controllers in draws.values())
    assert {random_arm(seed).n_joints for seed in arms} == set(range(MIN_JOINTS, MAX_JOINTS + 1))

"""The tuning procedure (nnsmc.studies.tuning): its score, its draws, its descent, resuming, and the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _helpers import Serial
from click.testing import CliRunner

from nnsmc.cli import main
from nnsmc.controllers import controller_names
from nnsmc.errors import ConfigError
from nnsmc.studies import tuning

SUMMARY = {"diverged": False, "ptp_peak_error_mm": 3.0, "ptp_settling_time_s": 2.0,
           "load_peak_error_mm": [10.0, 7.0], "load_settling_time_s": [1.0, None],
           "saturation_time_s": [0.5, 0.0, 0.0], "torque_variation_Nm_per_s": [100.0, 200.0, 300.0]}


def test_run_score_adds_peaks_settling_saturation_and_chattering():
    # 3 + 10 + 5 * (2 + 1 + 10) + 20 * 0.5 + 600 / 100
    assert tuning.run_score(SUMMARY) == pytest.approx(3 + 10 + 65 + 10 + 6)
    hold = {**SUMMARY, "load_peak_error_mm": [], "load_settling_time_s": []}
    assert tuning.run_score(hold) == pytest.approx(3 + 10 + 10 + 6)
    assert tuning.run_score({**SUMMARY, "diverged": True}) == tuning.FAILED


def test_every_registered_controller_has_tuned_options_it_accepts():
    assert sorted(tuning.TUNED_OPTIONS) == sorted(controller_names())
    for name in controller_names():
        start = tuning.start_gains(name)
        assert list(start) == list(tuning.TUNED_OPTIONS[name])
        assert all(np.all(np.asarray(v) > 0) for v in start.values())


def test_random_draws_scale_whole_vectors_by_the_same_factors_for_every_controller():
    start = {"a": (1.0, 2.0, 4.0), "b": 10.0}
    draws = tuning.random_candidates(start, 20, draw_seed=1)
    assert draws == tuning.random_candidates(start, 20, draw_seed=1)
    factors = []
    for d in draws:
        ratio = np.asarray(d["a"]) / np.asarray(start["a"])
        assert np.allclose(ratio, ratio[0])
        factors.append((ratio[0], d["b"] / start["b"]))
    assert all(0.25 <= f <= 4.0 for pair in factors for f in pair)
    other = tuning.random_candidates({"x": 1.0, "y": (5.0, 5.0, 5.0)}, 20, draw_seed=1)
    assert np.allclose([(d["x"], d["y"][0] / 5.0) for d in other], factors)


class _Bowl:
    """A fake evaluator: the score is the squared distance of log2(gains) from a target."""

    def __init__(self, target: dict) -> None:
        self.target, self.asked = target, 0

    def __call__(self, candidates, stage):
        self.asked += len(candidates)
        return [sum((math.log2(v) - math.log2(t)) ** 2
                    for k in self.target for v, t in zip(np.atleast_1d(g[k]), np.atleast_1d(self.target[k])))
                for g in candidates]


def test_descent_finds_the_optimum_of_a_bowl_with_coarse_then_fine_factors():
    target = {"kp": (8.0, 0.5, 2.0 ** 0.5), "f": 1 / 16}
    bowl = _Bowl(target)
    start = {"kp": (1.0, 1.0, 1.0), "f": 1.0}
    best, score = tuning._descend(bowl, start, bowl([start], "")[0], budget=500, stage="test")
    assert score == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(best["kp"], target["kp"]) and best["f"] == pytest.approx(target["f"])


def test_descent_asks_for_at_most_its_budget():
    bowl = _Bowl({"kp": (1e6, 1e-6, 1e6)})
    start = {"kp": (1.0, 1.0, 1.0)}
    initial = bowl([start], "")[0]
    bowl.asked = 0
    _, score = tuning._descend(bowl, start, initial, budget=10, stage="test")
    assert bowl.asked == 10 and score < initial


@pytest.mark.slow
def test_tune_improves_on_its_start_logs_every_candidate_and_resumes(tmp_path):
    procedure = tuning.Procedure(seeds=(0,), samples=1, starts=1, budget=2)
    log = tmp_path / "pd.jsonl"
    executor = Serial()
    result = tuning.tune("pd", executor, procedure, log=log)
    assert result.score <= result.start_score
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert lines[0]["start"] == {k: list(v) for k, v in result.start.items()}
    assert len(lines) - 1 == len(result.history) == 4     # start, one draw, two descent candidates
    assert min(r["score"] for r in lines[1:]) == result.score
    assert executor.executed == 4 * len(tuning.SCORED_SCENARIOS)

    again = Serial()
    resumed = tuning.tune("pd", again, procedure, log=log)
    assert again.executed == 0
    assert (resumed.best, resumed.score) == (result.best, result.score)
    tuning.check(result, Serial(), [1])      # pd has no random part: seed 1 scores as seed 0
    assert result.checked["start"] == [pytest.approx(result.start_score)]
    assert result.checked["tuned"] == [pytest.approx(result.score)]
    assert result.adopted is (result.best if result.score < result.start_score else result.start)
    with pytest.raises(ConfigError, match="another tuning"):
        tuning.tune("pd", Serial(), tuning.Procedure(seeds=(0,), samples=2, starts=1, budget=2), log=log)


def test_procedure_rejects_bad_settings():
    with pytest.raises(ConfigError):
        tuning.Procedure(seeds=())
    with pytest.raises(ConfigError):
        tuning.Procedure(budget=0)
    with pytest.raises(ConfigError):
        tuning.start_gains("nope")


@pytest.mark.parametrize("args", [["--seeds", "a"], ["--controllers", "nope"], ["--seeds", "-1"]])
def test_cli_rejects_bad_input_with_status_2(args, tmp_path):
    out = tmp_path / "tuning"
    result = CliRunner().invoke(main, ["tune", "--out", str(out), *args])
    assert result.exit_code == 2, result.output
    assert not out.exists()


def test_tune_loads_the_robot_before_any_run_and_starts_from_its_joint_count(tmp_path, monkeypatch):
    broken = tmp_path / "two_roots.urdf"
    broken.write_text('<robot name="r"><link name="a"/><link name="b"/></robot>')
    executor, log = Serial(), tmp_path / "pd.jsonl"
    with pytest.raises(ConfigError, match=r"two_roots.urdf: 2 root links \['a', 'b'\]"):
        tuning.tune("pd", executor, tuning.Procedure(seeds=(0,), samples=1, starts=1, budget=1),
                    robot=str(broken), log=log)
    assert executor.executed == 0 and not log.exists()

    seen = []
    monkeypatch.setattr(tuning, "summarize", lambda base, run: seen.append(run.values) or SUMMARY)
    result = tuning.tune("pd", Serial(), tuning.Procedure(seeds=(0,), samples=1, starts=1, budget=1), robot="pelican")
    assert [len(result.start[k]) for k in ("kp", "kd")] == [2, 2]
    assert all(len(v["controller_options.kp"]) == 2 for v in seen)


def test_a_tuning_in_which_no_candidate_ran_is_an_error(tmp_path, monkeypatch):
    def fails(base, run):
        raise RuntimeError("the plant cannot be built")
    monkeypatch.setattr(tuning, "summarize", fails)
    with pytest.raises(ConfigError, match=r"tuning pd on direct-drive: no candidate ran \(all 3 failed\); the first "
                                          r"error: RuntimeError: the plant cannot be built"):
        tuning.tune("pd", Serial(), tuning.Procedure(seeds=(0,), samples=2, starts=1, budget=1))

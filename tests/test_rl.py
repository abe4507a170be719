"""The learned-policy study of docs/GYM.md (examples/rl_study.py) in a few hundred steps, with the
[rl] extra: SAC trains, checkpoints, resumes where it stopped, and is evaluated beside a controller
with the metrics of `compare`."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

_SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "rl_study.py"
_spec = importlib.util.spec_from_file_location("rl_study", _SCRIPT)
rl_study = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rl_study)

TINY = {"move_duration_s": 0.3, "goal_rad": 0.2, "first_change_s": 0.4, "change_interval_s": 0.2, "n_changes": 1,
        "duration_s": 0.6}                  # 300 samples: the PTP move to 0.2 rad, one payload put on


def test_sac_trains_resumes_from_its_checkpoint_and_is_evaluated_beside_pd(tmp_path):
    state = rl_study.train(tmp_path, 300, 150, TINY)
    assert state["steps"] == 300 and (tmp_path / "model.zip").is_file() and (tmp_path / "replay.pkl").is_file()
    state = rl_study.train(tmp_path, 400, 150, TINY)             # again, with a larger budget: continues
    assert state["steps"] == 400
    with open(tmp_path / "curve.csv") as f:
        assert [int(row["steps"]) for row in csv.DictReader(f)] == [150, 300, 400]
    assert rl_study.train(tmp_path, 400, 150, TINY)["steps"] == 400     # reached: nothing more to do
    rows = rl_study.evaluate(tmp_path, TINY, seeds=(101,), controllers=("pd",))
    assert [(r["controller"], r["arm"]) for r in rows] == [("sac", "nominal"), ("pd", "nominal"),
                                                           ("sac", "masses x1.3"), ("pd", "masses x1.3")]
    pd = rows[1]
    assert pd["completed"] == 1 and 0.0 < pd["ptp_peak_mm"] < 1e3 and pd["training_steps"] == 0
    assert rows[0]["training_steps"] == 400 and rows[0]["training_wall_s"] > 0.0
    assert json.loads((tmp_path / "table.json").read_text()) == json.loads(json.dumps(rows))
    assert "| sac | nominal |" in (tmp_path / "table.md").read_text()
    assert (tmp_path / "curve.png").stat().st_size > 1000


def test_the_study_reports_a_missing_checkpoint_in_one_error_line(tmp_path, capsys):
    assert rl_study.main(["evaluate", "--out", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")

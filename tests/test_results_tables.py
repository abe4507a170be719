"""The tables of docs/RESULTS.md that set the paper's four controllers beside the paper (the `tuned`
and the `paper` preset, seed 0, the direct-drive arm) are those of fresh runs: docs/regenerate.py
writes them, and each committed cell must give its run's figures to their printed precision and the
paper's as analysis/paper.py has them."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_SCRIPT = Path(__file__).resolve().parents[1] / "docs" / "regenerate.py"
_spec = importlib.util.spec_from_file_location("regenerate", _SCRIPT)
regenerate = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(regenerate)

STALE = "docs/RESULTS.md's table is stale: rerun `.venv/bin/python docs/regenerate.py`"


@pytest.mark.parametrize("preset", regenerate.PAPER_TABLES)
def test_the_committed_table_has_every_row_and_controller(preset):
    table = regenerate.read_paper_table(preset)
    assert list(table) == [row[0] for row in regenerate.PAPER_ROWS], STALE
    assert all(list(cells) == list(regenerate.PAPER_CONTROLLERS) for cells in table.values()), STALE


def test_a_cell_is_checked_number_by_number_and_with_the_papers_part():
    row = regenerate.PAPER_ROWS[2]                       # the load-change peaks, reported "4-5"
    summary = {"diverged": False, "load_peak_error_mm": [1.944, 1.0, 1.9, 1.08]}
    assert regenerate.paper_cell("cnnsmc", row, summary) == "1.94, 1.00, 1.90, 1.08 / 4-5"
    assert not regenerate.paper_cell_differences("1.94, 1.00, 1.90, 1.08 / 4-5", "cnnsmc", row, summary)
    assert regenerate.paper_cell_differences("1.94, 1.00, 1.90, 1.09 / 4-5", "cnnsmc", row, summary)
    assert regenerate.paper_cell_differences("1.94, 1.00, 1.90, 1.08 / 4", "cnnsmc", row, summary)
    assert regenerate.paper_cell_differences("1.94, 1.00, 1.90 / 4-5", "cnnsmc", row, summary)
    settle = regenerate.PAPER_ROWS[3]
    assert regenerate.paper_cell_differences("never, 1.00, 1.00, 1.00 / 1", "cnnsmc", settle,
                                             {"diverged": False, "load_settling_time_s": [1.0, 1.0, 1.0, 1.0]})


@pytest.mark.parametrize("preset", regenerate.PAPER_TABLES)
@pytest.mark.parametrize("controller", regenerate.PAPER_CONTROLLERS)
def test_every_cell_is_its_fresh_runs(preset, controller):
    table = regenerate.read_paper_table(preset)
    summary = regenerate.paper_run(preset, controller)
    differences = [f"{row[0]}: {d}" for row in regenerate.PAPER_ROWS
                   for d in regenerate.paper_cell_differences(table.get(row[0], {}).get(controller, "(missing)"),
                                                              controller, row, summary)]
    assert not differences, f"`{preset}` {controller}: {'; '.join(differences)}. {STALE}"

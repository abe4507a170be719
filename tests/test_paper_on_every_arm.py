"""Every built-in controller, with its default options for the arm (the tuned presets on the arms they
were tuned on, the default-gain rule elsewhere: docs/CONTROLLERS.md), completes the `paper` scenario
sized for that arm, but the runs of EVERY_ARM_LEAVES, which leave it: on every built-in arm, on the
4-joint MJCF arm and the 3-joint URDF arm (a rotated inertial, a fixed tool link as the tip) written
by the tests. Each run is also the one its cell of the
every-arm table of docs/CONTROLLERS.md quotes (written by docs/regenerate.py from these runs), and the
committed cell must give its figures to their printed precision: the table cannot drift."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from _helpers import EVERY_ARM_CONTROLLERS, EVERY_ARM_FILES, EVERY_ARM_LEAVES, every_arm

import nnsmc

pytestmark = pytest.mark.slow  # the paper's scenario with every controller on every arm

_SCRIPT = Path(__file__).resolve().parents[1] / "docs" / "regenerate.py"
_spec = importlib.util.spec_from_file_location("regenerate", _SCRIPT)
regenerate = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(regenerate)

STALE = "docs/CONTROLLERS.md's every-arm table is stale: rerun `.venv/bin/python docs/regenerate.py`"


@pytest.fixture(scope="module")
def arms(tmp_path_factory) -> dict[str, nnsmc.Robot]:
    return every_arm(tmp_path_factory.mktemp("arms"))


@pytest.fixture(scope="module")
def table() -> dict[str, dict[str, str]]:
    return regenerate.read_table()


def test_the_arms_are_every_built_in_one_and_both_files(arms):
    assert set(nnsmc.robot_names()) <= set(arms)
    assert [arms[name].n_joints for name in EVERY_ARM_FILES] == [4, 3]


def test_the_docs_table_has_a_row_per_arm_with_its_payload_and_a_cell_per_controller(arms, table):
    assert list(table) == list(arms), STALE
    for arm, robot in arms.items():
        assert table[arm]["payload"] == regenerate.fmt(regenerate.payload_kg(robot)), f"{arm}: {STALE}"
        assert all(table[arm].get(c) for c in EVERY_ARM_CONTROLLERS), f"{arm}: {STALE}"


def test_a_cell_agrees_within_half_its_last_printed_digit():
    assert regenerate.fmt(0.0024) == "0.00240" and regenerate.fmt(158.4) == "158" and regenerate.fmt(9.996) == "10.0"
    assert regenerate.agrees("158", 158.49) and regenerate.agrees("158", 157.5) and not regenerate.agrees("158", 158.6)
    assert regenerate.agrees("0.00240", 0.002404) and not regenerate.agrees("0.00240", 0.00241)
    assert regenerate.agrees("10.0", 9.996) and regenerate.agrees("10.0", 10.049)
    assert not regenerate.agrees("10.0", 10.06)


@pytest.mark.parametrize("arm", [*nnsmc.robot_names(), *EVERY_ARM_FILES])
@pytest.mark.parametrize("name", EVERY_ARM_CONTROLLERS)
def test_every_controller_completes_paper_on_every_arm_as_the_docs_table_says(arms, table, arm, name):
    robot = arms[arm]
    result, summary = regenerate.run(robot, name)
    if (arm, name) in EVERY_ARM_LEAVES:
        assert result.meta["status"] == "aborted" and summary["outcome"] == "diverged", result.meta.get("message")
    else:
        assert result.meta["status"] == "completed", result.meta.get("message")
        assert len(summary["load_peak_error_mm"]) == len(nnsmc.scenario("paper", robot=robot).payload_changes)
    differences = regenerate.cell_differences(table.get(arm, {}).get(name, "(no cell)"), summary)
    assert not differences, f"{arm} {name}: {'; '.join(differences)}. {STALE}"

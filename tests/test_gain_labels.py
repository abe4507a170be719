"""Every controller records where its gains came from (Controller.gains, in describe() and so in every
record), and figure titles say it: a preset on the arms it was tuned on, the gain rule on any other,
"given", or either with the gains given named."""

from __future__ import annotations

import pytest

import nnsmc
from nnsmc.analysis.plotting import run_title

BASELINES = ("pd", "ctc", "smc", "adaptive")
NEURAL = ("cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc")


@pytest.mark.parametrize("name", BASELINES + NEURAL)
def test_the_gains_come_from_the_preset_on_its_arms_and_from_the_rule_elsewhere(name):
    preset = "the 'tuned' preset" if name in NEURAL else "the tuned preset"
    assert nnsmc.make_controller(name, nnsmc.builtin_robot("direct-drive")).gains == preset
    on_panda = "the gain rule (d, eta of this arm's preset)" if name == "scnnsmc" else "the gain rule"
    assert nnsmc.make_controller(name, nnsmc.builtin_robot("panda")).gains == on_panda
    ctrl = nnsmc.make_controller(name, nnsmc.builtin_robot("pelican"))
    assert ctrl.describe()["gains"] == ctrl.gains and ctrl.gains.startswith("the gain rule")


def test_gains_given_are_named_and_all_given_is_given():
    robot = nnsmc.builtin_robot("pelican")
    assert nnsmc.make_controller("pd", robot, kp=100.0).gains == "the gain rule (kp given)"
    assert nnsmc.make_controller("pd", robot, kp=100.0, kd=5.0).gains == "given"
    assert nnsmc.make_controller("cnnsmc", preset="paper").gains == "the 'paper' preset"
    assert nnsmc.make_controller("scnnsmc", robot).gains == "the gain rule (eta of this arm's preset)"


def test_a_figure_title_says_where_the_gains_came_from():
    robot = nnsmc.builtin_robot("pelican")
    result = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), nnsmc.scenario("hold", robot, duration_s=0.2))
    assert run_title(result).startswith("PD (the gain rule), scenario hold")

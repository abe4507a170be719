"""Arguments of the Python API that are not of their type are a ConfigError naming the argument,
never a bare TypeError, an AttributeError or a silent misreading (issue 24, class 7): load_robot's
source, tip, freeze and check (`freeze=["j3"]` used to become {'j': '3'}), the paths of the state and
result loaders, make_controller's robot and simulate's arguments."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

import nnsmc
from nnsmc.model.robots import builtin_robot

NOT_A_MAPPING = st.one_of(st.lists(st.text(max_size=3), max_size=3), st.text(max_size=4), st.integers(),
                          st.floats(), st.booleans(), st.tuples(st.text(max_size=2), st.floats()),
                          st.dictionaries(st.integers(), st.floats(), min_size=1, max_size=2))


@pytest.mark.parametrize("source", [None, 3, 2.5, True, b"direct-drive.xml", ["direct-drive"]])
def test_a_source_that_is_no_name_or_path_is_refused_by_name(source):
    with pytest.raises(nnsmc.ConfigError, match=r"^source must be a built-in arm's name or a path"):
        nnsmc.load_robot(source)


@given(freeze=NOT_A_MAPPING)
def test_a_freeze_that_is_not_a_mapping_of_joint_names_is_refused(freeze):
    with pytest.raises(nnsmc.ConfigError, match=r"^freeze must be a mapping of names to values"):
        nnsmc.load_robot("direct-drive", freeze=freeze)


@pytest.mark.parametrize("argument, value", [("tip", 5), ("tip", ["tool"]), ("check", "no"), ("check", 0)])
def test_tip_and_check_of_another_type_are_refused_by_name(argument, value):
    with pytest.raises(nnsmc.ConfigError, match=rf"^{argument} must be"):
        nnsmc.load_robot("direct-drive", **{argument: value})


def test_the_good_arguments_still_load():
    assert nnsmc.load_robot("direct-drive", freeze=None, check=True) == builtin_robot("direct-drive")


@pytest.mark.parametrize("load", [lambda path: nnsmc.make_controller("cnnsmc").load_state(path),
                                  lambda path: nnsmc.make_controller("cnnsmc").save_state(path), nnsmc.Result.load],
                         ids=["load_state", "save_state", "Result.load"])
@pytest.mark.parametrize("path", [None, 3, b"s.npz"])
def test_a_path_that_is_not_one_is_refused_by_name(load, path):
    with pytest.raises(nnsmc.ConfigError, match=r"^path must be a path, got"):
        load(path)


def test_make_controller_refuses_a_robot_that_is_not_one():
    with pytest.raises(nnsmc.ConfigError, match=r"^robot must be an nnsmc.Robot, got 'direct-drive'"):
        nnsmc.make_controller("pd", "direct-drive")


@pytest.mark.parametrize("argument, value", [("robot", "direct-drive"), ("controller", "pd"), ("scenario", "hold"),
                                              ("plant", "analytic"), ("sensor", {"mode": "ideal"}), ("seed", True),
                                              ("seed", -1), ("seed", 1.5)])
def test_simulate_refuses_arguments_of_another_type_by_name(argument, value):
    arguments = {"robot": nnsmc.default_robot(), "controller": nnsmc.make_controller("pd"),
                 "scenario": nnsmc.scenario("hold", duration_s=0.01), argument: value}
    with pytest.raises(nnsmc.ConfigError, match=rf"^{argument} must be"):
        nnsmc.simulate(**arguments)

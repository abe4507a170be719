"""The plant registry (sim/plants.py): built-ins by lazy entry, plants registered from Python, the
compiled engine a plant declares (never inherits), and what a bad entry is told."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import nnsmc
from nnsmc.errors import ConfigError
from nnsmc.sim import plants
from nnsmc.studies.configuration import ExperimentConfig, Prepared


@pytest.fixture
def registry(monkeypatch):
    """The registry as it is, restored after the test."""
    monkeypatch.setattr(plants, "_REGISTRY", dict(plants._REGISTRY))
    return plants._REGISTRY


class WeakMotorsPlant(nnsmc.AnalyticPlant):
    """The analytic plant with its motors at 90 % of the commanded torque, for these tests."""

    name = "weak-motors"

    def advance(self, tau_Nm, duration_s, external_Nm=None) -> None:
        super().advance(0.9 * np.asarray(tau_Nm), duration_s, external_Nm)


def test_the_built_ins_are_registered_and_naming_one_imports_that_plant_alone():
    code = ("import sys, nnsmc\nfrom nnsmc.sim.plants import plant_names, plant_class\n"
            "print(plant_names(), plant_class('analytic').__name__, 'nnsmc.sim.mujoco_plant' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["['analytic',", "'mujoco']", "AnalyticPlant", "False"]
    assert plants.plant_class("mujoco") is nnsmc.MuJoCoPlant


def test_each_built_in_declares_its_engine_and_its_options():
    assert (nnsmc.AnalyticPlant.engine, nnsmc.MuJoCoPlant.engine) == ("compiled", "mujoco")
    assert plants.plant_options("analytic") == {"substeps": int}
    assert plants.plant_options("mujoco") == {"substeps": int, "coulomb": bool}


def test_a_subclass_inherits_no_engine_so_the_python_loop_runs_what_it_changed(registry):
    assert WeakMotorsPlant.engine is None
    nnsmc.register_plant(WeakMotorsPlant)
    assert "weak-motors" in nnsmc.plant_names()
    config = {"controller": "pd", "scenario": {"name": "ptp"}}
    weak = Prepared(ExperimentConfig.from_dict({**config, "plant": {"name": "weak-motors"}})).run()
    full = Prepared(ExperimentConfig.from_dict(config)).run()
    assert (weak.meta["engine"], full.meta["engine"]) == ("python", "compiled")
    assert np.abs(weak.tip_error - full.tip_error).max() > 1e-7


def test_a_plant_that_declares_the_compiled_engine_again_gets_it(registry):
    class Declared(nnsmc.AnalyticPlant):
        name = "declared"
        engine = "compiled"

    nnsmc.register_plant(Declared)
    run = Prepared(ExperimentConfig.from_dict({"controller": "pd", "scenario": {"name": "ptp"},
                                               "plant": {"name": "declared"}})).run()
    assert run.meta["engine"] == "compiled"


def test_the_engine_a_plant_does_not_declare_is_refused():
    plant = WeakMotorsPlant(nnsmc.default_robot())
    controller = nnsmc.make_controller("pd", nnsmc.default_robot())
    with pytest.raises(ConfigError, match="compiled engine needs a plant that declares it"):
        nnsmc.simulate(nnsmc.default_robot(), controller, nnsmc.scenario("ptp"), plant=plant,
                       engine="compiled")


@pytest.mark.parametrize("entry, match", [
    ("builtins:dict", "not a subclass of nnsmc.Plant"),
    ("nnsmc.sim.plant:AnalyticPlant", "registered as 'misnamed' but its name is 'analytic'"),
])
def test_an_entry_that_is_not_the_plant_it_names_is_refused(registry, entry, match):
    registry["misnamed"] = entry
    with pytest.raises(ConfigError, match=match):
        plants.plant_class("misnamed")


def test_registering_what_is_not_a_plant_is_refused():
    with pytest.raises(ConfigError, match="not a subclass of nnsmc.Plant"):
        nnsmc.register_plant(int)


def test_an_unknown_plant_or_option_is_one_config_error_naming_the_known_ones():
    with pytest.raises(ConfigError, match=r"unknown plant 'bullet'; known: \['analytic', 'mujoco'"):
        plants.make_plant("bullet", nnsmc.default_robot(), 0.002)
    with pytest.raises(ConfigError, match="coulomb"):
        plants.make_plant("analytic", nnsmc.default_robot(), 0.002, coulomb=False)

"""Saving and restoring a learned controller's state (Controller.save_state / load_state,
controllers/state_file.py): a restored controller continues exactly, reset() after a load is a warm
start, and a file that does not fit the controller loading it is refused."""

from __future__ import annotations

import functools
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
from _helpers import planar_arm
from hypothesis import given
from hypothesis import strategies as st

import nnsmc
from nnsmc.controllers import learned_controllers

LEARNED = ("cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc", "adaptive")


def _samples(n, seed=3):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(0.2, 0.8, 3), rng.uniform(-1, 1, 3), rng.uniform(0.2, 0.8, 3), rng.uniform(-1, 1, 3),
             rng.uniform(-5, 5, 3)) for _ in range(n)]


def _bad(sample):
    return (np.full(3, np.nan), *sample[1:])


def test_the_learned_controllers_are_the_neural_ones():
    assert sorted(learned_controllers()) == sorted(LEARNED)


@pytest.mark.parametrize("name", LEARNED)
def test_a_restored_controller_makes_exactly_the_next_torques_of_the_original(name, tmp_path, robot):
    original = nnsmc.make_controller(name, robot, seed=1)
    for s in _samples(30):
        original.step(*s)
    original.step(*_bad(_samples(1)[0]))                   # the held torque and the count are state too
    path = original.save_state(tmp_path / "learned")
    assert path == tmp_path / "learned.npz"
    restored = nnsmc.make_controller(name, robot, seed=99)   # another seed: other initial weights
    restored.load_state(path)
    assert restored.rejected_samples == original.rejected_samples == 1
    later = _samples(20, seed=4)
    later.insert(5, _bad(later[4]))
    for s in later:
        np.testing.assert_array_equal(restored.step(*s), original.step(*s))
    for key, values in original.state_dict().items():
        np.testing.assert_array_equal(restored.state_dict()[key], values, err_msg=key)


@pytest.mark.parametrize("name", LEARNED)
def test_reset_after_a_load_keeps_the_learned_weights_and_clears_the_rest(name, tmp_path, robot):
    trained = nnsmc.make_controller(name, robot, seed=1)
    for s in _samples(30):
        trained.step(*s)
    trained.step(*_bad(_samples(1)[0]))
    path = trained.save_state(tmp_path / "learned.npz")
    fresh = nnsmc.make_controller(name, robot, seed=1)
    warm = nnsmc.make_controller(name, robot, seed=1)
    warm.load_state(path)
    warm.reset()
    saved, now, initial = trained.state_dict(), warm.state_dict(), fresh.state_dict()
    assert set(now) == set(saved) and warm.learned
    for key in now:
        want = saved[key] if key in warm.learned else initial[key]
        np.testing.assert_array_equal(now[key], want, err_msg=key)
    assert warm.rejected_samples == 0
    assert not np.array_equal(saved[warm.learned[0]], initial[warm.learned[0]])   # it did learn


def test_a_state_file_is_an_npz_of_named_arrays_with_json_metadata(tmp_path, robot):
    ctrl = nnsmc.make_controller("cnnsmc", robot, hidden=7)
    ctrl.step(*_samples(1)[0])
    with np.load(ctrl.save_state(tmp_path / "s.npz"), allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        shapes = {name: data[name].shape for name in data.files if name != "meta"}
    assert meta["format"] == "nnsmc-controller-state" and meta["format_version"] == 1
    assert meta["n_joints"] == 3 and meta["robot"] == robot.name
    assert meta["controller"] == json.loads(json.dumps(ctrl.describe()))
    assert shapes == {"w_hidden": (1, 7, 10), "w_out": (1, 6, 8), "filter": (10,), "held": (4,)}


def test_a_learned_network_loads_into_a_controller_with_other_gains_or_learning_off(tmp_path, robot):
    trained = nnsmc.make_controller("dnnsmc", robot)
    for s in _samples(10):
        trained.step(*s)
    path = trained.save_state(tmp_path / "s.npz")
    frozen = nnsmc.make_controller("dnnsmc", robot, learning=False, d=(10.0, 20.0, 30.0))
    frozen.load_state(path)
    frozen.step(*_samples(1)[0])
    np.testing.assert_array_equal(frozen.w_out, trained.w_out)     # evaluated, not learned further


@pytest.mark.parametrize("other, options, message", [
    ("dnnsmc", {}, "holds the state of controller 'cnnsmc', not 'dnnsmc'"),
    ("cnnsmc", {"hidden": 61}, "saved with option hidden = 60; this controller has 61"),
    ("cnnsmc", {"output_scale": 2.0},
     r"saved with option output_scale = \[1.0, 1.0\]; this controller has \[2.0, 2.0\]"),
    ("cnnsmc", {"output_activation": "tanh", "output_scale": 1.0}, "saved with option output_activation = 'linear'"),
])
def test_a_mismatched_file_is_refused(other, options, message, tmp_path, robot):
    path = nnsmc.make_controller("cnnsmc", robot).save_state(tmp_path / "s.npz")
    target = nnsmc.make_controller(other, robot, **options)
    before = target.state_dict()
    with pytest.raises(nnsmc.ConfigError, match=message):
        target.load_state(path)
    for key, values in target.state_dict().items():
        np.testing.assert_array_equal(values, before[key])      # nothing was loaded


def test_a_file_of_another_arm_is_refused(tmp_path, robot):
    path = nnsmc.make_controller("adaptive", robot).save_state(tmp_path / "s.npz")
    with pytest.raises(nnsmc.ConfigError, match="a 3-joint arm; this controller's arm has 2 joints"):
        nnsmc.make_controller("adaptive", planar_arm()).load_state(path)


def test_damaged_foreign_and_non_finite_files_are_refused(tmp_path, robot):
    ctrl = nnsmc.make_controller("sdnnsmc", robot)
    with pytest.raises(nnsmc.ConfigError, match="no controller state file at"):
        ctrl.load_state(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(nnsmc.ConfigError, match="is not a readable nnsmc controller state"):
        ctrl.load_state(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", meta=np.array("{}"), x=np.zeros(3))
    with pytest.raises(nnsmc.ConfigError, match="is not an nnsmc controller state file"):
        ctrl.load_state(tmp_path / "other.npz")
    path = ctrl.save_state(tmp_path / "s.npz")
    with np.load(path) as data:
        arrays = dict(data)
    arrays["w_out"] = arrays["w_out"].copy()
    arrays["w_out"][0, 0, 0] = np.nan
    np.savez(tmp_path / "nan.npz", **arrays)
    with pytest.raises(nnsmc.ConfigError, match="array w_out holds non-finite values"):
        ctrl.load_state(tmp_path / "nan.npz")
    arrays["w_out"] = arrays["w_out"][:, :, :-1]
    np.savez(tmp_path / "short.npz", **arrays)
    with pytest.raises(nnsmc.ConfigError,
                       match=r"array w_out has shape \(3, 2, 5\).*expected float64 of shape \(3, 2, 6\)"):
        ctrl.load_state(tmp_path / "short.npz")


@pytest.mark.parametrize("name", ["pd", "ctc", "smc"])
def test_controllers_without_learned_state_say_so(name, tmp_path, robot):
    ctrl = nnsmc.make_controller(name, robot)
    assert ctrl.learned == ()
    with pytest.raises(nnsmc.ConfigError, match=f"controller '{name}' has no learned state to save"):
        ctrl.save_state(tmp_path / "s.npz")
    with pytest.raises(nnsmc.ConfigError, match=f"controller '{name}' has no learned state to load"):
        ctrl.load_state(tmp_path / "s.npz")


# --- tampered files (issue 24, class 7) ---------------------------------------------------------------

META_FIELDS = [("format",), ("format_version",), ("robot",), ("n_joints",), ("controller",), ("controller", "name"),
               ("controller", "seed"), ("controller", "sample_time_s"), ("controller", "options"),
               ("controller", "options", "hidden")]
JSON_OF_KIND = {"none": st.none(), "bool": st.booleans(),
                "number": st.one_of(st.integers(-2 ** 70, 2 ** 70), st.floats(allow_nan=False)),
                "text": st.text(max_size=8), "list": st.lists(st.integers(), max_size=3),
                "object": st.dictionaries(st.text(max_size=4), st.integers(), max_size=3)}


def _kind(value) -> str:
    return {bool: "bool", int: "number", float: "number", str: "text", list: "list", dict: "object"}.get(
        type(value), "none")


_MISSING = object()


@functools.cache
def _saved_state() -> dict:
    """The members of a cnnsmc state file on the default arm, saved once."""
    with tempfile.TemporaryDirectory() as folder:
        path = nnsmc.make_controller("cnnsmc", hidden=7).save_state(Path(folder) / "good.npz")
        with np.load(path) as data:
            return dict(data)


def _tampered(members: dict, field: tuple[str, ...], value, folder: Path) -> Path:
    meta = json.loads(str(members["meta"]))
    *parents, last = field
    holder = meta
    for key in parents:
        holder = holder[key]
    if value is _MISSING:
        del holder[last]
    else:
        holder[last] = value
    path = folder / "tampered.npz"
    np.savez(path, **dict(members, meta=np.array(json.dumps(meta))))
    return path


@given(data=st.data())
def test_every_meta_field_of_another_type_or_missing_is_a_config_error_naming_the_file(data, robot):
    members = _saved_state()
    field = data.draw(st.sampled_from(META_FIELDS))
    meta = json.loads(str(members["meta"]))
    original = functools.reduce(lambda holder, key: holder[key], field, meta)
    others = [strategy for kind, strategy in JSON_OF_KIND.items() if kind != _kind(original)]
    value = data.draw(st.one_of(st.just(_MISSING), *others))
    ctrl = nnsmc.make_controller("cnnsmc", robot, hidden=7)
    with tempfile.TemporaryDirectory() as folder:
        path = _tampered(members, field, value, Path(folder))
        with pytest.raises(nnsmc.ConfigError) as refused:
            ctrl.load_state(path)
    assert str(path) in str(refused.value)


@pytest.mark.parametrize("field, value, message", [
    (("controller",), "cnnsmc", "meta field controller must be a JSON object, got 'cnnsmc'"),
    (("controller", "options"), None, "meta field controller.options must be a JSON object, got None"),
    (("n_joints",), True, "meta field n_joints must be an integer >= 1, got True"),
    (("format_version",), True, "has format_version True"),
])
def test_the_audits_tampered_meta_fields_are_refused_by_name(field, value, message, tmp_path, robot):
    members = _saved_state()
    path = _tampered(members, field, value, tmp_path)
    with pytest.raises(nnsmc.ConfigError, match=f"{path}: {message}" if "meta field" in message else message):
        nnsmc.make_controller("cnnsmc", robot, hidden=7).load_state(path)


@pytest.mark.parametrize("count", [-5.0, 1.5])
def test_a_count_of_rejected_samples_that_is_not_a_non_negative_integer_is_refused(count, tmp_path, robot):
    members = _saved_state()
    held = members["held"].copy()
    held[-1] = count
    np.savez(tmp_path / "held.npz", **dict(members, held=held))
    with pytest.raises(nnsmc.ConfigError, match=f"the count of rejected samples, must be a non-negative integer, "
                                                f"got {count}"):
        nnsmc.make_controller("cnnsmc", robot, hidden=7).load_state(tmp_path / "held.npz")

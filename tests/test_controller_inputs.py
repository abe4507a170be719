"""What Controller.step does with inputs it cannot use (controllers/base.py, _screen.py): every
registered controller refuses inputs of the wrong shape, and a sample with a non-finite input leaves
its state untouched, returns the last torque and is counted, in the compiled and the NumPy path."""

from __future__ import annotations

import numpy as np
import pytest

import nnsmc
from nnsmc.sampling import DEFAULT_SAMPLE_TIME_S

pytestmark = pytest.mark.slow  # every controller through every engine

NAMES = nnsmc.controller_names()
NN_CONTROLLERS = ("cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc")
# (controller, path): "step" everywhere, and the NumPy reference of the neural-network law
PATHS = [(name, "step") for name in NAMES] + [(name, "reference_step") for name in NN_CONTROLLERS]


def _samples(n=12, seed=7):
    """(q, qd, q_ref, qd_ref, qdd_ref) of a slow motion with measurement noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DEFAULT_SAMPLE_TIME_S
    w = np.array([3.0, 2.0, 4.0])
    q_ref = np.array([0.3, 0.6, 1.2]) + 0.2 * np.sin(np.outer(t, w))
    qd_ref = 0.2 * w * np.cos(np.outer(t, w))
    qdd_ref = -0.2 * w * w * np.sin(np.outer(t, w))
    q = q_ref + rng.normal(0.0, 1e-3, q_ref.shape)
    qd = qd_ref + rng.normal(0.0, 1e-2, qd_ref.shape)
    return [tuple(np.ascontiguousarray(x[k]) for x in (q, qd, q_ref, qd_ref, qdd_ref)) for k in range(n)]


def _poisoned(sample, which, value):
    bad = [x.copy() for x in sample]
    bad[which][1] = value
    return tuple(bad)


@pytest.mark.parametrize("name, path", PATHS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_sample_is_rejected_and_changes_nothing(name, path, bad, robot):
    samples = _samples()
    clean = nnsmc.make_controller(name, robot, seed=2)
    screened = nnsmc.make_controller(name, robot, seed=2)
    want = [getattr(clean, path)(*s) for s in samples]
    got = []
    for k, s in enumerate(samples):
        if k in (4, 5):                      # two bad samples in a row: in q, then in qdd_ref
            held = getattr(screened, path)(*_poisoned(s, 0 if k == 4 else 4, bad))
            np.testing.assert_array_equal(held, got[-1])     # the last torque, again
        got.append(getattr(screened, path)(*s))
    # every finite sample gives exactly the torque of a controller that never saw the bad ones
    np.testing.assert_array_equal(np.array(got), np.array(want))
    assert screened.rejected_samples == 2 and clean.rejected_samples == 0


@pytest.mark.parametrize("name, path", PATHS)
def test_before_the_first_sample_the_held_torque_is_zero_and_reset_clears_the_count(name, path, robot):
    ctrl = nnsmc.make_controller(name, robot)
    sample = _samples()[0]
    held = getattr(ctrl, path)(*_poisoned(sample, 1, np.nan))
    assert held.dtype == np.float64 and held.shape == (3,)
    np.testing.assert_array_equal(held, np.zeros(3))
    assert ctrl.rejected_samples == 1
    first = getattr(ctrl, path)(*sample)
    getattr(ctrl, path)(*_poisoned(sample, 2, np.inf))
    ctrl.reset()
    assert ctrl.rejected_samples == 0
    np.testing.assert_array_equal(getattr(ctrl, path)(*_poisoned(sample, 3, np.nan)), np.zeros(3))
    np.testing.assert_array_equal(getattr(ctrl, path)(*sample), first)


@pytest.mark.parametrize("name, path", PATHS)
def test_inputs_of_the_wrong_shape_are_refused_naming_the_argument(name, path, robot):
    ctrl = nnsmc.make_controller(name, robot)
    q, qd, q_ref, qd_ref, qdd_ref = _samples()[0]
    step = getattr(ctrl, path)
    with pytest.raises(nnsmc.ConfigError, match=r"qd must have shape \(3,\) \(one value per joint\), got shape \(2,\)"):
        step(q, qd[:2], q_ref, qd_ref, qdd_ref)
    with pytest.raises(nnsmc.ConfigError, match=r"q_ref must have shape \(3,\).*got shape \(1, 3\)"):
        step(q, qd, q_ref[None, :], qd_ref, qdd_ref)
    with pytest.raises(nnsmc.ConfigError, match=r"qdd_ref must have shape \(3,\).*got shape \(\)"):
        step(q, qd, q_ref, qd_ref, 0.0)
    with pytest.raises(nnsmc.ConfigError, match="q must be 3 real numbers"):
        step(["a", "b", "c"], qd, q_ref, qd_ref, qdd_ref)
    assert ctrl.rejected_samples == 0


@pytest.mark.parametrize("name", NAMES)
def test_lists_and_integers_are_taken_as_float_arrays(name, robot):
    as_arrays = nnsmc.make_controller(name, robot)
    as_lists = nnsmc.make_controller(name, robot)
    sample = (np.array([0.0, 1.0, 1.0]), np.zeros(3), np.array([0.0, 1.0, 1.0]), np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(as_lists.step([0, 1, 1], [0, 0, 0], (0, 1, 1), np.zeros(3, dtype=np.int32),
                                                np.zeros(3, dtype=np.float32)), as_arrays.step(*sample))



@pytest.mark.parametrize("name", NN_CONTROLLERS)
def test_the_one_call_entry_takes_float64_arrays_alone_and_sends_the_rest_the_long_way(name, robot):
    """The neural-network laws step through one compiled call (Controller._entry) for five float64
    C-contiguous arrays; other inputs (read-only, strided, lists) take the checked path, give
    the same torques, and compile no new version of the entry."""
    from nnsmc.controllers import _nnsmc_kernel as k

    samples = _samples(4)
    fast, other = nnsmc.make_controller(name, robot), nnsmc.make_controller(name, robot)
    assert fast._entry is not None
    signatures = list(k.checked_step.signatures)
    strided = np.zeros((3, 2))
    for i, (q, qd, q_ref, qd_ref, qdd_ref) in enumerate(samples):
        strided[:, 0] = qd
        read_only = q_ref.copy()
        read_only.flags.writeable = False
        variants = (q.tolist() if i == 0 else q, strided[:, 0], read_only,
                    list(qd_ref), qdd_ref)
        np.testing.assert_array_equal(other.step(*variants), fast.step(q, qd, q_ref, qd_ref, qdd_ref))
    assert list(k.checked_step.signatures) == signatures == [k.checked_step.signatures[0]]
    with pytest.raises(nnsmc.ConfigError, match=r"qd must have shape \(3,\)"):
        fast.step(q, qd[:2], q_ref, qd_ref, qdd_ref)     # a float64 array of the wrong length


def test_a_controller_class_must_implement_the_law_not_the_template():
    with pytest.raises(nnsmc.ConfigError, match=r"defines step\(\); implement _step\(\)"):
        class Old(nnsmc.Controller):   # noqa: F841 - the class statement itself is refused
            name = "old"

            def step(self, q, qd, q_ref, qd_ref, qdd_ref):
                return np.zeros(3)


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_a_run_reports_the_rejected_samples(engine, robot):
    ctrl = nnsmc.make_controller("cnnsmc", robot)
    ctrl.step(*_poisoned(_samples()[0], 0, np.nan))          # before the run: reset() clears it
    result = nnsmc.simulate(robot, ctrl, nnsmc.scenario("hold", duration_s=0.05), engine=engine)
    assert result.meta["rejected_samples"] == 0 and result.meta["engine"] == engine

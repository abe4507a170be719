"""The public dynamics and kinematics functions' fast path (model/calls.py): float64 arrays go straight
to the kernel's machine code, anything else is checked and converted first; both give the same
result bit for bit, the kernels of the controllers and the simulation give it too, and bad input
raises the ConfigError it always did."""

from __future__ import annotations

import pickle
import re

import numpy as np
import pytest

import nnsmc
from nnsmc.model import calls
from nnsmc.model.dynamics_kernels import forward_dynamics_kernel, rnea
from nnsmc.model.kinematics import _tip_jacobian, tip_position_kernel
from nnsmc.model.robots import random_chain

ARMS = [nnsmc.builtin_robot("direct-drive").with_payload(2.0), nnsmc.builtin_robot("panda"),
        nnsmc.builtin_robot("ur5"), random_chain(4, seed=3)]
FUNCTIONS = {   # name: (function, the number of joint-space arguments)
    "mass_matrix": (nnsmc.mass_matrix, 1), "bias_torque": (nnsmc.bias_torque, 2),
    "gravity_torque": (nnsmc.gravity_torque, 1), "friction_torque": (nnsmc.friction_torque, 1),
    "inverse_dynamics": (nnsmc.inverse_dynamics, 3), "forward_dynamics": (nnsmc.forward_dynamics, 3),
    "tip_position": (nnsmc.tip_position, 1), "tip_jacobian": (nnsmc.tip_jacobian, 1),
}


def _state(robot: nnsmc.Robot, seed: int = 0) -> list[np.ndarray]:
    return list(np.random.default_rng(seed).uniform(-1.5, 1.5, (3, robot.n_joints)))


@pytest.mark.parametrize("name", FUNCTIONS)
@pytest.mark.parametrize("robot", ARMS, ids=lambda r: f"{r.name}-{r.n_joints}")
def test_every_form_of_input_gives_the_fast_paths_result_bit_for_bit(robot, name):
    function, k = FUNCTIONS[name]
    args = _state(robot)[:k]
    fast = function(robot, *args)
    forms = {"list": [a.tolist() for a in args], "tuple": [tuple(a) for a in args],
             "strided": [np.repeat(a, 2)[::2] for a in args], "read-only": [np.frombuffer(a.tobytes()) for a in args],
             "float32 as float64": [a.astype(np.float32) for a in args]}
    for form, values in forms.items():
        expected = fast if form != "float32 as float64" else function(robot, *[v.astype(np.float64) for v in values])
        np.testing.assert_array_equal(function(robot, *values), expected, err_msg=form, strict=True)
    integers = [np.arange(robot.n_joints) - i for i in range(k)]
    np.testing.assert_array_equal(function(robot, *integers), function(robot, *[v.astype(float) for v in integers]))


@pytest.mark.parametrize("robot", ARMS, ids=lambda r: f"{r.name}-{r.n_joints}")
def test_the_results_are_those_of_the_kernels_the_controllers_and_the_simulation_call(robot):
    q, qd, x = _state(robot, seed=1)
    a = robot.arrays
    t = tuple
    zero = (0.0,) * robot.n_joints
    np.testing.assert_array_equal(nnsmc.bias_torque(robot, q, qd), rnea(a, t(q), t(qd), zero, a.gravity))
    np.testing.assert_array_equal(nnsmc.gravity_torque(robot, q), rnea(a, t(q), zero, zero, a.gravity))
    np.testing.assert_array_equal(nnsmc.forward_dynamics(robot, q, qd, x),
                                  forward_dynamics_kernel(a, t(q), t(qd), t(x)))
    np.testing.assert_array_equal(nnsmc.tip_position(robot, q), tip_position_kernel(a, q))
    np.testing.assert_array_equal(nnsmc.tip_jacobian(robot, q), _tip_jacobian(a, q))


def test_float64_arrays_take_the_fast_path(monkeypatch):
    def refuse(*_):
        raise AssertionError("the checked path was taken")

    robot = ARMS[1]
    args = _state(robot)
    expected = {name: function(robot, *args[:k]) for name, (function, k) in FUNCTIONS.items()}
    monkeypatch.setattr(calls, "state_vector", refuse)
    for name, (function, k) in FUNCTIONS.items():
        np.testing.assert_array_equal(function(robot, *args[:k]), expected[name], err_msg=name)
    with pytest.raises(AssertionError, match="checked path"):
        nnsmc.mass_matrix(robot, args[0].tolist())


class _LooksLikeAnArray:
    """1-D float64 by its attributes (as a pandas Series is), an array only through __array__."""

    ndim = 1
    dtype = np.dtype(np.float64)

    def __init__(self, values: np.ndarray):
        self.values = values

    def __array__(self, dtype=None, copy=None):
        return self.values


@pytest.mark.parametrize("name", FUNCTIONS)
def test_an_object_that_only_looks_like_an_array_is_converted(name):
    function, k = FUNCTIONS[name]
    robot = ARMS[1]
    args = _state(robot)[:k]
    np.testing.assert_array_equal(function(robot, *map(_LooksLikeAnArray, args)), function(robot, *args))


def test_each_call_returns_a_new_array():
    robot = ARMS[1]
    q1, q2, _ = _state(robot)
    m1 = nnsmc.mass_matrix(robot, q1)
    kept = m1.copy()
    m2 = nnsmc.mass_matrix(robot, q2)
    assert m1 is not m2
    np.testing.assert_array_equal(m1, kept)
    assert m1.flags.c_contiguous and m1.flags.writeable and m1.shape == (7, 7)


BAD = [   # (what, value for an arm of 3 joints, the message)
    ("not finite", np.array([0.0, np.nan, 0.0]), "{name} must be finite, got [0.0, nan, 0.0]"),
    ("infinite", np.array([np.inf, 0.0, 0.0]), "{name} must be finite, got [inf, 0.0, 0.0]"),
    ("too short", np.zeros(2), "{name} must have shape (3,), got (2,)"),
    ("too long", np.zeros(4), "{name} must have shape (3,), got (4,)"),
    ("2-D", np.zeros((1, 3)), "{name} must have shape (3,), got (1, 3)"),
    ("0-D", np.array(1.0), "{name} must have shape (3,), got ()"),
    ("strings", np.array(["a", "b", "c"]), "{name} must be 3 numbers, got array(['a', 'b', 'c'], dtype='<U1')"),
    ("a list with a NaN", [0.0, float("nan"), 1.0], "{name} must be finite, got [0.0, nan, 1.0]"),
]
ARGUMENTS = {"mass_matrix": ("q",), "bias_torque": ("q", "qd"), "gravity_torque": ("q",), "friction_torque": ("qd",),
             "inverse_dynamics": ("q", "qd", "qdd"), "forward_dynamics": ("q", "qd", "tau"),
             "tip_position": ("q",), "tip_jacobian": ("q",)}


@pytest.mark.parametrize("what, value, message", BAD, ids=[b[0] for b in BAD])
@pytest.mark.parametrize("name", FUNCTIONS)
def test_bad_input_raises_the_config_error_naming_the_argument(name, what, value, message):
    function, k = FUNCTIONS[name]
    robot = ARMS[0]
    for i, argument in enumerate(ARGUMENTS[name]):
        args = [np.zeros(3)] * k
        args[i] = value
        with pytest.raises(nnsmc.ConfigError, match="^" + re.escape(message.format(name=argument)) + "$"):
            function(robot, *args)


def test_another_payload_is_another_model():
    robot = nnsmc.builtin_robot("panda")
    q, qd, _ = _state(robot)
    empty = nnsmc.mass_matrix(robot, q), nnsmc.gravity_torque(robot, q), nnsmc.bias_torque(robot, q, qd)
    loaded = robot.with_payload(3.0)
    heavy = nnsmc.mass_matrix(loaded, q), nnsmc.gravity_torque(loaded, q), nnsmc.bias_torque(loaded, q, qd)
    np.testing.assert_array_equal(loaded.packed.flat, loaded.arrays.packed())
    assert not np.array_equal(loaded.packed.flat, robot.packed.flat)
    for before, after in zip(empty, heavy):
        assert np.max(np.abs(after - before)) > 1e-3
    # the unloaded arm's cached model is untouched by the loaded one's
    np.testing.assert_array_equal(nnsmc.mass_matrix(robot, q), empty[0])
    np.testing.assert_array_equal(nnsmc.gravity_torque(robot.with_payload(3.0), q), heavy[1])


def test_an_arm_used_by_the_calls_pickles_and_computes_the_same():
    robot = nnsmc.builtin_robot("ur5")
    q, qd, _ = _state(robot)
    expected = nnsmc.bias_torque(robot, q, qd)
    copy = pickle.loads(pickle.dumps(robot))
    np.testing.assert_array_equal(nnsmc.bias_torque(copy, q, qd), expected)

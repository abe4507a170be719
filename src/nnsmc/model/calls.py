"""The public dynamics and kinematics functions as one compiled call from Python each (dynamics.py,
kinematics.py).

Called through its Numba dispatcher, a kernel costs more than it computes: the dispatcher types
every argument on every call (the RobotArrays are fourteen), the arguments were first checked and
made tuples of floats, and the result array is boxed. Here each function's kernel takes
(packed, like, out, x1[, x2[, x3]]) and returns a bool: `packed` the arm as one array
(Robot.packed), `like` n zeros (a joint tuple: it gives the kernel n), `out` the result's array
(allocated by the caller: cheaper than boxing one made in the kernel), x1.. the joint-space
arguments, 1-D float64 arrays of any strides. It screens them itself (`admitted`): False, and
nothing computed, unless each has n entries, all finite.

`call` makes such a kernel the function that calls its machine code (_jit.entry, made once per
number of joints) directly when every argument is a 1-D float64 array (what the machine code can
read: another dimension would be misread, or overwrite memory; an object with the same `ndim` and
`dtype` that is not an ndarray, a pandas Series say, is refused by the machine code with a
TypeError). Any other input, or a refusal, takes the long way: each argument checked and converted
by state_vector (the ConfigError of a bad one), then the same kernel. One computation on both paths,
so both give the same result bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import types

from .._jit import entry, inline_kernel, python_kernel
from .._validation import state_vector
from .robot import PackedRobot, Robot

_F8 = np.dtype(np.float64)
_empty = np.empty
STRIDED = types.float64[:]     # a joint-space argument's type in the kernels: 1-D float64, any strides


def inlined(dispatcher):
    """The kernel `dispatcher`'s function compiled to be inlined into its callers: a kernel called
    from another passes its arguments and result through memory (an ArmModel of 7 joints is 1.8 kB)
    and counts the references of every array in them."""
    return inline_kernel(dispatcher.py_func)


@inline_kernel
def admitted(like, x) -> bool:
    """True if x has n entries (n = len(like)), all finite."""
    if x.shape[0] != len(like):
        return False
    for j in range(len(like)):
        if not np.isfinite(x[j]):
            return False
    return True


@inline_kernel
def store(out, values) -> None:
    """The tuple `values` (out.size floats) into the C-contiguous array `out`, in order."""
    flat = out.reshape(out.size)
    for i in range(len(values)):
        flat[i] = values[i]


def square(n: int) -> tuple[int, ...]:
    """The shape of an n x n result."""
    return (n, n)


def per_joint(n: int) -> tuple[int, ...]:
    """The shape of a result with an entry per joint."""
    return (n,)


def point(n: int) -> tuple[int, ...]:
    """The shape of a point of the base frame."""
    return (3,)


def jacobian(n: int) -> tuple[int, ...]:
    """The shape of a point's Jacobian."""
    return (3, n)


Body = Callable[..., bool]
Shape = Callable[[int], tuple[int, ...]]


def call(names: tuple[str, ...], shape: Shape) -> Callable[[Body], Callable[..., np.ndarray]]:
    """Decorator: a kernel body of (packed, like, out, *arguments) -> bool (the module's text),
    compiled, as the function (robot, *arguments) -> result of shape shape(n); `names` are the
    arguments' (in the ConfigError of a bad one). The compiled kernel is the function's `kernel`."""
    def decorate(body: Body) -> Callable[..., np.ndarray]:
        compiled = python_kernel(body)
        codes: dict[int, tuple[Body, tuple[int, ...]]] = {}    # per number of joints: machine code, result shape

        def machine_code(arm: PackedRobot) -> tuple[Body, tuple[int, ...]]:
            out_shape = shape(arm.n)
            codes[arm.n] = entry(compiled, arm.flat, arm.like, _empty(out_shape), *[STRIDED] * len(names)), out_shape
            return codes[arm.n]

        def run(robot: Robot, *values: object) -> np.ndarray:
            arm = robot.packed
            try:
                code, out_shape = codes[arm.n]
            except KeyError:
                code, out_shape = machine_code(arm)
            out = _empty(out_shape)
            try:
                for value in values:
                    if value.ndim != 1 or value.dtype is not _F8:
                        break
                else:
                    if code(arm.flat, arm.like, out, *values):
                        return out
            except (AttributeError, TypeError):     # not an array (TypeError: one that only looks like one)
                pass
            checked = [state_vector(name, value, arm.n) for name, value in zip(names, values)]
            if not code(arm.flat, arm.like, out, *checked):
                raise AssertionError(f"{body.__name__} refused checked arguments")
            return out

        run.kernel = compiled
        run.__name__ = run.__qualname__ = body.__name__
        run.__doc__ = body.__doc__
        return run
    return decorate

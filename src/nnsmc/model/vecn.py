"""Joint-space n-vectors (and n x n matrices, tuples of rows) as tuples inside compiled kernels.

A tuple's length is part of its type, so a kernel over joint tuples is compiled once per number of
joints n, and its loops over range(len(q)) have a constant trip count that the compiler unrolls:
one code path for every n, at the speed of hand-unrolled code (no arrays, no allocation, no
reference counting). `put` replaces one entry (Numba's tuple_setitem) and `filled` makes a tuple as
long as another; both are Numba's to compile.
"""

from __future__ import annotations

import numpy as np
from numba.cpython.unsafe.tuple import tuple_setitem as put
from numba.extending import overload

from .._jit import inline_kernel

__all__ = ["add", "axpy", "filled", "joint_tuple", "matrices", "of", "put", "rows", "squared", "sub", "to_array",
           "zeros_like"]


def _entrywise(name: str, params: str, entry: str, length=lambda n: n):
    """A compiled function of joint tuples (and scalars) whose result is the tuple
    (entry(0), entry(1), ...) as long as its first argument, written out entry by entry (straight-line
    code, whatever the optimiser unrolls); `entry` is a format string of the index {i}; `length`
    maps the first argument's length to the result's."""
    def build(first, *_):
        items = "".join(entry.format(i=i) + ", " for i in range(length(first.count)))
        scope: dict = {}
        exec(f"def compute({params}):\n    return ({items})\n", scope)
        return scope["compute"]

    scope: dict = {}
    exec(f"def {name}({params}):\n    raise NotImplementedError('{name} is for compiled kernels')\n"
         f"def typed({params}):\n    return build({params})\n", {"build": build}, scope)
    # a function of its own, left to LLVM to inline: inlined by Numba (inline="always"), every use
    # was typed again and a cold start took 11 % longer, at the same speed of the compiled loops
    overload(scope[name])(scope["typed"])
    return scope[name]


add = _entrywise("add", "x, y", "x[{i}] + y[{i}]")
sub = _entrywise("sub", "x, y", "x[{i}] - y[{i}]")
axpy = _entrywise("axpy", "x, s, y", "x[{i}] + s * y[{i}]")      # x + s y
filled = _entrywise("filled", "template, value", "value")          # as long as template, every entry value
zeros_like = _entrywise("zeros_like", "x", "0.0")
squared = _entrywise("squared", "x", "0.0", length=lambda n: n * n)   # n x n zeros, flat
of = _entrywise("of", "like, arr", "arr[{i}]")                     # array entries as a tuple as long as `like`
rows = _entrywise("rows", "like, arr", "(arr[{i}, 0], arr[{i}, 1], arr[{i}, 2])")     # (n, 3) -> n 3-tuples
matrices = _entrywise("matrices", "like, arr", "((arr[{i}, 0, 0], arr[{i}, 0, 1], arr[{i}, 0, 2]), "
                      "(arr[{i}, 1, 0], arr[{i}, 1, 1], arr[{i}, 1, 2]), "
                      "(arr[{i}, 2, 0], arr[{i}, 2, 1], arr[{i}, 2, 2]))")           # (n, 3, 3) -> n 3x3 tuples


def joint_tuple(values) -> tuple[float, ...]:
    """An array or sequence of joint values as the kernels take them, from Python: a tuple of floats."""
    return tuple(np.asarray(values, dtype=np.float64).tolist())


@inline_kernel
def to_array(x) -> np.ndarray:
    out = np.empty(len(x))
    for i in range(len(x)):
        out[i] = x[i]
    return out

"""3-vectors and 3x3 matrices as tuples inside compiled kernels: no heap allocation per operation.

The functions that read or write arrays are inlined into their callers (a call that passes an array
costs two atomic reference-count operations; tuples are passed by value).

A vector is (x, y, z); a matrix is a tuple of three row vectors.
"""

from __future__ import annotations

import numpy as np

from .._jit import inline_kernel, kernel


@inline_kernel
def of(row):
    """Tuple from an array row of length 3."""
    return (row[0], row[1], row[2])


@inline_kernel
def row(arr, i: int):
    """Tuple from row i of an (n, 3) array (indexed in place: a view would cost reference counting)."""
    return (arr[i, 0], arr[i, 1], arr[i, 2])


@inline_kernel
def mat_at(arr, i: int):
    """Matrix tuple from entry i of an (n, 3, 3) array."""
    return ((arr[i, 0, 0], arr[i, 0, 1], arr[i, 0, 2]), (arr[i, 1, 0], arr[i, 1, 1], arr[i, 1, 2]),
            (arr[i, 2, 0], arr[i, 2, 1], arr[i, 2, 2]))


@inline_kernel
def store_row(arr, i: int, a) -> None:
    """Write a vector tuple into row i of an (n, 3) array."""
    arr[i, 0] = a[0]
    arr[i, 1] = a[1]
    arr[i, 2] = a[2]





@inline_kernel
def store(row, a) -> None:
    """Write a vector tuple into an array row of length 3."""
    row[0] = a[0]
    row[1] = a[1]
    row[2] = a[2]


@kernel
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@kernel
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@kernel
def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@kernel
def div(a, s):
    return (a[0] / s, a[1] / s, a[2] / s)


@kernel
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@kernel
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel
def matvec(m, v):
    return (dot(m[0], v), dot(m[1], v), dot(m[2], v))


@kernel
def transpose(m):
    return ((m[0][0], m[1][0], m[2][0]), (m[0][1], m[1][1], m[2][1]), (m[0][2], m[1][2], m[2][2]))


@kernel
def matmul(a, b):
    bt = transpose(b)
    return ((dot(a[0], bt[0]), dot(a[0], bt[1]), dot(a[0], bt[2])),
            (dot(a[1], bt[0]), dot(a[1], bt[1]), dot(a[1], bt[2])),
            (dot(a[2], bt[0]), dot(a[2], bt[1]), dot(a[2], bt[2])))


@kernel
def mat_add(a, b):
    return (add(a[0], b[0]), add(a[1], b[1]), add(a[2], b[2]))


@kernel
def shifted(inertia, mass, offset):
    """Inertia about a point displaced by -offset from the centre of mass (parallel-axis theorem):
    I + m (|d|^2 E - d d^T)."""
    d2 = dot(offset, offset)
    x, y, z = offset
    return ((inertia[0][0] + mass * (d2 - x * x), inertia[0][1] - mass * x * y, inertia[0][2] - mass * x * z),
            (inertia[1][0] - mass * y * x, inertia[1][1] + mass * (d2 - y * y), inertia[1][2] - mass * y * z),
            (inertia[2][0] - mass * z * x, inertia[2][1] - mass * z * y, inertia[2][2] + mass * (d2 - z * z)))


@kernel
def axis_rotation(axis, angle):
    """Rotation by `angle` rad about the unit vector `axis` (Rodrigues' formula)."""
    x, y, z = axis
    c = np.cos(angle)
    s = np.sin(angle)
    v = 1.0 - c
    return ((c + x * x * v, x * y * v - z * s, x * z * v + y * s),
            (y * x * v + z * s, c + y * y * v, y * z * v - x * s),
            (z * x * v - y * s, z * y * v + x * s, c + z * z * v))


IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
ZERO = (0.0, 0.0, 0.0)

"""The one place kernels are compiled: Numba's njit with an on-disk cache (fast second start)."""

from __future__ import annotations

import numba

kernel = numba.njit(cache=True, fastmath=False, nogil=True)

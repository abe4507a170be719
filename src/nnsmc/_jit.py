"""The one place kernels are compiled: Numba's njit with an on-disk cache (fast second start).

Numba keys a cached function on its own file only, so a kernel that inlines a kernel from another
file could load stale machine code after that other file changed. The cache therefore lives in a
folder named by a hash of all of this package's sources: any change of the code starts a new cache.

Numba adds an entry to a function's cache by reading its index, picking the first free number for the
machine code's file, and writing both back: two processes adding different signatures of one function
at once (a sweep's workers on an empty cache, running different controllers through the one compiled
loop) can pick the same number, and the index of one can then name the machine code of the other. Each
entry is therefore added under a lock (`_one_writer_at_a_time`), held across processes.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import os
from pathlib import Path

import llvmlite.binding
import numba
from numba.core import caching

_PACKAGE = Path(__file__).resolve().parent


def _source_hash() -> str:
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cache_dir() -> Path:
    base = os.environ.get("NNSMC_CACHE_DIR") or os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "nnsmc" / f"numba-{numba.__version__}-{_source_hash()}"


CACHE_DIR = _cache_dir()
numba.config.CACHE_DIR = str(CACHE_DIR)
SAVE_LOCK = CACHE_DIR / "save.lock"


def _one_writer_at_a_time(save):
    """Numba's IndexDataCacheFile.save (read the index, number the new entry, write both) under an
    exclusive lock on SAVE_LOCK, so no two processes number entries of one function at once."""
    @functools.wraps(save)
    def locked(self, key, data):
        SAVE_LOCK.parent.mkdir(parents=True, exist_ok=True)
        with SAVE_LOCK.open("a") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX)       # released when the file closes
            save(self, key, data)
    return locked


caching.IndexDataCacheFile.save = _one_writer_at_a_time(caching.IndexDataCacheFile.save)
# The kernels loop over the joints with a trip count fixed by the joint tuples' length (model/vecn.py):
# unrolled, the tuples live in registers; LLVM's default threshold (150) leaves the larger loop
# bodies rolled, and each tuple_setitem then copies the whole tuple through memory (measured: a 7-
# joint plant sample 6x, a 3-joint one 4x slower). Unrolling changes no floating-point result.
llvmlite.binding.set_option("nnsmc", "-unroll-threshold=4000")
kernel = numba.njit(cache=True, fastmath=False, nogil=True)
# A kernel's helper, inlined into its caller by Numba (no call overhead in inner loops).
inline_kernel = numba.njit(cache=True, fastmath=False, nogil=True, inline="always")
# A kernel of a microsecond called once from Python (model/calls.py): it keeps the GIL, whose release
# and retaking around the call cost more than the call does otherwise (measured: 55 ns of 160).
python_kernel = numba.njit(cache=True, fastmath=False)


def entry(dispatcher, *args, literal: tuple[int, ...] = ()):
    """The machine code of the kernel `dispatcher` for the types of `args` (a Numba type stands for
    itself) (from the cache, or compiled now), to call once a sample from Python without Numba's
    dispatch, which types every argument on every call (what that costs: benchmarks/HISTORY.md, "The
    kernels' machine code called directly"). It converts nothing and checks no dtype, dimension or
    layout: its caller passes arguments of exactly these types, or they are misread (an array of more
    dimensions overwrites memory). The arguments at the positions `literal` are typed as their values:
    the machine code is specialised to them (and must be called with the same values)."""
    return dispatcher.compile(tuple(numba.types.literal(a) if i in literal
                                    else a if isinstance(a, numba.types.Type) else dispatcher.typeof_pyval(a)
                                    for i, a in enumerate(args)))


def not_compiled(keys: set[str]) -> list[str]:
    """Those of `keys` (what a run compiles, e.g. "analytic/cnnsmc/3 joints") that no run has marked
    compiled into this cache yet: their first run compiles kernels for a minute or more."""
    return sorted(k for k in keys if not _marker(k).exists())


def mark_compiled(keys: set[str]) -> None:
    """Record `keys` as compiled into this cache (after a run of each has finished)."""
    for key in keys:
        path = _marker(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.touch()


def _marker(key: str) -> Path:
    return CACHE_DIR / "compiled" / hashlib.sha256(key.encode()).hexdigest()[:16]

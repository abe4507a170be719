"""The kernel cache under two writers: an entry is added to a function's cache (its index read, the
entry numbered, index and machine code written) with the cache's save lock held, so no other process
numbers an entry of the same function meanwhile (_jit.py)."""

import fcntl

from numba.core import caching

from nnsmc import _jit


class LockProbe:
    """Pickled by Numba while it writes the entry: records whether another open of the save lock
    could take it then."""

    taken_elsewhere: list[bool] = []

    def __reduce__(self):
        with _jit.SAVE_LOCK.open("a") as other:
            try:
                fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
                LockProbe.taken_elsewhere.append(True)
            except BlockingIOError:
                LockProbe.taken_elsewhere.append(False)
        return (LockProbe, ())


def test_an_entry_is_written_with_the_save_lock_held(tmp_path):
    cache_file = caching.IndexDataCacheFile(str(tmp_path), "probe", source_stamp=("stamp", 1))
    LockProbe.taken_elsewhere.clear()
    cache_file.save(("key", 1), LockProbe())
    assert LockProbe.taken_elsewhere == [False]
    assert isinstance(cache_file.load(("key", 1)), LockProbe)


def test_the_locked_save_keeps_numbas_numbering(tmp_path):
    first = caching.IndexDataCacheFile(str(tmp_path), "probe", source_stamp=("stamp", 1))
    second = caching.IndexDataCacheFile(str(tmp_path), "probe", source_stamp=("stamp", 1))
    first.save("a", "machine code of a")
    second.save("b", "machine code of b")
    assert (first.load("a"), first.load("b")) == ("machine code of a", "machine code of b")

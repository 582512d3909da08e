"""Files a scenario names (elevation image, gain schedule, offline log), read once.

Validation opens every file a scenario names, so that a bad one is reported
with its key before anything runs; the build then needs the same contents.
:func:`read_once` makes a loader remember what it read, keyed by the file's
resolved path, size and modification time (and the loader's other
arguments): validation and build share one read, and a file changed on disk
is read again.  Pure Python: imports nothing of drake_gh.
"""

import functools
import os
from pathlib import Path

_CACHE: dict = {}
# How many times each loader actually read a file (tests check "read once").
READS: dict = {}


def read_once(loader):
    """Decorates ``loader(path, *args)`` so that it reads each file once."""
    name = f"{loader.__module__}.{loader.__qualname__}"

    @functools.wraps(loader)
    def cached(path, *args):
        p = Path(path).resolve()
        try:
            st = os.stat(p)
            stamp = (st.st_size, st.st_mtime_ns)
        except OSError:
            return loader(path, *args)   # the loader reports the missing file
        key = (name, str(p), stamp, args)
        if key not in _CACHE:
            _CACHE[key] = loader(p, *args)
            READS[name] = READS.get(name, 0) + 1
        return _CACHE[key]

    return cached


def clear() -> None:
    _CACHE.clear()
    READS.clear()

"""numba's threads for small work: a parallel kernel run on the calling thread alone.

A numba kernel with ``prange`` wakes every thread of its pool on each call, whatever the
size of its work. On a busy machine (a tiled run's worker processes, a parallel test
session) a woken thread may wait for a core for a scheduler slice: a call on a few cells
then costs about a millisecond instead of a tenth of one, and a tiled run of hundreds of
small tiles pays it on every scan. :func:`one_thread` runs such a call with
``numba.set_num_threads(1)`` (per calling thread, so other threads are not affected):
the same compiled kernel, the same result, no wake-up.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numba

__all__ = ["one_thread"]


@contextmanager
def one_thread(when: bool = True) -> Iterator[None]:
    """Within the block, numba's parallel kernels called from this thread use one thread
    (if ``when``); the previous count is restored after it, also on an exception."""
    if not when:
        yield
        return
    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(saved)

"""Long numba kernels in slices, so that Ctrl-C and SIGTERM are answered promptly.

Python runs its signal handlers (``KeyboardInterrupt`` for SIGINT; the command line's
:class:`tin.cli.interrupts.Interrupts` for SIGTERM too) only between bytecodes of the
main thread: never inside a numba kernel, which may run for minutes on one call (IDW
with a large k, natural neighbours on a big window, the scan of a huge grid). The
callers of such kernels therefore call them on consecutive slices of their work (rows,
queries, points) through :func:`in_slices`, which sizes each slice to take about
:data:`SLICE_SECONDS`: a pending signal is acted on when the slice ends, and the
caller's clean-up (temporary files) runs as for any other exception. A kernel that
computes each item on its own gives the same result, bit for bit, in any slicing.
"""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["SLICE_SECONDS", "in_slices"]

SLICE_SECONDS = 0.1
"""Aimed-at duration of one slice: a signal waits at most about this long (plus one
slice's misjudgement: a slice is at most 4 times its predecessor)."""


def in_slices(
    total: int,
    run: Callable[[int, int], object],
    *,
    first: int = 256,
    seconds: float = SLICE_SECONDS,
) -> None:
    """Call ``run(lo, hi)`` on consecutive slices covering ``range(total)``, in order.

    The first slice has ``first`` items; each next one is sized from the time the last
    took per item, to take about ``seconds``, growing at most 4-fold per slice. The
    overhead is one Python call per slice (a few microseconds against ``seconds``)."""
    lo, size = 0, max(1, first)
    while lo < total:
        hi = min(total, lo + size)
        start = time.perf_counter()
        run(lo, hi)
        spent = time.perf_counter() - start
        done = hi - lo
        lo = hi
        fit = int(done * seconds / spent) if spent > 0 else 4 * done
        size = max(1, min(4 * done, fit))

"""Numba kernels of per-cell point statistics on a north-up grid (see :mod:`.binning`).

Cell rule (exactly ``numpy.histogram2d`` on ``(x, -y)`` with edges
``left + xres * arange(ncols + 1)`` and ``-(top - yres * arange(nrows + 1))``):
column ``c`` holds ``xe[c] <= x < xe[c + 1]`` with ``xe[c] = left + c * xres``, and row
``r`` holds ``ye[r + 1] < y <= ye[r]`` with ``ye[r] = top - r * yres``; a point on the
right edge ``xe[ncols]`` goes to the last column, one on the bottom edge ``ye[nrows]`` to
the last row. The edges are computed with the same two roundings as numpy's, and the
first guess ``floor((x - left) / xres)`` is corrected against them, so that the rule is
exact, also at UTM-sized offsets.
"""

from __future__ import annotations

import numba

__all__ = ["bin_stats"]

COUNT, MIN, MAX, SUM = 0, 1, 2, 3
"""``kind`` of :func:`bin_stats`: what each cell accumulates."""


@numba.njit(cache=True, inline="always")
def _column(x, left, xres, ncols):
    """Column of x, or -1 outside ``[left, left + ncols * xres]``."""
    if not (left <= x <= left + ncols * xres):
        return -1
    c = int((x - left) / xres)
    if c > ncols - 1:
        c = ncols - 1
    while c > 0 and x < left + c * xres:
        c -= 1
    while c < ncols - 1 and x >= left + (c + 1) * xres:
        c += 1
    return c


@numba.njit(cache=True, inline="always")
def _row(y, top, yres, nrows):
    """Row of y (row 0 at the top), or -1 outside ``[top - nrows * yres, top]``."""
    if not (top - nrows * yres <= y <= top):
        return -1
    r = int((top - y) / yres)
    if r > nrows - 1:
        r = nrows - 1
    while r > 0 and y > top - r * yres:
        r -= 1
    while r < nrows - 1 and y <= top - (r + 1) * yres:
        r += 1
    return r


@numba.njit(cache=True)
def bin_stats(x, y, z, left, top, xres, yres, nrows, ncols, r0, c0, kind, count, out):
    """One pass over the points into a window (rows ``r0..``, columns ``c0..``).

    ``count`` (zeros) takes the number of points of each window cell. ``kind`` COUNT:
    nothing else (``z`` and ``out`` unused); MIN / MAX: ``out`` (+inf / -inf, the window's
    shape) takes the extreme z; SUM: ``out`` (zeros) takes the sum of z, in point order
    (:func:`~tin.analysis.binning.bin_points` sorts them by z first)."""
    rows, cols = count.shape
    for i in range(x.shape[0]):
        c = _column(x[i], left, xres, ncols) - c0
        if c < 0 or c >= cols:
            continue
        r = _row(y[i], top, yres, nrows) - r0
        if r < 0 or r >= rows:
            continue
        count[r, c] += 1.0
        if kind == MIN:
            if z[i] < out[r, c]:
                out[r, c] = z[i]
        elif kind == MAX:
            if z[i] > out[r, c]:
                out[r, c] = z[i]
        elif kind == SUM:
            out[r, c] += z[i]

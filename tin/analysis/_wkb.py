"""Kernel: polygons as little-endian 2D WKB, packed in parallel (for
:func:`tin.analysis.vector.polygon_wkb`)."""

from __future__ import annotations

import numba

__all__ = ["pack_polygons"]


@numba.njit(cache=True, inline="always")
def _put_u4(out, at, value):
    for b in range(4):
        out[at + b] = (value >> (8 * b)) & 0xFF


@numba.njit(parallel=True, cache=True)
def pack_polygons(coords, offsets, starts, out):
    """Little-endian 2D WKB of the one-ring polygon of each open ring
    ``offsets[i]:offsets[i + 1]`` (in vertices) of ``coords`` (the float64 vertices as
    bytes), closed by repeating its first vertex, into ``out[starts[i]:starts[i + 1]]``
    (see :func:`tin.analysis.vector.polygon_wkb`)."""
    for i in numba.prange(offsets.shape[0] - 1):
        at = starts[i]
        k = offsets[i + 1] - offsets[i]
        out[at] = 1  # little-endian
        _put_u4(out, at + 1, 3)  # polygon
        _put_u4(out, at + 5, 1)  # rings
        _put_u4(out, at + 9, k + 1)  # points
        at += 13
        lo, size = 16 * offsets[i], 16 * k
        out[at : at + size] = coords[lo : lo + size]
        out[at + size : at + size + 16] = coords[lo : lo + 16]

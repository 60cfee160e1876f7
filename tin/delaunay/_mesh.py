"""The flat-array mesh the kernel builds: corners, twins, slots (after mapbox/delaunator).

Seed step: the *triangulation T* itself - the data structure every other step reads and
rewrites (the outer triangle p0 p-1 p-2 is its first triangle, see :mod:`._build`).

Two flat int32 arrays over *corners*. Triangle slot ``t`` owns corners ``3t, 3t+1, 3t+2``;
``V[c]`` is the vertex at corner ``c`` (delaunator's ``triangles``) and every triangle is
counter-clockwise (CCW) in that order. Corner ``c`` also names the half-edge from ``V[c]``
to ``V[_next(c)]``; ``H[c]`` (delaunator's ``halfedges``) is the opposite half-edge in the
neighbouring triangle, or -1 on the outer boundary. Vertex ids >= 0 are rows of the point
array; -1 and -2 are the symbolic vertices p-1 and p-2 (:mod:`._symbolic`).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _tri(c):
    """Triangle slot of corner c >= 0 (c // 3 without Python's floor-division sign fix-ups)."""
    return (c * 2863311531) >> 33


@nb.njit(cache=True, inline="always")
def _next(c):
    """The next corner of c's triangle (CCW)."""
    return c - 2 if c - 3 * _tri(c) == 2 else c + 1


@nb.njit(cache=True, inline="always")
def _prev(c):
    """The previous corner of c's triangle (CCW)."""
    return c + 2 if c - 3 * _tri(c) == 0 else c - 1


@nb.njit(cache=True, inline="always")
def _link(H, a, b):
    """Make half-edges a and b twins (b may be -1: a is then on the outer boundary)."""
    H[a] = b
    if b >= 0:
        H[b] = a


@nb.njit(cache=True, inline="always")
def _write_triangle(V, c, a, b, d):
    """Slot of corner c (its first corner) holds the CCW triangle (a, b, d)."""
    V[c] = a
    V[c + 1] = b
    V[c + 2] = d


@nb.njit(cache=True)
def _grow_int32(arr, need):
    """``arr`` if it holds ``need`` items, else a copy with room for at least ``need``."""
    if need <= arr.shape[0]:
        return arr
    cap = max(need, 2 * arr.shape[0] + 16)
    out = np.empty(cap, np.int32)
    for i in range(arr.shape[0]):  # a loop, not a slice copy: no shape-error code to compile
        out[i] = arr[i]
    return out

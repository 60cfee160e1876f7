"""Numba kernels of TIN contours: which triangles each level crosses, and the walk that cuts
and stitches their segments into polylines.

Symbolic rule: a vertex whose z equals the level counts as *above* it (as if raised by an
infinitesimal). Every triangle is then either not crossed or crossed on exactly two edges,
each crossed edge has one end below (``z < level``) and one above (``z >= level``), and
the two triangles of an interior edge agree on it. So each crossed triangle gives one
segment, each crossed edge is shared by at most two segments, and the segments form
disjoint paths and cycles: no segment is lost or doubled, whatever lies exactly on a
level. The crossing point of edge (below ``a``, above ``b``) is ``b`` itself when
``z_b == level``, else ``a + (level - z_a) / (z_b - z_a) * (b - a)`` - computed from the
edge alone, so both triangles of the edge produce the same bits. Zero-length pieces
(several crossed edges meeting at one vertex on the level) are merged away.

Orientation: each line runs with higher ground on its left, so closed lines around a
summit are counter-clockwise (seen from above) and those around a pit clockwise.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["crossings_by_level", "trace_levels"]


@numba.njit(cache=True)
def crossings_by_level(z, triangles, keep, levels):
    """Triangles crossed by each level, in CSR form ``(start, triangles)``.

    Triangle ``t`` (kept) is crossed by level ``L`` when ``min z < L <= max z``.
    """
    m = triangles.shape[0]
    n_levels = levels.shape[0]
    lo = np.zeros(m, dtype=np.int64)
    hi = np.zeros(m, dtype=np.int64)
    counts = np.zeros(n_levels + 1, dtype=np.int64)
    for t in range(m):
        if not keep[t]:
            continue
        z0, z1, z2 = z[triangles[t, 0]], z[triangles[t, 1]], z[triangles[t, 2]]
        zmin = min(z0, z1, z2)
        zmax = max(z0, z1, z2)
        lo[t] = np.searchsorted(levels, zmin, side="right")
        hi[t] = np.searchsorted(levels, zmax, side="right")
        for i in range(lo[t], hi[t]):
            counts[i + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    crossed = np.empty(start[-1], dtype=np.int64)
    for t in range(m):
        for i in range(lo[t], hi[t]):
            crossed[fill[i]] = t
            fill[i] += 1
    return start, crossed


@numba.njit(cache=True)
def _entry_exit(z, triangles, t, level):
    """(entry edge, exit edge) of the segment level cuts from triangle t (edge k is the one
    opposite vertex k); higher ground is on the left of entry -> exit."""
    bits = 0
    for k in range(3):
        if z[triangles[t, k]] >= level:
            bits |= 1 << k
    above = bits == 1 or bits == 2 or bits == 4  # one vertex above, two below
    lone = 0
    for k in range(3):
        if ((bits >> k) & 1) == (1 if above else 0):
            lone = k
    if above:  # circle the high vertex counter-clockwise
        return (lone + 2) % 3, (lone + 1) % 3
    return (lone + 1) % 3, (lone + 2) % 3


@numba.njit(cache=True)
def _cut(x, y, z, triangles, t, k, level, xy, edges, at, first):
    """Write the crossing point of edge k of triangle t at ``xy[at]`` (below, above in
    ``edges[at]``); return ``at + 1``, or ``at`` if it repeats the point at ``at - 1`` of
    the same line (which starts at ``first``)."""
    a, b = triangles[t, (k + 1) % 3], triangles[t, (k + 2) % 3]
    if z[a] >= level:
        a, b = b, a  # a below, b above
    if z[b] == level:
        px, py = x[b], y[b]
    else:
        f = (level - z[a]) / (z[b] - z[a])
        px, py = x[a] + f * (x[b] - x[a]), y[a] + f * (y[b] - y[a])
    if at > first and xy[at - 1, 0] == px and xy[at - 1, 1] == py:
        return at
    xy[at, 0] = px
    xy[at, 1] = py
    edges[at, 0] = a
    edges[at, 1] = b
    return at + 1


@numba.njit(cache=True)
def _across(neighbors, keep, t, k):
    u = neighbors[t, k]
    if u < 0 or not keep[u]:
        return -1
    return u


@numba.njit(cache=True)
def _trace(x, y, z, triangles, neighbors, keep, mark, t0, level, closed, xy, edges, at):
    """Follow one line from triangle ``t0``, writing from ``at``; return the index after
    its last point (``at`` itself if the line collapsed to a point)."""
    first = at
    entry, _ = _entry_exit(z, triangles, t0, level)
    at = _cut(x, y, z, triangles, t0, entry, level, xy, edges, at, first)
    t = t0
    while True:
        mark[t] = -1
        _, leave = _entry_exit(z, triangles, t, level)
        at = _cut(x, y, z, triangles, t, leave, level, xy, edges, at, first)
        u = _across(neighbors, keep, t, leave)
        if u < 0 or u == t0:
            break
        t = u
    if closed and (xy[at - 1, 0] != xy[first, 0] or xy[at - 1, 1] != xy[first, 1]):
        xy[at, 0], xy[at, 1] = xy[first, 0], xy[first, 1]
        edges[at, 0], edges[at, 1] = edges[first, 0], edges[first, 1]
        at += 1
    if at - first < (3 if closed else 2):
        return first  # the line collapsed to a point (a summit or pit on the level)
    return at


@numba.njit(cache=True)
def trace_levels(x, y, z, triangles, neighbors, keep, levels, start, crossed):
    """All lines of all levels: ``(xy, edges, offsets, level_index, closed)``.

    Points are in the coordinates of ``x, y``; ``edges[i]`` is the TIN edge (below
    vertex, above vertex) point ``i`` lies on. Open lines (from and to the hull or a
    triangle left out by ``keep``) come first within a level, then closed ones, whose
    last point repeats the first.
    """
    n_cross = crossed.shape[0]
    xy = np.empty((2 * n_cross + 1, 2))
    edges = np.empty((2 * n_cross + 1, 2), dtype=np.int64)
    offsets = np.zeros(n_cross + 1, dtype=np.int64)
    line_level = np.empty(n_cross, dtype=np.int64)
    line_closed = np.empty(n_cross, dtype=np.bool_)
    mark = np.full(triangles.shape[0], -1, dtype=np.int64)
    n_lines = 0
    at = 0
    for lev in range(levels.shape[0]):
        level = levels[lev]
        for i in range(start[lev], start[lev + 1]):
            mark[crossed[i]] = lev
        for closed in (False, True):
            for i in range(start[lev], start[lev + 1]):
                t = crossed[i]
                if mark[t] != lev:
                    continue
                if not closed:
                    entry, _ = _entry_exit(z, triangles, t, level)
                    if _across(neighbors, keep, t, entry) >= 0:
                        continue  # not where a line enters the kept mesh
                end = _trace(x, y, z, triangles, neighbors, keep, mark, t, level, closed,
                             xy, edges, at)  # fmt: skip
                if end > at:
                    line_level[n_lines] = lev
                    line_closed[n_lines] = closed
                    at = end
                    n_lines += 1
                    offsets[n_lines] = at
    return xy[:at], edges[:at], offsets[: n_lines + 1], line_level[:n_lines], line_closed[:n_lines]

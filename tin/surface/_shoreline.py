"""Numba kernel of :mod:`tin.surface.shoreline`: the lowest height of a TIN along
segments, pair by pair (segment, triangle), with exact predicates."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from tin.predicates import orient2d


@nb.njit(cache=True)
def _sign(v):  # type: ignore[no-untyped-def]
    return 1 if v > 0.0 else (-1 if v < 0.0 else 0)


@nb.njit(cache=True)
def _between(ax, ay, bx, by, x, y):  # type: ignore[no-untyped-def]
    """Whether ``(x, y)``, collinear with ``a -> b``, lies on the closed segment (exact)."""
    return min(ax, bx) <= x <= max(ax, bx) and min(ay, by) <= y <= max(ay, by)


@nb.njit(cache=True)
def _crossing(ax, ay, az, bx, by, bz, px, py, qx, qy, sx, sy):  # type: ignore[no-untyped-def]
    """The height along ``a -> b`` where the segment ``p -> q`` crosses it (coordinates
    shifted by ``(sx, sy)``: the formula of the ring's own arithmetic)."""
    ex, ey = ax - sx, ay - sy
    fx, fy = (bx - sx) - ex, (by - sy) - ey
    p0, p1 = px - sx, py - sy
    dx, dy = (qx - sx) - p0, (qy - sy) - p1
    denom = dx * fy - dy * fx
    wx, wy = ex - p0, ey - p1
    s = 0.5
    if denom != 0.0:
        s = (wx * dy - wy * dx) / denom
    if not (s >= 0.0):  # NaN too
        s = 0.0
    s = min(s, 1.0)
    return az + s * (bz - az)


@nb.njit(cache=True)
def _pair(  # type: ignore[no-untyped-def]
    x,
    y,
    z,
    lx,
    ly,
    lz,
    gx,
    gy,
    tri,
    nbr,
    t,
    px,
    py,
    qx,
    qy,
    plx,
    ply,
    sx,
    sy,
    z_scale,
    hull_touch,
):
    """(meets, lowest) for segment ``p -> q`` and triangle ``t``: whether the closed
    triangle meets the closed segment, and the lowest of the heights of the triangle at
    ``p`` (its plane, when it holds ``p``), at the crossings of the segment with its edges
    and at its vertices on the segment. ``hull_touch[t, k]`` is set where a hull edge
    meets the segment."""
    best = math.inf
    meets = False
    v0 = tri[t, 0]
    inside_p = True
    inside_q = True
    for k in range(3):
        a = tri[t, (k + 1) % 3]
        b = tri[t, (k + 2) % 3]
        if orient2d(x[a], y[a], x[b], y[b], px, py) < 0.0:
            inside_p = False
        if orient2d(x[a], y[a], x[b], y[b], qx, qy) < 0.0:
            inside_q = False
    if inside_p:
        meets = True
        a = v0  # the facet plane from the first vertex, as linear interpolation does
        v = lz[a] + gx[t] * (plx - lx[a]) + gy[t] * (ply - ly[a])
        if z_scale != 1.0:
            v /= z_scale
        best = min(best, v)
    if inside_q:
        meets = True
    for k in range(3):
        a = tri[t, (k + 1) % 3]
        b = tri[t, (k + 2) % 3]
        if x[b] < x[a] or (x[b] == x[a] and y[b] < y[a]):  # canonical: a the lowest
            a, b = b, a
        d1 = _sign(orient2d(px, py, qx, qy, x[a], y[a]))
        d2 = _sign(orient2d(px, py, qx, qy, x[b], y[b]))
        d3 = _sign(orient2d(x[a], y[a], x[b], y[b], px, py))
        d4 = _sign(orient2d(x[a], y[a], x[b], y[b], qx, qy))
        hit = False
        if d1 * d2 < 0 and d3 * d4 < 0:
            hit = True
            best = min(best, _crossing(x[a], y[a], z[a], x[b], y[b], z[b], px, py, qx, qy, sx, sy))
        if d1 == 0 and _between(px, py, qx, qy, x[a], y[a]):
            hit = True
            best = min(best, z[a])
        if d2 == 0 and _between(px, py, qx, qy, x[b], y[b]):
            hit = True
            best = min(best, z[b])
        if d3 == 0 and _between(x[a], y[a], x[b], y[b], px, py):
            hit = True
        if d4 == 0 and _between(x[a], y[a], x[b], y[b], qx, qy):
            hit = True
        if hit:
            meets = True
            if nbr[t, k] < 0:
                hull_touch[t, k] = True
    return meets, best


@nb.njit(cache=True)
def shoreline_kernel(  # type: ignore[no-untyped-def]
    x,
    y,
    z,
    lx,
    ly,
    lz,
    gx,
    gy,
    tri,
    nbr,
    px,
    py,
    qx,
    qy,
    plx,
    ply,
    sx,
    sy,
    z_scale,
    meets,
    hull_touch,
    seg_met,
):
    """The lowest height over every (segment, triangle) pair that meets (see
    :func:`_pair`); ``meets``, ``hull_touch`` and ``seg_met`` flag the triangles, hull
    edges and segments that take part. Triangles are bucketed on a grid over the
    segments' box (a monotone cell index: boxes that meet share a bucket)."""
    m = tri.shape[0]
    ns = px.shape[0]
    best = math.inf
    if ns == 0 or m == 0:
        return best
    bx0, by0 = math.inf, math.inf
    bx1, by1 = -math.inf, -math.inf
    for s in range(ns):
        bx0 = min(bx0, px[s], qx[s])
        bx1 = max(bx1, px[s], qx[s])
        by0 = min(by0, py[s], qy[s])
        by1 = max(by1, py[s], qy[s])
    tx0 = np.empty(m)
    tx1 = np.empty(m)
    ty0 = np.empty(m)
    ty1 = np.empty(m)
    cand = np.zeros(m, dtype=np.bool_)
    nc = 0
    for t in range(m):
        a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
        tx0[t] = min(x[a], x[b], x[c])
        tx1[t] = max(x[a], x[b], x[c])
        ty0[t] = min(y[a], y[b], y[c])
        ty1[t] = max(y[a], y[b], y[c])
        if tx0[t] <= bx1 and tx1[t] >= bx0 and ty0[t] <= by1 and ty1[t] >= by0:
            cand[t] = True
            nc += 1
    if nc == 0:
        return best
    side = max(bx1 - bx0, by1 - by0) / max(1.0, math.sqrt(nc / 4.0))
    if not (side > 0.0):
        side = 1.0
    gw = int((bx1 - bx0) / side) + 1
    gh = int((by1 - by0) / side) + 1
    start = np.zeros(gw * gh + 1, dtype=np.int64)
    for t in range(m):
        if cand[t]:
            c0 = min(max(int(math.floor((tx0[t] - bx0) / side)), 0), gw - 1)
            c1 = min(max(int(math.floor((tx1[t] - bx0) / side)), 0), gw - 1)
            r0 = min(max(int(math.floor((ty0[t] - by0) / side)), 0), gh - 1)
            r1 = min(max(int(math.floor((ty1[t] - by0) / side)), 0), gh - 1)
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    start[r * gw + c + 1] += 1
    for k in range(gw * gh):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    items = np.empty(start[-1], dtype=np.int64)
    for t in range(m):
        if cand[t]:
            c0 = min(max(int(math.floor((tx0[t] - bx0) / side)), 0), gw - 1)
            c1 = min(max(int(math.floor((tx1[t] - bx0) / side)), 0), gw - 1)
            r0 = min(max(int(math.floor((ty0[t] - by0) / side)), 0), gh - 1)
            r1 = min(max(int(math.floor((ty1[t] - by0) / side)), 0), gh - 1)
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    items[fill[r * gw + c]] = t
                    fill[r * gw + c] += 1
    seen = np.full(m, -1, dtype=np.int64)
    for s in range(ns):
        sx0, sx1 = min(px[s], qx[s]), max(px[s], qx[s])
        sy0, sy1 = min(py[s], qy[s]), max(py[s], qy[s])
        c0 = min(max(int(math.floor((sx0 - bx0) / side)), 0), gw - 1)
        c1 = min(max(int(math.floor((sx1 - bx0) / side)), 0), gw - 1)
        r0 = min(max(int(math.floor((sy0 - by0) / side)), 0), gh - 1)
        r1 = min(max(int(math.floor((sy1 - by0) / side)), 0), gh - 1)
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                cell = r * gw + c
                for i in range(start[cell], start[cell + 1]):
                    t = items[i]
                    if seen[t] == s:
                        continue
                    seen[t] = s
                    if tx0[t] > sx1 or tx1[t] < sx0 or ty0[t] > sy1 or ty1[t] < sy0:
                        continue
                    met, low = _pair(
                        x, y, z, lx, ly, lz, gx, gy, tri, nbr, t, px[s], py[s], qx[s], qy[s],
                        plx[s], ply[s], sx[s], sy[s], z_scale, hull_touch,
                    )  # fmt: skip
                    if met:
                        meets[t] = True
                        seg_met[s] = True
                        best = min(best, low)
    return best

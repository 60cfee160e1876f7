"""Numba kernels of :mod:`tin.surface.constraints`: points against a ring, and the
regions of a mesh bounded by constrained edges."""

from __future__ import annotations

import numba as nb
import numpy as np

from tin.predicates import orient2d


@nb.njit(cache=True)
def ring_side_kernel(px, py, ring):
    """-1 outside, 0 on, 1 inside the closed polygon ``ring`` (open, (r, 2)) for each
    point; exact (crossing-number parity with exact orientations)."""
    n = px.shape[0]
    r = ring.shape[0]
    out = np.full(n, -1, np.int8)
    x0 = ring[:, 0].min()
    x1 = ring[:, 0].max()
    y0 = ring[:, 1].min()
    y1 = ring[:, 1].max()
    for i in range(n):
        x, y = px[i], py[i]
        if x < x0 or x > x1 or y < y0 or y > y1:
            continue
        inside = False
        on = False
        for k in range(r):
            ax, ay = ring[k, 0], ring[k, 1]
            bx, by = ring[(k + 1) % r, 0], ring[(k + 1) % r, 1]
            o = orient2d(ax, ay, bx, by, x, y)
            if o == 0.0 and min(ax, bx) <= x <= max(ax, bx) and min(ay, by) <= y <= max(ay, by):
                on = True
                break
            if (ay > y) != (by > y):
                # the edge straddles the horizontal line through the point: it crosses
                # to the right when the point is left of the upward-directed edge
                if (o > 0.0) == (by > ay):
                    inside = not inside
        out[i] = 0 if on else (1 if inside else -1)
    return out


@nb.njit(cache=True)
def components(nbr, blocked):
    """Label of each triangle: connected across edges not ``blocked`` (m, 3)."""
    m = nbr.shape[0]
    label = np.full(m, -1, np.int64)
    stack = np.empty(m, np.int64)
    count = 0
    for s in range(m):
        if label[s] >= 0:
            continue
        label[s] = count
        top = 0
        stack[0] = s
        top = 1
        while top > 0:
            top -= 1
            t = stack[top]
            for k in range(3):
                u = nbr[t, k]
                if u >= 0 and not blocked[t, k] and label[u] < 0:
                    label[u] = count
                    stack[top] = u
                    top += 1
        count += 1
    return label

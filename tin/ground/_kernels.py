"""numba kernels of the ground filter: cell grids, isolated points, the densification test.

Cells are row-major ids ``iy * nx + ix`` of a grid with lower-left corner ``(x0, y0)``;
the points of cell ``c`` are ``order[starts[c]:starts[c + 1]]`` (a CSR table). Distances
are in the points' own unit; ``sin_angle`` is the sine of the largest angle allowed.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True)
def cell_ids(x, y, x0, y0, cell, nx, ny):
    """Cell id of every point (clamped into the grid)."""
    n = x.shape[0]
    out = np.empty(n, np.int64)
    for i in range(n):
        ix = min(max(int((x[i] - x0) / cell), 0), nx - 1)
        iy = min(max(int((y[i] - y0) / cell), 0), ny - 1)
        out[i] = iy * nx + ix
    return out


@nb.njit(cache=True)
def csr(ids, n_cells):
    """``(order, starts)``: the points sorted by cell (stable) and each cell's first slot."""
    counts = np.zeros(n_cells + 1, np.int64)
    for c in ids:
        counts[c + 1] += 1
    for c in range(n_cells):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    order = np.empty(ids.shape[0], np.int64)
    for i in range(ids.shape[0]):
        c = ids[i]
        order[fill[c]] = i
        fill[c] += 1
    return order, counts


@nb.njit(cache=True)
def _sorted_by_cell(x, y, z, order, starts):
    """``(sx, sy, sz, perm)``: the coordinates in cell order and, within each cell, by z
    (``perm[s]`` the point at slot s), so the neighbour scans read memory in runs and
    look only at the z range they need."""
    n = order.shape[0]
    perm = order.copy()
    for c in range(starts.shape[0] - 1):
        lo = starts[c]
        hi = starts[c + 1]
        if hi - lo <= 32:  # insertion sort of a small cell (stable)
            for i in range(lo + 1, hi):
                j = perm[i]
                zj = z[j]
                k = i - 1
                while k >= lo and z[perm[k]] > zj:
                    perm[k + 1] = perm[k]
                    k -= 1
                perm[k + 1] = j
        else:
            part = perm[lo:hi].copy()
            local = np.argsort(z[part], kind="mergesort")
            for i in range(hi - lo):
                perm[lo + i] = part[local[i]]
    sx = np.empty(n)
    sy = np.empty(n)
    sz = np.empty(n)
    for s in range(n):
        j = perm[s]
        sx[s] = x[j]
        sy[s] = y[j]
        sz[s] = z[j]
    return sx, sy, sz, perm


@nb.njit(cache=True)
def _count_near(sx, sy, sz, su, starts, nx, ny, cx, cy, s, r2, rise, slope, two_sided, k_min):
    """How many usable points (up to ``k_min``) other than slot s lie within ``sqrt(r2)``
    in XY and within ``rise + slope * distance`` in Z (both ways if ``two_sided``, else
    only upwards), from the 3 x 3 cells around (cx, cy), its own cell first. Each cell's
    slots are sorted by z: only the z range ``rise + slope * sqrt(r2)`` around is read."""
    px = sx[s]
    py = sy[s]
    pz = sz[s]
    # widened by a rounding margin: the exact test below decides
    reach = (rise + slope * math.sqrt(r2)) * (1.0 + 1e-9) + 1e-9 * abs(pz)
    z_lo = pz - reach if two_sided else -np.inf
    z_hi = pz + reach
    found = 0
    for step in range(10):
        if step == 0:
            jx, jy = cx, cy
        else:
            k = step - 1  # the 8 others, skipping the centre (k = 4)
            jx = cx - 1 + k % 3
            jy = cy - 1 + k // 3
            if k == 4 or jx < 0 or jy < 0 or jx >= nx or jy >= ny:
                continue
        c = jy * nx + jx
        lo = starts[c]
        hi = starts[c + 1]
        if two_sided:  # the first slot at z >= z_lo
            while lo < hi:
                mid = (lo + hi) >> 1
                if sz[mid] < z_lo:
                    lo = mid + 1
                else:
                    hi = mid
            hi = starts[c + 1]
        for t in range(lo, hi):
            dz = sz[t] - pz
            if sz[t] > z_hi:
                break
            if t == s or not su[t]:
                continue
            dx = sx[t] - px
            dy = sy[t] - py
            d2 = dx * dx + dy * dy
            if d2 > r2:
                continue
            if two_sided:
                dz = abs(dz)
            if dz <= (rise if slope == 0.0 else rise + slope * math.sqrt(d2)):
                found += 1
                if found >= k_min:
                    return found
    return found


@nb.njit(cache=True)
def isolated(x, y, z, order, starts, nx, ny, cell, radius_z, k_min, usable):
    """Points with fewer than ``k_min`` other usable points within ``cell`` in XY (from
    the 3 x 3 cells around) and ``radius_z`` in Z: isolated returns (spikes, multipath,
    birds), which must never seed nor join the ground. ``order``, ``starts``: the CSR
    table of the grid of ``nx`` x ``ny`` cells of side ``cell``."""
    n = x.shape[0]
    out = np.zeros(n, np.bool_)
    sx, sy, sz, perm = _sorted_by_cell(x, y, z, order, starts)
    su = np.empty(n, np.bool_)
    for s in range(n):
        su[s] = usable[perm[s]]
    c2 = cell * cell
    for c in range(nx * ny):
        cx = c % nx
        cy = c // nx
        for s in range(starts[c], starts[c + 1]):
            if not su[s]:
                continue
            found = _count_near(
                sx, sy, sz, su, starts, nx, ny, cx, cy, s, c2, radius_z, 0.0, True, k_min
            )
            out[perm[s]] = found < k_min
    return out


@nb.njit(cache=True)
def lowest_per_cell(z, order, starts, usable):
    """Index of the lowest usable point of every non-empty cell (cells in id order)."""
    n_cells = starts.shape[0] - 1
    out = np.empty(n_cells, np.int64)
    k = 0
    for c in range(n_cells):
        best = -1
        for s in range(starts[c], starts[c + 1]):
            j = order[s]
            if usable[j] and (best < 0 or z[j] < z[best]):
                best = j
        if best >= 0:
            out[k] = best
            k += 1
    return out[:k]


@nb.njit(cache=True, inline="always")
def _plane(tri, vx, vy, vz, t):
    """Unit normal (nx, ny, nz > 0) of triangle t and its first vertex."""
    a = tri[t, 0]
    b = tri[t, 1]
    c = tri[t, 2]
    ux = vx[b] - vx[a]
    uy = vy[b] - vy[a]
    uz = vz[b] - vz[a]
    wx = vx[c] - vx[a]
    wy = vy[c] - vy[a]
    wz = vz[c] - vz[a]
    nx_ = uy * wz - uz * wy
    ny_ = uz * wx - ux * wz
    nz_ = ux * wy - uy * wx
    norm = math.sqrt(nx_ * nx_ + ny_ * ny_ + nz_ * nz_)
    if norm == 0.0 or nz_ <= 0.0:
        return 0.0, 0.0, 0.0, a
    return nx_ / norm, ny_ / norm, nz_ / norm, a


@nb.njit(cache=True)
def facet_slopes(tri, vx, vy, vz):
    """Gradient (rise over run) and XY area of every triangle."""
    m = tri.shape[0]
    grad = np.zeros(m)
    area = np.zeros(m)
    for t in range(m):
        nx_, ny_, nz_, a = _plane(tri, vx, vy, vz, t)
        b = tri[t, 1]
        c = tri[t, 2]
        area[t] = 0.5 * abs((vx[b] - vx[a]) * (vy[c] - vy[a]) - (vy[b] - vy[a]) * (vx[c] - vx[a]))
        if nz_ > 0.0:
            grad[t] = math.sqrt(nx_ * nx_ + ny_ * ny_) / nz_
    return grad, area


@nb.njit(cache=True)
def low_outliers(x, y, z, order, starts, nx, ny, radius, rise, slope, k_min):
    """Points with fewer than ``k_min`` others within ``radius`` in XY that are not much
    higher: ``z_j - z_i <= rise + slope * distance_xy``. A cluster of returns below the
    ground (multipath) passes the isolation test but fails this one, for all its
    neighbours are the ground far above it; any point with lower neighbours passes."""
    n = x.shape[0]
    out = np.zeros(n, np.bool_)
    sx, sy, sz, perm = _sorted_by_cell(x, y, z, order, starts)
    su = np.ones(n, np.bool_)
    r2 = radius * radius
    for c in range(nx * ny):
        cx = c % nx
        cy = c // nx
        for s in range(starts[c], starts[c + 1]):
            found = _count_near(
                sx, sy, sz, su, starts, nx, ny, cx, cy, s, r2, rise, slope, False, k_min
            )
            out[perm[s]] = found < k_min
    return out


@nb.njit(cache=True)
def gather_rows(x, y, z, head, ids):
    """``(xy, z)`` of the rows ``head`` (k, 3) followed by the points ``ids``, in one pass."""
    k = head.shape[0]
    n = k + ids.shape[0]
    xy = np.empty((n, 2))
    zz = np.empty(n)
    for i in range(k):
        xy[i, 0] = head[i, 0]
        xy[i, 1] = head[i, 1]
        zz[i] = head[i, 2]
    for i in range(ids.shape[0]):
        j = ids[i]
        xy[k + i, 0] = x[j]
        xy[k + i, 1] = y[j]
        zz[k + i] = z[j]
    return xy, zz

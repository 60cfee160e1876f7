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
def isolated(x, y, z, ids, order, starts, nx, ny, cell, radius_z, k_min, usable):
    """Points with fewer than ``k_min`` other usable points within ``cell`` in XY (from
    the 3 x 3 cells around) and ``radius_z`` in Z: isolated returns (spikes, multipath,
    birds), which must never seed nor join the ground."""
    n = x.shape[0]
    out = np.zeros(n, np.bool_)
    c2 = cell * cell
    for i in range(n):
        if not usable[i]:
            continue
        cx = ids[i] % nx
        cy = ids[i] // nx
        found = 0
        for jy in range(max(cy - 1, 0), min(cy + 2, ny)):
            for jx in range(max(cx - 1, 0), min(cx + 2, nx)):
                c = jy * nx + jx
                for s in range(starts[c], starts[c + 1]):
                    j = order[s]
                    if j == i or not usable[j]:
                        continue
                    dx = x[j] - x[i]
                    dy = y[j] - y[i]
                    if dx * dx + dy * dy <= c2 and abs(z[j] - z[i]) <= radius_z:
                        found += 1
                        if found >= k_min:
                            break
                if found >= k_min:
                    break
            if found >= k_min:
                break
        out[i] = found < k_min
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
def densify_step(px, py, pz, loc, tri, vx, vy, vz, max_d, sin_angle, n_tri):
    """Axelsson's test of every candidate against the triangle it lies in: its distance
    to the triangle's plane at most ``max_d`` and the largest angle between the plane
    and the lines to the three vertices at most ``asin(sin_angle)``. Of the candidates
    that pass, each triangle takes the one nearest its plane. Returns their indices."""
    best = np.full(n_tri, -1, np.int64)
    best_d = np.full(n_tri, np.inf)
    for i in range(px.shape[0]):
        t = loc[i]
        if t < 0:
            continue
        nx_, ny_, nz_, a = _plane(tri, vx, vy, vz, t)
        if nz_ == 0.0:
            continue
        d = abs((px[i] - vx[a]) * nx_ + (py[i] - vy[a]) * ny_ + (pz[i] - vz[a]) * nz_)
        if d > max_d or d >= best_d[t]:
            continue
        ok = True
        for k in range(3):
            v = tri[t, k]
            ex = px[i] - vx[v]
            ey = py[i] - vy[v]
            ez = pz[i] - vz[v]
            r = math.sqrt(ex * ex + ey * ey + ez * ez)
            if r == 0.0 or d > sin_angle * r:
                ok = False
                break
        if ok:
            best[t] = i
            best_d[t] = d
    k = 0
    for t in range(n_tri):
        if best[t] >= 0:
            best[k] = best[t]
            k += 1
    return best[:k]


@nb.njit(cache=True)
def height_above(px, py, pz, loc, tri, vx, vy, vz):
    """``(dz, gradient)``: each point's height above the TIN's facet (vertical, NaN
    outside the TIN) and that facet's gradient (rise over run)."""
    n = px.shape[0]
    dz = np.full(n, np.nan)
    grad = np.zeros(n)
    for i in range(n):
        t = loc[i]
        if t < 0:
            continue
        nx_, ny_, nz_, a = _plane(tri, vx, vy, vz, t)
        if nz_ == 0.0:
            continue
        dz[i] = pz[i] - (vz[a] - ((px[i] - vx[a]) * nx_ + (py[i] - vy[a]) * ny_) / nz_)
        grad[i] = math.sqrt(nx_ * nx_ + ny_ * ny_) / nz_
    return dz, grad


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
def low_outliers(x, y, z, ids, order, starts, nx, ny, radius, rise, slope, k_min):
    """Points with fewer than ``k_min`` others within ``radius`` in XY that are not much
    higher: ``z_j - z_i <= rise + slope * distance_xy``. A cluster of returns below the
    ground (multipath) passes the isolation test but fails this one, for all its
    neighbours are the ground far above it; any point with lower neighbours passes."""
    n = x.shape[0]
    out = np.zeros(n, np.bool_)
    r2 = radius * radius
    for i in range(n):
        cx = ids[i] % nx
        cy = ids[i] // nx
        found = 0
        for jy in range(max(cy - 1, 0), min(cy + 2, ny)):
            for jx in range(max(cx - 1, 0), min(cx + 2, nx)):
                c = jy * nx + jx
                for s in range(starts[c], starts[c + 1]):
                    j = order[s]
                    if j == i:
                        continue
                    dx = x[j] - x[i]
                    dy = y[j] - y[i]
                    d2 = dx * dx + dy * dy
                    if d2 <= r2 and z[j] - z[i] <= rise + slope * math.sqrt(d2):
                        found += 1
                        if found >= k_min:
                            break
                if found >= k_min:
                    break
            if found >= k_min:
                break
        out[i] = found < k_min
    return out


@nb.njit(cache=True)
def changed(loc, owner, tri):
    """Candidates whose triangle (slot ``loc``, vertices ``owner``) is gone from ``tri``:
    only they can pass the densification test now (the others failed it in a triangle
    that is still there)."""
    n = loc.shape[0]
    out = np.ones(n, np.bool_)
    m = tri.shape[0]
    for i in range(n):
        t = loc[i]
        if 0 <= t < m and tri[t, 0] == owner[i, 0] and tri[t, 1] == owner[i, 1]:
            out[i] = tri[t, 2] != owner[i, 2]
    return out

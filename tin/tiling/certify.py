"""Certification: when a tile's triangle, and so a cell's value, is the global one.

A tile holds every point in the closed rectangle ``R`` (core plus buffer), and all points
lie in their bounding box ``G``. Let ``T`` be a triangle of the tile's triangulation whose
closed circumdisk meets ``G`` only inside ``R``. Any point that could make ``T`` illegal in
the global triangulation lies in that disk (on its circle, the cocircular tie-break of
:mod:`tin.delaunay._symbolic` decides, and it depends only on the four points'
coordinates), so it is a point of the tile, which ``T`` already passed: ``T`` is a triangle
of the global Delaunay triangulation. The test is in input coordinates, in floating point
with a forward error bound; a case the bound cannot decide counts as *not* certified, so
a rounding error can only cost a bigger buffer, never a wrong cell.

A cell is then certified when

* its owner in the tile (the triangle under its centre, by the scan's +x rule, see
  :mod:`tin.surface._scan`) is a certified triangle that owns it by that rule: the global
  run gives the cell the same triangle, and with the run's one
  :class:`~tin.surface.LocalFrame` and the triangle's canonical vertex order
  (:class:`tin.surface.TIN`) the same bits;
* or no triangle of the tile covers it and its centre lies outside the convex hull of all
  the points (exact test): nodata in both runs;
* or the tile holds every point: its TIN is then the global TIN.

A centre that a triangle holds only because it sits on the tile's hull (the "hull-only"
rule of the scan) is not certified until the buffer reaches all points: its global owner
may be a triangle across that edge. Integer lattices whose cell centres fall exactly on the
right or top side of the data's hull therefore grow those tiles to the whole data set
(still correct, only slower). With ``max_edge``, a removed triangle still owns its cells
(they are nodata in both runs). For ``slope_method="horn"`` a cell needs all nine cells of
its 3x3 window certified.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tin.predicates import orient2d
from tin.raster import Bounds
from tin.surface._scan import INSIDE, _centre, _cover, _edge
from tin.surface.model import TIN

__all__ = ["convex_hull", "certified_triangles", "certified_cells", "window_certified"]

_U = 2.0**-53  # unit roundoff of float64


# ---------------------------------------------------------------- the global hull
# (The numba kernels carry annotations for mypy only; numba ignores them.)
@njit(cache=True)
def _hull_chain(x: np.ndarray, y: np.ndarray, order: np.ndarray) -> np.ndarray:
    """CCW convex hull (strict corners only) of the points in lexicographic ``order``."""
    n = order.shape[0]
    hull = np.empty(2 * n + 1, dtype=np.int64)
    k = 0
    for step in range(2):  # lower chain left to right, then upper chain right to left
        start = k
        for m in range(n):
            p = order[m] if step == 0 else order[n - 1 - m]
            while k >= start + 2 and (
                orient2d(x[hull[k - 2]], y[hull[k - 2]], x[hull[k - 1]], y[hull[k - 1]], x[p], y[p])
                <= 0.0
            ):
                k -= 1
            hull[k] = p
            k += 1
        k -= 1  # the chain's last point starts the other chain
    return hull[:k]


def convex_hull(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the CCW convex hull corners of the points ``(x, y)`` (exact predicates;
    collinear points on the hull's sides are left out)."""
    order = np.lexsort((y, x))
    return _hull_chain(np.ascontiguousarray(x), np.ascontiguousarray(y), order)


@njit(cache=True)
def _outside_hull(
    hx: np.ndarray,
    hy: np.ndarray,
    left: float,
    top: float,
    xres: float,
    yres: float,
    row_off: int,
    col_off: int,
    owner: np.ndarray,
    out: np.ndarray,
) -> None:
    """``out[i, j]`` = True where ``owner`` is -1 and the cell centre lies strictly
    outside the closed CCW polygon ``hx, hy`` (local coordinates of the grid)."""
    m = hx.shape[0]
    for i in range(owner.shape[0]):
        cy = _centre(top, i + row_off, -yres)
        for j in range(owner.shape[1]):
            if owner[i, j] != -1:
                continue
            cx = _centre(left, j + col_off, xres)
            for k in range(m):
                kk = k + 1 if k + 1 < m else 0
                if orient2d(hx[k], hy[k], hx[kk], hy[kk], cx, cy) < 0.0:
                    out[i, j] = True
                    break


@njit(cache=True)
def _owned_by_rule(
    x: np.ndarray,
    y: np.ndarray,
    tri: np.ndarray,
    nbr: np.ndarray,
    left: float,
    top: float,
    xres: float,
    yres: float,
    row_off: int,
    col_off: int,
    owner: np.ndarray,
    out: np.ndarray,
) -> None:
    """``out[i, j]`` = True where the owner ``t >= 0`` holds the centre by the +x rule
    (not only as a hull-only triangle, see :mod:`tin.surface._scan`)."""
    for i in range(owner.shape[0]):
        cy = _centre(top, i + row_off, -yres)
        for j in range(owner.shape[1]):
            t = owner[i, j]
            if t < 0:
                continue
            a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
            e0 = _edge(x, y, b, c, nbr[t, 0] < 0)
            e1 = _edge(x, y, c, a, nbr[t, 1] < 0)
            e2 = _edge(x, y, a, b, nbr[t, 2] < 0)
            cx = _centre(left, j + col_off, xres)
            out[i, j] = _cover(e0, e1, e2, cx, cy) == INSIDE


# ---------------------------------------------------------------- circumdisks
def _circumcentres(p: np.ndarray) -> tuple[np.ndarray, ...]:
    """Circumcentre ``(ux, uy)`` relative to the first vertex, radius ``r``, the error
    bounds ``eux, euy, er`` and ``good`` (the bound is valid) of triangles ``p`` (m, 3, 2).

    Forward error analysis with generous constants (each operation rounds by at most
    ``_U`` relative; the inputs are exact): ``d`` is twice the signed area, ``nx, ny`` the
    numerators of the centre. ``good`` is False where the bound is unusable (``d`` not
    known to half its size, magnitudes beyond 1e±100 or not finite).
    """
    bx, by = p[:, 1, 0] - p[:, 0, 0], p[:, 1, 1] - p[:, 0, 1]
    cx, cy = p[:, 2, 0] - p[:, 0, 0], p[:, 2, 1] - p[:, 0, 1]
    big = np.maximum.reduce([np.abs(bx), np.abs(by), np.abs(cx), np.abs(cy)])
    with np.errstate(all="ignore"):
        bb, cc = bx * bx + by * by, cx * cx + cy * cy
        d = bx * cy - by * cx
        ed = 8 * _U * (np.abs(bx * cy) + np.abs(by * cx)) + 1e-300
        nx = cy * bb - by * cc
        ny = bx * cc - cx * bb
        tiny = 1e-300 * (1.0 + big)
        enx = 16 * _U * (np.abs(cy) * bb + np.abs(by) * cc) + tiny
        eny = 16 * _U * (np.abs(bx) * cc + np.abs(cx) * bb) + tiny
        ux, uy = nx / (2.0 * d), ny / (2.0 * d)
        slack = 2.0 * (np.abs(d) - ed)
        eux = (enx + np.abs(ux) * 2.0 * ed) / slack + 2 * _U * np.abs(ux)
        euy = (eny + np.abs(uy) * 2.0 * ed) / slack + 2 * _U * np.abs(uy)
        r = np.hypot(ux, uy)
        er = eux + euy + 2 * _U * r
        good = (ed < 0.5 * np.abs(d)) & (big <= 1e100) & (big >= 1e-100)
        good &= np.isfinite(eux) & np.isfinite(euy) & np.isfinite(r)
    return ux, uy, r, eux, euy, er, good


def _strips(held: Bounds, data: Bounds) -> list[Bounds]:
    """The parts of the data box ``data`` outside the closed rectangle ``held`` (closed
    boxes, so conservative), as up to four boxes."""
    out = []
    if held.left > data.left:
        out.append(Bounds(data.left, data.bottom, held.left, data.top))
    if held.right < data.right:
        out.append(Bounds(held.right, data.bottom, data.right, data.top))
    if held.bottom > data.bottom:
        out.append(Bounds(data.left, data.bottom, data.right, held.bottom))
    if held.top < data.top:
        out.append(Bounds(data.left, held.top, data.right, data.top))
    return out


def certified_triangles(p: np.ndarray, held: Bounds, data: Bounds) -> np.ndarray:
    """Whether the closed circumdisk of each triangle ``p`` (m, 3, 2), in input
    coordinates, provably meets the data box ``data`` only inside ``held``.

    Decided in floating point with a forward error bound (:func:`_circumcentres`): True
    only when the disk clears every part of ``data`` outside ``held`` by more than twice
    the bound on the rounding; undecidable cases are False.
    """
    ux, uy, r, eux, euy, er, ok = _circumcentres(p)
    ax, ay = p[:, 0, 0], p[:, 0, 1]
    with np.errstate(all="ignore"):
        for box in _strips(held, data):
            x0, x1, y0, y1 = box.left - ax, box.right - ax, box.bottom - ay, box.top - ay
            dx = np.maximum(np.maximum(x0 - ux, ux - x1), 0.0)
            dy = np.maximum(np.maximum(y0 - uy, uy - y1), 0.0)
            dist = np.hypot(dx, dy)
            size = np.abs(x0) + np.abs(x1) + np.abs(y0) + np.abs(y1) + np.abs(ux) + np.abs(uy)
            bound = eux + euy + er + 4 * _U * (size + dist + r)
            ok &= dist - r > 2.0 * bound
    return ok


# ---------------------------------------------------------------- cells
def certified_cells(
    tin: TIN | None,
    held: Bounds,
    owner: np.ndarray,
    scanned: tuple[int, ...],
    *,
    local_grid: tuple[float, float, float, float],
    hull: tuple[np.ndarray, np.ndarray],
    data_box: Bounds,
) -> np.ndarray:
    """Per scanned cell: is its value (and owner) certified? (See the module notes.)

    ``tin`` is the tile's TIN of the points in ``held`` (None when it has none), ``owner``
    the scan's owner of each cell of the window ``scanned`` (row_off, col_off, rows, cols),
    ``local_grid`` the grid's ``(left, top, xres, yres)`` in the run's local frame, ``hull``
    the CCW convex hull of all the run's points in that frame, ``data_box`` their bounding
    box in input coordinates.
    """
    left, top, xres, yres = local_grid
    row_off, col_off = scanned[0], scanned[1]
    ok = np.zeros(owner.shape, dtype=bool)
    _outside_hull(hull[0], hull[1], left, top, xres, yres, row_off, col_off, owner, ok)
    if tin is None:
        return ok
    by_rule = np.zeros(owner.shape, dtype=bool)
    _owned_by_rule(
        tin._x, tin._y, tin.triangles, tin.neighbors, left, top, xres, yres, row_off, col_off,
        owner, by_rule,
    )  # fmt: skip
    removed = owner <= -2
    by_rule |= removed  # a removed triangle claims only the cells it owns by the rule
    tri = np.where(removed, -2 - owner, owner)
    used = np.unique(tri[tri >= 0])
    good = np.zeros(tin.n_triangles, dtype=bool)
    good[used] = certified_triangles(tin.vertices[:, :2][tin.triangles[used]], held, data_box)
    return ok | (by_rule & (tri >= 0) & good[np.maximum(tri, 0)])


def window_certified(
    ok: np.ndarray, scanned: tuple[int, ...], window: tuple[int, ...], horn: bool
) -> np.ndarray:
    """Certification of the window's cells from that of the scanned cells: the cell's
    own, or with Horn's method that of all the cells of its 3x3 window in the grid."""
    r, c = window[0] - scanned[0], window[1] - scanned[1]
    rows, cols = window[2], window[3]
    if not horn:
        return ok[r : r + rows, c : c + cols]
    pad = np.pad(ok, 1, constant_values=True)  # cells outside the grid: none to certify
    out = np.ones((rows, cols), dtype=bool)
    for di in range(3):
        for dj in range(3):
            out &= pad[r + di : r + di + rows, c + dj : c + dj + cols]
    return out


# ---------------------------------------------------------------- meshes
@njit(cache=True)
def _on_global_hull(x, y, a, b, hx, hy):  # type: ignore[no-untyped-def]
    """Whether the edge ``a -> b`` (a tile's hull edge, the tile's triangles on its left)
    lies on the hull of all points: no corner ``hx, hy`` of the global CCW hull is strictly
    on its right. Local coordinates; exact predicates."""
    for k in range(hx.shape[0]):
        if orient2d(x[a], y[a], x[b], y[b], hx[k], hy[k]) < 0.0:
            return False
    return True


def stars_certified(
    tin: TIN,
    in_core: np.ndarray,
    held: Bounds,
    *,
    hull: tuple[np.ndarray, np.ndarray],
    data_box: Bounds,
) -> bool:
    """Whether the tile's star of every vertex flagged ``in_core`` is its global star.

    It is when every triangle around such a vertex is certified (so a global triangle)
    and every hull edge of the tile's triangulation at such a vertex is an edge of the
    global hull: the triangles around the vertex then close a full cycle, or run from one
    global hull edge to the other, exactly as in the global triangulation.
    """
    tri, nbr = tin.triangles, tin.neighbors
    touches = np.asarray(in_core[tri].any(axis=1), dtype=bool)
    if not touches.any():
        return True
    used = np.flatnonzero(touches)
    p = tin.vertices[:, :2][tri[used]]
    if not certified_triangles(p, held, data_box).all():
        return False
    for t, k in zip(*np.nonzero((nbr < 0) & touches[:, None]), strict=True):
        a, b = tri[t, (k + 1) % 3], tri[t, (k + 2) % 3]
        if (in_core[a] or in_core[b]) and not _on_global_hull(
            tin._x, tin._y, a, b, hull[0], hull[1]
        ):
            return False
    return True


def lowest_vertex_in(tin: TIN, in_core: np.ndarray) -> np.ndarray:
    """Triangles whose lexicographically lowest vertex (by x, then y) is flagged
    ``in_core``: the triangles a tile writes, so that each global triangle is written by
    exactly one tile."""
    tri = tin.triangles
    x, y = tin.vertices[:, 0], tin.vertices[:, 1]
    lowest = tri[:, 0].copy()
    for k in (1, 2):
        v = tri[:, k]
        lower = (x[v] < x[lowest]) | ((x[v] == x[lowest]) & (y[v] < y[lowest]))
        lowest = np.where(lower, v, lowest)
    return np.flatnonzero(in_core[lowest])

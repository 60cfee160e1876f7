"""Certified-seamless tiled rasterization: many small TINs, one raster equal to a global run.

:func:`rasterize_tiled` splits the output grid into tiles (edges on cell edges), builds for
each tile a TIN of the points in its core plus a buffer, rasterizes only the core cells and
*certifies* each of them: a cell keeps its value only when it is proven to be the value a
single TIN of all the points gives that cell (``TIN.from_points(xyz).rasterize(...)``),
to the last bit. Uncertified cells make the tile double its buffer and redo them.

Why a certified cell is right
-----------------------------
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
  run gives the cell the same triangle, and with the run's one :class:`LocalFrame` and the
  triangle's canonical vertex order (:class:`tin.surface.TIN`) the same bits;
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

Conventions: lengths (``resolution``, ``tile_size``, ``buffer``, ``max_edge``) are in CRS
units; rows run from the top; values are at cell centres, as in :meth:`TIN.rasterize`.
Exactness assumes the local transform ``x - origin`` is exact, as it is for the default
origin with non-negative coordinates below 2**53 (UTM and every LiDAR tile).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from affine import Affine
from numba import njit

from tin._checks import real_number
from tin.crs import as_crs
from tin.errors import DegenerateInputError
from tin.predicates import orient2d
from tin.raster import Bounds, Raster
from tin.surface._scan import INSIDE, _centre, _cover, _edge
from tin.surface.model import TIN, BandOptions, LocalFrame, grid_bounds, local_frame
from tin.surface.options import DUPLICATE_POLICIES, is_whole_cells
from tin.units import require_projected_points

__all__ = ["TileReport", "rasterize_tiled"]

_U = 2.0**-53  # unit roundoff of float64
_AUTO_SPACINGS = 4.0  # buffer="auto": this many mean point spacings


@dataclass(frozen=True)
class TileReport:
    """What a tiled run did.

    tiles : int
        Tiles of the output grid.
    tiles_grown : int
        Tiles that needed a bigger buffer than the first one.
    attempts : int
        Tile attempts in all: one per tile and per growth step.
    buffer : float
        The first buffer, in CRS units.
    max_buffer : float
        The largest buffer any tile used, in CRS units.
    max_points : int
        The most points one TIN held.
    seconds : float
        Wall time of the run.
    """

    tiles: int
    tiles_grown: int
    attempts: int
    buffer: float
    max_buffer: float
    max_points: int
    seconds: float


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


# ---------------------------------------------------------------- one tile
@dataclass
class _Run:
    """What every tile of a run shares."""

    xyz: np.ndarray
    by_x: np.ndarray  # rows sorted by x (stable)
    x_sorted: np.ndarray
    grid: Bounds
    xres: float
    yres: float
    frame: LocalFrame
    data_box: Bounds
    hull_x: np.ndarray  # the global hull, local coordinates
    hull_y: np.ndarray
    options: BandOptions
    max_edge: float | None
    duplicate_policy: str
    certify: bool

    def rows_in(self, held: Bounds) -> np.ndarray:
        """Input rows inside the closed rectangle ``held``, in input order."""
        lo = np.searchsorted(self.x_sorted, held.left, side="left")
        hi = np.searchsorted(self.x_sorted, held.right, side="right")
        rows = self.by_x[lo:hi]
        y = self.xyz[rows, 1]
        return np.sort(rows[(y >= held.bottom) & (y <= held.top)])

    def local_grid(self) -> tuple[float, float, float, float]:
        """``(left, top, xres, yres)`` of the grid in the frame's local coordinates."""
        f = self.frame
        return (
            (self.grid.left - f.origin_x) * f.xy_scale,
            (self.grid.top - f.origin_y) * f.xy_scale,
            self.xres * f.xy_scale,
            self.yres * f.xy_scale,
        )


def _certified_cells(
    run: _Run, tin: TIN | None, held: Bounds, owner: np.ndarray, scanned: tuple[int, ...]
) -> np.ndarray:
    """Per scanned cell: is its elevation (and owner) certified? (See the module notes.)"""
    left, top, xres, yres = run.local_grid()
    row_off, col_off = scanned[0], scanned[1]
    ok = np.zeros(owner.shape, dtype=bool)
    _outside_hull(run.hull_x, run.hull_y, left, top, xres, yres, row_off, col_off, owner, ok)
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
    good[used] = certified_triangles(tin.vertices[:, :2][tin.triangles[used]], held, run.data_box)
    return ok | (by_rule & (tri >= 0) & good[np.maximum(tri, 0)])


def _window_ok(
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


def _attempt(
    run: _Run, held: Bounds, window: tuple[int, int, int, int]
) -> tuple[np.ndarray, np.ndarray, int]:
    """Values of ``window`` from a TIN of the points in ``held``, which of them are
    certified, and the number of points used."""
    rows = run.rows_in(held)
    full = rows.size == run.xyz.shape[0]
    tin = None
    if rows.size >= 3:
        try:
            tin = TIN.from_points(
                run.xyz[rows], frame=run.frame, duplicate_policy=run.duplicate_policy
            )
        except DegenerateInputError:
            tin = None
    if tin is None:
        values = np.full(window[2:], np.nan)
        scanned = window
        owner = np.full(window[2:], -1, dtype=np.int32)
        if run.options.band != "elevation" and run.options.slope_method == "horn":
            scanned = _ring(window, run)
            owner = np.full(scanned[2:], -1, dtype=np.int32)
    else:
        values, owner, scanned = tin._cells(
            run.grid, run.xres, run.yres, window, run.options, run.max_edge
        )
    if full or not run.certify:
        return values, np.ones(window[2:], dtype=bool), rows.size
    ok = _certified_cells(run, tin, held, owner, scanned)
    horn = run.options.band != "elevation" and run.options.slope_method == "horn"
    return values, _window_ok(ok, scanned, window, horn), rows.size


def _ring(window: tuple[int, int, int, int], run: _Run) -> tuple[int, int, int, int]:
    """The window and a ring of one cell around it, clipped to the grid."""
    nrows = int(round((run.grid.top - run.grid.bottom) / run.yres))
    ncols = int(round((run.grid.right - run.grid.left) / run.xres))
    r0, c0 = max(window[0] - 1, 0), max(window[1] - 1, 0)
    r1, c1 = min(window[0] + window[2] + 1, nrows), min(window[1] + window[3] + 1, ncols)
    return (r0, c0, r1 - r0, c1 - c0)


def _tile(
    run: _Run, core: tuple[int, int, int, int], buffer: float, out: np.ndarray
) -> tuple[int, float, int]:
    """Fill the core window ``(row_off, col_off, rows, cols)`` of ``out`` with certified
    values, doubling the buffer until every cell is certified. Returns (growth steps, last
    buffer, most points held)."""
    r0, c0, nr, nc = core
    g = run.grid
    left, right = g.left + c0 * run.xres, g.left + (c0 + nc) * run.xres
    top, bottom = g.top - r0 * run.yres, g.top - (r0 + nr) * run.yres
    pending = np.ones((nr, nc), dtype=bool)
    steps = 0
    most = 0
    while True:
        held = Bounds(left - buffer, bottom - buffer, right + buffer, top + buffer)
        rr, cc = np.nonzero(pending)
        i0, j0 = int(rr.min()), int(cc.min())
        window = (r0 + i0, c0 + j0, int(rr.max()) - i0 + 1, int(cc.max()) - j0 + 1)
        values, ok, points = _attempt(run, held, window)
        most = max(most, points)
        sub = pending[i0 : i0 + window[2], j0 : j0 + window[3]]
        take = sub & ok
        out[window[0] : window[0] + window[2], window[1] : window[1] + window[3]][take] = values[
            take
        ]
        sub &= ~ok
        if not pending.any():
            return steps, buffer, most
        steps += 1
        buffer *= 2.0


# ---------------------------------------------------------------- the run
def _tile_cells(tile_size: Any, xres: float, yres: float) -> tuple[int, int]:
    size = real_number("tile_size", tile_size, positive=True)
    cells = []
    for res, axis in ((yres, "y"), (xres, "x")):
        k = size / res
        if not is_whole_cells(k) or round(k) < 1:
            raise ValueError(
                f"tile_size {size!r} is not a whole number of cells of size {res!r} "
                f"along {axis} ({k:.6f} cells)"
            )
        cells.append(int(round(k)))
    return cells[0], cells[1]


def _first_buffer(buffer: Any, data: Bounds, n: int) -> float:
    """The first buffer in CRS units: ``"auto"`` is a few mean point spacings,
    ``sqrt(area / n)`` over the points' bounding box."""
    if isinstance(buffer, str):
        if buffer != "auto":
            raise ValueError(f"buffer must be a length or 'auto', got {buffer!r}")
        area = (data.right - data.left) * (data.top - data.bottom)
        return _AUTO_SPACINGS * math.sqrt(area / n)
    return real_number("buffer", buffer, positive=True)


def _as_xyz(xyz: Any) -> np.ndarray:
    arr = np.asarray(xyz, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"xyz must have shape (n, 3); got {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError(f"row {int(np.flatnonzero(bad)[0])} of xyz is not finite")
    return np.ascontiguousarray(arr)


def _prepare(xyz: np.ndarray, frame: LocalFrame) -> tuple[Bounds, np.ndarray, np.ndarray]:
    """The data box (input coordinates) and the convex hull of all points (local
    coordinates of the frame, the scan's arithmetic); DegenerateInputError as
    :func:`tin.triangulate` when there is no triangle to make."""
    lx = (xyz[:, 0] - frame.origin_x) * frame.xy_scale
    ly = (xyz[:, 1] - frame.origin_y) * frame.xy_scale
    hull = convex_hull(lx, ly)
    if hull.size < 3:
        raise DegenerateInputError(
            "need at least 3 distinct points that are not all collinear; no triangle can be formed"
        )
    lo, hi = xyz[:, :2].min(axis=0), xyz[:, :2].max(axis=0)
    box = Bounds(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    return box, np.ascontiguousarray(lx[hull]), np.ascontiguousarray(ly[hull])


def _plan(
    xyz: Any,
    resolution: Any,
    bounds: Any,
    origin: tuple[float, float] | None,
    options: BandOptions,
    max_edge: float | None,
    duplicate_policy: str,
    certify: bool,
) -> _Run:
    """Check the run's arguments and compute what its tiles share."""
    points = _as_xyz(xyz)
    if duplicate_policy not in DUPLICATE_POLICIES:
        raise ValueError(
            f"duplicate_policy must be one of {DUPLICATE_POLICIES}, got {duplicate_policy!r}"
        )
    if max_edge is not None:
        max_edge = real_number("max_edge", max_edge, positive=True)
    xres, yres = TIN._resolution(resolution)
    grid = grid_bounds(bounds, points[:, :2], xres, yres)
    frame = local_frame(points[:, :2], points[:, 2], origin)
    data_box, hull_x, hull_y = _prepare(points, frame)
    by_x = np.argsort(points[:, 0], kind="stable")
    return _Run(
        points, by_x, points[by_x, 0], grid, xres, yres, frame, data_box, hull_x, hull_y,
        options, max_edge, duplicate_policy, certify,
    )  # fmt: skip


def rasterize_tiled(
    xyz: Any,
    resolution: float | tuple[float, float],
    *,
    tile_size: float,
    buffer: float | str = "auto",
    bounds: tuple[float, float, float, float] | None = None,
    band: str = "elevation",
    max_edge: float | None = None,
    nodata: float = np.nan,
    crs: Any = None,
    origin: tuple[float, float] | None = None,
    duplicate_policy: str = "first",
    slope_method: str = "tin",
    units: str = "degrees",
    azimuth: float = 315.0,
    altitude: float = 45.0,
    z_factor: float = 1.0,
    _certify: bool = True,
) -> tuple[Raster, TileReport]:
    """Rasterize the TIN of ``xyz`` (n, 3) tile by tile, certified equal to one global run.

    The result is bit-identical to ``TIN.from_points(xyz, origin=origin,
    duplicate_policy=...).rasterize(resolution, bounds=bounds, band=band, ...)`` (see the
    module notes for why), while each TIN holds only a tile's points.

    Parameters
    ----------
    xyz : array-like (n, 3)
        Points in CRS units (x, y, z).
    resolution, bounds, band, max_edge, nodata, slope_method, units, azimuth, altitude,
    z_factor :
        As in :meth:`tin.surface.TIN.rasterize`; the grid is the same.
    tile_size : float
        Side of a tile in CRS units, a whole number of cells along x and y. Tiles start at
        the grid's top-left corner; the last row and column of tiles may be smaller.
    buffer : float or "auto"
        First buffer around each tile's core, in CRS units; a tile whose cells are not all
        certified doubles it and redoes those cells. ``"auto"`` is 4 mean point spacings
        (``sqrt(area / n)`` over the points' bounding box).
    crs : optional
        Carried to the raster (anything :func:`tin.as_crs` accepts).
    origin : (float, float), optional
        The run's local origin (default: the floor of the minimum x and y); with the
        run's power-of-two scales it makes the :class:`LocalFrame` every tile computes in.
    duplicate_policy : str
        As in :class:`tin.surface.TIN` (every XY duplicate of a point lands in the same
        tiles, in input order, so the choice is the global one).

    Returns
    -------
    (Raster, TileReport)
    """
    started = time.perf_counter()
    nodata = real_number("nodata", nodata, allow_nan=True)
    options = BandOptions.checked(band, slope_method, units, azimuth, altitude, z_factor)
    run = _plan(xyz, resolution, bounds, origin, options, max_edge, duplicate_policy, _certify)
    require_projected_points(as_crs(crs), band, run.xyz[:, :2])  # no slope of degrees
    grid, xres, yres = run.grid, run.xres, run.yres
    tile_rows, tile_cols = _tile_cells(tile_size, xres, yres)
    first = _first_buffer(buffer, run.data_box, run.xyz.shape[0])
    nrows = int(round((grid.top - grid.bottom) / yres))
    ncols = int(round((grid.right - grid.left) / xres))
    out = np.full((nrows, ncols), np.nan)
    tiles = grown = attempts = most = 0
    widest = first
    for r0 in range(0, nrows, tile_rows):
        for c0 in range(0, ncols, tile_cols):
            core = (r0, c0, min(tile_rows, nrows - r0), min(tile_cols, ncols - c0))
            steps, used, points_held = _tile(run, core, first, out)
            tiles += 1
            grown += steps > 0
            attempts += steps + 1
            widest, most = max(widest, used), max(most, points_held)
    data = np.where(np.isnan(out), nodata, out)
    raster = Raster(
        data, Affine(xres, 0.0, grid.left, 0.0, -yres, grid.top), crs=crs, nodata=nodata, band=band
    )
    report = TileReport(tiles, grown, attempts, first, widest, most, time.perf_counter() - started)
    return raster, report

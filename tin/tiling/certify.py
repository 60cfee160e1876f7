"""Certification: when a tile's triangle, and so a cell's value, is the global one.

A tile holds every point of a region: a closed rectangle ``R`` (core plus buffer) and
some whole bins of the run's :class:`BinGrid` (every point lies in its bin, and the run
knows which bins hold points). Let ``T`` be a triangle of the tile's triangulation whose
closed circumdisk meets no non-empty bin outside the region. Any point that could make
``T`` illegal in
the global triangulation lies in that disk (on its circle, the cocircular tie-break of
:mod:`tin.delaunay._symbolic` decides, and it depends only on the four points'
coordinates), so it is a point of the tile, which ``T`` already passed: ``T`` is a triangle
of the global Delaunay triangulation. The test is in input coordinates, in floating point
with a forward error bound; a case the bound cannot decide counts as *not* certified, so
a rounding error can only cost a bigger buffer, never a wrong cell.

A cell is then certified when

* its owner in the tile (the triangle under its centre, by the scan's +x rule, see
  :mod:`tin.mesh.scan`) is a certified triangle that owns it by that rule: the global
  run gives the cell the same triangle, and with the run's one
  :class:`~tin.mesh.LocalFrame` and the triangle's canonical vertex order
  (:class:`tin.mesh.LiftedMesh`) the same bits;
* or no triangle of the tile covers it and its centre lies outside the convex hull of all
  the points (exact test): nodata in both runs;
* or the tile holds every point: its TIN is then the global TIN;
* or, with ``max_edge`` ``L``, no kept triangle of the tile holds its centre and either
  the region holds every point within ``L`` of it, or every point of the run provably
  lies farther than ``L / sqrt(3)`` from it (:func:`nodata_cells`): nodata in both runs.
  (Every point of a triangle whose edges are all at most ``L`` lies within ``L / sqrt(3)``
  of one of its corners: the circumradius of an acute triangle is ``a / (2 sin A)`` with
  ``A >= 60`` degrees its largest angle, ``a <= L``; in a right or obtuse one, half the
  longest edge.) The cell then has no owner, no elevation and no gradient in either run,
  whichever removed triangle the scans give it. This keeps tiles beside empty areas (a
  lake, the edge of a survey inside the data's convex hull) from growing to far-away
  points to certify the long triangles across them.

A centre that a triangle holds only because it sits on the tile's hull (the "hull-only"
rule of the scan) is not certified until the buffer reaches all points: its global owner
may be a triangle across that edge. Integer lattices whose cell centres fall exactly on the
right or top side of the data's hull therefore grow those tiles to the whole data set
(still correct, only slower). With ``max_edge``, a removed triangle still owns its cells
(they are nodata in both runs). For ``slope_method="horn"`` a cell needs all nine cells of
its 3x3 window certified.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from numba import njit

from tin.mesh.lifted import LiftedMesh
from tin.mesh.scan import INSIDE, cell_centre, cell_cover, scan_edge
from tin.predicates import incircle, orient2d
from tin.raster.raster import BoundingBox

__all__ = [
    "Blockers",
    "HullEdges",
    "certified_cells",
    "certified_triangles",
    "convex_hull",
    "nodata_cells",
    "window_certified",
]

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
        cy = cell_centre(top, i + row_off, -yres)
        for j in range(owner.shape[1]):
            if owner[i, j] != -1:
                continue
            cx = cell_centre(left, j + col_off, xres)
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
    (not only as a hull-only triangle, see :mod:`tin.mesh.scan`)."""
    for i in range(owner.shape[0]):
        cy = cell_centre(top, i + row_off, -yres)
        for j in range(owner.shape[1]):
            t = owner[i, j]
            if t < 0:
                continue
            a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
            e0 = scan_edge(x, y, b, c, nbr[t, 0] < 0)
            e1 = scan_edge(x, y, c, a, nbr[t, 1] < 0)
            e2 = scan_edge(x, y, a, b, nbr[t, 2] < 0)
            cx = cell_centre(left, j + col_off, xres)
            out[i, j] = cell_cover(e0, e1, e2, cx, cy) == INSIDE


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


@dataclass(frozen=True)
class BinGrid:
    """Where a run's points are, to the precision of square bins: ``counts[c, r]`` points
    have ``floor((x - x0) / size) == col0 + c`` and ``floor((y - y0) / size) == row0 + r``
    (rows count up in y; CRS units). Only non-empty bins can hold a point that breaks a
    tile's triangle, so certification tests circumdisks against them.

    ``boxes[c, r]`` is a closed box ``(left, bottom, right, top)`` that holds every point
    of the bin: the bounding box of its points where the store recorded it, else the bin's
    square widened by the rounding of ``floor`` (the points of a bin along the data's
    edge fill only part of its square: a disk that meets the square only beyond them
    meets no point)."""

    x0: float
    y0: float
    size: float
    col0: int
    row0: int
    counts: np.ndarray  # (ncols, nrows) int64
    boxes: np.ndarray | None = None  # (ncols, nrows, 4) float64; None: the squares

    def __post_init__(self) -> None:
        if self.boxes is None:
            object.__setattr__(self, "boxes", self._squares())

    def _squares(self) -> np.ndarray:
        """Each bin's square, widened by the rounding of ``floor((x - x0) / size)``."""
        ncols, nrows = self.counts.shape
        size = self.size
        bl = self.x0 + (np.arange(ncols) + self.col0) * size
        pad = 8 * _U * (np.abs(bl) + abs(self.x0) + 2.0 * size)
        bb = self.y0 + (np.arange(nrows) + self.row0) * size
        pady = 8 * _U * (np.abs(bb) + abs(self.y0) + 2.0 * size)
        out = np.empty((ncols, nrows, 4), dtype=np.float64)
        out[:, :, 0] = (bl - pad)[:, None]
        out[:, :, 1] = (bb - pady)[None, :]
        out[:, :, 2] = (bl + size + 2 * pad)[:, None]
        out[:, :, 3] = (bb + size + 2 * pady)[None, :]
        return out

    @classmethod
    def of(
        cls,
        x0: float,
        y0: float,
        size: float,
        bins: Iterable[tuple[int, int, int]],
        boxes: Mapping[tuple[int, int], tuple[float, float, float, float]] | None = None,
    ) -> BinGrid:
        """The grid of ``(col, row, count)`` for every non-empty bin; ``boxes`` maps
        ``(col, row)`` to a closed box holding every point of that bin (the others get
        their square)."""
        table = np.array([b for b in bins if b[2] > 0], dtype=np.int64).reshape(-1, 3)
        if table.shape[0] == 0:
            return cls(x0, y0, size, 0, 0, np.zeros((0, 0), dtype=np.int64))
        col0, row0 = int(table[:, 0].min()), int(table[:, 1].min())
        shape = (int(table[:, 0].max()) - col0 + 1, int(table[:, 1].max()) - row0 + 1)
        counts = np.zeros(shape, dtype=np.int64)
        counts[table[:, 0] - col0, table[:, 1] - row0] = table[:, 2]
        grid = cls(x0, y0, size, col0, row0, counts)
        assert grid.boxes is not None
        for (col, row), box in (boxes or {}).items():
            c, r = col - col0, row - row0
            if 0 <= c < shape[0] and 0 <= r < shape[1] and counts[c, r] > 0:
                grid.boxes[c, r] = box
        return grid

    def meeting(self, box: BoundingBox) -> tuple[slice, slice]:
        """Index ranges of ``counts`` for the bins that meet the closed ``box``."""
        c0 = math.floor((box.left - self.x0) / self.size) - self.col0
        c1 = math.floor((box.right - self.x0) / self.size) - self.col0
        r0 = math.floor((box.bottom - self.y0) / self.size) - self.row0
        r1 = math.floor((box.top - self.y0) / self.size) - self.row0
        ncols, nrows = self.counts.shape
        return (
            slice(min(max(c0, 0), ncols), min(max(c1 + 1, 0), ncols)),
            slice(min(max(r0, 0), nrows), min(max(r1 + 1, 0), nrows)),
        )


@dataclass
class Region:
    """The points a tile holds: every point in the closed rectangle ``box``, and every
    point of the bins flagged in ``extra`` (a mask like ``grid.counts``)."""

    box: BoundingBox
    grid: BinGrid
    extra: np.ndarray

    @classmethod
    def rectangle(cls, box: BoundingBox, grid: BinGrid) -> Region:
        return cls(box, grid, np.zeros(grid.counts.shape, dtype=bool))

    def extra_bins(self) -> list[tuple[int, int]]:
        """``(col, row)`` of the whole bins held beyond the box."""
        cc, rr = np.nonzero(self.extra)
        return [
            (int(c) + self.grid.col0, int(r) + self.grid.row0) for c, r in zip(cc, rr, strict=True)
        ]


@njit(cache=True)
def _clear_of(ux, uy, r, err, x0, x1, y0, y1):  # type: ignore[no-untyped-def]
    """Whether a disk (centre ``ux, uy``, radius ``r``, the sum ``err`` of the error
    bounds on them) provably misses the closed rectangle ``[x0, x1] x [y0, y1]`` (same
    coordinates), with the rounding of this test bounded too."""
    dx = max(x0 - ux, ux - x1, 0.0)
    dy = max(y0 - uy, uy - y1, 0.0)
    dist = math.hypot(dx, dy)
    size = abs(x0) + abs(x1) + abs(y0) + abs(y1) + abs(ux) + abs(uy)
    bound = err + 4 * _U * (size + dist + r)
    return dist - r > 2.0 * bound


@njit(cache=True)
def _meets_outside(ux, uy, r, err, bin_box, held):  # type: ignore[no-untyped-def]
    """Whether the disk may meet the part of the closed ``bin_box`` outside the closed
    ``held`` box (both (left, bottom, right, top), relative to the disk's frame): the up
    to four closed strips of the bin beyond each side of ``held``."""
    bl, bb, br, bt = bin_box
    left, bottom, right, top = held
    if bl < left and not _clear_of(ux, uy, r, err, bl, min(br, left), bb, bt):
        return True
    if br > right and not _clear_of(ux, uy, r, err, max(bl, right), br, bb, bt):
        return True
    if bb < bottom and not _clear_of(ux, uy, r, err, bl, br, bb, min(bt, bottom)):
        return True
    return bt > top and not _clear_of(ux, uy, r, err, bl, br, max(bb, top), bt)


@njit(cache=True)
def _disks_clear(  # type: ignore[no-untyped-def]
    ux,
    uy,
    r,
    eux,
    euy,
    er,
    good,
    tx,
    ty,
    box,
    x0,
    y0,
    size,
    col0,
    row0,
    counts,
    boxes,
    extra,
    ok,
    need,
    seg,
    sx0,
    sy0,
    ssize,
    start,
    items,
    sncols,
    snrows,
):
    """Per disk (relative to its triangle's first vertex ``tx[i, 0], ty[i, 0]``): ``ok``
    when it misses every point the region does not hold, i.e. the part outside ``box`` of
    the box ``boxes[c, r]`` (holding every point of the bin) of every non-empty bin not in
    ``extra``, or (with segments ``seg`` and their index, see :class:`Blockers`) when each
    such part it may meet is hidden from the triangle's inside; ``need`` flags the bins
    that it may meet and that are not hidden."""
    ncols, nrows = counts.shape
    left, bottom, right, top = box[0], box[1], box[2], box[3]
    lines = np.empty((_MAX_BLOCKERS, 5))
    near = np.empty(4)
    stamp = np.zeros(seg.shape[0], dtype=np.int64)
    stack = np.empty((4 * _SPLIT_DEPTH + 1, 5))
    for i in range(ux.shape[0]):
        if not good[i]:
            ok[i] = False
            continue
        ax, ay = tx[i, 0], ty[i, 0]
        cx, cy, reach = ax + ux[i], ay + uy[i], r[i] + eux[i] + euy[i] + er[i]
        err = eux[i] + euy[i] + er[i]
        c0 = max(int(math.floor((cx - reach - x0) / size)) - 1 - col0, 0)
        c1 = min(int(math.floor((cx + reach - x0) / size)) + 1 - col0, ncols - 1)
        r0 = max(int(math.floor((cy - reach - y0) / size)) - 1 - row0, 0)
        r1 = min(int(math.floor((cy + reach - y0) / size)) + 1 - row0, nrows - 1)
        n_lines = -1  # the blockers of this triangle: found on the first bin they could hide
        for c in range(c0, c1 + 1):
            for rr in range(r0, r1 + 1):
                if counts[c, rr] == 0 or extra[c, rr]:
                    continue
                bl, bb, br, bt = boxes[c, rr, 0], boxes[c, rr, 1], boxes[c, rr, 2], boxes[c, rr, 3]
                if bl >= left and br <= right and bb >= bottom and bt <= top:
                    continue  # the whole bin is in the box
                bin_box = (bl - ax, bb - ay, br - ax, bt - ay)
                held = (left - ax, bottom - ay, right - ax, top - ay)
                if not _meets_outside(ux[i], uy[i], r[i], err, bin_box, held):
                    continue
                if seg.shape[0] > 0:
                    if n_lines < 0:
                        n_lines = _blockers_of(
                            tx[i], ty[i], ux[i], uy[i], r[i], eux[i], euy[i], er[i], seg, sx0,
                            sy0, ssize, start, items, sncols, snrows, stamp, i + 1, lines, near,
                        )  # fmt: skip
                    # the bin's exact extent (a segment on a bin's side hides all of it)
                    # cut to the box of its points: both hold every point of the bin
                    el, er_ = _bin_span(c + col0, x0, size, bl, br)
                    eb, et = _bin_span(rr + row0, y0, size, bb, bt)
                    el, er_, eb, et = max(el, bl), min(er_, br), max(eb, bb), min(et, bt)
                    if _outside_hidden(
                        el, eb, er_, et, box, ax, ay, ux[i], uy[i], r[i], err, lines, n_lines,
                        near, stack,
                    ):  # fmt: skip
                        continue
                ok[i] = False
                need[c, rr] = True


# ---------------------------------------------------------------- visibility
@njit(cache=True)
def _bin_start(k, x0, size):  # type: ignore[no-untyped-def]
    """The smallest double ``x`` with ``floor((x - x0) / size) >= k`` as the store computes
    it (that expression only grows with ``x``), or NaN if it is not within 64 ulps of
    ``x0 + k * size``."""
    x = x0 + k * size
    for _ in range(64):
        if math.floor((x - x0) / size) >= k:
            below = np.nextafter(x, -np.inf)
            if math.floor((below - x0) / size) < k:
                return x
            x = below
        else:
            x = np.nextafter(x, np.inf)
    return np.nan


@njit(cache=True)
def _bin_span(k, x0, size, lo, hi):  # type: ignore[no-untyped-def]
    """The closed range of the doubles in bin ``k`` along one axis (the padded ``lo, hi``
    if it cannot be found)."""
    a, b = _bin_start(k, x0, size), _bin_start(k + 1, x0, size)
    if math.isnan(a) or math.isnan(b):
        return lo, hi
    return a, np.nextafter(b, -np.inf)


_MAX_BLOCKERS = 8  # segments kept per triangle
_MAX_CANDIDATES = 256  # segments looked at per triangle, nearest cells first
_SPLIT_DEPTH = 3  # a bin part is split in four up to this many times


@dataclass(frozen=True)
class Blockers:
    """Segments that block visibility in a constrained Delaunay triangulation (CDT), for
    :func:`certified_triangles`: ``segments`` (k, 4) rows ``x0, y0, x1, y1`` in input
    coordinates, each a subset of the union of the global CDT's constrained edges (an
    input breakline or ring edge is: the CDT splits it, never drops it), with a grid
    index (``start``, ``items``: the segments near each of ``ncols * nrows`` square cells
    of side ``size`` from ``(x0, y0)``) that only orders the search (nearest cells first)
    and bounds its work: a segment it misses is only a segment not used.

    Why a point hidden this way cannot break a triangle ``T`` of a tile's CDT (same
    segments, a subset of the points): ``T`` is a global triangle when no point visible
    from its inside lies in its closed circumdisk ``D`` (a CDT's triangles are exactly its
    constrained Delaunay triangles; ties as in :mod:`tin.tiling.certify`). A segment
    ``s = uv`` *hides* the part of ``D`` strictly beyond its line when ``T``'s corners
    are all on the other closed side (exact orientation tests), neither ``u`` nor ``v``
    lies inside ``D`` (exact in-circle tests) and the foot of ``D``'s centre on the line
    lies strictly between ``u`` and ``v`` (with a bound on the rounding): the chord the
    line cuts from ``D`` then lies in ``s``. For ``p`` inside ``T`` (inside ``D``) and
    ``q`` in ``D`` beyond the line, the open segment ``pq`` lies inside ``D``, so it crosses
    the line inside the chord, on ``s``: ``q`` is not visible from ``p``. (A constrained
    edge of ``T`` itself hides everything beyond it; so does a long boundary side beside
    the long, thin triangles along it.) A tile's point may be anywhere in its bin, so a
    bin part outside the held region is hidden when it provably misses ``D``, or lies
    strictly beyond one hiding line, or misses the bounding box of ``D`` and of each
    cap ``D`` makes on ``T``'s side of a hiding line, or when each of its quarters is
    hidden (up to :data:`_SPLIT_DEPTH` times). Such bins are not read for ``T``.
    """

    segments: np.ndarray
    x0: float
    y0: float
    size: float
    ncols: int
    nrows: int
    start: np.ndarray
    items: np.ndarray

    @classmethod
    def of(cls, segments: np.ndarray, cells: int = 64) -> Blockers:
        """The index of ``segments`` (k, 4) on at most ``cells`` by ``cells`` cells;
        zero-length and non-finite rows are left out."""
        seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
        keep = np.isfinite(seg).all(axis=1) & ((seg[:, 0] != seg[:, 2]) | (seg[:, 1] != seg[:, 3]))
        seg = np.ascontiguousarray(seg[keep])
        if seg.shape[0] == 0:
            empty = np.zeros(2, dtype=np.int64)
            return cls(seg, 0.0, 0.0, 1.0, 1, 1, empty, np.zeros(0, dtype=np.int64))
        xs, ys = seg[:, [0, 2]], seg[:, [1, 3]]
        x0, y0 = float(xs.min()), float(ys.min())
        extent = max(float(xs.max()) - x0, float(ys.max()) - y0)
        size = extent / cells if extent > 0 else 1.0
        ncols = min(int((float(xs.max()) - x0) / size) + 1, cells + 1)
        nrows = min(int((float(ys.max()) - y0) / size) + 1, cells + 1)
        start, items = _index_segments(seg, x0, y0, size, ncols, nrows)
        return cls(seg, x0, y0, size, ncols, nrows, start, items)


@njit(cache=True)
def _index_segments(seg, x0, y0, size, ncols, nrows):  # type: ignore[no-untyped-def]
    """The cells each segment passes near (two passes: count, then fill)."""
    start = np.zeros(ncols * nrows + 1, dtype=np.int64)
    for step in range(2):
        if step == 1:
            for k in range(ncols * nrows):
                start[k + 1] += start[k]
            items = np.empty(start[-1], dtype=np.int64)
            fill = start[:-1].copy()
        for k in range(seg.shape[0]):
            px, py, qx, qy = seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3]
            dx, dy = qx - px, qy - py
            length = math.hypot(dx, dy)
            c0 = min(max(int((min(px, qx) - x0) / size), 0), ncols - 1)
            c1 = min(max(int((max(px, qx) - x0) / size), 0), ncols - 1)
            r0 = min(max(int((min(py, qy) - y0) / size), 0), nrows - 1)
            r1 = min(max(int((max(py, qy) - y0) / size), 0), nrows - 1)
            for c in range(c0, c1 + 1):
                for r in range(r0, r1 + 1):
                    mx, my = x0 + (c + 0.5) * size, y0 + (r + 0.5) * size
                    if abs(dx * (my - py) - dy * (mx - px)) > 0.75 * size * length:
                        continue  # the line misses the cell
                    cell = r * ncols + c
                    if step == 0:
                        start[cell + 1] += 1
                    else:
                        items[fill[cell]] = k
                        fill[cell] += 1
    return start, items


@njit(cache=True)
def _blocker(  # type: ignore[no-untyped-def]
    tx, ty, ux, uy, r, eux, euy, er, px, py, qx, qy, out, near
):
    """Whether segment ``p q`` hides the part of the triangle's disk beyond its line (see
    :class:`Blockers`); if so ``out`` gets ``(px, py, qx, qy, side)`` (the triangle's side
    of the line: the sign of ``orient2d(p, q, corner)``) and ``near`` (left, bottom,
    right, top, relative to the first corner) shrinks to the bounding box of the cap on
    the triangle's side."""
    ax, ay = tx[0], ty[0]
    pu, pv = px - ax, py - ay  # the segment, the centre: relative to the first corner
    qu, qv = qx - ax, qy - ay
    du, dv = qx - px, qy - py  # from the inputs: one rounding each
    scale = abs(pu) + abs(pv) + abs(qu) + abs(qv) + abs(ux) + abs(uy) + r
    ec = eux + euy + 64 * _U * scale  # on each coordinate of the centre, relative
    dsum = abs(du) + abs(dv)
    # the centre's foot strictly between p and q
    at_p = (ux - pu) * du + (uy - pv) * dv
    at_q = (qu - ux) * du + (qv - uy) * dv
    e_dot = ec * (dsum + 64 * _U * scale) + 8 * _U * scale * dsum + 1e-300
    if not (at_p > e_dot and at_q > e_dot):
        return False
    cross = du * (uy - pv) - dv * (ux - pu)  # |d| times the centre's signed distance
    length = math.hypot(du, dv)
    dist = abs(cross) / length
    e_dist = 2.0 * ec + 64 * _U * scale
    if dist - r > e_dist + er:
        return False  # the line misses the disk: nothing beyond it to hide
    # exact: the corners on one closed side, p and q not inside the circle
    o0 = orient2d(px, py, qx, qy, tx[0], ty[0])
    o1 = orient2d(px, py, qx, qy, tx[1], ty[1])
    o2 = orient2d(px, py, qx, qy, tx[2], ty[2])
    if o0 >= 0.0 and o1 >= 0.0 and o2 >= 0.0:
        side = 1.0
    elif o0 <= 0.0 and o1 <= 0.0 and o2 <= 0.0:
        side = -1.0
    else:
        return False
    turn = orient2d(tx[0], ty[0], tx[1], ty[1], tx[2], ty[2])
    if turn == 0.0:
        return False
    ccw = 1.0 if turn > 0.0 else -1.0
    if ccw * incircle(tx[0], ty[0], tx[1], ty[1], tx[2], ty[2], px, py) > 0.0:
        return False
    if ccw * incircle(tx[0], ty[0], tx[1], ty[1], tx[2], ty[2], qx, qy) > 0.0:
        return False
    out[0], out[1], out[2], out[3], out[4] = px, py, qx, qy, side
    # the cap on the triangle's side: its chord's ends and the circle's extreme points
    # in that closed half-plane bound it
    t = at_p / (length * length)
    fu, fv = pu + t * du, pv + t * dv
    e_f = ec + 64 * _U * scale
    r_hi = r + er + 64 * _U * scale
    low = max(dist - e_dist, 0.0)
    w2 = r_hi * r_hi - low * low + 16 * _U * r_hi * r_hi
    w = math.sqrt(max(w2, 0.0)) * (1.0 + 8 * _U)
    hu, hv = abs(du) / length * w + e_f + 8 * _U * w, abs(dv) / length * w + e_f + 8 * _U * w
    lo_u, hi_u, lo_v, hi_v = fu - hu, fu + hu, fv - hv, fv + hv
    e_side = dsum * (ec + er + 64 * _U * scale) + 16 * _U * dsum * (scale + r)
    reach = r + er + ec
    for k in range(4):
        eu = r if k == 0 else (-r if k == 1 else 0.0)
        ev = r if k == 2 else (-r if k == 3 else 0.0)
        s = side * (du * (uy + ev - pv) - dv * (ux + eu - pu))
        if s >= -e_side:  # the extreme point may be on the triangle's side
            if k == 0:
                hi_u = max(hi_u, ux + reach)
            elif k == 1:
                lo_u = min(lo_u, ux - reach)
            elif k == 2:
                hi_v = max(hi_v, uy + reach)
            else:
                lo_v = min(lo_v, uy - reach)
    near[0], near[1] = max(near[0], lo_u), max(near[1], lo_v)
    near[2], near[3] = min(near[2], hi_u), min(near[3], hi_v)
    return True


@njit(cache=True)
def _blockers_of(  # type: ignore[no-untyped-def]
    tx,
    ty,
    ux,
    uy,
    r,
    eux,
    euy,
    er,
    seg,
    x0,
    y0,
    size,
    start,
    items,
    ncols,
    nrows,
    stamp,
    mark,
    lines,
    near,
):
    """The hiding segments of one triangle (see :class:`Blockers`) into ``lines``, and
    ``near`` (in input coordinates, with a margin for the rounding) the bounding box of
    what the disk may show; returns their number. Cells nearest the triangle first."""
    ax, ay = tx[0], ty[0]
    reach = r + eux + euy + er
    near[0], near[1], near[2], near[3] = ux - reach, uy - reach, ux + reach, uy + reach
    lo_x, hi_x = min(tx[0], tx[1], tx[2]), max(tx[0], tx[1], tx[2])
    lo_y, hi_y = min(ty[0], ty[1], ty[2]), max(ty[0], ty[1], ty[2])
    c0 = min(max(int(math.floor((lo_x - x0) / size)), 0), ncols - 1)
    c1 = min(max(int(math.floor((hi_x - x0) / size)), 0), ncols - 1)
    r0 = min(max(int(math.floor((lo_y - y0) / size)), 0), nrows - 1)
    r1 = min(max(int(math.floor((hi_y - y0) / size)), 0), nrows - 1)
    dc0 = min(max(int(math.floor((ax + ux - reach - x0) / size)), 0), ncols - 1)
    dc1 = min(max(int(math.floor((ax + ux + reach - x0) / size)), 0), ncols - 1)
    dr0 = min(max(int(math.floor((ay + uy - reach - y0) / size)), 0), nrows - 1)
    dr1 = min(max(int(math.floor((ay + uy + reach - y0) / size)), 0), nrows - 1)
    rings = max(c0 - dc0, dc1 - c1, r0 - dr0, dr1 - r1, 0)
    n = 0
    seen = 0
    for k in range(rings + 1):
        for c in range(c0 - k, c1 + k + 1):
            if c < 0 or c >= ncols:
                continue
            edge = c == c0 - k or c == c1 + k
            rr = r0 - k
            while rr <= r1 + k:
                if 0 <= rr < nrows:
                    cell = rr * ncols + c
                    for m in range(start[cell], start[cell + 1]):
                        s = items[m]
                        if stamp[s] == mark:
                            continue
                        stamp[s] = mark
                        seen += 1
                        if _blocker(
                            tx, ty, ux, uy, r, eux, euy, er, seg[s, 0], seg[s, 1], seg[s, 2],
                            seg[s, 3], lines[n], near,
                        ):  # fmt: skip
                            n += 1
                            if n == _MAX_BLOCKERS:
                                break
                        if seen >= _MAX_CANDIDATES:
                            break
                    if n == _MAX_BLOCKERS or seen >= _MAX_CANDIDATES:
                        break
                # on the ring: every row at its two edge columns, else the two end rows
                rr = rr + 1 if edge or k == 0 or rr == r1 + k else r1 + k
            if n == _MAX_BLOCKERS or seen >= _MAX_CANDIDATES:
                break
        if n == _MAX_BLOCKERS or seen >= _MAX_CANDIDATES:
            break
    # to input coordinates, widened by the rounding of that sum
    for k in range(4):
        base = ax if k % 2 == 0 else ay
        v = base + near[k]
        slack = 4 * _U * (abs(base) + abs(near[k])) + 1e-300
        near[k] = v - slack if k < 2 else v + slack
    return n


@njit(cache=True)
def _outside_hidden(  # type: ignore[no-untyped-def]
    bl, bb, br, bt, box, ax, ay, ux, uy, r, err, lines, n_lines, near, stack
):
    """Whether every part of the bin ``[bl, br] x [bb, bt]`` outside the held ``box`` is
    hidden from the triangle (input coordinates; see :class:`Blockers`)."""
    left, bottom, right, top = box[0], box[1], box[2], box[3]
    for k in range(4):
        if k == 0 and bl < left:
            part = (bl, bb, min(br, left), bt)
        elif k == 1 and br > right:
            part = (max(bl, right), bb, br, bt)
        elif k == 2 and bb < bottom:
            part = (bl, bb, br, min(bt, bottom))
        elif k == 3 and bt > top:
            part = (bl, max(bb, top), br, bt)
        else:
            continue
        if not _part_hidden(part, ax, ay, ux, uy, r, err, lines, n_lines, near, stack):
            return False
    return True


@njit(cache=True)
def _part_hidden(  # type: ignore[no-untyped-def]
    part, ax, ay, ux, uy, r, err, lines, n_lines, near, stack
):
    """Whether the closed rectangle ``part`` (left, bottom, right, top) is hidden: each
    piece of it (split in four where a hiding line crosses it) misses the bounding box
    ``near``, or the disk, or lies strictly beyond a hiding line (exact)."""
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3] = part
    stack[0, 4] = _SPLIT_DEPTH
    top = 1
    while top > 0:
        top -= 1
        x0, y0, x1, y1, depth = (
            stack[top, 0],
            stack[top, 1],
            stack[top, 2],
            stack[top, 3],
            stack[top, 4],
        )
        if x0 > near[2] or x1 < near[0] or y0 > near[3] or y1 < near[1]:
            continue
        if _clear_of(ux, uy, r, err, x0 - ax, x1 - ax, y0 - ay, y1 - ay):
            continue
        beyond = False
        partly = False
        for j in range(n_lines):
            px, py, qx, qy, side = lines[j, 0], lines[j, 1], lines[j, 2], lines[j, 3], lines[j, 4]
            count = 0
            if side * orient2d(px, py, qx, qy, x0, y0) < 0.0:
                count += 1
            if side * orient2d(px, py, qx, qy, x1, y0) < 0.0:
                count += 1
            if side * orient2d(px, py, qx, qy, x0, y1) < 0.0:
                count += 1
            if side * orient2d(px, py, qx, qy, x1, y1) < 0.0:
                count += 1
            if count == 4:
                beyond = True
                break
            partly = partly or count > 0
        if beyond:
            continue
        if not partly or depth <= 0:
            return False
        xm, ym = 0.5 * x0 + 0.5 * x1, 0.5 * y0 + 0.5 * y1
        for q in range(4):
            stack[top, 0] = x0 if q % 2 == 0 else xm
            stack[top, 2] = xm if q % 2 == 0 else x1
            stack[top, 1] = y0 if q < 2 else ym
            stack[top, 3] = ym if q < 2 else y1
            stack[top, 4] = depth - 1
            top += 1
    return True


def certified_triangles(
    p: np.ndarray,
    region: Region,
    need: np.ndarray | None = None,
    blockers: Blockers | None = None,
) -> np.ndarray:
    """Whether the closed circumdisk of each triangle ``p`` (m, 3, 2), in input
    coordinates, provably holds no point that ``region`` does not hold; with
    ``blockers`` (the triangles are those of a constrained Delaunay triangulation with
    those segments), no such point that may be visible from the triangle's inside (see
    :class:`Blockers`).

    Decided in floating point with a forward error bound (:func:`_circumcentres`): True
    only when the disk clears, by more than twice the bound on the rounding, every
    non-empty bin's part outside the region (or, with ``blockers``, every such part is
    provably hidden); undecidable cases are False. ``need``, a mask like
    ``region.grid.counts``, gets the bins the uncertified triangles may need.
    """
    m = p.shape[0]
    ok = np.ones(m, dtype=bool)
    grid = region.grid
    if m == 0 or grid.counts.size == 0:
        return ok
    ux, uy, r, eux, euy, er, good = _circumcentres(p)
    box = np.array(region.box, dtype=np.float64)
    scratch = np.zeros(grid.counts.shape, dtype=bool) if need is None else need
    b = Blockers.of(np.zeros((0, 4))) if blockers is None else blockers
    _disks_clear(
        ux, uy, r, eux, euy, er, good, np.ascontiguousarray(p[:, :, 0]),
        np.ascontiguousarray(p[:, :, 1]), box, grid.x0, grid.y0, grid.size, grid.col0,
        grid.row0, grid.counts, grid.boxes, region.extra, ok, scratch,
        b.segments, b.x0, b.y0, b.size, b.start, b.items, b.ncols, b.nrows,
    )  # fmt: skip
    return ok


# ---------------------------------------------------------------- empty areas
#: How much farther than ``max_edge / sqrt(3)`` the nearest point must provably be: a
#: relative margin for the rounding of the edge lengths that ``max_edge`` is tested on,
#: and an absolute one (times the coordinates' size) for that of cell centres.
_FAR_RELATIVE = 1e-9
_FAR_ABSOLUTE = 1e-12


@njit(cache=True)
def _disk_held(  # type: ignore[no-untyped-def]
    x, y, reach, box, x0, y0, size, col0, row0, counts, boxes, extra, need, mark
):
    """Whether the disk of radius ``reach`` around ``(x, y)`` misses the part outside the
    held ``box`` of every non-empty bin not in ``extra`` (so the region holds every point
    of the run in it); with ``mark``, ``need`` gets the bins it may meet."""
    ncols, nrows = counts.shape
    left, bottom, right, top = box[0], box[1], box[2], box[3]
    margin = 8 * _U * (abs(x) + abs(y) + reach) + 1e-300
    if x - reach - margin > left and x + reach + margin < right:
        if y - reach - margin > bottom and y + reach + margin < top:
            return True  # the disk lies in the held box
    clear = True
    c0 = max(int(math.floor((x - reach - x0) / size)) - 1 - col0, 0)
    c1 = min(int(math.floor((x + reach - x0) / size)) + 1 - col0, ncols - 1)
    r0 = max(int(math.floor((y - reach - y0) / size)) - 1 - row0, 0)
    r1 = min(int(math.floor((y + reach - y0) / size)) + 1 - row0, nrows - 1)
    for c in range(c0, c1 + 1):
        for rr in range(r0, r1 + 1):
            if counts[c, rr] == 0 or extra[c, rr]:
                continue
            bl, bb, br, bt = boxes[c, rr, 0], boxes[c, rr, 1], boxes[c, rr, 2], boxes[c, rr, 3]
            if bl >= left and br <= right and bb >= bottom and bt <= top:
                continue  # the whole bin is in the box: its points are held
            bin_box = (bl - x, bb - y, br - x, bt - y)
            held = (left - x, bottom - y, right - x, top - y)
            if _meets_outside(0.0, 0.0, reach, 0.0, bin_box, held):
                clear = False
                if not mark:
                    return False
                need[c, rr] = True
    return clear


@njit(cache=True)
def _nodata_kernel(  # type: ignore[no-untyped-def]
    px, py, cx, cy, max_edge, box, x0, y0, size, col0, row0, counts, boxes, extra, out, need
):
    """``out[k]`` = True when centre ``k`` provably has no kept triangle in the global run
    (see :func:`nodata_cells`); ``need`` gets the bins that would decide the others."""
    n = cx.shape[0]
    if n == 0:
        return
    bx0, by0, bx1, by1 = cx.min(), cy.min(), cx.max(), cy.max()
    size_xy = max(abs(bx0), abs(bx1), abs(by0), abs(by1))
    slack = _FAR_ABSOLUTE * size_xy
    whole = max_edge * (1.0 + _FAR_RELATIVE) + slack  # every point this near is held
    reach = max_edge / math.sqrt(3.0) * (1.0 + _FAR_RELATIVE) + slack  # no point this near
    gx0, gy0 = bx0 - reach, by0 - reach
    # Buckets of side above ``reach`` (with slack for rounding: a point within reach of a
    # centre is in the 3 x 3 buckets around the centre's), no more of them than points.
    area = (bx1 - gx0 + reach) * (by1 - gy0 + reach)
    side = max(reach * (1.0 + 1e-6), math.sqrt(area / (4 * (n + px.shape[0]) + 16)), 1e-300)
    gw = int((bx1 + reach - gx0) / side) + 1
    gh = int((by1 + reach - gy0) / side) + 1
    start = np.zeros(gw * gh + 1, dtype=np.int64)
    bucket = np.full(px.shape[0], -1, dtype=np.int64)
    for i in range(px.shape[0]):
        u, v = (px[i] - gx0) / side, (py[i] - gy0) / side
        if u < -1.0 or v < -1.0 or u > gw + 1.0 or v > gh + 1.0:
            continue  # farther than reach from every centre
        a, b = min(max(int(math.floor(u)), 0), gw - 1), min(max(int(math.floor(v)), 0), gh - 1)
        bucket[i] = b * gw + a
        start[bucket[i] + 1] += 1
    for k in range(gw * gh):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    order = np.empty(start[-1], dtype=np.int64)
    for i in range(px.shape[0]):
        if bucket[i] >= 0:
            order[fill[bucket[i]]] = i
            fill[bucket[i]] += 1
    for k in range(n):
        x, y = cx[k], cy[k]
        if _disk_held(
            x, y, whole, box, x0, y0, size, col0, row0, counts, boxes, extra, need, False
        ):
            out[k] = True
            continue
        far = True
        a = int(math.floor((x - gx0) / side))
        b = int(math.floor((y - gy0) / side))
        for bb in range(max(b - 1, 0), min(b + 2, gh)):
            for aa in range(max(a - 1, 0), min(a + 2, gw)):
                cell = bb * gw + aa
                for m in range(start[cell], start[cell + 1]):
                    i = order[m]
                    if math.hypot(px[i] - x, py[i] - y) <= reach:
                        far = False
                        break
                if not far:
                    break
            if not far:
                break
        if far:  # the points the tile does not hold: the bins they may be in
            far = _disk_held(
                x, y, reach, box, x0, y0, size, col0, row0, counts, boxes, extra, need, False
            )
        if not far:
            _disk_held(x, y, whole, box, x0, y0, size, col0, row0, counts, boxes, extra, need, True)
        out[k] = far


def nodata_cells(
    held: Region,
    xy: np.ndarray,
    cx: np.ndarray,
    cy: np.ndarray,
    max_edge: float,
    need: np.ndarray | None = None,
) -> np.ndarray:
    """Per centre ``(cx[k], cy[k])`` (CRS units) of a cell that no kept triangle of the
    tile holds: True when no kept triangle holds it in the global run either, because

    * the region holds every point within ``max_edge`` of it: a kept global triangle
      holding it has its corners within ``max_edge`` of it, so in the tile, where its
      circumdisk is empty too (a subset of the points), and the tile's scan would have
      given the cell to it (or, on an edge or a corner, to the same side as the global
      scan: the triangle across is then the same in both);
    * or every point of the run lies farther than ``max_edge / sqrt(3)`` from it (see the
      module notes).

    ``xy`` (n, 2 or more columns) are the points ``held`` holds; the others are known
    only by their bins, whose parts outside the held box must clear the disks. Undecidable
    cases (a point or a bin within the margins of a radius) are False; ``need`` gets the
    bins that the disk of ``max_edge`` around each of those may meet.
    """
    out = np.zeros(cx.shape[0], dtype=bool)
    if cx.shape[0] == 0 or not (max_edge > 0 and math.isfinite(max_edge)):
        return out
    grid = held.grid
    boxes: np.ndarray | None
    if grid.counts.size == 0:
        counts, extra = np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1), dtype=bool)
        boxes = np.zeros((1, 1, 4))
    else:
        counts, extra, boxes = grid.counts, held.extra, grid.boxes
    scratch = np.zeros(counts.shape, dtype=bool) if need is None or need.size == 0 else need
    _nodata_kernel(
        np.ascontiguousarray(xy[:, 0], dtype=np.float64),
        np.ascontiguousarray(xy[:, 1], dtype=np.float64),
        np.ascontiguousarray(cx, dtype=np.float64), np.ascontiguousarray(cy, dtype=np.float64),
        float(max_edge), np.array(held.box, dtype=np.float64), grid.x0, grid.y0, grid.size,
        grid.col0, grid.row0, counts, boxes, extra, out, scratch,
    )  # fmt: skip
    return out


# ---------------------------------------------------------------- cells
def certified_cells(
    mesh: LiftedMesh | None,
    held: Region,
    owner: np.ndarray,
    scanned: tuple[int, ...],
    *,
    local_grid: tuple[float, float, float, float],
    hull: tuple[np.ndarray, np.ndarray],
    need: np.ndarray | None = None,
    blockers: Blockers | None = None,
) -> np.ndarray:
    """Per scanned cell: is its value (and owner) certified? (See the module notes.)

    ``mesh`` is the tile's TIN mesh of the points ``held`` holds (None when it has none),
    ``owner`` the scan's owner of each cell of the window ``scanned`` (row_off, col_off,
    rows, cols), ``local_grid`` the grid's ``(left, top, xres, yres)`` in the run's local
    frame, ``hull`` the CCW convex hull of all the run's points in that frame. ``need``
    gets the bins that the uncertified triangles' circumdisks may meet. ``blockers``:
    the mesh is a constrained Delaunay one with those segments (see
    :func:`certified_triangles`).
    """
    left, top, xres, yres = local_grid
    row_off, col_off = scanned[0], scanned[1]
    ok = np.zeros(owner.shape, dtype=bool)
    _outside_hull(hull[0], hull[1], left, top, xres, yres, row_off, col_off, owner, ok)
    if mesh is None:
        return ok
    by_rule = np.zeros(owner.shape, dtype=bool)
    _owned_by_rule(
        mesh.local_x, mesh.local_y, mesh.triangles, mesh.neighbors, left, top, xres, yres,
        row_off, col_off,
        owner, by_rule,
    )  # fmt: skip
    removed = owner <= -2
    by_rule |= removed  # a removed triangle claims only the cells it owns by the rule
    tri = np.where(removed, -2 - owner, owner)
    seen = np.zeros(mesh.n_triangles, dtype=bool)
    seen[tri[tri >= 0]] = True
    used = np.flatnonzero(seen)
    good = np.zeros(mesh.n_triangles, dtype=bool)
    good[used] = certified_triangles(mesh.xy[mesh.triangles[used]], held, need, blockers)
    return ok | (by_rule & (tri >= 0) & good[np.maximum(tri, 0)])


def natural_cells_certified(
    mesh: LiftedMesh | None,
    held: Region,
    owner: np.ndarray,
    scanned: tuple[int, ...],
    *,
    local_grid: tuple[float, float, float, float],
    hull: tuple[np.ndarray, np.ndarray],
    need: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`certified_cells` for natural-neighbour values (Sibson or Laplace): a cell
    needs, besides its owner, every triangle its value rests on certified (its cavity
    and the triangles across the cavity's boundary, see
    :func:`tin.interpolate._natural.support_triangles`), and the cavity's hull edges on the
    global hull. The local cavity is then the global one, and the value the same bits.
    """
    ok = certified_cells(mesh, held, owner, scanned, local_grid=local_grid, hull=hull, need=need)
    if mesh is None or not (owner >= 0).any():
        return ok
    from tin.interpolate.natural import support_certified, support_triangles

    left, top, xres, yres = local_grid
    grid = (left, top, xres, yres, scanned[0], scanned[1])
    used = support_triangles(mesh, owner, grid)
    good = np.zeros(mesh.n_triangles, dtype=bool)
    at = np.flatnonzero(used)
    good[at] = certified_triangles(mesh.xy[mesh.triangles[at]], held, need)
    hull_ok = np.zeros(mesh.triangles.shape, dtype=bool)
    for t, k in zip(*np.nonzero((mesh.neighbors < 0) & used[:, None]), strict=True):
        a, b = mesh.triangles[t, (k + 1) % 3], mesh.triangles[t, (k + 2) % 3]
        hull_ok[t, k] = _on_global_hull(mesh.local_x, mesh.local_y, a, b, hull[0], hull[1])
    rests = support_certified(mesh, owner, grid, good, hull_ok)
    return ok & (rests | (owner < 0))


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


@dataclass(frozen=True)
class HullEdges:
    """The hull edges ``a -> b`` (the triangulation on their left) of a tile's *whole*
    triangulation: ``xy`` (k, 2, 2) in input coordinates, ``local`` (k, 2, 2) in the
    run's frame. For a mesh clipped by a boundary or holes, its open edges are those
    and the cut edges, which :func:`stars_certified` must not take for hull edges."""

    xy: np.ndarray
    local: np.ndarray

    @classmethod
    def of(cls, xy: np.ndarray, triangles: np.ndarray, neighbors: np.ndarray,
           frame: tuple[float, float, float, float]) -> HullEdges:  # fmt: skip
        """The edges without a neighbour of ``triangles`` (CCW) over the vertices ``xy``
        (input coordinates), going local in ``frame`` (a LocalFrame) as a mesh does."""
        t, k = np.nonzero(np.asarray(neighbors) < 0)
        tri = np.asarray(triangles)
        ends = np.stack([tri[t, (k + 1) % 3], tri[t, (k + 2) % 3]], axis=1)
        pts = np.asarray(xy, dtype=np.float64)[ends].reshape(-1, 2, 2)
        ox, oy, s = frame[0], frame[1], frame[2]
        local = np.stack([(pts[:, :, 0] - ox) * s, (pts[:, :, 1] - oy) * s], axis=2)
        return cls(pts, local)

    @classmethod
    def of_mesh(cls, mesh: LiftedMesh) -> HullEdges:
        """The open edges of ``mesh`` (its whole triangulation: not clipped)."""
        return cls.of(mesh.xy, mesh.triangles, mesh.neighbors, mesh.frame)

    def on_global_hull(self, k: int, hull: tuple[np.ndarray, np.ndarray]) -> bool:
        """Whether edge ``k`` lies on the hull of all points (CCW corners ``hull``)."""
        e = self.local[k]
        return bool(_on_global_hull(e[:, 0], e[:, 1], 0, 1, hull[0], hull[1]))


def stars_certified(
    mesh: LiftedMesh,
    in_core: np.ndarray,
    held: Region,
    *,
    hull: tuple[np.ndarray, np.ndarray],
    need: np.ndarray | None = None,
    blockers: Blockers | None = None,
    unsure: np.ndarray | None = None,
    outline: tuple[HullEdges, np.ndarray] | None = None,
) -> bool:
    """Whether the tile's star of every vertex flagged ``in_core`` is its global star.

    It is when every triangle around such a vertex is certified (so a global triangle)
    and every hull edge of the tile's triangulation at such a vertex is an edge of the
    global hull: the triangles around the vertex then close a full cycle, or run from one
    global hull edge to the other, exactly as in the global triangulation.

    A constrained tile (``blockers``: see :func:`certified_triangles`) gives its kept
    triangles as ``mesh``, ``unsure`` (per triangle: a vertex of unknown height, never
    certified) and ``outline``: the hull edges of its whole triangulation with which of
    them have an end in the core. Its kept star of a core vertex is then the global one:
    every direction from the vertex that the global triangulation covers the tile's
    covers too, and a triangle there is kept in both or in neither (kept or removed by
    the side of the rings it lies on, see :mod:`tin.tiling.constrained`).
    """
    tri = mesh.triangles
    touches = np.asarray(in_core[tri].any(axis=1), dtype=bool)
    used = np.flatnonzero(touches)
    if unsure is not None and unsure[used].any():
        return False
    if used.size and not certified_triangles(mesh.xy[tri[used]], held, need, blockers).all():
        return False
    if outline is None:
        edges = HullEdges.of_mesh(mesh)
        t, k = np.nonzero(mesh.neighbors < 0)
        a, b = tri[t, (k + 1) % 3], tri[t, (k + 2) % 3]
        at_core = in_core[a] | in_core[b]
    else:
        edges, at_core = outline
    return all(edges.on_global_hull(int(k), hull) for k in np.flatnonzero(at_core))


def lowest_vertex_in(mesh: LiftedMesh, in_core: np.ndarray) -> np.ndarray:
    """Triangles whose lexicographically lowest vertex (by x, then y) is flagged
    ``in_core``: the triangles a tile writes, so that each global triangle is written by
    exactly one tile."""
    tri = mesh.triangles
    x, y = mesh.xy[:, 0], mesh.xy[:, 1]
    lowest = tri[:, 0].copy()
    for k in (1, 2):
        v = tri[:, k]
        lower = (x[v] < x[lowest]) | ((x[v] == x[lowest]) & (y[v] < y[lowest]))
        lowest = np.where(lower, v, lowest)
    return np.flatnonzero(in_core[lowest])

"""A lake's level without a ``z`` in a tiled run: the lowest height of the points' TIN on
its shoreline, found before the tiles from the points along the shoreline only.

The in-memory level is the minimum, over every pair (shoreline segment, triangle of the
TIN of all the points) whose closed sets meet, of a height that depends on that segment
and that triangle alone (:mod:`tin.surface.shoreline`). The shoreline's segments are
taken in chunks; a chunk holds the points of the bins along its segments (a
:class:`~tin.tiling.certify.Region` of whole bins) and builds their TIN in the frame of
all the points, as the in-memory run does. The chunk's minimum is the global one when

* every segment meets a triangle of the chunk's TIN,
* every triangle that meets a segment is certified (:func:`certified_triangles`: a
  triangle of the global TIN),
* and every hull edge of the chunk's TIN that meets a segment lies on the hull of all
  the points.

Then the chunk's triangles meeting a segment are exactly the global ones: a point ``x``
of a segment lies in the chunk's hull (the segment cannot leave it across an edge of the
global hull, and the shoreline lies in that hull), and the chunk's triangles around
``x``, all global, are all the global triangles around it (one holding it inside, the two
sides of an edge, or the whole star of a vertex, closed or from one global hull edge to
the other). Otherwise the chunk holds more bins: those the uncertified circumdisks may
meet (the nearest first), or the ring of bins around it; at the latest it holds every
point, whose TIN is the global one. The level is the minimum over the chunks: the same
float as the in-memory run's, ties included (a term is a min over every triangle around
a point, never the one a walk finds).
"""

from __future__ import annotations

import math

import numpy as np

from tin.errors import DegenerateInputError
from tin.io.vectors import Polygon
from tin.mesh.frame import LocalFrame
from tin.predicates import orient2d
from tin.raster.raster import BoundingBox
from tin.surface.model import TIN
from tin.surface.shoreline import ShoreSegments, ShoreTouch, lowest_on_segments, ring_segments
from tin.tiling.certify import BinGrid, Region, certified_triangles
from tin.tiling.task import PointSource

__all__ = ["LakeLevels"]

_CHUNK_BINS = 256  # bins a chunk of shoreline starts with, at most (more when one segment needs it)


class LakeLevels:
    """``levels(i, lake)``: the level of a lake without ``z`` from the run's points
    (``source`` reads a region, ``bins`` says where the points are, ``frame`` is the
    frame of the TIN of all the points, ``hull`` their CCW hull in its local coordinates,
    ``total`` their number). ``chunks`` and ``attempts`` count the work done."""

    def __init__(
        self,
        source: PointSource,
        bins: BinGrid,
        frame: LocalFrame,
        hull: tuple[np.ndarray, np.ndarray],
        policy: str,
        total: int,
    ) -> None:
        self.source, self.bins, self.frame, self.hull = source, bins, frame, hull
        self.policy, self.total = policy, total
        self.chunks = 0
        self.attempts = 0

    def __call__(self, i: int, lake: Polygon) -> float:
        segments = ring_segments(lake.rings)
        level = math.inf
        for rows, mask in _chunks(segments, self.bins):
            level = min(level, self._chunk(segments.take(rows), mask))
            self.chunks += 1
        if not math.isfinite(level):
            raise ValueError(f"lakes[{i}]: no triangle of the points' TIN meets its shoreline")
        return level

    def _chunk(self, segments: ShoreSegments, extra: np.ndarray) -> float:
        grid = self.bins
        p = segments.p[0]
        held = Region(BoundingBox(p[0], p[1], p[0], p[1]), grid, extra.copy())
        reach = 2
        while True:
            self.attempts += 1
            points = self.source.read_region(held)
            holds_all = points.shape[0] >= self.total
            base = None
            if points.shape[0] >= 3:
                try:
                    base = TIN.from_points(points, frame=self.frame, duplicate_policy=self.policy)
                except DegenerateInputError:
                    base = None
            need = np.zeros(grid.counts.shape, dtype=bool)
            if base is not None:
                touch = lowest_on_segments(base.mesh, segments)
                if holds_all or self._global(base, touch, held, need):
                    return touch.level
            elif holds_all:
                return math.inf
            new = need & ~held.extra
            if new.any():
                new, reach = _nearest(held, new, reach)
            else:
                new = _ring_around(held.extra, grid.counts)
            held.extra |= new

    def _global(self, base: TIN, touch: ShoreTouch, held: Region, need: np.ndarray) -> bool:
        """Whether the chunk's triangles meeting a segment are the global ones."""
        if not touch.segments.all():
            return False
        mesh = base.mesh
        used = np.flatnonzero(touch.triangles)
        ok = certified_triangles(mesh.xy[mesh.triangles[used]], held, need)
        if not ok.all():
            return False
        hx, hy = self.hull
        for t, k in zip(*np.nonzero(touch.hull_edges), strict=True):
            a, b = mesh.triangles[t, (k + 1) % 3], mesh.triangles[t, (k + 2) % 3]
            if not _on_hull(mesh.local_x, mesh.local_y, int(a), int(b), hx, hy):
                return False
        return True


def _on_hull(x: np.ndarray, y: np.ndarray, a: int, b: int, hx: np.ndarray, hy: np.ndarray) -> bool:
    """Whether the edge ``a -> b`` (the TIN's triangles on its left) lies on the hull of
    all the points: no corner of that CCW hull strictly on its right (exact)."""
    return all(orient2d(x[a], y[a], x[b], y[b], hx[k], hy[k]) >= 0.0 for k in range(hx.shape[0]))


def _segment_bins(p: np.ndarray, q: np.ndarray, grid: BinGrid) -> set[tuple[int, int]]:
    """Bins (indices into ``grid.counts``) along the segment ``p -> q`` and around them:
    a start, the certificate decides."""
    n = int(math.ceil(float(np.hypot(*(q - p))) / (0.5 * grid.size))) + 1
    t = np.linspace(0.0, 1.0, n + 1)
    xs, ys = p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])
    cols = np.floor((xs - grid.x0) / grid.size).astype(np.int64) - grid.col0
    rows = np.floor((ys - grid.y0) / grid.size).astype(np.int64) - grid.row0
    ncols, nrows = grid.counts.shape
    out: set[tuple[int, int]] = set()
    for c, r in zip(cols.tolist(), rows.tolist(), strict=True):
        for dc in (-1, 0, 1):
            for dr in (-1, 0, 1):
                if 0 <= c + dc < ncols and 0 <= r + dr < nrows:
                    out.add((c + dc, r + dr))
    return out


def _chunks(segments: ShoreSegments, grid: BinGrid) -> list[tuple[np.ndarray, np.ndarray]]:
    """Runs of consecutive segments whose bins number at most :data:`_CHUNK_BINS` (a
    longer segment alone), each with its bins as a mask like ``grid.counts``."""
    out: list[tuple[np.ndarray, np.ndarray]] = []
    rows: list[int] = []
    bins: set[tuple[int, int]] = set()
    for k in range(len(segments)):
        mine = _segment_bins(segments.p[k], segments.q[k], grid)
        if rows and len(bins | mine) > _CHUNK_BINS:
            out.append((np.array(rows), _mask(bins, grid)))
            rows, bins = [], set()
        rows.append(k)
        bins |= mine
    if rows:
        out.append((np.array(rows), _mask(bins, grid)))
    return out


def _mask(bins: set[tuple[int, int]], grid: BinGrid) -> np.ndarray:
    mask = np.zeros(grid.counts.shape, dtype=bool)
    if bins:
        cc, rr = zip(*bins, strict=True)
        mask[list(cc), list(rr)] = True
    return mask & (grid.counts > 0)


def _ring_around(extra: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The non-empty bins next to those of ``extra`` (8-neighbours), widening until one is
    found; everything when nothing is held (or all the rest when nothing new is near)."""
    if not extra.any():
        return counts > 0
    grown = extra.copy()
    while True:
        wider = grown.copy()
        wider[1:, :] |= grown[:-1, :]
        wider[:-1, :] |= grown[1:, :]
        wider[:, 1:] |= wider[:, :-1].copy()
        wider[:, :-1] |= wider[:, 1:].copy()
        new = wider & ~extra & (counts > 0)
        if new.any() or wider.all():
            return new if new.any() else (counts > 0) & ~extra
        grown = wider


def _nearest(held: Region, new: np.ndarray, reach: int) -> tuple[np.ndarray, int]:
    """The bins of ``new`` within ``reach`` bins of the held ones, doubling ``reach`` until
    there are some (a sliver on the chunk's hull has a huge circumdisk: grow toward the
    points that break it, not to everything it meets)."""
    cc, rr = np.nonzero(held.extra)
    if cc.size == 0:
        return new, reach
    ncols, nrows = new.shape
    while True:
        near = np.zeros_like(new)
        c0, c1 = max(int(cc.min()) - reach, 0), min(int(cc.max()) + reach + 1, ncols)
        r0, r1 = max(int(rr.min()) - reach, 0), min(int(rr.max()) + reach + 1, nrows)
        near[c0:c1, r0:r1] = True
        if (new & near).any():
            return new & near, reach * 2
        reach *= 2

"""Tiled rasterization of points held in memory: many small TINs, one raster equal to a
global run (the in-memory face of :mod:`tin.tiling`; the proof is in
:mod:`tin.tiling.certify`).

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

from tin._checks import real_number
from tin.crs import as_crs
from tin.errors import DegenerateInputError
from tin.mesh.frame import LocalFrame, local_frame
from tin.raster.grid import Grid, resolution_pair
from tin.raster.raster import BoundingBox, Raster
from tin.surface.bands import DUPLICATE_POLICIES, RasterSpec
from tin.tiling.certify import BinGrid, Region, convex_hull
from tin.tiling.grid import TileGrid
from tin.tiling.task import TileContext, compute_tile
from tin.units import require_projected_points

__all__ = [
    "TILED_METHODS",
    "TileReport",
    "check_tileable",
    "first_buffer",
    "hull_in_frame",
    "rasterize_tiled",
]

TILED_METHODS = ("linear", "natural", "laplace")
"""The interpolation methods a tile can certify: a cell's value rests on triangles (its
own, or its natural-neighbour cavity). ``nearest`` and ``idw`` rest on the k nearest
vertices, which no certificate here bounds."""


def check_tileable(spec: RasterSpec, key: str = "method") -> None:
    """``ValueError`` naming ``key`` when tiles cannot certify ``spec.method``."""
    if not spec.point_band and spec.method not in TILED_METHODS:
        raise ValueError(
            f"{key} = {spec.method!r} cannot run in tiles (a tile cannot certify "
            f"{spec.method!r} values); use one of {TILED_METHODS}, or run in memory"
        )


_AUTO_SPACINGS = 4.0  # buffer="auto": this many mean point spacings
BINS_PER_TILE = 8  # bins of the run's BinGrid along a tile's side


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


class ArraySource:
    """The points of an in-memory run, found by region through a sort on x and a sort
    by bin of a :class:`BinGrid` anchored like the run's."""

    def __init__(self, xyz: np.ndarray, x0: float, y0: float, bin_size: float) -> None:
        self.xyz = xyz
        self.by_x = np.argsort(xyz[:, 0], kind="stable")
        self.x_sorted = xyz[self.by_x, 0]
        col = np.floor((xyz[:, 0] - x0) / bin_size).astype(np.int64)
        row = np.floor((xyz[:, 1] - y0) / bin_size).astype(np.int64)
        keys, self._counts = np.unique(np.column_stack([col, row]), axis=0, return_counts=True)
        self._keys = [(int(c), int(r)) for c, r in keys]
        order = np.lexsort((row, col))  # rows grouped by (col, row), as ``keys``
        starts = np.concatenate([[0], np.cumsum(self._counts)])
        self._rows = {k: order[starts[i] : starts[i + 1]] for i, k in enumerate(self._keys)}
        boxes = {}
        for key, rows in self._rows.items():
            x, y = xyz[rows, 0], xyz[rows, 1]
            boxes[key] = (float(x.min()), float(y.min()), float(x.max()), float(y.max()))
        self.grid = BinGrid.of(x0, y0, bin_size, ((c, r, int(n)) for (c, r), n in zip(
            self._keys, self._counts, strict=True)), boxes)  # fmt: skip

    def _in_box(self, box: BoundingBox) -> np.ndarray:
        lo = np.searchsorted(self.x_sorted, box.left, side="left")
        hi = np.searchsorted(self.x_sorted, box.right, side="right")
        rows = self.by_x[lo:hi]
        y = self.xyz[rows, 1]
        return rows[(y >= box.bottom) & (y <= box.top)]

    def read_region(self, region: Region) -> np.ndarray:
        """Points the region holds, in input order."""
        parts = [self._in_box(region.box)]
        parts += [self._rows[k] for k in region.extra_bins() if k in self._rows]
        return self.xyz[np.unique(np.concatenate(parts))]


def first_buffer(buffer: Any, data: BoundingBox, n: int) -> float:
    """The first buffer in CRS units: ``"auto"`` is a few mean point spacings,
    ``sqrt(area / n)`` over the points' bounding box."""
    if isinstance(buffer, str):
        if buffer != "auto":
            raise ValueError(f"buffer must be a length or 'auto', got {buffer!r}")
        area = (data.right - data.left) * (data.top - data.bottom)
        return _AUTO_SPACINGS * math.sqrt(area / n)
    return real_number("buffer", buffer, positive=True)


def hull_in_frame(xy: np.ndarray, frame: LocalFrame) -> tuple[np.ndarray, np.ndarray]:
    """The CCW convex hull of the points ``xy`` (n, 2), in the frame's local coordinates
    (the scan's arithmetic); DegenerateInputError as :func:`tin.triangulate` when there is
    no triangle to make."""
    lx = (xy[:, 0] - frame.origin_x) * frame.xy_scale
    ly = (xy[:, 1] - frame.origin_y) * frame.xy_scale
    hull = convex_hull(lx, ly)
    if hull.size < 3:
        raise DegenerateInputError(
            "need at least 3 distinct points that are not all collinear; no triangle can be formed"
        )
    return np.ascontiguousarray(lx[hull]), np.ascontiguousarray(ly[hull])


def _as_xyz(xyz: Any) -> np.ndarray:
    arr = np.asarray(xyz, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"xyz must have shape (n, 3); got {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError(f"row {int(np.flatnonzero(bad)[0])} of xyz is not finite")
    return np.ascontiguousarray(arr)


def check_duplicate_policy(duplicate_policy: str) -> None:
    """ValueError unless ``duplicate_policy`` is one of :data:`DUPLICATE_POLICIES`."""
    if duplicate_policy not in DUPLICATE_POLICIES:
        raise ValueError(
            f"duplicate_policy must be one of {DUPLICATE_POLICIES}, got {duplicate_policy!r}"
        )


def _context(
    points: np.ndarray,
    resolution: Any,
    bounds: Any,
    tile_size: Any,
    origin: tuple[float, float] | None,
    spec: RasterSpec,
    duplicate_policy: str,
    certify: bool,
) -> tuple[TileContext, ArraySource, BoundingBox]:
    """Check the run's arguments; what its tiles share, where they read their points
    and the points' bounding box."""
    check_duplicate_policy(duplicate_policy)
    if spec.max_edge == "auto":
        raise ValueError('max_edge="auto" needs the whole TIN: give a length in CRS units')
    max_edge = spec.max_edge_length(lambda: None)
    xres, yres = resolution_pair(resolution)
    grid = Grid.of(bounds, points[:, :2], xres, yres).bounds
    tiles = TileGrid.checked(grid, xres, yres, tile_size)
    frame = local_frame(points[:, :2], points[:, 2], origin)
    hull_x, hull_y = hull_in_frame(points[:, :2], frame)
    lo, hi = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    box = BoundingBox(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    side = min(tiles.tile_cols * xres, tiles.tile_rows * yres) / BINS_PER_TILE
    source = ArraySource(points, math.floor(box.left), math.floor(box.bottom), side)
    ctx = TileContext(
        tiles, frame, source.grid, hull_x, hull_y, (spec,), max_edge, duplicate_policy,
        points.shape[0], certify,
    )  # fmt: skip
    return ctx, source, box


def rasterize_tiled(
    xyz: Any,
    resolution: float | tuple[float, float],
    *,
    tile_size: float,
    buffer: float | str = "auto",
    bounds: tuple[float, float, float, float] | None = None,
    crs: Any = None,
    origin: tuple[float, float] | None = None,
    duplicate_policy: str = "first",
    certify: bool = True,
    spec: RasterSpec | None = None,
    **options: Any,
) -> tuple[Raster, TileReport]:
    """Rasterize the TIN of ``xyz`` (n, 3) tile by tile, certified equal to one global run.

    The result is bit-identical to ``TIN.from_points(xyz, origin=origin,
    duplicate_policy=...).rasterize(resolution, bounds=bounds, spec=spec, **options)``
    (see :mod:`tin.tiling.certify` for why), while each TIN holds only a tile's points.

    Parameters
    ----------
    xyz : array-like (n, 3)
        Points in CRS units (x, y, z).
    resolution, bounds, spec, options :
        As in :meth:`tin.TIN.rasterize`; the grid is the same. ``max_edge`` is a length
        (``"auto"`` needs the whole TIN), and ``method`` is ``"linear"``, ``"natural"``
        or ``"laplace"`` (tiles cannot certify ``"nearest"`` and ``"idw"``).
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
        As in :class:`tin.TIN` (every XY duplicate of a point lands in the same tiles, in
        input order, so the choice is the global one).
    certify : bool
        False makes each tile trust its first buffer (no certificate, no growth): only
        for showing what certification prevents, as the tests do.

    Returns
    -------
    (Raster, TileReport)
    """
    started = time.perf_counter()
    spec = RasterSpec.of(spec, **options)
    check_tileable(spec)
    points = _as_xyz(xyz)
    require_projected_points(as_crs(crs), spec.band, points[:, :2])  # no slope of degrees
    ctx, source, box = _context(
        points, resolution, bounds, tile_size, origin, spec, duplicate_policy, certify
    )
    tiles = ctx.tiles
    first = first_buffer(buffer, box, points.shape[0])
    out = np.full((tiles.nrows, tiles.ncols), np.nan)
    count = grown = attempts = most = 0
    widest = first
    for _key, window in tiles.windows():
        tile = compute_tile(ctx, source, window, first)
        r0, c0, rows, cols = window
        out[r0 : r0 + rows, c0 : c0 + cols] = tile.values[0]
        count += 1
        grown += tile.growth_steps > 0
        attempts += tile.attempts
        widest, most = max(widest, tile.buffer), max(most, tile.most_points)
    data = np.where(np.isnan(out), spec.nodata, out)
    raster = Raster(
        data, tiles.output.transform, crs=crs, nodata=spec.nodata, band=spec.band,
        units=spec.unit,
    )  # fmt: skip
    report = TileReport(count, grown, attempts, first, widest, most, time.perf_counter() - started)
    return raster, report

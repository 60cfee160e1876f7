"""A DEM (a GeoTIFF path or a :class:`tin.Raster`) as a TIN of its cell centres
(:meth:`tin.TIN.from_raster`).

Nodata cells are left out, and their holes stay holes: no triangle of the TIN holds a
nodata cell centre, on its edges included. Without ``max_error`` the TIN is the Delaunay
triangulation of the valid cells, less the triangles over a nodata centre. With
``max_error`` it is simplified as it is built, on the grid (:mod:`tin.delaunay.greedy`,
the heightmap case of hmm and pydelatin), never triangulating every cell first: from the
corners of the convex hull of the valid cells, each new triangle scanned over its cells;
a triangle over a nodata centre that still holds a valid cell (not a vertex) is split
first, at its worst valid cell, and those left at the end hold no valid cell but their
vertices, and are dropped. The bound is certified at every valid cell the TIN covers
(see :mod:`tin.surface.simplify`).

Valid cells that no triangle free of nodata can reach (a lone cell, a one-cell line
between nodata) are in no triangle, so not in the TIN. If ``max_triangles`` or
``max_vertices`` stops the simplification while a triangle over nodata still holds
valid cells, those cells are not covered and the certified ``max_error`` is inf.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tin.mesh.frame import LocalFrame, local_frame
from tin.raster.raster import Raster

if TYPE_CHECKING:
    from tin.delaunay import Triangulation
    from tin.surface.model import TIN
    from tin.surface.simplify import Simplification

__all__ = ["clipped_tin", "dem_grid", "dem_triangulation", "full_triangles_over_nodata"]


def dem_grid(source: str | os.PathLike[str] | Raster, crs: Any = None) -> Raster:
    """``source`` as a :class:`Raster` with NaN for nodata: a Raster as it is (its
    nodata cells made NaN), or a DEM file read with :func:`tin.io.read_raster_points`
    (its checks and errors) and put back on its grid."""
    if isinstance(source, Raster):
        # NaN nodata: the data already is (read only from here on, so not copied)
        data = source.data
        if not np.isnan(source.nodata):
            data = np.where(source.valid, data, np.nan)
        return Raster(data, source.transform, crs=source.crs if crs is None else crs)
    if not isinstance(source, (str, os.PathLike)):
        raise TypeError(f"source must be a DEM path or a tin.Raster, got {type(source).__name__}")
    from affine import Affine

    from tin.io.raster_points import read_raster_points

    cloud = read_raster_points(Path(source), crs=crs)
    g = cloud.grid
    assert g is not None  # no crs_out: the reader keeps the source grid
    data = np.full((g.height, g.width), np.nan)
    xyz = cloud.xyz
    col = np.floor((xyz[:, 0] - g.left) / g.xres).astype(np.int64)
    row = np.floor((g.top - xyz[:, 1]) / g.yres).astype(np.int64)
    data[row, col] = xyz[:, 2]
    return Raster(data, Affine(g.xres, 0.0, g.left, 0.0, -g.yres, g.top), crs=cloud.crs)


def _grid_frame(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> LocalFrame:
    """:func:`local_frame` of every cell centre (x per column, y per row) and ``z``, from
    the four corner centres and the extremes of z (the frame reads only the extremes of
    x and y and the largest ``|z|``)."""
    xs = np.array([x.min(), x.max()])
    ys = np.array([y.min(), y.max()])
    return local_frame(np.column_stack([np.repeat(xs, 2), np.tile(ys, 2)]), [z.min(), z.max()])


def _hull_candidates(valid: np.ndarray) -> np.ndarray:
    """Flat cell ids of each row's first and last valid cell (the hull's corners are
    among them)."""
    rows = np.flatnonzero(valid.any(axis=1))
    ncols = valid.shape[1]
    first = valid[rows].argmax(axis=1)
    last = ncols - 1 - valid[rows, ::-1].argmax(axis=1)
    return np.unique(np.concatenate([rows * ncols + first, rows * ncols + last]))


def _convex_ring(xy: np.ndarray) -> np.ndarray:
    """Rows of ``xy`` on its convex hull, CCW (monotone chain; collinear ones kept, the
    exact corner test comes after)."""
    from tin.predicates import orient2d

    order = np.lexsort((xy[:, 1], xy[:, 0]))

    def chain(idx: np.ndarray) -> list[int]:
        out: list[int] = []
        for i in idx:
            while len(out) >= 2:
                a, b = xy[out[-2]], xy[out[-1]]
                if orient2d(a[0], a[1], b[0], b[1], xy[i, 0], xy[i, 1]) < 0.0:
                    out.pop()
                else:
                    break
            out.append(int(i))
        return out

    lower = chain(order)
    upper = chain(order[::-1])
    ring = lower[:-1] + upper[:-1]
    return np.array(list(dict.fromkeys(ring)), np.int32)


def dem_triangulation(
    grid: Raster,
    max_error: float,
    max_triangles: int | None = None,
    max_vertices: int | None = None,
) -> tuple[Triangulation, np.ndarray, LocalFrame, Simplification, np.ndarray | None]:
    """The simplified TIN of :meth:`tin.TIN.from_raster` as pieces: the triangulation of
    the kept cell centres, their z, the frame (of all valid cells), the record and the
    triangles to keep (None: all; else those not over a nodata centre)."""
    from tin.delaunay.greedy import (
        exact_grid_centres,
        greedy_grid_triangulation,
        grid_triangles_over_nodata,
        hull_corners,
    )
    from tin.errors import DegenerateInputError
    from tin.surface.simplify import Simplification, check_limits

    valid = ~np.isnan(grid.data)
    n_valid = int(valid.sum())
    if n_valid < 3:
        raise DegenerateInputError(f"the DEM has {n_valid} valid cell(s); a TIN needs at least 3")
    rows, cols = grid.shape
    x, y = grid.cell_centers()
    z = grid.data.ravel()
    exact = exact_grid_centres(x, y)
    if n_valid == rows * cols:
        if rows < 2 or cols < 2:
            raise DegenerateInputError(
                f"the DEM is {rows} x {cols} cells: its cell centres are collinear"
            )
        frame = _grid_frame(x, y, z)
        corners = None
        n_corners = 4
    else:
        ids = np.flatnonzero(valid.ravel())
        r, c = np.divmod(ids, cols)
        vxy = np.column_stack([x[c], y[r]])
        frame = local_frame(vxy, z[ids])
        cand = np.searchsorted(ids, _hull_candidates(valid))
        ring = cand[_convex_ring(vxy[cand])]
        corners = ids[hull_corners(vxy, ring)]
        if corners.size < 3:
            raise DegenerateInputError("the valid cells of the DEM are collinear")
        # the lexicographically highest valid cell (largest y, then x) goes first: the
        # last valid cell of the first row that has one
        p0 = ids[np.searchsorted(r, r[0], side="right") - 1]
        corners = np.roll(corners, -int(np.flatnonzero(corners == p0)[0]))
        n_corners = corners.size
    error, triangles, vertices = check_limits(max_error, max_triangles, max_vertices, n_corners)
    result = greedy_grid_triangulation(
        x,
        y,
        z if frame.z_scale == 1.0 else z * frame.z_scale,
        error * frame.z_scale,
        triangles,
        vertices,
        corners=corners,
        exact=exact,
    )
    region = None
    if corners is not None:
        cells = result.kept[np.asarray(result.triangulation.triangles)]
        over = grid_triangles_over_nodata(x, y, z, cells, exact)
        if over.any():
            region = ~over
    record = Simplification(result.error / frame.z_scale, error, result.stopped_by, n_valid)
    return result.triangulation, z[result.kept], frame, record, region


def full_triangles_over_nodata(grid: Raster, triangulation: Triangulation) -> np.ndarray | None:
    """For the Delaunay triangulation of the valid cell centres of ``grid`` (in row-major
    order, as :meth:`tin.TIN.from_raster` builds it): which triangles to keep (those
    over no nodata centre), or None if there is no nodata."""
    from tin.delaunay.greedy import exact_grid_centres, grid_triangles_over_nodata

    valid = ~np.isnan(grid.data)
    if valid.all():
        return None
    x, y = grid.cell_centers()
    ids = np.flatnonzero(valid.ravel())
    cells = ids[np.asarray(triangulation.triangles)]
    over = grid_triangles_over_nodata(x, y, grid.data.ravel(), cells, exact_grid_centres(x, y))
    return ~over if over.any() else None


def clipped_tin(
    cls: type[TIN],
    triangulation: Triangulation,
    z: np.ndarray,
    region: np.ndarray,
    crs: Any,
    frame: LocalFrame | None,
) -> TIN:
    """The TIN of ``triangulation`` with only the triangles of ``region`` (a mesh with
    holes: its locate walks the whole triangulation, as a clipped constrained TIN's)."""
    from tin.errors import DegenerateInputError
    from tin.surface.constraints import Clipped, ConstrainedMesh

    if not region.any():
        raise DegenerateInputError("every triangle of the DEM's valid cells holds a nodata cell")
    clipped = Clipped(triangulation, region)
    tin = cls(clipped, z, crs=crs, frame=frame)  # type: ignore[arg-type]  # what TIN reads
    m = tin.mesh
    mesh = ConstrainedMesh(m.xy, m.z, m.triangles, m.neighbors, m.frame)
    locator = (
        triangulation.points,
        triangulation.triangles,
        triangulation.neighbors,
        clipped.full_to_kept,
    )
    mesh.attach(np.zeros(m.triangles.shape, dtype=bool), locator)
    tin.mesh = mesh
    tin.triangles, tin.neighbors = mesh.triangles, mesh.neighbors
    tin.triangulation = triangulation
    # the point bands bin the cells the TIN holds: its vertices
    rows = tin.vertex_rows
    points = np.asarray(triangulation.points)
    tin._input_xy = np.ascontiguousarray(points[rows])
    tin._input_z = np.ascontiguousarray(np.asarray(z, dtype=np.float64)[rows])
    return tin

"""A DEM (a GeoTIFF path or a :class:`tin.Raster`) as a TIN of its cell centres
(:meth:`tin.TIN.from_raster`).

Nodata cells are left out. With ``max_error`` the TIN is simplified as it is built
(:mod:`tin.delaunay.greedy`), never triangulating every cell first: a grid without nodata
is scanned cell by cell on the grid (the heightmap case of hmm and pydelatin); one with
nodata runs the point kernel on the valid cells, from the corners of their convex hull
(found from each row's first and last valid cells). Either way the bound is certified
at every valid cell (see :mod:`tin.surface.simplify`).

Limitation: the TIN covers the convex hull of the valid cells, so triangles may span a
nodata hole or notch (every valid cell is still within the bound; the hole's area is
not). Rasterize with ``max_edge`` to keep such triangles out of rasters.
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
    from tin.surface.simplify import Simplification

__all__ = ["dem_grid", "dem_triangulation"]


def dem_grid(source: str | os.PathLike[str] | Raster, crs: Any = None) -> Raster:
    """``source`` as a :class:`Raster` with NaN for nodata: a Raster as it is (its
    nodata cells made NaN), or a DEM file read with :func:`tin.io.read_raster_points`
    (its checks and errors) and put back on its grid."""
    if isinstance(source, Raster):
        data = np.where(source.valid, source.data, np.nan)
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


def _grid_centres(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(rows * cols, 2): the centres of every cell in row-major order (x per column, y
    per row)."""
    out = np.empty((y.size, x.size, 2), np.float64)
    out[:, :, 0] = x[None, :]
    out[:, :, 1] = y[:, None]
    return out.reshape(-1, 2)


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
) -> tuple[Triangulation, np.ndarray, LocalFrame, Simplification]:
    """The simplified TIN of :meth:`tin.TIN.from_raster` as pieces: the triangulation of
    the kept cell centres, their z, the frame (of all valid cells) and the record."""
    from tin.delaunay.greedy import (
        exact_grid_centres,
        greedy_grid_triangulation,
        greedy_triangulation,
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
    if n_valid == rows * cols:
        if rows < 2 or cols < 2:
            raise DegenerateInputError(
                f"the DEM is {rows} x {cols} cells: its cell centres are collinear"
            )
        xy = _grid_centres(x, y)
        z = grid.data.ravel()
        frame = _grid_frame(x, y, z)
        error, triangles, vertices = check_limits(max_error, max_triangles, max_vertices, 4)
        result = greedy_grid_triangulation(
            xy,
            z * frame.z_scale,
            cols,
            error * frame.z_scale,
            triangles,
            vertices,
            exact=exact_grid_centres(x, y),
        )
    else:
        ids = np.flatnonzero(valid.ravel())
        r, c = np.divmod(ids, cols)
        xy = np.column_stack([x[c], y[r]])
        z = grid.data.ravel()[ids]
        frame = local_frame(xy, z)
        cand = np.searchsorted(ids, _hull_candidates(valid))
        ring = cand[_convex_ring(xy[cand])]
        corners = hull_corners(xy, ring)
        if corners.size < 3:
            raise DegenerateInputError("the valid cells of the DEM are collinear")
        error, triangles, vertices = check_limits(
            max_error, max_triangles, max_vertices, corners.size
        )
        s = frame.xy_scale
        local = (
            (xy[:, 0] - frame.origin_x) * s,
            (xy[:, 1] - frame.origin_y) * s,
            z * frame.z_scale,
        )
        result = greedy_triangulation(
            xy, local, corners, error * frame.z_scale, triangles, vertices
        )
    record = Simplification(result.error / frame.z_scale, error, result.stopped_by, n_valid)
    return result.triangulation, z[result.kept], frame, record

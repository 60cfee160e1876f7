"""The cells of one raster band: what :meth:`tin.TIN.rasterize`, ``write_raster`` and a
tile of a tiled run compute on a window of a grid.

:func:`band_cells` is the one place that turns a :class:`~tin.surface.bands.RasterSpec`
into cell values: the exact scan of the mesh (:meth:`tin.mesh.LiftedMesh.scan`), the
interpolation method on the cells the scan gave a triangle, and the derived bands from
facet or Horn gradients; or, for the point bands, the points binned per cell. Values on
a window are bit-identical to the same cells of the whole grid (Horn's method reads a
ring of one cell around the window).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from tin.raster import terrain
from tin.raster.grid import Window

if TYPE_CHECKING:
    from tin.mesh.lifted import LiftedMesh
    from tin.raster.grid import Grid
    from tin.surface.bands import RasterSpec

__all__ = ["BandCells", "band_cells", "band_values", "no_cells"]


class BandCells(NamedTuple):
    """A band on a window: ``values`` (rows, cols of the window; NaN for no data), the
    ``owner`` of every *scanned* cell (-1 none, ``-2 - t`` triangle ``t`` removed by
    ``max_edge``; -1 everywhere for a point band) and the ``scanned`` window: the window
    itself, or for Horn's method the window and a ring of one cell, clipped to the grid."""

    values: np.ndarray
    owner: np.ndarray
    scanned: Window


def band_cells(
    mesh: LiftedMesh | None,
    spec: RasterSpec,
    grid: Grid,
    window: tuple[int, int, int, int],
    max_edge: float | None,
    points: tuple[np.ndarray, np.ndarray] | None = None,
) -> BandCells:
    """The band of ``spec`` on ``window`` of ``grid``; ``max_edge`` is the resolved
    length (CRS units) or None. A point band bins ``points`` = ``(xy, z)``, the input
    rows (duplicates included); without a mesh, a surface band is :func:`no_cells`."""
    window = Window(*window)
    if spec.point_band:
        if points is None:
            raise ValueError(f"band {spec.band!r} needs the input points")
        from tin.analysis.binning import point_band_cells

        values = point_band_cells(points[0], points[1], grid, window, spec.band)
        return BandCells(values, np.full(values.shape, -1, dtype=np.int32), window)
    if mesh is None:
        return no_cells(spec, grid, window)
    scanned = grid.ring(window) if spec.horn else window
    owner, elevation = mesh.scan(grid, scanned, mesh.keep(max_edge))
    if spec.method != "linear":
        elevation = _interpolated(mesh, spec, grid, scanned, owner, elevation)
    if spec.band == "elevation":
        return BandCells(elevation, owner, scanned)
    gx, gy = _cell_gradients(mesh, spec, owner, elevation, grid)
    data = spec.from_gradient(gx, gy)
    r, c = window.row_off - scanned.row_off, window.col_off - scanned.col_off
    inner = data[r:, c:][: window.rows, : window.cols]
    return BandCells(np.ascontiguousarray(inner), owner, scanned)


def band_values(
    mesh: LiftedMesh | None,
    spec: RasterSpec,
    grid: Grid,
    window: tuple[int, int, int, int],
    max_edge: float | None,
    points: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """``band_cells(...).values``, the same bits, for callers that need no owners. The
    elevation by ``idw`` skips the exact scan: the cells inside the TIN are those of
    :func:`tin.mesh.footprint.footprint` (``owner >= 0`` of the scan, exactly, at a
    few ns per cell against the scan's 250) and IDW needs no triangle."""
    if mesh is not None and spec.method == "idw" and spec.band == "elevation":
        from tin.mesh.footprint import footprint

        window = Window(*window)
        inside = footprint(mesh, grid, window, mesh.keep(max_edge))
        return _idw_cells(mesh, spec, grid, window, inside)
    return band_cells(mesh, spec, grid, window, max_edge, points).values


def no_cells(spec: RasterSpec, grid: Grid, window: tuple[int, int, int, int]) -> BandCells:
    """What :func:`band_cells` gives where there is no mesh: NaN and no owner."""
    window = Window(*window)
    scanned = grid.ring(window) if spec.horn else window
    return BandCells(np.full(window[2:], np.nan), np.full(scanned[2:], -1, dtype=np.int32), scanned)


def _interpolated(
    mesh: LiftedMesh,
    spec: RasterSpec,
    grid: Grid,
    scanned: Window,
    owner: np.ndarray,
    linear: np.ndarray,
) -> np.ndarray:
    """The elevation of the scanned cells by ``spec.method`` (not linear), on the cells
    the scan gave a triangle; ``linear`` is the scan's elevation (z units)."""
    if spec.method in ("natural", "laplace"):
        from tin.interpolate.natural import natural_cells

        left, top, xres, yres = grid.local(mesh.frame)
        local = (left, top, xres, yres, scanned.row_off, scanned.col_off)
        return natural_cells(mesh, spec.method, owner, linear, local)
    if spec.method == "idw":
        return _idw_cells(mesh, spec, grid, scanned, owner >= 0)
    rows, cols, cx, cy = _centres(grid, scanned, owner >= 0)
    from tin.interpolate.linear import nearest

    out = np.full(owner.shape, np.nan)
    out[rows, cols] = nearest(mesh, cx, cy)
    return out


def _centres(
    grid: Grid, window: Window, inside: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rows, columns (of ``window``) and centres (CRS units) of the cells ``inside``."""
    rows, cols = np.nonzero(inside)
    b = grid.bounds
    cx = b.left + (cols + window.col_off + 0.5) * grid.xres
    cy = b.top - (rows + window.row_off + 0.5) * grid.yres
    return rows, cols, cx, cy


def _idw_cells(
    mesh: LiftedMesh, spec: RasterSpec, grid: Grid, window: Window, inside: np.ndarray
) -> np.ndarray:
    """IDW of the mesh's vertices at the centres of the cells ``inside`` (a bool mask of
    ``window``), NaN elsewhere."""
    from tin.interpolate.idw import mesh_idw

    rows, cols, cx, cy = _centres(grid, window, inside)
    out = np.full(inside.shape, np.nan)
    out[rows, cols] = mesh_idw(mesh, cx, cy, spec.idw)
    return out


def _cell_gradients(
    mesh: LiftedMesh, spec: RasterSpec, owner: np.ndarray, elevation: np.ndarray, grid: Grid
) -> tuple[np.ndarray, np.ndarray]:
    """Gradient per cell: the facet's under the centre (``"tin"``) or Horn's 3x3."""
    if spec.slope_method == "horn":
        return terrain.horn_gradient(elevation, grid.xres, grid.yres)
    fgx, fgy = mesh.gradients()
    has = owner >= 0  # -1: no triangle; -2 - t: triangle t removed by max_edge
    at = np.where(has, owner, 0)
    return np.where(has, fgx[at], np.nan), np.where(has, fgy[at], np.nan)

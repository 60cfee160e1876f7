"""Rasters that do not interpolate: per-cell statistics of points on a north-up grid.

:func:`bin_points` is the entry point (``TIN.rasterize(band=...)`` and ``tin.io`` gridding
are for the lead to wire to it). The kernel is :mod:`tin.analysis._binning`.

Conventions
-----------
* The grid is north-up: ``left`` and ``top`` are the outer edges (CRS units) of cell
  ``(0, 0)``, row 0 is the top row, ``xres`` and ``yres`` (> 0, CRS units) are the cell
  width and height; the grid spans ``[left, left + ncols * xres]`` by
  ``[top - nrows * yres, top]``.
* Cell ``(r, c)`` holds the points with ``xe[c] <= x < xe[c + 1]`` and
  ``ye[r + 1] < y <= ye[r]``, where ``xe[c] = left + c * xres`` and
  ``ye[r] = top - r * yres`` as float64 (one rounding for the product, one for the sum).
  Points exactly on the grid's right edge ``xe[ncols]`` go to the last column and those on
  its bottom edge ``ye[nrows]`` to the last row. This is exactly ``numpy.histogram2d`` on
  ``(x, -y)`` with the edges ``xe`` and ``-ye`` (which closes its last bins the same way),
  transposed. Points outside the grid are ignored.
* Bands: ``count`` (points per cell), ``density`` (``count / (xres * yres)``, points per
  square CRS unit), ``min``, ``max`` and ``mean`` of ``z`` (z units). Empty cells are 0 for
  ``count`` and ``density``, NaN for ``min``, ``max`` and ``mean``. ``mean`` is the sum of
  z in increasing order of z divided by the count: the same bits for the same points in
  any order (a tile of a tiled run reads them in another order than a file holds them).
* ``window=(row_off, col_off, rows, cols)`` computes only those cells of the grid; they
  equal the same cells of the whole grid exactly (the rule above is applied with the
  whole grid's edges). Each call is one pass over all the points: O(n) time, O(cells of
  the window) memory.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

import numpy as np

from tin._checks import real_number
from tin.analysis import _binning

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.raster.grid import Grid

__all__ = ["BANDS", "bin_points", "point_band_cells"]

BANDS: Final = ("count", "density", "min", "max", "mean")
"""The statistics :func:`bin_points` computes."""

_KIND: Final = {
    "count": _binning.COUNT,
    "density": _binning.COUNT,
    "min": _binning.MIN,
    "max": _binning.MAX,
    "mean": _binning.SUM,
}


def bin_points(
    x: ArrayLike,
    y: ArrayLike,
    z: ArrayLike | None = None,
    *,
    left: float,
    top: float,
    xres: float,
    yres: float,
    nrows: int,
    ncols: int,
    band: str,
    window: tuple[int, int, int, int] | None = None,
) -> np.ndarray:
    """Per-cell ``band`` of the points ``(x, y[, z])`` on a grid: (rows, cols) float64.

    ``x``, ``y`` (and ``z``, needed for ``min``, ``max`` and ``mean`` only) are arrays of
    one shape, finite; ``window`` is ``(row_off, col_off, rows, cols)`` inside the grid
    (default: the whole grid). The cell rule and the band values are in the module
    docstring. ``ValueError`` names the first bad argument.
    """
    if band not in BANDS:
        raise ValueError(f"band must be one of {', '.join(BANDS)}; got {band!r}")
    left = real_number("left", left)
    top = real_number("top", top)
    xres = real_number("xres", xres, positive=True)
    yres = real_number("yres", yres, positive=True)
    nrows = _count("nrows", nrows)
    ncols = _count("ncols", ncols)
    row_off, col_off, rows, cols = _window(window, nrows, ncols)
    xs, ys = _coordinates(x, y)
    kind = _KIND[band]
    zs = _values(z, xs.shape[0], band) if kind != _binning.COUNT else xs[:0]
    if kind == _binning.SUM:  # summed by increasing z: independent of the points' order
        order = np.argsort(zs, kind="stable")
        xs, ys, zs = xs[order], ys[order], zs[order]
    count = np.zeros((rows, cols))
    start = {_binning.MIN: np.inf, _binning.MAX: -np.inf}.get(kind, 0.0)
    out = np.full((rows, cols) if kind != _binning.COUNT else (0, 0), start)
    args = (left, top, xres, yres, nrows, ncols, row_off, col_off, kind, count, out)
    _binning.bin_stats(xs, ys, zs, *args)
    if band == "count":
        return count
    if band == "density":
        return count / (xres * yres)
    empty = count == 0
    if band == "mean":
        with np.errstate(invalid="ignore", divide="ignore"):
            out /= count
    out[empty] = np.nan
    return out


def point_band_cells(
    xy: np.ndarray, z: np.ndarray, grid: Grid, window: tuple[int, int, int, int], band: str
) -> np.ndarray:
    """One of :data:`BANDS` of the points ``(xy, z)`` (CRS and z units) on ``window =
    (row_off, col_off, rows, cols)`` of ``grid``: the statistic of the points in each
    cell, NaN for an empty cell's min, max or mean; equal to the same cells of the whole
    grid, so tiles and blocks of rows can compute it apart."""
    nrows, ncols = grid.shape
    return bin_points(
        xy[:, 0],
        xy[:, 1],
        z if band in ("min", "max", "mean") else None,
        left=grid.bounds.left,
        top=grid.bounds.top,
        xres=grid.xres,
        yres=grid.yres,
        nrows=nrows,
        ncols=ncols,
        band=band,
        window=window,
    )


def _count(name: str, value: object) -> int:
    """``value`` as a positive int, or ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _window(
    window: tuple[int, int, int, int] | None, nrows: int, ncols: int
) -> tuple[int, int, int, int]:
    """``window`` checked to lie inside the ``nrows`` x ``ncols`` grid."""
    if window is None:
        return 0, 0, nrows, ncols
    if len(window) != 4:
        raise ValueError(f"window must be (row_off, col_off, rows, cols), got {window!r}")
    row_off, col_off, rows, cols = window
    for name, value in (("row_off", row_off), ("col_off", col_off)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
            raise ValueError(f"window {name} must be an integer >= 0, got {value!r}")
    rows, cols = _count("window rows", rows), _count("window cols", cols)
    if row_off + rows > nrows or col_off + cols > ncols:
        raise ValueError(
            f"window {tuple(window)} reaches outside the {nrows} x {ncols} grid "
            f"(rows {row_off}..{row_off + rows - 1}, columns {col_off}..{col_off + cols - 1})"
        )
    return int(row_off), int(col_off), rows, cols


def _coordinates(x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``x`` and ``y`` as flat float64 arrays, checked for shape and finiteness."""
    xs = np.asarray(x, dtype=np.float64)
    ys = np.asarray(y, dtype=np.float64)
    if xs.shape != ys.shape:
        raise ValueError(f"x and y must have one shape, got {xs.shape} and {ys.shape}")
    xs, ys = np.ascontiguousarray(xs.ravel()), np.ascontiguousarray(ys.ravel())
    for name, values in (("x", xs), ("y", ys)):
        bad = np.count_nonzero(~np.isfinite(values))
        if bad:
            raise ValueError(f"{name} has {bad} non-finite values (NaN or inf)")
    return xs, ys


def _values(z: ArrayLike | None, n: int, band: str) -> np.ndarray:
    """``z`` as a flat float64 array of ``n`` finite values, for ``band``."""
    if z is None:
        raise ValueError(f"band {band!r} needs z")
    zs = np.ascontiguousarray(np.asarray(z, dtype=np.float64).ravel())
    if zs.shape[0] != n:
        raise ValueError(f"z must have one value per point ({n}), got {zs.shape[0]}")
    bad = np.count_nonzero(~np.isfinite(zs))
    if bad:
        raise ValueError(f"z has {bad} non-finite values (NaN or inf)")
    return zs

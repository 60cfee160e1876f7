"""Natural-neighbour interpolation on a TIN (Sibson, and Laplace's non-Sibsonian form),
without changing its triangulation.

:meth:`tin.TIN.interpolate` and :meth:`tin.TIN.rasterize` with ``method="natural"`` or
``"laplace"`` come here; the kernels are :mod:`tin.analysis._natural`.

Conventions
-----------
* Inside the convex hull, ``natural`` is Sibson's value: the z of the natural neighbours
  weighted by the areas q's Voronoi cell would take from theirs. ``laplace`` weights them
  by the length of the Voronoi edge q would share with each, divided by the distance to
  it. Both are exact on planes (linear precision) and equal the vertex z at a vertex.
* Exactly on the hull boundary the cell is unbounded; there the value is the linear one
  along the hull edge (the limit of both coordinates). Outside the hull: NaN, or
  ValueError with ``strict=True``.
* Coordinates in CRS units; the computation runs in the TIN's local frame, relative to
  each query point.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

from tin._slices import in_slices
from tin.analysis import _natural

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.surface.model import TIN

__all__ = ["NATURAL_METHODS", "interpolate_natural", "natural_cells", "natural_coordinates"]

NATURAL_METHODS = {"natural": _natural.SIBSON, "laplace": _natural.LAPLACE}
"""The interpolation methods of this module, by the name :meth:`tin.TIN.interpolate` takes."""


def circumcircles(tin: TIN) -> np.ndarray:
    """The TIN's circumcircle table (see :func:`tin.analysis._natural.circumcircles`),
    computed once per TIN."""
    return tin._cached(
        "circumcircles", lambda: _natural.circumcircles(tin._x, tin._y, tin.triangles)
    )


def _code(method: str) -> int:
    if method not in NATURAL_METHODS:
        raise ValueError(f"method must be one of {sorted(NATURAL_METHODS)}, got {method!r}")
    return NATURAL_METHODS[method]


def interpolate_natural(
    tin: TIN, x: ArrayLike, y: ArrayLike, *, method: str = "natural", strict: bool = False
) -> np.ndarray:
    """Sibson (``"natural"``) or Laplace (``"laplace"``) interpolation of ``tin`` at
    ``(x, y)`` (array-likes of one shape); z units, NaN outside the hull."""
    code = _code(method)
    x, y, where, qx, qy = tin._queries(x, y, strict)
    out = np.empty(where.size)
    mesh = (tin._x, tin._y, tin._z, tin.triangles, tin.neighbors, circumcircles(tin))
    threads = numba.get_num_threads()

    def run(lo: int, hi: int) -> None:  # in slices of about 0.1 s: Ctrl-C is answered
        # scratch per chunk is a few arrays of the mesh's size: chunks only for big calls
        chunks = max(1, min(threads, (hi - lo) // 50_000))
        part = (where[lo:hi], qx[lo:hi], qy[lo:hi], code, out[lo:hi], chunks)
        _natural.natural_values(*mesh, *part)

    in_slices(where.size, run)
    if tin.frame.z_scale != 1.0:
        out /= tin.frame.z_scale
    on_hull = np.flatnonzero(np.isnan(out) & (where >= 0))
    if on_hull.size:
        out[on_hull] = tin.interpolate(x.ravel()[on_hull], y.ravel()[on_hull])
    return out.reshape(x.shape)


def natural_coordinates(
    tin: TIN, x: float, y: float, *, method: str = "natural"
) -> tuple[np.ndarray, np.ndarray]:
    """The natural neighbours of the point ``(x, y)`` (row indices of ``tin.vertices``)
    and their coordinates, which sum to 1: Sibson's (``"natural"``, the share of the
    point's would-be Voronoi cell taken from each neighbour's) or Laplace's.

    Both are non-negative, and ``coordinates @ tin.vertices[ids, :2]`` is ``(x, y)``
    (linear precision). A point on a vertex has that vertex alone. ``ValueError`` for a
    point outside the hull or on its boundary (where the cell is unbounded)."""
    code = _code(method)
    _, _, where, qx, qy = tin._queries(np.asarray([x]), np.asarray([y]), True)
    ids, raw = _natural.coordinates(
        tin._x,
        tin._y,
        tin.triangles,
        tin.neighbors,
        circumcircles(tin),
        where[0],
        qx[0],
        qy[0],
        code,
    )
    total = float(raw.sum())
    if not (np.isfinite(total) and total > 0.0):
        raise ValueError(
            f"({x!r}, {y!r}) is on the TIN's hull boundary: its natural-neighbour cell is unbounded"
        )
    return ids, raw / total


def natural_cells(
    tin: TIN,
    method: str,
    owner: np.ndarray,
    linear: np.ndarray,
    grid: tuple[float, float, float, float, int, int],
) -> np.ndarray:
    """Natural-neighbour values of the cells of a raster window (z units, NaN for none).

    ``owner`` and ``linear`` are the scan's triangle per cell (``>= 0`` has a value) and
    linear elevation (z units) of the window; ``grid`` is ``(left, top, xres, yres,
    row_off, col_off)`` in the TIN's local units. Cells on the hull boundary keep their
    linear value (the limit of natural-neighbour coordinates there)."""
    code = _code(method)
    out = np.full(owner.shape, np.nan)
    mesh = (tin._x, tin._y, tin._z, tin.triangles, tin.neighbors, circumcircles(tin))
    threads, cols = numba.get_num_threads(), max(owner.shape[1], 1)
    left, top, xres, yres, row_off, col_off = grid

    def run(r0: int, r1: int) -> None:  # bands of rows of about 0.1 s: Ctrl-C is answered
        bands = max(1, min(threads, r1 - r0, (r1 - r0) * cols // 20_000))
        rows = (left, top, xres, yres, row_off + r0, col_off)
        _natural.natural_window(*mesh, owner[r0:r1], rows, code, out[r0:r1], bands)

    in_slices(owner.shape[0], run, first=max(1, 4096 // cols))
    if tin.frame.z_scale != 1.0:
        out /= tin.frame.z_scale
    on_hull = np.isnan(out) & (owner >= 0)
    out[on_hull] = linear[on_hull]
    return out

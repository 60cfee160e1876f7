"""Natural-neighbour (Sibson) interpolation on a TIN, without changing its triangulation.

:func:`interpolate_natural` is the entry point (``TIN.interpolate(method="natural")``
is for the lead to wire to it). The kernel is :mod:`tin.analysis._natural`.

Conventions
-----------
* Inside the convex hull the value is Sibson's: the z of the natural neighbours weighted
  by the areas q's Voronoi cell would take from theirs. It is exact on planes (linear
  precision) and equals the vertex z at a vertex.
* Exactly on the hull boundary Sibson's cell is unbounded; there the value is the linear
  one along the hull edge (the limit of Sibson's coordinates). Outside the hull: NaN, or
  ValueError with ``strict=True``.
* Coordinates in CRS units; the computation runs in the TIN's local frame, relative to
  each query point.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

from tin.analysis import _natural

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.surface.model import TIN

__all__ = ["interpolate_natural"]


def interpolate_natural(
    tin: TIN, x: ArrayLike, y: ArrayLike, *, strict: bool = False
) -> np.ndarray:
    """Sibson natural-neighbour interpolation of ``tin`` at ``(x, y)`` (same shapes)."""
    x, y, where, qx, qy = tin._queries(x, y, strict)
    outside = where < 0
    frame = tin.frame
    out = np.empty(where.size)
    mesh = (tin._x, tin._y, tin._z, tin.triangles, tin.neighbors)
    # scratch per chunk is two arrays of the triangle count: chunks only for big calls
    chunks = max(1, min(numba.get_num_threads(), where.size // 50_000))
    _natural.natural_values(*mesh, where, qx, qy, out, chunks)
    if frame.z_scale != 1.0:
        out /= frame.z_scale
    on_hull = np.flatnonzero(np.isnan(out) & ~outside)
    if on_hull.size:
        out[on_hull] = tin.interpolate(x.ravel()[on_hull], y.ravel()[on_hull])
    return out.reshape(x.shape)

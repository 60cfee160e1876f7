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
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape:
        raise ValueError(f"x and y must have the same shape, got {x.shape} and {y.shape}")
    linear = tin.interpolate(x, y, strict=strict)  # the hull boundary, and strict's check
    where = np.ascontiguousarray(tin.locate(x, y).ravel(), dtype=np.int64)
    frame = tin.frame
    qx = np.ascontiguousarray((x.ravel() - frame.origin_x) * frame.xy_scale)
    qy = np.ascontiguousarray((y.ravel() - frame.origin_y) * frame.xy_scale)
    out = np.empty(where.size)
    mesh = (tin._x, tin._y, tin._z, tin.triangles, tin.neighbors)
    _natural.natural_values(*mesh, where, qx, qy, out)
    if frame.z_scale != 1.0:
        out /= frame.z_scale
    on_hull = np.isnan(out) & (where >= 0)
    out[on_hull] = linear.ravel()[on_hull]
    return out.reshape(x.shape)

"""Facet gradients: the one formula for the plane through a triangle.

The rasterizer, the interpolators and the terrain derivatives all call
:func:`plane_gradient`, so they agree to the last bit. Coordinates are local (relative to
the TIN origin); a gradient is ``(dz/dx, dz/dy)`` in z units per XY unit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["facet_gradients", "plane_gradient"]


@njit(inline="always", cache=True)
def plane_gradient(xa, ya, za, xb, yb, zb, xc, yc, zc):
    """Gradient ``(dz/dx, dz/dy)`` of the plane through three points; NaN if collinear.

    The one formula for facet gradients everywhere (rasterizer, interpolation, slope), so
    they agree to the last bit.
    """
    dx1, dy1, dz1 = xb - xa, yb - ya, zb - za
    dx2, dy2, dz2 = xc - xa, yc - ya, zc - za
    det = dx1 * dy2 - dx2 * dy1
    if det == 0.0:
        return np.nan, np.nan
    return (dz1 * dy2 - dz2 * dy1) / det, (dz2 * dx1 - dz1 * dx2) / det


@njit(cache=True)
def _facet_gradients_kernel(x, y, z, tri, gx, gy):
    """Fill ``gx, gy`` (m,) with the facet gradient of every triangle."""
    for t in range(tri.shape[0]):
        a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
        gx[t], gy[t] = plane_gradient(x[a], y[a], z[a], x[b], y[b], z[b], x[c], y[c], z[c])


def facet_gradients(x, y, z, triangles):
    """Gradient ``(dz/dx, dz/dy)`` of the plane through each triangle's three vertices.

    ``x, y, z`` are (n,) vertex arrays (pass local XY, relative to an origin, to keep full
    precision with projected coordinates); ``triangles`` is (m, 3). Returns two (m,) arrays.
    Degenerate (zero-area) triangles give NaN.
    """
    tri = np.ascontiguousarray(triangles)
    gx = np.empty(tri.shape[0])
    gy = np.empty(tri.shape[0])
    _facet_gradients_kernel(
        np.ascontiguousarray(x, dtype=np.float64),
        np.ascontiguousarray(y, dtype=np.float64),
        np.ascontiguousarray(z, dtype=np.float64),
        tri,
        gx,
        gy,
    )
    return gx, gy

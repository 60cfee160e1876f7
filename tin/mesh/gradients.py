"""Facet gradients: the one formula for the plane through a triangle.

The rasterizer, the interpolators and the terrain derivatives all call
:func:`plane_gradient`, so they agree to the last bit. Coordinates are local (relative to
the TIN origin); a gradient is ``(dz/dx, dz/dy)`` in z units per XY unit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["facet_gradients", "plane_gradient"]


#: A 2 x 2 determinant ``a*d - b*c`` computed in floats is kept when it is at least this
#: fraction of ``|a*d| + |b*c|``: then cancellation lost at most 40 of its 53 bits, and
#: its rounding (a few units of 2**-53 of that sum) is below 2**-13 of it.
_CANCELLATION = 2.0**-40


@njit(inline="always", cache=True)
def _two_product(a, b):
    """``a * b`` as ``(p, e)`` with ``p + e`` exact (Dekker's product, no FMA needed)."""
    p = a * b
    c = 134217729.0 * a  # 2**27 + 1: Veltkamp's split into 26-bit halves
    ah = c - (c - a)
    al = a - ah
    c = 134217729.0 * b
    bh = c - (c - b)
    bl = b - bh
    return p, al * bl - (((p - ah * bh) - al * bh) - ah * bl)


@njit(inline="always", cache=True)
def _det2(a, b, c, d):
    """``a*d - b*c``: the plain float formula where it is accurate, else from exact
    products (to about one rounding), so a sliver's plane keeps its vertices."""
    ad = a * d
    bc = b * c
    det = ad - bc
    if abs(det) >= _CANCELLATION * (abs(ad) + abs(bc)):
        return det
    p, e = _two_product(a, d)
    q, f = _two_product(b, c)
    return (p - q) + (e - f)


@njit(cache=True)
def plane_gradient(xa, ya, za, xb, yb, zb, xc, yc, zc):
    """Gradient ``(dz/dx, dz/dy)`` of the plane through three points; NaN if collinear.

    The one formula for facet gradients everywhere (rasterizer, interpolation, slope), so
    they agree to the last bit. Its three determinants are the float formula unless that
    cancels (a sliver, say two vertices a unit in the last place apart, where the float
    determinant can be wrong by its own size): those are computed from exact products,
    so the plane still passes through the vertices to rounding.

    A plain call (once per triangle), not ``inline="always"``: its callers then share
    one compile of it instead of typing and lowering it each.
    """
    dx1, dy1, dz1 = xb - xa, yb - ya, zb - za
    dx2, dy2, dz2 = xc - xa, yc - ya, zc - za
    det = _det2(dx1, dx2, dy1, dy2)
    if det == 0.0:
        return np.nan, np.nan
    return _det2(dz1, dz2, dy1, dy2) / det, _det2(dx1, dx2, dz1, dz2) / det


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

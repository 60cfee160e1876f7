"""Linear and nearest-vertex interpolation of a :class:`~tin.mesh.LiftedMesh`.

``linear`` evaluates the facet plane under each query (the formula the raster scan
uses, so a plane is reproduced to rounding); ``nearest`` takes the z of the nearest
vertex in XY (a walk on the Delaunay graph from the containing triangle). Coordinates in
CRS units, values in z units, NaN outside the hull (``ValueError`` with ``strict``).
The kernels are in ``_linear``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tin.interpolate import _linear

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.mesh.lifted import LiftedMesh

__all__ = ["linear", "nearest"]


def linear(mesh: LiftedMesh, x: ArrayLike, y: ArrayLike, *, strict: bool = False) -> np.ndarray:
    """The facet plane's z under each ``(x, y)``; the shape of ``x``."""
    q = mesh.queries(x, y, strict)
    out = np.empty(q.where.size, dtype=np.float64)
    gx, gy = mesh.local_gradients()
    _linear.linear(
        mesh.local_x, mesh.local_y, mesh.local_z, mesh.triangles, gx, gy, q.where, q.qx, q.qy, out
    )
    return _in_z_units(mesh, out).reshape(q.x.shape)


def nearest(mesh: LiftedMesh, x: ArrayLike, y: ArrayLike, *, strict: bool = False) -> np.ndarray:
    """The z of the vertex nearest in XY to each ``(x, y)`` inside the hull."""
    q = mesh.queries(x, y, strict)
    out = np.empty(q.where.size, dtype=np.float64)
    start, adj = mesh.adjacency()
    _linear.nearest(
        mesh.local_x,
        mesh.local_y,
        mesh.local_z,
        mesh.triangles,
        start,
        adj,
        q.where,
        q.qx,
        q.qy,
        out,
    )
    return _in_z_units(mesh, out).reshape(q.x.shape)


def _in_z_units(mesh: LiftedMesh, out: np.ndarray) -> np.ndarray:
    if mesh.frame.z_scale != 1.0:
        out /= mesh.frame.z_scale
    return out

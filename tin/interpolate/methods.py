"""One entry for every interpolation method over a :class:`~tin.mesh.LiftedMesh`.

:func:`interpolate` is what :meth:`tin.TIN.interpolate` delegates to: ``linear`` and
``nearest`` (:mod:`tin.interpolate.linear`), ``natural`` and ``laplace``
(:mod:`tin.interpolate.natural`) and ``idw`` (:mod:`tin.interpolate.idw`). Every method
answers inside the convex hull and gives NaN outside it (``ValueError`` with
``strict``), so they fill the same cells.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tin.interpolate.options import IDW_DEFAULTS, INTERPOLATION_METHODS

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.mesh.lifted import LiftedMesh

__all__ = ["interpolate"]


def interpolate(
    mesh: LiftedMesh,
    x: ArrayLike,
    y: ArrayLike,
    method: str = "linear",
    *,
    strict: bool = False,
    idw: tuple[float, float | None, int | None] = IDW_DEFAULTS,
) -> np.ndarray:
    """z of ``mesh`` at ``(x, y)`` (CRS units, array-likes of one shape) by ``method``;
    ``idw`` is ``(power, radius, k)``, already checked."""
    if method not in INTERPOLATION_METHODS:
        raise ValueError(f"method must be one of {INTERPOLATION_METHODS}, got {method!r}")
    if method in ("natural", "laplace"):
        from tin.interpolate.natural import interpolate_natural

        return interpolate_natural(mesh, x, y, method=method, strict=strict)
    if method == "idw":
        from tin.interpolate.idw import mesh_idw

        q = mesh.queries(x, y, strict)
        out = np.full(q.where.size, np.nan)
        inside = np.flatnonzero(q.where >= 0)
        out[inside] = mesh_idw(mesh, q.x.ravel()[inside], q.y.ravel()[inside], idw)
        return out.reshape(q.x.shape)
    from tin.interpolate.linear import linear, nearest

    return (linear if method == "linear" else nearest)(mesh, x, y, strict=strict)

"""``max_edge = "auto"`` in a tiled run with breaklines, a boundary, holes or lakes.

An in-memory constrained TIN resolves ``"auto"`` (:func:`tin.surface.bands.auto_max_edge`)
from its own vertices and area: the vertices of the kept triangles (points in lakes or
under a hard or lake vertex dropped, points outside the boundary or inside a hole left
out, constraint vertices and crossing points in) and the area of the kept triangles. Both
follow from the constraints and the points' convex hull, without the points' TIN:

* the kept triangles cover the regions bounded by constrained edges that the boundary
  and holes keep, within the hull of the points and the constraint vertices (a point
  dropped in a lake lies in the hull of the lake's vertices). The constrained TIN of the
  constraints and the corners of the points' hull (:func:`kept_area`) has the same
  constrained edges and the same hull, so the same regions, classified the same way;
* a point is a vertex when it is not dropped, not at the XY of a constraint vertex
  (merged with it), and lies in a kept triangle of that TIN (closed: a point on a cut
  is a corner of the kept triangles on its side); one pass over the store counts the
  distinct XY of those; a constraint vertex is one when it is a vertex of that TIN.

The count is exact; the area is the same union of triangles summed in another order (a
few ulps apart), and ``"auto"`` rounds to 3 significant digits, so both runs get the same
length unless the unrounded one lies within ~1e-13 of a rounding boundary.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tin.errors import DegenerateInputError
from tin.surface.bands import auto_max_edge
from tin.surface.constraints import constrained_tin, polygon_side
from tin.surface.model import TIN
from tin.tiling._hull import hull_corners
from tin.tiling.constrained import TileConstraints, _rows_in

__all__ = ["clipped_size", "constrained_auto_max_edge", "kept_area"]


def kept_area(tc: TileConstraints, candidates: np.ndarray) -> TIN | None:
    """The constrained TIN of the corners of the points' hull (among ``candidates``, (m,
    2)) and every constraint of ``tc`` (heights left at 0): the triangles the global
    constrained TIN keeps, tiled coarsely. None when it has no triangle."""
    corners = hull_corners(np.ascontiguousarray(candidates[:, :2], dtype=np.float64))
    xyz = np.column_stack([corners, np.zeros(corners.shape[0])])

    def zero(xy: np.ndarray, what: list[str]) -> np.ndarray:
        return np.zeros(xy.shape[0])

    try:
        return constrained_tin(
            TIN, xyz, crs=None, **tc.kwargs(), duplicate_policy="first", origin=None,
            frame=None, progress=None, soft_z=zero,
        )  # fmt: skip
    except DegenerateInputError:
        return None


def constrained_auto_max_edge(
    tc: TileConstraints, store: Any, candidates: np.ndarray
) -> float | None:
    """``max_edge = "auto"`` of the global constrained TIN of the points of ``store`` (a
    :class:`~tin.tiling.store.PointStore`) whose hull corners are among ``candidates``
    (see the module notes): one pass over the store."""
    vertices, area = clipped_size(tc, store, candidates)
    return auto_max_edge(vertices, area)


def clipped_size(tc: TileConstraints, store: Any, candidates: np.ndarray) -> tuple[int, float]:
    """The number of vertices and the planimetric area of the global constrained TIN
    (what :meth:`tin.TIN.auto_max_edge` reads); (0, 0.0) when it has no triangle."""
    tin = kept_area(tc, candidates)
    if tin is None:
        return 0, 0.0
    mesh = tin.mesh
    clipped = bool(tc.boundary or tc.holes)

    def keep(xyz: np.ndarray) -> np.ndarray:
        xy = xyz[:, :2]
        ok = ~_rows_in(xy, tc.xy)
        for lake in tc.lakes:
            ok &= polygon_side(xy, lake) < 0
        if clipped and ok.any():
            at = np.flatnonzero(ok)
            ok[at] = np.asarray(mesh.locate(xy[at, 0], xy[at, 1])).ravel() >= 0
        return ok

    points = store.distinct_xy(keep)
    own = int(_rows_in(tin.vertices[:, :2], tc.xy).sum())
    return points + own, tin.area.planimetric

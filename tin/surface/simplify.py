"""Simplification of a TIN with a certified vertical error (:meth:`tin.TIN.simplify`).

Greedy insertion (Garland & Heckbert 1995, :mod:`tin.delaunay.greedy`): start from the
corners of the convex hull and insert, one at a time, the vertex farthest (vertically)
from the current surface, until every vertex of the original is within ``max_error`` of
it, or a count limit comes first. The result is the Delaunay triangulation of the
vertices kept (the same mesh :func:`tin.triangulate` gives for them), in the same
arithmetic frame as the original, and deterministic.

``Simplification`` records what was asked and what came out: ``max_error`` is the largest
vertical distance between an original vertex and the simplified surface, computed at
every vertex (not estimated) in the mesh's local frame, in z units.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from tin._checks import real_number

if TYPE_CHECKING:
    from tin.delaunay import Triangulation
    from tin.surface.model import TIN

__all__ = ["Simplification", "check_limits", "simplify"]


@dataclass(frozen=True)
class Simplification:
    """How a simplified TIN was made (``TIN.simplification``).

    ``max_error``: the certified bound (z units): no vertex of the source is farther
    (vertically) from this TIN; ``requested``: the ``max_error`` asked for;
    ``stopped_by``: ``"max_error"`` (the bound was met: ``max_error <= requested``),
    ``"max_triangles"`` or ``"max_vertices"`` (a limit came first: ``max_error`` may be
    larger than asked); ``source_vertices``: vertices of the TIN it was made from."""

    max_error: float
    requested: float
    stopped_by: str
    source_vertices: int

    @property
    def met(self) -> bool:
        """True if the requested bound holds."""
        return self.max_error <= self.requested


def _count(name: str, value: object, smallest: int, what: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer or None, got {value!r}")
    if int(value) < smallest:
        raise ValueError(
            f"{name}={int(value)} is below the {smallest} {what} of the convex hull alone; "
            f"the smallest possible {name} is {smallest}"
        )
    return int(value)


def check_limits(
    max_error: object, max_triangles: object, max_vertices: object, corners: int
) -> tuple[float, int | None, int | None]:
    """The arguments of :meth:`tin.TIN.simplify` checked, for a hull of ``corners``
    corners (its triangulation has ``corners - 2`` triangles): ValueError naming one."""
    error = real_number("max_error", max_error, positive=True)
    triangles = _count("max_triangles", max_triangles, corners - 2, "triangles")
    vertices = _count("max_vertices", max_vertices, corners, "vertices")
    return error, triangles, vertices


def simplify(
    tin: TIN,
    max_error: float,
    max_triangles: int | None = None,
    max_vertices: int | None = None,
) -> tuple[Triangulation, np.ndarray, Simplification]:
    """What :meth:`tin.TIN.simplify` builds its TIN from: the triangulation of the kept
    vertices, their z, and the :class:`Simplification` record."""
    from tin.delaunay.greedy import greedy_triangulation, mesh_hull_corners

    if tin.triangulation.segments.shape[0]:
        raise ValueError(
            "simplify() does not keep constrained edges yet; this TIN has "
            f"{tin.triangulation.segments.shape[0]} of them"
        )
    mesh = tin.mesh
    xy = np.ascontiguousarray(mesh.xy)
    corners = mesh_hull_corners(xy, tin.triangles, tin.neighbors)
    error, triangles, vertices = check_limits(max_error, max_triangles, max_vertices, corners.size)
    z_scale = tin.frame.z_scale
    result = greedy_triangulation(
        xy,
        (mesh.local_x, mesh.local_y, mesh.local_z),
        corners,
        error * z_scale,
        triangles,
        vertices,
    )
    record = Simplification(result.error / z_scale, error, result.stopped_by, tin.n_vertices)
    return result.triangulation, mesh.z[result.kept], record

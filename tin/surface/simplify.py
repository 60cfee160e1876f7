"""Simplification of a TIN with a certified vertical error (:meth:`tin.TIN.simplify`).

Greedy insertion (Garland & Heckbert 1995, :mod:`tin.delaunay.greedy`): start from the
corners of the convex hull and insert, one at a time, the vertex farthest (vertically)
from the current surface, until every vertex of the original is within ``max_error`` of
it, or a count limit comes first. The result is the Delaunay triangulation of the
vertices kept (the same mesh :func:`tin.triangulate` gives for them), in the same
arithmetic frame as the original, and deterministic.

A constrained TIN (breaklines, boundary, holes, lakes: :mod:`tin.surface.constraints`,
or a TIN of ``tin.triangulate(points, segments=)``) starts instead from the constrained
Delaunay triangulation of its constrained vertices (every endpoint of a constrained
edge: breakline, ring and crossing vertices, points on a segment) and of the corners of
the convex hull of its vertices, with its constrained edges; the greedy loop then
inserts with flips that never remove a constrained edge
(:func:`tin.delaunay.greedy.greedy_constrained`). So every constrained vertex and edge
is kept, and the result is the CDT of the kept vertices with the same segments (what
``TIN.from_points`` builds from them with the same features). A clipped TIN stays
clipped the same way: each region of the new mesh bounded by constrained edges is kept
when it lies on the kept side of one of them in the source (an exact, combinatorial
test), so removed regions stay removed; lakes have no vertex inside but constrained
ones, all at the level, so they stay flat. The bound is certified at every vertex of
the source, which are all in its kept region.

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


def _count(name: str, value: object, smallest: int, what: str, start: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer or None, got {value!r}")
    if int(value) < smallest:
        raise ValueError(
            f"{name}={int(value)} is below the {smallest} {what} of {start}; "
            f"the smallest possible {name} is {smallest}"
        )
    return int(value)


def check_limits(
    max_error: object,
    max_triangles: object,
    max_vertices: object,
    corners: int,
    start: tuple[int, int, str] | None = None,
) -> tuple[float, int | None, int | None]:
    """The arguments of :meth:`tin.TIN.simplify` checked, for a hull of ``corners``
    corners (its triangulation has ``corners - 2`` triangles), or for a start of
    ``start`` = (triangles, vertices, what it is): ValueError naming one."""
    error = real_number("max_error", max_error, positive=True)
    tri0, vert0, what = (corners - 2, corners, "the convex hull alone") if start is None else start
    triangles = _count("max_triangles", max_triangles, tri0, "triangles", what)
    vertices = _count("max_vertices", max_vertices, vert0, "vertices", what)
    return error, triangles, vertices


def simplify(
    tin: TIN,
    max_error: float,
    max_triangles: int | None = None,
    max_vertices: int | None = None,
) -> TIN:
    """:meth:`tin.TIN.simplify`: the simplified TIN (of the class of ``tin``), its
    ``simplification`` set."""
    if tin.constrained or tin.triangulation.segments.shape[0]:
        return _simplify_constrained(tin, max_error, max_triangles, max_vertices)
    triangulation, z, record = _simplify(tin, max_error, max_triangles, max_vertices)
    out = type(tin)(triangulation, z, crs=tin.crs, frame=tin.frame)
    out.simplification = record
    return out


def _simplify(
    tin: TIN,
    max_error: float,
    max_triangles: int | None = None,
    max_vertices: int | None = None,
) -> tuple[Triangulation, np.ndarray, Simplification]:
    """What :meth:`tin.TIN.simplify` builds its TIN from: the triangulation of the kept
    vertices, their z, and the :class:`Simplification` record."""
    from tin.delaunay.greedy import greedy_triangulation, mesh_hull_corners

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


def _simplify_constrained(
    tin: TIN,
    max_error: float,
    max_triangles: int | None,
    max_vertices: int | None,
) -> TIN:
    """Greedy insertion into the CDT of the constrained vertices and segments and the
    corners of the hull of the vertices (:func:`tin.delaunay.greedy.greedy_constrained`),
    in this TIN's vertex numbering; the regions of a clipped TIN kept as they are."""
    from tin.delaunay import triangulate
    from tin.delaunay.greedy import greedy_constrained, hull_corners, mesh_hull_corners
    from tin.surface import constraints

    cls = type(tin)
    mesh = tin.mesh
    nv = mesh.n_vertices
    xy = np.ascontiguousarray(mesh.xy)
    segs = np.asarray(tin.segments, dtype=np.int64)
    if segs.shape[0] == 0:  # a TIN of a constrained Triangulation, made directly
        vertex_of = np.full(tin.triangulation.points.shape[0], -1, np.int64)
        vertex_of[tin.vertex_rows] = np.arange(nv)
        segs = vertex_of[np.asarray(tin.triangulation.segments, dtype=np.int64)]
        segs = segs[(segs >= 0).all(axis=1)]
    clipped = isinstance(mesh, constraints.ConstrainedMesh) and mesh.locator is not None
    if clipped:  # not convex: the hull of its boundary's vertices
        tri = np.asarray(tin.triangles)
        open_edge = np.asarray(tin.neighbors) < 0
        if segs.shape[0] == 0:  # clipped without constrained edges (a DEM with nodata):
            segs = _open_edges(tri, open_edge)  # its outline is kept as constrained edges
        ends = [tri[open_edge[:, k], (k + j) % 3] for k in range(3) for j in (1, 2)]
        rim = np.unique(np.concatenate(ends))
        corners = rim[hull_corners(xy[rim], triangulate(xy[rim]).hull)]
    else:
        corners = mesh_hull_corners(xy, tin.triangles, tin.neighbors)
    seeds = np.unique(np.concatenate([corners.astype(np.int64), segs.ravel()]))
    seed_id = np.full(nv, -1, np.int64)
    seed_id[seeds] = np.arange(seeds.size)
    seed = triangulate(xy[seeds], seed_id[segs] if segs.size else None)
    if seed.points.shape[0] != seeds.size or seed.segments.shape[0] != segs.shape[0]:
        raise RuntimeError("internal error: the constrained edges of this TIN do not form a CDT")
    kept_sides = constraints.directed_edges(tin.triangles, nv) if clipped else None

    def region(tri: Triangulation, rows: np.ndarray) -> np.ndarray | None:
        if kept_sides is None:
            return None
        vertices = rows[np.asarray(tri.triangles, dtype=np.int64)]
        return constraints.kept_faces(vertices, tri.neighbors, segs, nv, kept_sides)

    seed_region = region(seed, seeds)
    seed_tri = np.asarray(seed.triangles)
    if seed_region is not None:
        seed_tri = seed_tri[seed_region]
    start = (seed_tri.shape[0], int(np.unique(seed_tri).size), "the constraints and hull alone")
    error, triangles, vertices = check_limits(max_error, max_triangles, max_vertices, 0, start)
    z_scale = tin.frame.z_scale
    result = greedy_constrained(
        xy,
        (mesh.local_x, mesh.local_y, mesh.local_z),
        seed,
        seeds,
        error * z_scale,
        triangles,
        vertices,
        start[:2],
    )
    record = Simplification(result.error / z_scale, error, result.stopped_by, tin.n_vertices)
    z = mesh.z[result.kept]
    if isinstance(mesh, constraints.ConstrainedMesh):
        out = constraints.clipped_tin(
            cls,
            result.triangulation,
            z,
            region(result.triangulation, result.kept),
            crs=tin.crs,
            frame=tin.frame,
        )
        out._input_xy = np.ascontiguousarray(out.mesh.xy)
        out._input_z = np.ascontiguousarray(out.mesh.z)
        out._lake_levels = tin._lake_levels
        out._constraint_stats = dict(tin._constraint_stats)
    else:
        out = cls(result.triangulation, z, crs=tin.crs, frame=tin.frame)
    out.simplification = record
    return out


def _open_edges(triangles: np.ndarray, open_edge: np.ndarray) -> np.ndarray:
    """(e, 2) int64, each row ``i < j``, sorted: the edges of ``triangles`` without a
    neighbour (``open_edge[t, k]``: the edge opposite corner ``k`` of triangle ``t``)."""
    t, k = np.nonzero(open_edge)
    edges = np.column_stack([triangles[t, (k + 1) % 3], triangles[t, (k + 2) % 3]])
    return np.unique(np.sort(edges.astype(np.int64), axis=1), axis=0)

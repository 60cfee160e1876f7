"""The lowest height of a TIN along a lake's shoreline: a lake's level without a ``z``.

The level is the minimum, over every pair (shoreline segment ``p -> q``, triangle ``T``
of the TIN of the points) whose closed sets meet (exact predicates), of

* the height of ``T``'s facet plane at ``p`` when ``T`` holds ``p`` (the formula of
  linear interpolation; a vertex ``p`` on an edge or a vertex of the TIN takes the
  lowest of the triangles around it, not the one a walk happens to find);
* the height along each edge of ``T`` where the segment crosses it (its endpoints in
  lexicographic order, in the ring's arithmetic: coordinates less the floor of the
  ring's lowest corner);
* the height of each vertex of ``T`` on the segment.

That is the minimum of the piecewise-linear surface on the shoreline, and every term
depends on one segment and one triangle only (its vertices, their heights and the TIN's
frame), never on how the triangles are numbered or stored: a tiled run that knows the
global triangles meeting a segment (:mod:`tin.tiling.lakes`) gets the same bits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tin.mesh.lifted import LiftedMesh
from tin.surface._shoreline import shoreline_kernel

__all__ = ["ShoreSegments", "ShoreTouch", "lowest_on_segments", "ring_segments"]


@dataclass(frozen=True)
class ShoreSegments:
    """Closed segments ``p[k] -> q[k]`` (k, 2) of shoreline rings (CRS units) and the
    ``shift`` (k, 2) of each one's ring (the floor of the ring's lowest x and y)."""

    p: np.ndarray
    q: np.ndarray
    shift: np.ndarray

    def __len__(self) -> int:
        return int(self.p.shape[0])

    def take(self, rows: np.ndarray) -> ShoreSegments:
        return ShoreSegments(self.p[rows], self.q[rows], self.shift[rows])


def ring_segments(rings: Sequence[np.ndarray]) -> ShoreSegments:
    """The segments of closed open rings ((n, 2) or (n, 3); the last vertex joins the
    first)."""
    p, q, shift = [], [], []
    for ring in rings:
        xy = np.ascontiguousarray(np.asarray(ring, dtype=np.float64)[:, :2])
        p.append(xy)
        q.append(np.roll(xy, -1, axis=0))
        shift.append(np.broadcast_to(np.floor(xy.min(axis=0)), xy.shape))
    if not p:
        empty = np.zeros((0, 2))
        return ShoreSegments(empty, empty, empty)
    return ShoreSegments(*(np.ascontiguousarray(np.vstack(v)) for v in (p, q, shift)))


@dataclass(frozen=True)
class ShoreTouch:
    """What :func:`lowest_on_segments` found: the ``level`` (inf when no triangle meets
    a segment), and which ``triangles`` (m,), hull edges ``hull_edges`` (m, 3; the edge
    opposite each corner, with no neighbour) and ``segments`` (k,) took part."""

    level: float
    triangles: np.ndarray
    hull_edges: np.ndarray
    segments: np.ndarray


def lowest_on_segments(mesh: LiftedMesh, segments: ShoreSegments) -> ShoreTouch:
    """The lowest height of ``mesh`` over the pairs (segment, triangle) that meet (see
    the module notes)."""
    m, k = mesh.n_triangles, len(segments)
    meets = np.zeros(m, dtype=np.bool_)
    hull = np.zeros((m, 3), dtype=np.bool_)
    met = np.zeros(k, dtype=np.bool_)
    if m == 0 or k == 0:
        return ShoreTouch(math.inf, meets, hull, met)
    f = mesh.frame
    p, q, s = segments.p, segments.q, segments.shift
    plx = np.ascontiguousarray((p[:, 0] - f.origin_x) * f.xy_scale)  # as mesh.queries
    ply = np.ascontiguousarray((p[:, 1] - f.origin_y) * f.xy_scale)
    gx, gy = mesh.local_gradients()
    xy = mesh.xy
    level = shoreline_kernel(
        np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]),
        np.ascontiguousarray(mesh.z, dtype=np.float64), mesh.local_x, mesh.local_y,
        mesh.local_z, gx, gy, np.ascontiguousarray(mesh.triangles),
        np.ascontiguousarray(mesh.neighbors), np.ascontiguousarray(p[:, 0]),
        np.ascontiguousarray(p[:, 1]), np.ascontiguousarray(q[:, 0]),
        np.ascontiguousarray(q[:, 1]), plx, ply, np.ascontiguousarray(s[:, 0]),
        np.ascontiguousarray(s[:, 1]), float(f.z_scale), meets, hull, met,
    )  # fmt: skip
    return ShoreTouch(float(level), meets, hull, met)

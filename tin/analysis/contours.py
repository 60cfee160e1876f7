"""Contour lines cut exactly from a TIN's facets (behind :meth:`tin.TIN.contours`).

Conventions
-----------
* The line of level ``L`` is where the TIN's linear facets take the value ``L``. Every
  line vertex lies on a TIN edge (``Contours.edges`` names it) at the point where the
  edge's linear interpolation is exactly ``L`` (up to one rounding), or on a vertex whose
  z is ``L``.
* A vertex exactly at a level counts as slightly above it (a symbolic perturbation, see
  :mod:`tin.analysis._contours`): no segment is duplicated or missing, whatever lies on
  a level. A flat ridge exactly at a level therefore gives a line that runs along the ridge
  and back (the boundary of the infinitely thin region above the level); a summit vertex
  exactly at a level gives no line.
* Lines are stitched across triangles: *closed* where they close (the last point repeats
  the first), *open* where they reach the convex hull or a triangle left out by
  ``max_edge``. Each runs with higher ground on its left (closed lines around a summit are
  counter-clockwise seen from above).
* Coordinates and levels are in CRS units; the cut is computed in the TIN's local frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from tin._checks import real_number
from tin.analysis import _contours

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.mesh.lifted import LiftedMesh

__all__ = ["Contours", "contour_levels", "contour_lines"]

MAX_LEVELS = 1_000_000
"""More levels than this is almost surely a wrong ``interval`` (a unit mix-up)."""


@dataclass(frozen=True)
class Contours:
    """Contour polylines as flat arrays.

    Attributes
    ----------
    xy : (k, 2) float64
        Line vertices, CRS units; line ``i`` is ``xy[offsets[i]:offsets[i + 1]]``.
    offsets : (c + 1,) int64
        Start of each line in ``xy``.
    elevation : (c,) float64
        The level of each line.
    closed : (c,) bool
        Whether the line closes (its last point then repeats the first).
    edges : (k, 2) int64
        For each vertex, the TIN edge it lies on as (vertex below the level, vertex at or
        above it), rows of :attr:`tin.TIN.vertices`.
    levels : (l,) float64
        The levels asked for, ascending (a level may have no line).
    """

    xy: np.ndarray
    offsets: np.ndarray
    elevation: np.ndarray
    closed: np.ndarray
    edges: np.ndarray
    levels: np.ndarray

    def __len__(self) -> int:
        return int(self.elevation.shape[0])

    def line(self, i: int) -> np.ndarray:
        """(k, 2) vertices of line ``i``."""
        return self.xy[self.offsets[i] : self.offsets[i + 1]]

    def lengths(self) -> np.ndarray:
        """(c,) XY length of each line, CRS units."""
        step = np.hypot(*np.diff(self.xy, axis=0).T)
        starts = self.offsets[:-1]
        counts = np.diff(self.offsets)
        total = np.zeros(len(self))
        if step.size:
            cumulative = np.concatenate([[0.0], np.cumsum(step)])
            total = cumulative[starts + counts - 1] - cumulative[starts]
        return total

    def to_shapely(self) -> Any:
        """The lines as a NumPy object array of :class:`shapely.LineString` (needs
        shapely 2, the ``vector`` extra)."""
        import shapely

        index = np.repeat(np.arange(len(self)), np.diff(self.offsets))
        out = np.empty(len(self), dtype=object)
        if len(self):
            out[:] = shapely.linestrings(self.xy, indices=index)
        return out


def contour_levels(
    zmin: float, zmax: float, interval: float | None, base: float, levels: ArrayLike | None
) -> np.ndarray:
    """The sorted, distinct levels: ``levels`` as given, or every ``base + k * interval``
    in ``(zmin, zmax]`` (the levels that can cross a triangle)."""
    if (interval is None) == (levels is None):
        raise ValueError("give exactly one of interval and levels")
    if levels is not None:
        values = np.unique(np.asarray(levels, dtype=np.float64).ravel())
        if not np.isfinite(values).all():
            raise ValueError("levels must be finite numbers")
        return values
    step = real_number("interval", interval, positive=True)
    origin = real_number("base", base)
    first = math.floor((zmin - origin) / step)
    last = math.ceil((zmax - origin) / step)
    if last - first > MAX_LEVELS:
        raise ValueError(
            f"interval={step!r} gives {last - first} levels over z in [{zmin}, {zmax}] "
            f"(more than {MAX_LEVELS}); is it in the units of z?"
        )
    values = origin + np.arange(first, last + 1, dtype=np.float64) * step
    return values[(values > zmin) & (values <= zmax)]


def contour_lines(
    mesh: LiftedMesh,
    interval: float | None = None,
    base: float = 0.0,
    levels: ArrayLike | None = None,
    keep: np.ndarray | None = None,
) -> Contours:
    """Contours of ``mesh`` every ``interval`` from ``base``, or at ``levels`` (z units);
    only the triangles flagged in ``keep`` (m,) are cut (all by default; a TIN passes
    those its ``max_edge`` keeps, as in ``rasterize``)."""
    z = mesh.z
    wanted = contour_levels(float(z.min()), float(z.max()), interval, base, levels)
    kept = np.ascontiguousarray(mesh.keep(None) if keep is None else keep, dtype=bool)
    frame = mesh.frame
    local_levels = np.ascontiguousarray(wanted * frame.z_scale)
    x, y, lz = mesh.local_x, mesh.local_y, mesh.local_z
    start, crossed = _contours.crossings_by_level(lz, mesh.triangles, kept, local_levels)
    xy, edges, offsets, level_index, closed = _contours.trace_levels(
        x, y, lz, mesh.triangles, mesh.neighbors, kept, local_levels, start, crossed
    )
    if frame.xy_scale != 1.0:
        xy /= frame.xy_scale
    xy[:, 0] += frame.origin_x
    xy[:, 1] += frame.origin_y
    return Contours(xy, offsets, wanted[level_index], closed, edges, wanted)

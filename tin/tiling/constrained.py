"""Breaklines, a boundary, holes and lakes in a tiled run.

The constraints are small next to the points, so every tile gets all of them
(:class:`TileConstraints`, in the run's shared :class:`~tin.tiling.task.TileContext`) and
its TIN is the constrained Delaunay triangulation of its points and *every* constraint
(:func:`tin.surface.constraints.constrained_tin`, the in-memory code). Why a tile's
certified triangle is then a global one:

* A triangle ``T`` of a constrained Delaunay triangulation (CDT) is in it because its
  closed circumdisk holds no vertex visible from ``T``'s inside, with visibility blocked
  by the constrained segments. The tile has every segment and every constraint vertex;
  crossing points are computed from the two input segments' endpoints alone
  (:mod:`tin.delaunay._constrain`), so they are the global ones too. A point the tile
  does not hold and whose bin the circumdisk misses, or is hidden from ``T`` behind a
  segment (the certificate of :mod:`tin.tiling.certify` with
  :class:`~tin.tiling.certify.Blockers`), cannot break ``T``; an unheld point exactly
  on a segment (which splits the segment globally) lies on the chord, in the closed
  visible part of the circumdisk of every triangle with that piece of segment as an
  edge, so those are not certified. The CDT with its simulation-of-simplicity ties is
  unique, so ``T`` is a triangle of the global CDT.
* Boundary and hole classification is per region bounded by constrained edges, from a
  representative triangle's centroid tested against the polygons: every point of one such
  region is on the same side of every ring (the rings are constrained edges), so a tile
  classifies a region's triangles as the global run does.
* Points dropped in lakes or under a hard vertex, and heights of hard vertices, lake
  vertices and points on hard segments, are per point and per constraint: the same rule
  in every tile.
* Heights taken from the TIN of the points alone (soft breakline, boundary and hole
  vertices, crossing points off hard lines) are the linear value of that TIN's triangle
  holding the XY. A tile takes it from its own points' TIN (in the frame of all the
  points, as the in-memory run's) only where that triangle holds the XY strictly inside
  and is certified (on an edge or a vertex the in-memory value depends on which triangle
  its walk finds), or where a held point has that XY and ``duplicate_policy="first"``
  (the point's row comes first: its z is the vertex's); elsewhere the height is unknown
  in this tile (a stand-in of 0 that no certified cell uses: every triangle with such a
  vertex is left uncertified, and the tile grows). A lake's level without a ``z``
  attribute (the lowest height of the TIN on its whole shoreline) is found before the
  tiles, from the points along the shoreline (:mod:`tin.tiling.lakes`), and the tiles
  get it as the lake's ``z``.

An in-memory constrained TIN takes its frame's origin and its default grid from the
vertices of its mesh, clipped by the boundary (:func:`kept_corners`), and its hull from
the points and the constraint vertices together; the run's context does the same. (Its
frame's scales, powers of two, may differ when a point dropped in a lake has the run's
largest ``|z|``: a power-of-two scale changes no bit of a result.)

The certificate of a tile's triangles is restricted to what they can see
(:class:`tin.tiling.certify.Blockers`, from :func:`blocking_segments`): a bin part
strictly beyond a segment that cuts the triangle's circumdisk in a chord lying in the
segment is hidden from the triangle, so a tile along a long boundary side or lake shore
no longer reads the bins beyond it. Limits: a tile along a long constrained edge still
holds the points along all of it on its own side (the thin cap of the disk). Where a
soft vertex lies exactly on an edge of the points' TIN, the in-memory height is that of
whichever of the two triangles its walk finds (the same value but perhaps not the same
last bit); a tile then waits until it holds every point, and uses its own walk's
triangle.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tin.errors import DegenerateInputError
from tin.io.vectors import Polygon, Polyline, read_lines, read_polygons
from tin.mesh.frame import LocalFrame
from tin.predicates import orient2d
from tin.surface.constraints import build_constrained, constrained_tin, polygon_side
from tin.surface.model import TIN
from tin.tiling.certify import Blockers, HullEdges, Region, certified_triangles

__all__ = [
    "TileConstraints",
    "blocking_segments",
    "kept_corners",
    "outside_kept",
    "read_tile_constraints",
    "tile_tin",
    "whole_hull_edges",
    "whole_triangulation",
]

_KEYS = ("breaklines", "boundary", "holes", "lakes")


@dataclass(frozen=True)
class TileConstraints:
    """Every constraint of a run, read once in its CRS, for every tile.

    ``points_frame`` is the frame of the TIN of the points alone (soft heights); ``xy``
    the vertices of the constraints' own CDT, crossings included, and ``z`` the heights
    they carry (hard vertices, lake levels): both decide the run's frame and hull."""

    breaklines: tuple[Polyline, ...]
    boundary: tuple[Polygon, ...]
    holes: tuple[Polygon, ...]
    lakes: tuple[Polygon, ...]
    points_frame: LocalFrame
    xy: np.ndarray
    z: np.ndarray

    def kwargs(self) -> dict[str, Any]:
        """The constraint keywords of :func:`~tin.surface.constraints.constrained_tin`."""
        return {k: list(getattr(self, k)) or None for k in _KEYS}


def read_tile_constraints(
    sources: Mapping[str, Sequence[tuple[str, str | int | None]]],
    crs: Any,
    points_frame: LocalFrame,
    hull: tuple[np.ndarray, np.ndarray],
    lake_level: Callable[[int, Polygon], float] | None = None,
) -> TileConstraints:
    """Read every ``(path, layer)`` of ``sources`` (key -> files) in the points' ``crs``
    and check them as the in-memory run would, before any tile runs: a soft vertex
    outside the points' convex hull ``hull`` (CCW, local coordinates of
    ``points_frame``), two constraints at one XY at different heights... raise the same
    ``ValueError``. A lake without a ``z`` takes ``lake_level(i, lake)``
    (:class:`tin.tiling.lakes.LakeLevels`), and keeps it as its ``z`` for the tiles;
    without ``lake_level`` it is refused."""
    read: dict[str, list[Any]] = {k: [] for k in _KEYS}
    for key in _KEYS:
        for path, layer in sources.get(key, ()):
            if key == "breaklines":
                read[key] += read_lines(path, crs=crs, layer=layer, name=key)
            else:
                z_field = "z" if key == "lakes" else None
                read[key] += read_polygons(path, crs=crs, layer=layer, z_field=z_field, name=key)

    def inside_hull(xy: np.ndarray, what: list[str]) -> np.ndarray:
        f = points_frame
        for k, (x, y) in enumerate(xy):
            lx, ly = (x - f.origin_x) * f.xy_scale, (y - f.origin_y) * f.xy_scale
            if not _in_polygon(hull[0], hull[1], lx, ly):
                raise ValueError(
                    f"{what[k]} at ({float(x)!r}, {float(y)!r}) is outside the points' "
                    "convex hull: its height is unknown (clip it to the data)"
                )
        return np.full(xy.shape[0], np.nan)

    none = np.zeros((0, 3))
    kwargs = {k: v or None for k, v in read.items()}
    try:  # the constraints alone: their checks, vertices and crossings
        built = build_constrained(TIN, none, None, **kwargs, duplicate_policy="first",
                                  soft_z=inside_hull, lake_level=lake_level)  # fmt: skip
        xy, z = built.triangulation.points, built.z
        read["lakes"] = [
            replace(p, z=float(level))
            for p, level in zip(read["lakes"], built.lake_levels, strict=True)
        ]
    except DegenerateInputError:  # collinear: no crossing to find
        rings = [p.rings for k in _KEYS[1:] for p in read[k]]
        parts = [ln.coords[:, :2] for ln in read["breaklines"]] + [
            r[:, :2] for rs in rings for r in rs
        ]
        xy = np.vstack(parts)
        z = np.array([c for ln in read["breaklines"] if ln.has_z for c in ln.coords[:, 2]])
    levels = [float(p.z) for p in read["lakes"] if p.z is not None]
    z = np.concatenate([z[np.isfinite(z)], levels])
    return TileConstraints(
        tuple(read["breaklines"]), tuple(read["boundary"]), tuple(read["holes"]),
        tuple(read["lakes"]), points_frame, np.ascontiguousarray(xy[:, :2]), z,
    )  # fmt: skip


def kept_corners(tc: TileConstraints, corners: np.ndarray) -> np.ndarray:
    """The lower-left and upper-right corners (2, 2) of the vertices of the global
    constrained TIN, from ``corners``, those of all the points: what an in-memory run
    takes its grid and frame from (the clipped mesh's vertices). With a boundary, the box
    of its exterior vertices: the kept triangles lie in the closed polygons, and each
    exterior vertex is a corner of a kept one. Else the box of the points and the
    constraint vertices (a hole's or a lake's inside lies within its vertices' box)."""
    xy = np.vstack([p.exterior[:, :2] for p in tc.boundary]) if tc.boundary else None
    if xy is None:
        xy = np.vstack([corners, tc.xy])
    return np.array([xy.min(axis=0), xy.max(axis=0)])


def _in_polygon(hx: np.ndarray, hy: np.ndarray, x: float, y: float) -> bool:
    """Whether ``(x, y)`` is in the closed CCW convex polygon ``hx, hy`` (exact)."""
    m = hx.shape[0]
    return all(
        orient2d(hx[k], hy[k], hx[(k + 1) % m], hy[(k + 1) % m], x, y) >= 0.0 for k in range(m)
    )


class _SoftHeights:
    """The heights of the points' TIN that a tile can vouch for (see the module notes);
    ``unknown`` collects the XY it could not."""

    def __init__(
        self,
        points: np.ndarray,
        tc: TileConstraints,
        policy: str,
        held: Region,
        holds_all: bool,
        need: np.ndarray,
    ) -> None:
        self.base: TIN | None = None
        if points.shape[0] >= 3:
            try:
                self.base = TIN.from_points(points, frame=tc.points_frame, duplicate_policy=policy)
            except DegenerateInputError:
                pass
        self.held, self.holds_all, self.need = held, holds_all, need
        self.points = points if policy == "first" else None
        self.unknown: list[np.ndarray] = []

    def __call__(self, xy: np.ndarray, what: list[str]) -> np.ndarray:
        z = np.zeros(xy.shape[0])
        known = np.zeros(xy.shape[0], dtype=bool)
        if self.base is not None and xy.shape[0]:
            mesh = self.base.mesh
            t = np.asarray(mesh.locate(xy[:, 0], xy[:, 1])).ravel()
            known = t >= 0
            if not self.holds_all:
                at = np.flatnonzero(known)
                corners = mesh.xy[mesh.triangles[t[at]]]
                pairs = zip(corners, xy[at], strict=True)
                strict = np.array([_strictly_inside(c, p) for c, p in pairs], dtype=bool)
                known[at] = strict & certified_triangles(corners, self.held, self.need)
            if known.any():
                z[known] = self.base.interpolate(xy[known, 0], xy[known, 1])
        if self.points is not None:  # under a held point, which comes first: its z wins
            known |= _rows_in(xy, self.points)
        self.unknown.append(xy[~known])
        return z


def _strictly_inside(tri: np.ndarray, p: np.ndarray) -> bool:
    """Whether ``p`` lies strictly inside the triangle ``tri`` (3, 2), CCW (exact): the
    only triangle holding it, whichever walk finds it."""
    (ax, ay), (bx, by), (cx, cy) = tri
    x, y = p
    return bool(
        orient2d(ax, ay, bx, by, x, y) > 0.0
        and orient2d(bx, by, cx, cy, x, y) > 0.0
        and orient2d(cx, cy, ax, ay, x, y) > 0.0
    )


def tile_tin(
    tc: TileConstraints,
    points: np.ndarray,
    frame: LocalFrame,
    policy: str,
    held: Region,
    holds_all: bool,
    need: np.ndarray,
) -> tuple[TIN | None, np.ndarray | None]:
    """A tile's constrained TIN (in the run's ``frame``) and, per triangle, whether it has
    a vertex whose height the tile cannot vouch for (never certified). ``need`` gets the
    bins that would vouch for more."""
    soft = _SoftHeights(points, tc, policy, held, holds_all, need)
    try:
        tin = constrained_tin(
            TIN, points, crs=None, **tc.kwargs(), duplicate_policy=policy, origin=None,
            frame=frame, progress=None, soft_z=soft,
        )  # fmt: skip
    except DegenerateInputError:
        return None, None
    unknown = np.vstack(soft.unknown) if soft.unknown else np.zeros((0, 2))
    bad = _rows_in(tin.vertices[:, :2], unknown)
    return tin, np.asarray(bad[tin.triangles].any(axis=1), dtype=bool)


def whole_triangulation(tin: TIN) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(xy, triangles, neighbors)`` of a tile's whole constrained triangulation, before
    the boundary and holes clip it (XY in CRS units)."""
    mesh = tin.mesh
    locator = getattr(mesh, "locator", None)  # a ConstrainedMesh clipped: the whole CDT
    if locator is None:
        return mesh.xy, mesh.triangles, mesh.neighbors
    points, triangles, neighbors, _ = locator
    return points, triangles, neighbors


def whole_hull_edges(tin: TIN) -> HullEdges:
    """The hull edges of a tile's whole constrained triangulation (the open edges of a
    clipped mesh are those and its cut edges)."""
    return HullEdges.of(*whole_triangulation(tin), tin.mesh.frame)


def _rows_in(xy: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(n,) bool: the rows of ``xy`` (n, 2) equal to a row of ``table`` (k, 2)."""
    if table.shape[0] == 0 or xy.shape[0] == 0:
        return np.zeros(xy.shape[0], dtype=bool)
    view = np.dtype((np.void, 16))
    a = np.ascontiguousarray(xy, dtype=np.float64) + 0.0  # -0.0 -> 0.0
    b = np.ascontiguousarray(table[:, :2], dtype=np.float64) + 0.0
    return np.isin(a.view(view).ravel(), b.view(view).ravel())


_MARGIN = 1e-6  # of a cell: how far from every ring a centre must be to count as outside


def outside_kept(tc: TileConstraints, cx: np.ndarray, cy: np.ndarray, cell: float) -> np.ndarray:
    """Per cell centre ``(cx, cy)`` (CRS units): True when it lies strictly outside every
    boundary polygon or strictly inside a hole (exact ring tests), and so do four probes
    a millionth of a ``cell`` away on its diagonals: no kept triangle holds it, in a tile
    or in the global run. The probes keep the rounding of a centre (the scan's local
    centre is within an ulp of this one) and a boundary edge bent by a rounded crossing
    point from changing the side."""
    out = np.zeros(cx.shape[0], dtype=bool)
    if not (tc.boundary or tc.holes) or cx.size == 0:
        return out
    d = _MARGIN * cell
    probes = [(0.0, 0.0), (d, d), (d, -d), (-d, d), (-d, -d)]
    for k, (dx, dy) in enumerate(probes):
        xy = np.column_stack([cx + dx, cy + dy])
        here = np.zeros(cx.shape[0], dtype=bool)
        if tc.boundary:
            here = np.all([polygon_side(xy, p) < 0 for p in tc.boundary], axis=0)
        for p in tc.holes:
            here |= polygon_side(xy, p) > 0
        out = here if k == 0 else out & here
    return out


_BLOCKERS: dict[int, tuple[TileConstraints, Blockers]] = {}  # id -> (the constraints, theirs)


def blocking_segments(tc: TileConstraints) -> Blockers:
    """Every edge of every breakline and ring of ``tc``, indexed once per process: each is
    a union of constrained edges of the global CDT (which splits them at crossings and
    at points on them, and drops none), so it blocks visibility in it."""
    hit = _BLOCKERS.get(id(tc))
    if hit is not None and hit[0] is tc:
        return hit[1]
    parts = [line.coords[:, :2] for line in tc.breaklines]
    pieces = [np.hstack([p[:-1], p[1:]]) for p in parts]
    for poly in (*tc.boundary, *tc.holes, *tc.lakes):
        for ring in poly.rings:
            xy = ring[:, :2]
            pieces.append(np.hstack([xy, np.roll(xy, -1, axis=0)]))
    blockers = Blockers.of(np.vstack(pieces) if pieces else np.zeros((0, 4)))
    if len(_BLOCKERS) >= 4:
        _BLOCKERS.clear()
    _BLOCKERS[id(tc)] = (tc, blockers)
    return blockers

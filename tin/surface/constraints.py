"""A constrained TIN: breaklines, a boundary, holes and flattened lakes.

:meth:`tin.TIN.from_points` hands its ``breaklines``, ``boundary``, ``holes`` and
``lakes`` here. They are read with :mod:`tin.io.vectors` (arrays, shapely geometries,
vector files reprojected to the points' CRS), turned into vertices and segments of one
constrained Delaunay triangulation (:func:`tin.triangulate` with ``segments``), given
heights, and the triangles outside the boundary or inside a hole are removed.

Heights (z units) of the TIN's vertices
---------------------------------------
* an input point: its z. Points inside or on a lake's shoreline are dropped, and so is
  a point at the XY of a hard or lake vertex (the constraint's height wins); a point
  exactly on a hard breakline segment takes the height interpolated along it;
* a vertex of a **hard** breakline ((n, 3) array, 3D geometry): its own z;
* a vertex of a **soft** breakline ((n, 2)), of the boundary or of a hole: the height
  of the TIN of the points alone (linear) at that XY. It must lie inside that TIN's hull;
* a vertex of a lake's shoreline, and every constraint vertex inside a lake: the lake's
  level, its ``z`` attribute if it has one, else the lowest height of the points' TIN
  along the whole shoreline (the minimum over the shoreline's vertices and its crossings
  with the TIN's edges: the minimum of the piecewise-linear surface on it, each term from
  one segment and one triangle, see :mod:`tin.surface.shoreline`);
* a **crossing point** of two constraints (a row of the triangulation >= the input
  count): the lake level if it lies on a shoreline (within a few ulps: crossing points
  are rounded to the nearest double) or inside a lake; else, if it lies on a hard
  breakline segment, the height interpolated linearly along that segment (two hard
  segments through it whose heights differ by more than 1e-9 of their magnitude are
  refused: a TIN has one height per XY, so a bridge over a stream must be split); else
  the points' TIN's height there, as for a soft vertex.

Two constraint vertices at one XY take the hard (or lake) height; two hard ones, or a
hard one and a lake, with different heights are refused. A hard breakline with a vertex
inside a lake, or crossing a shoreline, at another height than the lake's level is
refused (hydro-flattening would break it).

Triangles kept: with a ``boundary``, those inside one of its polygons (a polygon's own
holes excluded); never those inside a ``holes`` polygon. The triangles are classified
per region of the mesh bounded by constrained edges, so the cut follows the rings
exactly. Every lake triangle has its three vertices at the level, so the linear surface
there is the level bit for bit (the facet gradient is exactly zero).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from tin.mesh.lifted import LiftedMesh
from tin.predicates import orient2d
from tin.surface._constraints import components, ring_side_kernel

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.delaunay import Triangulation
    from tin.io.vectors import Polygon, Polyline
    from tin.surface.model import TIN

__all__ = ["ConstrainedMesh", "SoftHeights", "build_constrained", "has_constraints"]

SoftHeights = Callable[[np.ndarray, list[str]], np.ndarray]
"""``soft_z(xy, what)``: the heights (k,) at ``xy`` (k, 2) that the points' TIN would give
(``what`` names each for messages)."""

# priority of a constraint vertex's height: a lake level beats a hard z beats a soft one
_SOFT, _HARD, _LAKE = 0, 1, 2
# a crossing point is on a segment when within this many ulps of its coordinates
_ULPS = 16.0


def has_constraints(*values: Any) -> bool:
    """True when any of ``breaklines``, ``boundary``, ``holes``, ``lakes`` is given."""
    for v in values:
        if v is None:
            continue
        if isinstance(v, (list, tuple)) and len(v) == 0:
            continue
        return True
    return False


def ring_side(xy: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """-1 / 0 / 1: each point of ``xy`` (k, 2) outside / on / inside ``ring``."""
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    if xy.shape[0] == 0:
        return np.zeros(0, np.int8)
    ring = np.ascontiguousarray(ring[:, :2], dtype=np.float64)
    out: np.ndarray = ring_side_kernel(
        np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]), ring
    )
    return out


def polygon_side(xy: np.ndarray, polygon: Polygon) -> np.ndarray:
    """-1 / 0 / 1 for outside / on a ring / inside (the exterior minus the holes)."""
    side = ring_side(xy, polygon.exterior)
    for hole in polygon.holes:
        h = ring_side(xy, hole)
        side = np.where(h == 0, 0, np.where(h > 0, np.minimum(side, -1), side)).astype(np.int8)
    return side


# ---------------------------------------------------------------------------- checks
def _check_finite(coords: np.ndarray, what: str) -> None:
    bad = ~np.isfinite(coords).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{what}: vertex {k} is not finite ({coords[k].tolist()})")


def _check_simple(ring: np.ndarray, what: str) -> None:
    """ValueError if two edges of the closed ring that are not neighbours meet."""
    r = ring.shape[0]
    a = ring[:, :2]
    b = np.roll(a, -1, axis=0)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    for i in range(r):
        j = np.arange(i + 1, r)
        j = j[(j != (i + 1) % r) & ((j + 1) % r != i)]
        if j.size == 0:
            continue
        box = (lo[j, 0] <= hi[i, 0]) & (hi[j, 0] >= lo[i, 0])
        box &= (lo[j, 1] <= hi[i, 1]) & (hi[j, 1] >= lo[i, 1])
        for k in j[box]:
            if _segments_meet(a[i], b[i], a[k], b[k]):
                raise ValueError(
                    f"{what}: the ring crosses itself (edge {i} meets edge {int(k)} near "
                    f"({float(a[k, 0])!r}, {float(a[k, 1])!r}))"
                )


def _segments_meet(p: np.ndarray, q: np.ndarray, r: np.ndarray, s: np.ndarray) -> bool:
    o1 = orient2d(p[0], p[1], q[0], q[1], r[0], r[1])
    o2 = orient2d(p[0], p[1], q[0], q[1], s[0], s[1])
    o3 = orient2d(r[0], r[1], s[0], s[1], p[0], p[1])
    o4 = orient2d(r[0], r[1], s[0], s[1], q[0], q[1])
    if (o1 * o2 < 0) and (o3 * o4 < 0):
        return True

    def on(a: np.ndarray, b: np.ndarray, c: np.ndarray, o: float) -> bool:
        return o == 0.0 and bool(np.all(np.minimum(a, b) <= c) and np.all(c <= np.maximum(a, b)))

    return on(p, q, r, o1) or on(p, q, s, o2) or on(r, s, p, o3) or on(r, s, q, o4)


# ---------------------------------------------------------------------------- inputs
@dataclass
class _Vertices:
    """Constraint vertices as they are gathered: XY, z (NaN: to be taken from the
    points' TIN), priority and a label for messages."""

    xy: list[np.ndarray]
    z: list[np.ndarray]
    kind: list[np.ndarray]
    what: list[str]
    segments: list[np.ndarray]
    hard_segments: list[np.ndarray]  # (k, 2) rows of the gathered vertices
    count: int = 0

    def add(self, coords: np.ndarray, z: np.ndarray, kind: int, what: str, closed: bool) -> None:
        n = coords.shape[0]
        rows = np.arange(self.count, self.count + n)
        self.xy.append(np.ascontiguousarray(coords[:, :2], dtype=np.float64))
        self.z.append(np.asarray(z, dtype=np.float64))
        self.kind.append(np.full(n, kind, np.int8))
        self.what.extend(f"{what} vertex {k}" for k in range(n))
        pairs = np.column_stack([rows[:-1], rows[1:]])
        if closed:
            pairs = np.vstack([pairs, [[rows[-1], rows[0]]]])
        self.segments.append(pairs)
        if kind == _HARD:
            self.hard_segments.append(pairs)
        self.count += n


def _label(name: str, i: int, where: str) -> str:
    """How messages name feature ``i`` of ``name`` (``where`` says its file and row)."""
    if where.startswith(name):
        return where
    return f"{name}[{i}] ({where})" if where else f"{name}[{i}]"


def _read(source: Any, kind: str, crs: Any, name: str) -> list[Any]:
    from tin.io.vectors import Polygon, Polyline, read_lines, read_polygons

    if source is None:
        return []
    read = Polyline if kind == "line" else Polygon
    if isinstance(source, (list, tuple)) and all(isinstance(s, read) for s in source):
        return list(source)  # read already (a tiled run reads them once, in its CRS)
    if kind == "line":
        return list(read_lines(source, crs=crs, name=name))
    # a lake's level comes from its ``z`` attribute; a boundary's or hole's has no use
    return list(read_polygons(source, crs=crs, name=name, z_field="z" if name == "lakes" else None))


@dataclass(frozen=True)
class Built:
    """What :func:`build_constrained` gives the TIN: the triangulation, the z of each of
    its rows, the triangles kept, the input rows kept, the lake levels."""

    triangulation: Triangulation
    z: np.ndarray
    region: np.ndarray | None
    kept_rows: np.ndarray
    lake_levels: np.ndarray
    stats: dict[str, int]


def build_constrained(
    cls: type[TIN],
    xyz: np.ndarray,
    crs: Any,
    breaklines: Any,
    boundary: Any,
    holes: Any,
    lakes: Any,
    duplicate_policy: str,
    progress: Any = None,
    soft_z: SoftHeights | None = None,
    lake_level: Callable[[int, Polygon], float] | None = None,
) -> Built:
    """The constrained triangulation of ``xyz`` (n, 3) and the heights of its rows (see
    the module notes). ``soft_z(xy, what)``, when given, stands for the points' TIN in
    every height taken from it (a tile's certified heights; lakes then need a ``z``, or
    ``lake_level(i, lake)``: the level of lake ``i`` found elsewhere, as
    :func:`tin.surface.shoreline.lowest_on_segments` of the points' TIN gives it)."""
    from tin.delaunay import triangulate
    from tin.surface.shoreline import lowest_on_segments, ring_segments

    lines: list[Polyline] = _read(breaklines, "line", crs, "breaklines")
    bounds: list[Polygon] = _read(boundary, "polygon", crs, "boundary")
    hole_polys: list[Polygon] = _read(holes, "polygon", crs, "holes")
    lake_polys: list[Polygon] = _read(lakes, "polygon", crs, "lakes")
    bad = ~np.isfinite(xyz).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(f"xyz row {k} is not finite ({xyz[k].tolist()})")

    base_tin: list[TIN] = []

    def base() -> TIN:
        """The TIN of the points alone: the heights of soft vertices and lake levels."""
        if not base_tin:
            base_tin.append(cls.from_points(xyz, duplicate_policy=duplicate_policy))
        return base_tin[0]

    def base_z(xy: np.ndarray, what: list[str]) -> np.ndarray:
        if soft_z is not None:
            return soft_z(xy, what)
        z = base().interpolate(xy[:, 0], xy[:, 1])
        out = np.isnan(z)
        if out.any():
            k = int(np.flatnonzero(out)[0])
            raise ValueError(
                f"{what[k]} at ({float(xy[k, 0])!r}, {float(xy[k, 1])!r}) is outside the "
                "points' convex hull: its height is unknown (clip it to the data)"
            )
        return z

    # lakes first: their levels
    levels = []
    for i, lake in enumerate(lake_polys):
        what = _label("lakes", i, lake.where)
        for ring in lake.rings:
            _check_finite(ring, what)
            _check_simple(ring, what)
        shore = np.vstack([r[:, :2] for r in lake.rings])
        base_z(shore, [f"{what}: shoreline vertex {k}" for k in range(len(shore))])
        if lake.z is not None:
            if not math.isfinite(lake.z):
                raise ValueError(f"{what}: its z attribute is not finite ({lake.z!r})")
            levels.append(float(lake.z))
        elif lake_level is not None:
            levels.append(float(lake_level(i, lake)))
        elif soft_z is not None:
            raise ValueError(
                f"{what} has no z attribute: its level, the lowest height of the TIN on its "
                "shoreline, needs every point at once; give the lake a z attribute"
            )
        else:
            levels.append(lowest_on_segments(base().mesh, ring_segments(lake.rings)).level)
    lake_levels = np.asarray(levels, dtype=np.float64)

    verts = _Vertices([], [], [], [], [], [])
    for i, line in enumerate(lines):
        what = _label("breaklines", i, line.where)
        _check_finite(line.coords, what)
        if line.has_z:
            verts.add(line.coords, line.coords[:, 2], _HARD, what, closed=False)
        else:
            verts.add(line.coords, np.full(len(line), np.nan), _SOFT, what, closed=False)
    for name, polys in (("boundary", bounds), ("holes", hole_polys)):
        for i, poly in enumerate(polys):
            what = _label(name, i, poly.where)
            for ring in poly.rings:
                _check_finite(ring, what)
                _check_simple(ring, what)
                verts.add(ring, np.full(len(ring), np.nan), _SOFT, what, closed=True)
    for i, lake in enumerate(lake_polys):
        what = _label("lakes", i, lake.where)
        for ring in lake.rings:
            verts.add(ring, np.full(len(ring), lake_levels[i]), _LAKE, what, closed=True)

    cxy = np.vstack(verts.xy) if verts.xy else np.zeros((0, 2))
    cz = np.concatenate(verts.z) if verts.z else np.zeros(0)
    ckind = np.concatenate(verts.kind) if verts.kind else np.zeros(0, np.int8)

    # every constraint vertex in a closed lake takes its level
    lake_of = np.full(len(cxy), -1, np.int64)
    for i, lake in enumerate(lake_polys):
        inside = polygon_side(cxy, lake) >= 0
        other = inside & (lake_of >= 0) & (lake_levels[np.maximum(lake_of, 0)] != lake_levels[i])
        if other.any():
            k = int(np.flatnonzero(other)[0])
            raise ValueError(
                f"lakes[{i}] and lakes[{int(lake_of[k])}] overlap at different levels "
                f"(at {verts.what[k]})"
            )
        hard = inside & (ckind == _HARD) & (cz != lake_levels[i])
        if hard.any():
            k = int(np.flatnonzero(hard)[0])
            raise ValueError(
                f"{verts.what[k]} (z={float(cz[k])!r}) lies in lakes[{i}] whose level is "
                f"{float(lake_levels[i])!r}: a hard breakline cannot enter a flat lake"
            )
        lake_of[inside] = i
        cz[inside] = lake_levels[i]
        ckind[inside] = _LAKE

    # one vertex per XY: the highest priority wins; two heights of one priority conflict
    uxy, first, inverse = _unique_rows(cxy)
    uz = np.full(len(uxy), np.nan)
    ukind = np.full(len(uxy), -1, np.int8)
    uwhat = [verts.what[k] for k in first]
    order = np.lexsort((np.arange(len(cxy)), -ckind.astype(np.int64)))
    for k in order:  # highest priority first, then input order
        u = inverse[k]
        if ukind[u] < 0:
            ukind[u], uz[u], uwhat[u] = ckind[k], cz[k], verts.what[k]
        elif ckind[k] == ukind[u] and ckind[k] != _SOFT and cz[k] != uz[u]:
            raise ValueError(
                f"{verts.what[k]} (z={float(cz[k])!r}) and {uwhat[u]} (z={float(uz[u])!r}) "
                "share one XY at different heights"
            )
    soft = ukind == _SOFT
    if soft.any():
        uz[soft] = base_z(uxy[soft], [uwhat[k] for k in np.flatnonzero(soft)])

    # the points: those in or on a lake are dropped, so are those under a hard/lake vertex
    n = xyz.shape[0]
    in_lake = np.zeros(n, dtype=bool)
    for lake in lake_polys:
        in_lake |= polygon_side(xyz[:, :2], lake) >= 0
    under = _rows_in(xyz[:, :2], uxy[ukind != _SOFT]) & ~in_lake
    keep = ~in_lake & ~under
    kept_rows = np.flatnonzero(keep)
    points = xyz[kept_rows]
    nk = points.shape[0]

    all_xy = np.vstack([points[:, :2], uxy])
    segs = np.vstack(verts.segments) if verts.segments else np.zeros((0, 2), np.int64)
    segs = inverse[segs] + nk
    segs = segs[segs[:, 0] != segs[:, 1]]
    cdt = triangulate(all_xy, segs, progress=progress)
    z = np.concatenate([points[:, 2], uz])

    crossings = cdt.points[all_xy.shape[0] :]
    hard_pairs = (
        inverse[np.vstack(verts.hard_segments)] if verts.hard_segments else np.zeros((0, 2))
    )
    hard_pairs = hard_pairs[hard_pairs[:, 0] != hard_pairs[:, 1]]
    if hard_pairs.shape[0]:
        # an input point or soft vertex exactly on a hard breakline (the triangulation
        # split the segment there) takes the breakline's height, as a crossing point
        # does; a hard or lake vertex on another hard segment must agree with it
        ends = np.unique(np.asarray(cdt.segments))
        ends = ends[ends < all_xy.shape[0]]
        zp = _crossing_z(
            cdt.points[ends], uxy, uz, hard_pairs.astype(np.int64), lake_polys, lake_levels
        )
        free = (ends < nk) | (ukind[np.maximum(ends - nk, 0)] == _SOFT)
        on = ends[free & ~np.isnan(zp)]
        zp = zp[free & ~np.isnan(zp)]
        if on.size:
            z[on] = zp
            dup = np.asarray(cdt.duplicates)[:nk]
            merged = np.isin(dup, on)
            z[:nk][merged] = z[dup[merged]]
    if crossings.shape[0]:
        zc = _crossing_z(crossings, uxy, uz, hard_pairs.astype(np.int64), lake_polys, lake_levels)
        todo = np.isnan(zc)
        if todo.any():
            zc[todo] = base_z(
                crossings[todo],
                [f"the crossing point {k} of two constraints" for k in range(int(todo.sum()))],
            )
        z = np.concatenate([z, zc])

    region = None
    if bounds or hole_polys:
        region = _region(cdt, bounds, hole_polys)
        if not region.any():
            raise ValueError("no triangle is left inside the boundary and outside the holes")
    stats = {
        "points_in_lakes": int(in_lake.sum()),
        "points_under_constraints": int(under.sum()),
        "constraint_vertices": len(uxy),
        "crossings": int(crossings.shape[0]),
    }
    return Built(cdt, z, region, kept_rows, lake_levels, stats)


def _unique_rows(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if xy.shape[0] == 0:
        return xy, np.zeros(0, np.int64), np.zeros(0, np.int64)
    _, first, inverse = np.unique(xy, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # keep the first-seen order
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return xy[first[order]], first[order], rank[inverse.ravel()]


def _rows_in(xy: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(n,) bool: the rows of ``xy`` equal to a row of ``table``."""
    if table.shape[0] == 0 or xy.shape[0] == 0:
        return np.zeros(xy.shape[0], dtype=bool)
    a = np.ascontiguousarray(xy, dtype=np.float64) + 0.0  # -0.0 -> 0.0
    b = np.ascontiguousarray(table, dtype=np.float64) + 0.0
    view = np.dtype((np.void, 16))
    return np.isin(a.view(view).ravel(), b.view(view).ravel())


def _near_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For point ``p`` and segments (a, b) (k, 2): whether p lies on each (within
    :data:`_ULPS` ulps) and its parameter along it."""
    o = np.floor(p)
    pa, ab = p - o - (a - o), b - a
    length2 = (ab**2).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (pa * ab).sum(axis=1) / length2
        dist = np.abs(pa[:, 0] * ab[:, 1] - pa[:, 1] * ab[:, 0]) / np.sqrt(length2)
    scale = np.maximum(np.abs(p).max(), np.abs(a).max(axis=1))
    tol = _ULPS * np.spacing(scale)
    on = (length2 > 0) & (dist <= tol) & (t >= 0) & (t <= 1)
    return on, t


def _crossing_z(
    crossings: np.ndarray,
    uxy: np.ndarray,
    uz: np.ndarray,
    hard: np.ndarray,
    lakes: list[Polygon],
    levels: np.ndarray,
) -> np.ndarray:
    """The heights of the crossing points by the module's rule; NaN: the points' TIN's."""
    out = np.full(crossings.shape[0], np.nan)
    for i, lake in enumerate(lakes):
        inside = polygon_side(crossings, lake) >= 0
        for ring in lake.rings:
            a, b = ring[:, :2], np.roll(ring[:, :2], -1, axis=0)
            for j in np.flatnonzero(~inside):
                inside[j] = bool(_near_segment(crossings[j], a, b)[0].any())
        out[inside] = levels[i]
    if hard.shape[0]:
        # segments by their lowest x: those that can hold a point are a slice
        x_lo = np.minimum(uxy[hard[:, 0], 0], uxy[hard[:, 1], 0])
        order = np.argsort(x_lo, kind="stable")
        hard, x_lo = hard[order], x_lo[order]
        width = float(np.abs(uxy[hard[:, 0], 0] - uxy[hard[:, 1], 0]).max())
        for k in range(crossings.shape[0]):
            px = crossings[k, 0]
            pad = _ULPS * float(np.spacing(abs(px) + width))
            lo, hi = np.searchsorted(x_lo, [px - width - pad, px + pad], side="left")
            sub = hard[lo : hi + 1]
            a, b = uxy[sub[:, 0]], uxy[sub[:, 1]]
            za, zb = uz[sub[:, 0]], uz[sub[:, 1]]
            on, t = _near_segment(crossings[k], a, b)
            if not on.any():
                continue
            zs = (za + t * (zb - za))[on]
            x, y = crossings[k]
            if not np.isnan(out[k]):  # on a shoreline or in a lake
                if np.abs(zs - out[k]).max() > 1e-9 * max(1.0, abs(float(out[k]))):
                    raise ValueError(
                        f"a hard breakline crosses a lake shoreline at ({float(x)!r}, "
                        f"{float(y)!r}) at z={float(zs[0])!r}, not at the lake level "
                        f"{float(out[k])!r}: a hard breakline cannot enter a flat lake"
                    )
                continue
            if np.ptp(zs) > 1e-9 * max(1.0, float(np.abs(zs).max())):
                raise ValueError(
                    f"two hard breaklines cross at ({float(x)!r}, {float(y)!r}) at different "
                    f"heights ({float(zs.min())!r} and {float(zs.max())!r}); a TIN has one "
                    "height per XY: split or drop one of them"
                )
            out[k] = zs[0]
    return out


def _region(cdt: Triangulation, bounds: list[Polygon], holes: list[Polygon]) -> np.ndarray:
    """(m,) bool: the triangles of ``cdt`` inside the boundary and outside every hole."""
    tri = np.asarray(cdt.triangles, dtype=np.int64)
    nbr = np.asarray(cdt.neighbors)
    npts = cdt.points.shape[0]
    seg = np.asarray(cdt.segments, dtype=np.int64)
    keys = np.sort(seg, axis=1) @ np.array([npts, 1])
    blocked = np.zeros(tri.shape, dtype=bool)
    for k in range(3):
        a, b = tri[:, (k + 1) % 3], tri[:, (k + 2) % 3]
        blocked[:, k] = np.isin(np.minimum(a, b) * npts + np.maximum(a, b), keys)
    label = components(np.ascontiguousarray(nbr), blocked)
    p = cdt.points
    pa, pb, pc = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    u, v = pb - pa, pc - pa
    area = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    order = np.lexsort((-area, label))
    starts = np.flatnonzero(np.r_[True, label[order][1:] != label[order][:-1]])
    rep = order[starts]  # the largest triangle of each component
    centre = (pa[rep] + pb[rep] + pc[rep]) / 3.0
    inside = np.ones(rep.size, dtype=bool) if not bounds else np.zeros(rep.size, dtype=bool)
    for poly in bounds:
        inside |= polygon_side(centre, poly) > 0
    for poly in holes:
        inside &= polygon_side(centre, poly) < 0
    keep_label = np.zeros(int(label.max()) + 1, dtype=bool)
    keep_label[label[rep]] = inside
    out: np.ndarray = keep_label[label]
    return out


# ---------------------------------------------------------------------------- the mesh
class Clipped:
    """The part of a triangulation a clipped TIN is built from: what
    :class:`tin.TIN` reads of a :class:`tin.Triangulation` (``points``, ``duplicates``,
    ``triangles``, ``neighbors``), with only the triangles of ``region`` and -1 across
    the edges to removed ones."""

    def __init__(self, cdt: Triangulation, region: np.ndarray | None) -> None:
        self.points = cdt.points
        self.duplicates = cdt.duplicates
        if region is None:
            self.triangles, self.neighbors = cdt.triangles, cdt.neighbors
            self.full_to_kept = np.arange(cdt.n_triangles)
            return
        kept = np.flatnonzero(region)
        new = np.full(region.size + 1, -1, np.int64)  # new[-1] = -1 for the hull
        new[kept] = np.arange(kept.size)
        self.triangles = np.ascontiguousarray(cdt.triangles[kept])
        self.neighbors = np.ascontiguousarray(new[cdt.neighbors[kept]].astype(np.int32))
        self.full_to_kept = new[:-1]


class ConstrainedMesh(LiftedMesh):
    """A :class:`~tin.mesh.LiftedMesh` with constrained edges: ``keep(max_edge)`` counts
    only unconstrained edges, and ``locate`` works on a clipped (non-convex) mesh by
    walking the whole constrained triangulation."""

    constrained: np.ndarray
    locator: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None

    def attach(
        self,
        constrained: np.ndarray,
        locator: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None,
    ) -> None:
        """``constrained`` (m, 3) bool: the edge opposite each corner is constrained;
        ``locator``: (points, triangles, neighbors, full_to_kept) of the whole
        triangulation when the mesh is clipped."""
        object.__setattr__(self, "constrained", _frozen_bool(constrained))
        object.__setattr__(self, "locator", locator)

    def keep(self, max_edge: float | None) -> np.ndarray:
        """(m,) bool: triangles whose longest *unconstrained* XY edge is at most
        ``max_edge`` (CRS units): a long breakline or boundary edge never removes one."""
        if max_edge is None:
            return np.ones(self.n_triangles, dtype=bool)
        lengths = np.where(self.constrained, 0.0, self.edge_lengths())
        return np.ascontiguousarray(lengths.max(axis=1) <= max_edge)

    def locate(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        locator = self.locator
        if locator is None:
            return super().locate(x, y)
        from tin.delaunay import locate_points

        points, tri, nbr, full_to_kept = locator
        full = np.asarray(locate_points(points, tri, nbr, x, y))
        out = np.where(full >= 0, full_to_kept[np.maximum(full, 0)], -1)
        # a point on the cut (an edge or vertex shared with a removed triangle) may have
        # been given the removed one: look among the kept triangles around it
        miss = np.flatnonzero((full.ravel() >= 0) & (out.ravel() < 0))
        if miss.size:
            flat = out.reshape(-1)
            xs = np.broadcast_to(np.asarray(x, dtype=np.float64), full.shape).ravel()
            ys = np.broadcast_to(np.asarray(y, dtype=np.float64), full.shape).ravel()
            removed = full.ravel()
            for k in miss:
                flat[k] = self._on_cut(int(removed[k]), xs[k], ys[k])
        return out

    def _fans(self) -> tuple[np.ndarray, np.ndarray]:
        """(start, triangles): the whole triangulation's triangles around each vertex v
        are ``triangles[start[v]:start[v + 1]]`` (built once, on the first cut point)."""
        assert self.locator is not None
        _, tri, _, _ = self.locator

        def compute() -> tuple[np.ndarray, np.ndarray]:
            corners = np.asarray(tri, dtype=np.int64).ravel()
            order = np.argsort(corners, kind="stable")
            start = np.searchsorted(corners[order], np.arange(int(corners.max()) + 2))
            return start, order // 3

        fans: tuple[np.ndarray, np.ndarray] = self.cached("cut_fans", compute)
        return fans

    def _on_cut(self, removed: int, x: float, y: float) -> int:
        """A kept triangle holding (x, y) on its closure, or -1. (x, y) was located in the
        whole triangulation's triangle ``removed``, which the clip left out: the point is
        on its closure, so a kept triangle holding it shares a vertex with ``removed``."""
        assert self.locator is not None
        points, tri, _, full_to_kept = self.locator
        start, fan = self._fans()
        for v in tri[removed]:
            for s in fan[start[v] : start[v + 1]]:
                if full_to_kept[s] < 0:
                    continue
                a, b, c = points[tri[s, 0]], points[tri[s, 1]], points[tri[s, 2]]
                if (
                    orient2d(a[0], a[1], b[0], b[1], x, y) >= 0
                    and orient2d(b[0], b[1], c[0], c[1], x, y) >= 0
                    and orient2d(c[0], c[1], a[0], a[1], x, y) >= 0
                ):
                    return int(full_to_kept[s])
        return -1


def _frozen_bool(a: np.ndarray) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=bool).view()
    out.flags.writeable = False
    return out


def constrained_edges(triangles: np.ndarray, segments: np.ndarray, n: int) -> np.ndarray:
    """(m, 3) bool: the edge opposite each corner of ``triangles`` is one of ``segments``
    (vertex pairs, any order) of a mesh of ``n`` vertices."""
    tri = np.asarray(triangles, dtype=np.int64)
    keys = np.sort(np.asarray(segments, dtype=np.int64), axis=1) @ np.array([n, 1])
    out = np.zeros(tri.shape, dtype=bool)
    for k in range(3):
        a, b = tri[:, (k + 1) % 3], tri[:, (k + 2) % 3]
        out[:, k] = np.isin(np.minimum(a, b) * n + np.maximum(a, b), keys)
    return out


def refuse_method(method: str, what: str) -> None:
    """ValueError for a method other than linear on a constrained TIN."""
    if method != "linear":
        raise ValueError(
            f"{what} {method!r} does not honour a constrained TIN's breaklines, boundary "
            "and lakes (its weights reach across constrained edges); use method='linear'"
        )


def constrained_tin(
    cls: type[TIN],
    xyz: np.ndarray,
    *,
    crs: Any,
    breaklines: Any,
    boundary: Any,
    holes: Any,
    lakes: Any,
    duplicate_policy: str,
    origin: tuple[float, float] | None,
    frame: Any,
    progress: Any,
    soft_z: SoftHeights | None = None,
) -> TIN:
    """The TIN of ``xyz`` with constraints: what :meth:`tin.TIN.from_points` returns
    (``soft_z``: see :func:`build_constrained`)."""
    from tin.crs import as_crs

    xyz = np.asarray(xyz, dtype=np.float64)
    built = build_constrained(
        cls, xyz, as_crs(crs), breaklines, boundary, holes, lakes, duplicate_policy, progress,
        soft_z,
    )  # fmt: skip
    tin = clipped_tin(
        cls,
        built.triangulation,
        built.z,
        built.region,
        crs=crs,
        duplicate_policy=duplicate_policy,
        origin=origin,
        frame=frame,
    )
    mesh = tin.mesh
    # the point bands bin the input points the TIN kept: inside the boundary, outside
    # the holes and lakes
    rows = built.kept_rows
    inside = np.ones(rows.size, dtype=bool)
    if built.region is not None:
        inside = mesh.locate(xyz[rows, 0], xyz[rows, 1]) >= 0
    rows = rows[inside]
    tin._input_xy = np.ascontiguousarray(xyz[rows, :2])
    tin._input_z = np.ascontiguousarray(xyz[rows, 2])
    levels = built.lake_levels.view()
    levels.flags.writeable = False
    tin._lake_levels = levels
    tin._constraint_stats = dict(built.stats)
    return tin


def clipped_tin(
    cls: type[TIN],
    cdt: Triangulation,
    z: np.ndarray,
    region: np.ndarray | None,
    *,
    crs: Any,
    duplicate_policy: str = "first",
    origin: tuple[float, float] | None = None,
    frame: Any = None,
) -> TIN:
    """The TIN of the constrained triangulation ``cdt`` lifted by ``z`` (one per row),
    only the triangles of ``region`` kept (all if None), with a :class:`ConstrainedMesh`
    and :attr:`tin.TIN.segments` (its point bands, lake levels and statistics are the
    caller's to set)."""
    clipped = Clipped(cdt, region)
    tin = cls(
        clipped,  # type: ignore[arg-type]  # what TIN reads of a Triangulation
        z,
        crs=crs,
        duplicate_policy=duplicate_policy,
        origin=origin,
        frame=frame,
    )
    m = tin.mesh
    mesh = ConstrainedMesh(m.xy, m.z, m.triangles, m.neighbors, m.frame)
    n_rows = cdt.points.shape[0]
    vertex_of = np.full(n_rows, -1, np.int64)
    vertex_of[tin.vertex_rows] = np.arange(tin.vertex_rows.size)
    seg = vertex_of[np.asarray(cdt.segments, dtype=np.int64)]
    seg = seg[(seg >= 0).all(axis=1)]
    flags = constrained_edges(m.triangles, seg, m.n_vertices)
    edges = np.vstack(
        [np.sort(m.triangles[:, [(k + 1) % 3, (k + 2) % 3]], axis=1)[flags[:, k]] for k in range(3)]
    )
    segments = (
        np.unique(edges, axis=0).astype(np.int32) if edges.size else np.zeros((0, 2), np.int32)
    )
    locator = None
    if region is not None:
        locator = (cdt.points, cdt.triangles, cdt.neighbors, clipped.full_to_kept)
    mesh.attach(flags, locator)
    tin.mesh = mesh
    tin.triangles, tin.neighbors = mesh.triangles, mesh.neighbors
    tin.triangulation = cdt
    tin._segments = _frozen_int(segments)
    return tin


def kept_faces(
    triangles: np.ndarray,
    neighbors: np.ndarray,
    segments: np.ndarray,
    n: int,
    kept_sides: np.ndarray,
) -> np.ndarray:
    """(m,) bool: the triangles (a mesh of ``n`` vertices, constrained edges
    ``segments``) in the regions bounded by constrained edges that lie on the kept side
    of one: a region is kept when one of its triangles has a constrained edge u -> v
    (counter-clockwise in it) whose key ``u * n + v`` is in ``kept_sides`` (sorted; the
    directed edges of the triangles of the region kept in another mesh with the same
    constrained edges). A region with no constrained edge is kept. Exact: no
    coordinates are read."""
    tri = np.asarray(triangles, dtype=np.int64)
    blocked = constrained_edges(tri, segments, n)
    label = components(np.ascontiguousarray(neighbors, dtype=np.int32), blocked)
    n_labels = int(label.max()) + 1 if label.size else 0
    keep = np.ones(n_labels, dtype=bool)
    for k in range(3):
        rows = np.flatnonzero(blocked[:, k])
        keys = tri[rows, (k + 1) % 3] * n + tri[rows, (k + 2) % 3]
        hit = np.zeros(rows.size, dtype=bool)
        if kept_sides.size:
            pos = np.minimum(np.searchsorted(kept_sides, keys), kept_sides.size - 1)
            hit = kept_sides[pos] == keys
        # every constrained edge of a region agrees: a region is on one side of the cut
        keep[label[rows]] = hit
    out: np.ndarray = keep[label]
    return out


def directed_edges(triangles: np.ndarray, n: int) -> np.ndarray:
    """The sorted keys ``u * n + v`` of the counter-clockwise edges u -> v of
    ``triangles`` (a mesh of ``n`` vertices): what :func:`kept_faces` reads."""
    tri = np.asarray(triangles, dtype=np.int64)
    keys = np.concatenate([tri[:, k] * n + tri[:, (k + 1) % 3] for k in range(3)])
    return np.sort(keys)


def _frozen_int(a: np.ndarray) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=np.int32).view()
    out.flags.writeable = False
    return out


NO_SEGMENTS = _frozen_int(np.zeros((0, 2), np.int32))
"""The segments of an unconstrained TIN: none."""
NO_LEVELS = np.zeros(0, np.float64)
NO_LEVELS.flags.writeable = False
"""The lake levels of a TIN without lakes: none."""

"""Simplified tile meshes that join watertight (a tiled ``write.mesh`` after ``simplify``).

Each tile writes the greedy simplification (:func:`tin.delaunay.greedy.greedy_constrained`)
of the global TIN *inside its core square*, with the square's four sides as seams whose
vertices both neighbours decide alike, from the global TIN alone:

* **Certified first.** A tile uses its TIN only when every triangle of it that meets the
  closed square is certified (:func:`tin.tiling.certify.certified_triangles`: a triangle
  of the global Delaunay triangulation) and every hull edge of those that meets the
  square lies on the global hull. They are then exactly the global triangles meeting the
  closed square (the argument of :func:`tin.tiling.certify.stars_certified`, over the
  square), so two tiles know the same global triangles along the side they share.
* **The section of a side.** Along a side (x = c or y = c, between two grid corners) the
  global surface is piecewise linear; its breakpoints are the vertices on the side and
  the crossings of the global edges with it. An edge crosses the open side when it
  straddles the line and the side's ends lie strictly on either side of it (exact
  predicates); its crossing is computed from its endpoints in a fixed order (the lower
  across the line first), ``t = (c - u_a) / (u_b - u_a)``, ``s = s_a + t (s_b - s_a)``,
  ``z = z_a + t (z_b - z_a)``, so both tiles get the same bits. A corner of the grid
  inside the closed hull is a breakpoint of the sides through it; its z is that of the
  global vertex there, else of the plane of the global triangle holding it whose sorted
  vertex coordinates are smallest (evaluated in the run's frame, vertices in
  lexicographic order): the same in the four tiles around it. A corner outside the hull
  is not a vertex (a rounded crossing that lands on it is dropped from the seam).
* **The seam.** Each section is simplified in 1D, deterministically (Douglas-Peucker on
  the vertical distance: split at the first breakpoint farther than ``max_error`` from the
  chord, its ends always kept), so the seam is within ``max_error`` of the global surface
  at every breakpoint, hence along the whole side (both are linear between breakpoints).
* **The tile.** Its mesh is the greedy insertion of the global vertices strictly inside
  the square into the Delaunay triangulation of the four seams' vertices and the corners
  of the convex hull of all of them (the global hull's corners inside the square): its
  domain is the square clipped to the global hull, and its edges along a side are the
  seam's consecutive vertices, shared with the neighbour: no T-junction, no gap.

The bound is certified at every vertex of the global TIN in the closed square: those
inside by the greedy loop, those on a side (and every crossing) by the seam. A tile's
vertices are global vertices and seam vertices (crossings and corners: new vertices, as
the constrained vertices of a constrained simplification).

**Constraints** (breaklines, boundary, holes, lakes): the global TIN is a clipped
constrained one and a tile uses its kept triangles meeting the square, certified as
:func:`tin.tiling.certify.stars_certified` certifies a constrained star, over the square.
Each crossing of a constrained edge with a side, and each end of one on a side, is a
breakpoint the seam keeps (the 1D simplification runs between them), so both tiles split
the edge at the same vertex. The tile's mesh starts from the constrained Delaunay
triangulation of the seams, the constrained vertices in the square, the hull corners and
the *pieces* of the constrained edges in the square (from vertex or crossing to vertex or
crossing, on the edge: the same line), and inserts with flips that never remove a
constrained edge (as :meth:`tin.TIN.simplify` of a constrained TIN does). A region of it
bounded by those pieces is kept when a global kept triangle lies on the same side of the
edge of one of its pieces (:func:`tin.surface.constraints.kept_faces`, exact), so the
boundary, holes and lakes clip it as they clip the global TIN; a lake's vertices are all
constrained, at its level, so it stays flat. Along a side the seam leaves out what the
clip removes (no kept triangle meets it there): the ends of such a gap are crossings of
ring edges, kept by both tiles, and the triangles over the gap are removed in both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from tin.predicates import orient2d
from tin.tiling.certify import HullEdges, certified_triangles, convex_hull

if TYPE_CHECKING:
    from tin.mesh.frame import LocalFrame
    from tin.mesh.lifted import LiftedMesh
    from tin.raster.raster import BoundingBox
    from tin.tiling.certify import Blockers, Region

__all__ = [
    "Seam",
    "Side",
    "SimplifiedSquare",
    "meets_box",
    "seam",
    "side_crossings",
    "simplified_square",
    "simplify_section",
    "square_certified",
    "square_sides",
    "triangles_meeting",
]


# ---------------------------------------------------------------- exact box tests
# (The numba kernels carry annotations for mypy only; numba ignores them.)
@njit(cache=True)
def _triangles_meet_box(x, y, tri, left, bottom, right, top, out):  # type: ignore[no-untyped-def]
    """``out[t]``: the closed CCW triangle ``t`` meets the closed box (separating axes:
    the box's, then each triangle edge with the four corners strictly outside it)."""
    for t in range(tri.shape[0]):
        a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
        if max(x[a], x[b], x[c]) < left or min(x[a], x[b], x[c]) > right:
            continue
        if max(y[a], y[b], y[c]) < bottom or min(y[a], y[b], y[c]) > top:
            continue
        apart = False
        for k in range(3):
            p, q = tri[t, k], tri[t, (k + 1) % 3]
            if (
                orient2d(x[p], y[p], x[q], y[q], left, bottom) < 0.0
                and orient2d(x[p], y[p], x[q], y[q], right, bottom) < 0.0
                and orient2d(x[p], y[p], x[q], y[q], right, top) < 0.0
                and orient2d(x[p], y[p], x[q], y[q], left, top) < 0.0
            ):
                apart = True
                break
        out[t] = not apart


@njit(cache=True)
def _segment_meets_box(ax, ay, bx, by, left, bottom, right, top):  # type: ignore[no-untyped-def]
    """Whether the closed segment a-b meets the closed box (exact)."""
    if max(ax, bx) < left or min(ax, bx) > right or max(ay, by) < bottom or min(ay, by) > top:
        return False
    o1 = orient2d(ax, ay, bx, by, left, bottom)
    o2 = orient2d(ax, ay, bx, by, right, bottom)
    o3 = orient2d(ax, ay, bx, by, right, top)
    o4 = orient2d(ax, ay, bx, by, left, top)
    if o1 > 0.0 and o2 > 0.0 and o3 > 0.0 and o4 > 0.0:
        return False
    return not (o1 < 0.0 and o2 < 0.0 and o3 < 0.0 and o4 < 0.0)


def _box_outside_hull(box: BoundingBox, frame: LocalFrame, hx: np.ndarray, hy: np.ndarray) -> bool:
    """Whether the closed box (CRS units) certainly misses the global hull (CCW corners
    ``hx, hy`` in the local frame): the box, widened by far more than the rounding of
    going local, lies strictly outside one hull edge or beyond the hull's extent."""
    s = frame.xy_scale
    xs = np.array([box.left - frame.origin_x, box.right - frame.origin_x]) * s
    ys = np.array([box.bottom - frame.origin_y, box.top - frame.origin_y]) * s
    pad = 1e-9 * (1.0 + float(np.abs(np.concatenate([xs, ys])).max()))
    left, right, bottom, top = xs[0] - pad, xs[1] + pad, ys[0] - pad, ys[1] + pad
    if hx.size == 0 or right < hx.min() or left > hx.max() or top < hy.min() or bottom > hy.max():
        return True
    m = hx.size
    for k in range(m):
        ax, ay, bx, by = hx[k], hy[k], hx[(k + 1) % m], hy[(k + 1) % m]
        corners = ((left, bottom), (right, bottom), (right, top), (left, top))
        if all(orient2d(ax, ay, bx, by, px, py) < 0.0 for px, py in corners):
            return True
    return False


def triangles_meeting(mesh: LiftedMesh, box: BoundingBox) -> np.ndarray:
    """The triangles of ``mesh`` that meet the closed ``box`` (CRS units; exact)."""
    tri = np.ascontiguousarray(mesh.triangles)
    x, y = np.ascontiguousarray(mesh.xy[:, 0]), np.ascontiguousarray(mesh.xy[:, 1])
    meets = np.zeros(tri.shape[0], dtype=bool)
    _triangles_meet_box(x, y, tri, box.left, box.bottom, box.right, box.top, meets)
    return np.flatnonzero(meets)


def square_certified(
    mesh: LiftedMesh,
    box: BoundingBox,
    held: Region,
    *,
    frame: LocalFrame,
    hull: tuple[np.ndarray, np.ndarray],
    need: np.ndarray | None = None,
    blockers: Blockers | None = None,
    unsure: np.ndarray | None = None,
    outline: tuple[HullEdges, bool] | None = None,
) -> np.ndarray | None:
    """The triangles of the tile's ``mesh`` that meet the closed ``box`` when they are
    provably all the global triangles that do (see the module notes), else None (``need``
    gets the bins their circumdisks may meet). No triangle meeting it: an empty array when
    the box lies outside the global hull, else None (the tile grows).

    A constrained tile gives its kept triangles as ``mesh``, ``blockers`` and ``unsure``
    as :func:`tin.tiling.certify.stars_certified` takes them, and ``outline``: the hull
    edges of its whole triangulation and whether that meets the box (the argument of
    ``stars_certified``, over the square: what the global triangulation covers of the
    square the tile's covers, and a triangle there is kept in both or in neither)."""
    tri = np.ascontiguousarray(mesh.triangles)
    used = triangles_meeting(mesh, box)
    edges, covered = (HullEdges.of_mesh(mesh), used.size > 0) if outline is None else outline
    if not covered:
        return used if _box_outside_hull(box, frame, hull[0], hull[1]) else None
    if unsure is not None and unsure[used].any():
        return None
    if used.size and not certified_triangles(mesh.xy[tri[used]], held, need, blockers).all():
        return None
    for k in range(edges.xy.shape[0]):
        (ax, ay), (bx, by) = edges.xy[k]
        if _segment_meets_box(
            ax, ay, bx, by, box.left, box.bottom, box.right, box.top
        ) and not edges.on_global_hull(k, hull):
            return None
    return used


def meets_box(xy: np.ndarray, triangles: np.ndarray, box: BoundingBox) -> bool:
    """Whether a triangle of ``triangles`` over the vertices ``xy`` (CRS units) meets the
    closed ``box`` (exact)."""
    x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    tri = np.ascontiguousarray(triangles)
    meets = np.zeros(tri.shape[0], dtype=bool)
    _triangles_meet_box(x, y, tri, box.left, box.bottom, box.right, box.top, meets)
    return bool(meets.any())


# ---------------------------------------------------------------- sides and sections
@dataclass(frozen=True)
class Side:
    """A side of a tile's square: the line ``x = c`` (``vertical``) or ``y = c``, from
    ``lo`` to ``hi`` along it (CRS units); the same floats in both tiles beside it."""

    vertical: bool
    c: float
    lo: float
    hi: float

    def point(self, s: float) -> tuple[float, float]:
        return (self.c, s) if self.vertical else (s, self.c)


def square_sides(box: BoundingBox) -> list[Side]:
    """The four sides of a tile's square (left, right, bottom, top)."""
    return [
        Side(True, box.left, box.bottom, box.top),
        Side(True, box.right, box.bottom, box.top),
        Side(False, box.bottom, box.left, box.right),
        Side(False, box.top, box.left, box.right),
    ]


def corner_height(mesh: LiftedMesh, used: np.ndarray, px: float, py: float) -> float | None:
    """The global surface's z at the grid corner ``(px, py)`` (see the module notes), or
    None outside the global hull. ``used``: the global triangles meeting the square."""
    tri = mesh.triangles[used]
    x, y = mesh.xy[:, 0], mesh.xy[:, 1]
    tx, ty = x[tri], y[tri]
    near = (tx.min(axis=1) <= px) & (tx.max(axis=1) >= px)
    near &= (ty.min(axis=1) <= py) & (ty.max(axis=1) >= py)
    tri = tri[near]  # those whose box holds the corner: a few
    holding = []
    for t in range(tri.shape[0]):
        a, b, c = (int(v) for v in tri[t])
        if (
            orient2d(x[a], y[a], x[b], y[b], px, py) >= 0.0
            and orient2d(x[b], y[b], x[c], y[c], px, py) >= 0.0
            and orient2d(x[c], y[c], x[a], y[a], px, py) >= 0.0
        ):
            holding.append(sorted((float(x[v]), float(y[v]), v) for v in (a, b, c)))
    if not holding:
        return None
    for corners in holding:
        for vx, vy, v in corners:
            if vx == px and vy == py:
                return float(mesh.z[v])
    best = min(holding, key=lambda c: [(vx, vy) for vx, vy, _ in c])
    a, b, d = (v for _, _, v in best)
    lx, ly, lz = mesh.local_x, mesh.local_y, mesh.local_z
    ux, uy, uz = lx[b] - lx[a], ly[b] - ly[a], lz[b] - lz[a]
    wx, wy, wz = lx[d] - lx[a], ly[d] - ly[a], lz[d] - lz[a]
    det = ux * wy - wx * uy
    gx, gy = (uz * wy - wz * uy) / det, (wz * ux - uz * wx) / det
    f = mesh.frame
    qx, qy = (px - f.origin_x) * f.xy_scale, (py - f.origin_y) * f.xy_scale
    return float((lz[a] + gx * (qx - lx[a]) + gy * (qy - ly[a])) / f.z_scale)


def side_crossings(
    mesh: LiftedMesh, edges: np.ndarray, side: Side
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which of ``edges`` (k, 2) vertex pairs cross the open ``side`` (exact), and where:
    ``(rows, s, z)``, each crossing computed from the endpoints in a fixed order (the
    lower across the line first), so that every tile gets the same bits."""
    x, y, z = mesh.xy[:, 0], mesh.xy[:, 1], mesh.z
    u, s = (x, y) if side.vertical else (y, x)
    a, b = edges[:, 0].astype(np.int64), edges[:, 1].astype(np.int64)
    swap = (u[a] > u[b]) | ((u[a] == u[b]) & (s[a] > s[b]))
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    c = side.c
    straddle = np.flatnonzero((u[a] < c) & (c < u[b]))
    lo_pt, hi_pt = side.point(side.lo), side.point(side.hi)
    cross = []
    for k in straddle:
        i, j = a[k], b[k]
        o_lo = orient2d(x[i], y[i], x[j], y[j], lo_pt[0], lo_pt[1])
        o_hi = orient2d(x[i], y[i], x[j], y[j], hi_pt[0], hi_pt[1])
        if o_lo * o_hi < 0.0:  # the edge crosses the open side
            cross.append(k)
    rows = np.asarray(cross, dtype=np.int64)
    ka, kb = a[rows], b[rows]
    t = (c - u[ka]) / (u[kb] - u[ka])
    return rows, s[ka] + t * (s[kb] - s[ka]), z[ka] + t * (z[kb] - z[ka])


def section(
    mesh: LiftedMesh, used: np.ndarray, side: Side, z_lo: float | None, z_hi: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The global surface along ``side``: ``(s, z)`` of its breakpoints in order along it,
    one per position (the corners first and last when in the hull: ``z_lo``, ``z_hi``),
    and ``(s, z)`` of the crossings left out (rounded onto a corner or past it; their
    distance to the seam still counts). ``used``: the global triangles meeting the
    square (all those meeting the side)."""
    tri = mesh.triangles[used].astype(np.int64)
    x, y, z = mesh.xy[:, 0], mesh.xy[:, 1], mesh.z
    u, s = (x, y) if side.vertical else (y, x)
    pairs = np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    _, sc, zc = side_crossings(mesh, np.unique(np.sort(pairs, axis=1), axis=0), side)
    c = side.c
    verts = np.unique(tri)
    on = verts[(u[verts] == c) & (s[verts] > side.lo) & (s[verts] < side.hi)]
    ss = np.concatenate([sc, s[on]])
    zz = np.concatenate([zc, z[on]])
    inner = (ss > side.lo) & (ss < side.hi)
    order = np.lexsort((zz[inner], ss[inner]))
    si, zi = ss[inner][order], zz[inner][order]
    first = np.r_[True, si[1:] != si[:-1]] if si.size else np.zeros(0, dtype=bool)
    out_s = [si[first]]
    out_z = [zi[first]]
    if z_lo is not None:
        out_s.insert(0, np.array([side.lo]))
        out_z.insert(0, np.array([z_lo]))
    if z_hi is not None:
        out_s.append(np.array([side.hi]))
        out_z.append(np.array([z_hi]))
    extra = ~first
    left_s = np.concatenate([si[extra], np.clip(ss[~inner], side.lo, side.hi)])
    left_z = np.concatenate([zi[extra], zz[~inner]])
    return np.concatenate(out_s), np.concatenate(out_z), left_s, left_z


def simplify_section(
    s: np.ndarray, z: np.ndarray, tolerance: float, forced: np.ndarray | None = None
) -> np.ndarray:
    """(k,) bool: the breakpoints ``(s, z)`` (increasing ``s``) a 1D Douglas-Peucker on
    the vertical distance keeps: both ends and the ``forced`` ones, and then the first
    breakpoint farthest from the chord of each interval between kept ones farther than
    ``tolerance``, until none is."""
    n = s.size
    keep = np.zeros(n, dtype=bool)
    if n == 0:
        return keep
    keep[0] = keep[-1] = True
    if forced is not None:
        keep |= forced
    ends = np.flatnonzero(keep)
    stack = [(int(i), int(j)) for i, j in zip(ends[:-1], ends[1:], strict=True)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        e = _chord_errors(s[i : j + 1], z[i : j + 1])
        k = int(np.argmax(e))
        if e[k] > tolerance:
            keep[i + k] = True
            stack.append((i + k, j))
            stack.append((i, i + k))
    return keep


def _chord_errors(s: np.ndarray, z: np.ndarray) -> np.ndarray:
    """|z - chord| at each point of a run whose ends define the chord (0 at the ends)."""
    w = (s - s[0]) / (s[-1] - s[0])
    return np.abs(z - (z[0] + w * (z[-1] - z[0])))


def seam_error(s: np.ndarray, z: np.ndarray, at: np.ndarray, zs: np.ndarray) -> float:
    """The largest vertical distance between the points ``(at, zs)`` and the polyline of
    the kept breakpoints ``(s, z)`` (increasing ``s``), linear between them."""
    if at.size == 0:
        return 0.0
    if s.size == 1:
        return float(np.abs(zs - z[0]).max())
    k = np.clip(np.searchsorted(s, at, side="right") - 1, 0, s.size - 2)
    w = (at - s[k]) / (s[k + 1] - s[k])
    return float(np.abs(zs - (z[k] + w * (z[k + 1] - z[k]))).max())


@dataclass(frozen=True)
class Seam:
    """A side's seam: its vertices ``xyz`` (k, 3) in order along it, and the largest
    vertical distance (z units) of the global surface's breakpoints on it to the seam."""

    xyz: np.ndarray
    error: float


def seam(
    mesh: LiftedMesh,
    used: np.ndarray,
    side: Side,
    z_lo: float | None,
    z_hi: float | None,
    max_error: float,
    segments: np.ndarray | None = None,
) -> Seam:
    """The simplified section of ``side`` (see the module notes), decided from the global
    triangles ``used`` alone; with ``segments`` (k, 2), the constrained edges among their
    edges, every crossing of one and every end of one on the side is kept."""
    s, z, left_s, left_z = section(mesh, used, side, z_lo, z_hi)
    zs = mesh.frame.z_scale
    forced = None
    if segments is not None and segments.shape[0]:
        _, sc, _ = side_crossings(mesh, segments, side)
        x, y = mesh.xy[:, 0], mesh.xy[:, 1]
        u, sv = (x, y) if side.vertical else (y, x)
        ends = np.unique(segments)
        on = ends[u[ends] == side.c]
        forced = np.isin(s, np.concatenate([sc, sv[on]]))
    keep = simplify_section(s, z * zs, max_error * zs, forced)
    error = seam_error(s[keep], z[keep] * zs, np.concatenate([s, left_s]),
                       np.concatenate([z, left_z]) * zs) / zs  # fmt: skip
    pts = [side.point(float(v)) for v in s[keep]]
    xyz = np.column_stack([np.asarray(pts, dtype=np.float64).reshape(-1, 2), z[keep]])
    return Seam(xyz, error)


# ---------------------------------------------------------------- the tile's mesh
@dataclass(frozen=True)
class SimplifiedSquare:
    """A tile's simplified mesh: ``vertices`` (n, 3) CRS units, CCW ``triangles``, per
    triangle ``slope`` and ``aspect`` (degrees), and the certified ``max_error`` (z
    units) at every global vertex of its closed square."""

    vertices: np.ndarray
    triangles: np.ndarray
    slope: np.ndarray
    aspect: np.ndarray
    max_error: float


def simplified_square(
    mesh: LiftedMesh,
    used: np.ndarray,
    box: BoundingBox,
    max_error: float,
    constrained: np.ndarray | None = None,
) -> SimplifiedSquare:
    """The simplified mesh of the global TIN in the closed ``box`` (see the module
    notes); ``mesh`` a tile TIN's mesh in the run's frame, ``used`` its triangles meeting
    the box, all certified global ones (:func:`square_certified`). ``constrained``
    (m, 3) flags the constrained edges of a constrained mesh (the edge opposite each
    corner): see :func:`_constrained_square`."""
    from tin.delaunay import triangulate
    from tin.delaunay.greedy import greedy_constrained
    from tin.errors import DegenerateInputError
    from tin.surface.model import TIN

    frame = mesh.frame
    sides = square_sides(box)
    segments = None if constrained is None else _segments_of(mesh, used, constrained)
    cz = {
        (px, py): corner_height(mesh, used, px, py)
        for px in (box.left, box.right)
        for py in (box.bottom, box.top)
    }
    seams = [
        seam(
            mesh, used, side, cz[side.point(side.lo)], cz[side.point(side.hi)], max_error, segments
        )  # fmt: skip
        for side in sides
    ]
    x, y = mesh.xy[:, 0], mesh.xy[:, 1]
    verts = np.unique(mesh.triangles[used])
    inside = verts[(x[verts] > box.left) & (x[verts] < box.right)
                   & (y[verts] > box.bottom) & (y[verts] < box.top)]  # fmt: skip
    border = np.unique(np.vstack([sm.xyz for sm in seams]), axis=0)
    if border.shape[0] and np.unique(border[:, :2], axis=0).shape[0] != border.shape[0]:
        raise RuntimeError("internal error: two seams give one corner two heights")
    xyz = np.vstack([border, np.column_stack([mesh.xy[inside], mesh.z[inside]])])
    error = max([0.0, *(sm.error for sm in seams)])
    empty = SimplifiedSquare(np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0),
                             np.zeros(0), error)  # fmt: skip
    if xyz.shape[0] < 3:
        return empty
    xy = np.ascontiguousarray(xyz[:, :2])
    corners = convex_hull(xy[:, 0], xy[:, 1])
    if corners.size < 3:
        return empty
    pieces, kept_sides = (None, None)
    if segments is not None and segments.shape[0]:
        pieces, kept_sides = _constrained_square(mesh, used, box, segments, xy)
    ends = np.zeros(0, np.int64) if pieces is None else pieces.ravel()
    seeds = np.unique(np.concatenate([np.arange(border.shape[0]), corners, ends]))
    seed_id = np.full(xy.shape[0], -1, np.int64)
    seed_id[seeds] = np.arange(seeds.size)
    try:
        seed = triangulate(xy[seeds], None if pieces is None else seed_id[pieces])
    except DegenerateInputError:
        return empty
    if pieces is not None and (
        seed.points.shape[0] != seeds.size or seed.segments.shape[0] != pieces.shape[0]
    ):
        raise RuntimeError("internal error: a tile's constrained edges do not form a CDT")
    s = frame.xy_scale
    local = (
        (xy[:, 0] - frame.origin_x) * s,
        (xy[:, 1] - frame.origin_y) * s,
        xyz[:, 2] * frame.z_scale,
    )
    result = greedy_constrained(xy, local, seed, seeds, max_error * frame.z_scale)
    error = max(error, result.error / frame.z_scale)
    if pieces is None:
        tin = TIN(result.triangulation, xyz[result.kept, 2], frame=frame)
    else:
        from tin.surface.constraints import clipped_tin, kept_faces

        assert kept_sides is not None
        rows = result.kept[np.asarray(result.triangulation.triangles, dtype=np.int64)]
        region = kept_faces(rows, result.triangulation.neighbors, pieces, xy.shape[0],
                            kept_sides)  # fmt: skip
        if not region.any():
            return empty
        tin = clipped_tin(TIN, result.triangulation, xyz[result.kept, 2], region, crs=None,
                          frame=frame)  # fmt: skip
    return SimplifiedSquare(
        tin.vertices, np.asarray(tin.triangles, dtype=np.int64),
        tin.slope("degrees"), tin.aspect(), error,
    )  # fmt: skip


def _segments_of(mesh: LiftedMesh, used: np.ndarray, constrained: np.ndarray) -> np.ndarray:
    """(k, 2) the constrained edges of the triangles ``used`` (vertex pairs, sorted)."""
    tri = mesh.triangles[used].astype(np.int64)
    flags = constrained[used]
    pairs = [tri[flags[:, k]][:, [(k + 1) % 3, (k + 2) % 3]] for k in range(3)]
    both = np.vstack(pairs) if pairs else np.zeros((0, 2), np.int64)
    return np.unique(np.sort(both, axis=1), axis=0) if both.size else both.reshape(0, 2)


def _constrained_square(
    mesh: LiftedMesh, used: np.ndarray, box: BoundingBox, segments: np.ndarray, xy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The constrained edges ``segments`` of the global TIN cut to the closed ``box``, as
    rows of ``xy`` (the square's vertices: seams first): ``(pieces, kept_sides)``, the
    sorted keys ``u * n + v`` (``n`` rows) of the pieces' directions with a kept
    triangle on their left in the global TIN (what
    :func:`tin.surface.constraints.kept_faces` reads: a removed region of the square
    stays removed). A piece's ends are its global vertices in the square and its
    crossings with the sides (those of :func:`side_crossings`, seam vertices kept by
    :func:`seam`); the piece lies on its edge, so the sides of the two agree."""
    x, y = mesh.xy[:, 0], mesh.xy[:, 1]
    found: list[list[tuple[float, float]]] = [[] for _ in range(segments.shape[0])]
    for k, (i, j) in enumerate(segments):
        for v in (i, j):
            if box.left <= x[v] <= box.right and box.bottom <= y[v] <= box.top:
                found[k].append((float(x[v]), float(y[v])))
        for px in (box.left, box.right):  # an edge through a grid corner
            for py in (box.bottom, box.top):
                if (px, py) in found[k] or orient2d(x[i], y[i], x[j], y[j], px, py) != 0.0:
                    continue
                if min(x[i], x[j]) <= px <= max(x[i], x[j]) and min(y[i], y[j]) <= py <= max(
                    y[i], y[j]
                ):
                    found[k].append((px, py))
    for side in square_sides(box):
        rows, sc, _ = side_crossings(mesh, segments, side)
        for k, sv in zip(rows, sc, strict=True):
            found[int(k)].append(side.point(float(sv)))
    row_of = {(float(a), float(b)): r for r, (a, b) in enumerate(xy)}
    tri = mesh.triangles[used].astype(np.int64)
    directed = {(int(t[m]), int(t[(m + 1) % 3])) for t in tri for m in range(3)}
    n = xy.shape[0]
    pieces, keys = [], []
    for k, (i, j) in enumerate(segments):
        ends = list(dict.fromkeys(found[k]))
        if len(ends) < 2:
            continue  # the edge only touches the square
        if len(ends) > 2 or any(e not in row_of for e in ends):
            raise RuntimeError(
                "internal error: a constrained edge meets a tile side where its seam has no "
                "vertex (a crossing rounded onto a tile corner)"
            )
        p, q = ends  # ordered from i to j along the edge
        if (p[0] - x[i]) ** 2 + (p[1] - y[i]) ** 2 > (q[0] - x[i]) ** 2 + (q[1] - y[i]) ** 2:
            p, q = q, p
        rp, rq = row_of[p], row_of[q]
        pieces.append((rp, rq))
        if (int(i), int(j)) in directed:
            keys.append(rp * n + rq)
        if (int(j), int(i)) in directed:
            keys.append(rq * n + rp)
    out = np.asarray(pieces, dtype=np.int64).reshape(-1, 2)
    return out, np.sort(np.asarray(keys, dtype=np.int64))

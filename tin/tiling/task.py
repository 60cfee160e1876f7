"""One tile of a tiled run: a TIN of the tile's points, certified core cells, growth.

:func:`compute_tile` reads the points of the tile's core plus a buffer from a
:class:`PointSource`, builds their TIN in the run's frame, computes every band on the
cells still pending and keeps the certified ones (:mod:`tin.tiling.certify`). Cells left
uncertified make the tile double its buffer and redo only the window that holds them,
until none is left (at the latest when the buffer holds every point of the run, whose TIN
is then the global one).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from tin.errors import DegenerateInputError
from tin.mesh.frame import LocalFrame
from tin.raster.raster import BoundingBox
from tin.surface.bands import RasterSpec
from tin.surface.cells import band_cells
from tin.surface.model import TIN
from tin.tiling.certify import (
    BinGrid,
    Blockers,
    Region,
    certified_cells,
    lowest_vertex_in,
    natural_cells_certified,
    nodata_cells,
    stars_certified,
    window_certified,
)
from tin.tiling.grid import TileGrid, Window

if TYPE_CHECKING:
    from tin.tiling.constrained import TileConstraints

__all__ = ["PointSource", "TileContext", "TileMesh", "TileOutput", "compute_tile"]


class PointSource(Protocol):
    """Where a tile reads its points from: memory, or the run's store on disk."""

    def read_region(self, region: Region) -> np.ndarray:
        """Every point ``(x, y, z)`` (n, 3) that ``region`` holds (in its closed box or in
        one of its extra bins), each once, with XY duplicates in input order (other
        points in any order)."""
        ...


@dataclass(frozen=True)
class TileContext:
    """What every tile of a run shares; picklable, so worker processes get it whole.

    ``bins`` tells which bins of the plane hold points (certification tests against
    them), ``hull_x, hull_y`` are the CCW convex hull of all the run's points in the local
    coordinates of ``frame``, and ``total_points`` their number: a tile that holds that
    many holds them all. With ``constraints`` (:mod:`tin.tiling.constrained`) every tile's
    TIN holds all of them, and ``frame`` and the hull include their vertices.
    """

    tiles: TileGrid
    frame: LocalFrame
    bins: BinGrid
    hull_x: np.ndarray
    hull_y: np.ndarray
    bands: tuple[RasterSpec, ...]
    max_edge: float | None
    duplicate_policy: str
    total_points: int
    certify: bool = True
    mesh: bool = False  # also the tile's share of the global mesh (TileMesh)
    constraints: TileConstraints | None = None
    # with mesh: simplify it within this vertical error (z units), per tile square with
    # seams shared by the neighbours (tin.tiling.seams); None: the global triangles
    mesh_error: float | None = None


@dataclass
class TileMesh:
    """The global triangles whose lowest vertex lies in a tile's core: ``vertices`` (n, 3)
    in CRS units, ``triangles`` (m, 3) CCW indices into them, and per triangle ``slope``
    and ``aspect`` (degrees), bit-identical to the global TIN's. Simplified
    (``TileContext.mesh_error``): the tile square's simplified mesh
    (:func:`tin.tiling.seams.simplified_square`), ``max_error`` its certified bound and
    ``source_vertices`` the global vertices of its core (each in one tile)."""

    vertices: np.ndarray
    triangles: np.ndarray
    slope: np.ndarray
    aspect: np.ndarray
    max_error: float | None = None
    source_vertices: int = 0


@dataclass
class TileOutput:
    """A tile's certified values, one (rows, cols) float64 array per band of the context
    (NaN where there is no data), with what it took to get them."""

    window: Window
    values: list[np.ndarray]
    growth_steps: int = 0
    buffer: float = 0.0
    most_points: int = 0
    core_points: int = 0
    attempts: int = 0
    pending: list[np.ndarray] = field(default_factory=list, repr=False)
    uncovered: list[tuple[float, float]] = field(default_factory=list, repr=False)
    mesh: TileMesh | None = None
    mesh_pending: bool = False

    @property
    def done(self) -> bool:
        return not self.mesh_pending and not any(p.any() for p in self.pending)


def _tile_tin(
    ctx: TileContext, points: np.ndarray, held: Region, holds_all: bool, need: np.ndarray
) -> tuple[TIN | None, np.ndarray | None]:
    """The TIN of a tile's points in the run's frame (None when they make no triangle)
    and, with constraints, which of its triangles have a vertex of unknown height (see
    :func:`tin.tiling.constrained.tile_tin`)."""
    if ctx.constraints is not None:
        from tin.tiling.constrained import tile_tin

        return tile_tin(ctx.constraints, points, ctx.frame, ctx.duplicate_policy, held,
                        holds_all or not ctx.certify, need)  # fmt: skip
    if points.shape[0] < 3:
        return None, None
    try:
        tin = TIN.from_points(points, frame=ctx.frame, duplicate_policy=ctx.duplicate_policy)
    except DegenerateInputError:
        return None, None
    return tin, None


def _band_cells(
    ctx: TileContext, tin: TIN | None, points: np.ndarray, spec: RasterSpec, window: Window
) -> tuple[np.ndarray, np.ndarray, Window]:
    """Values of one band on ``window``, the owner of every scanned cell and the scanned
    window (see :func:`tin.surface.cells.band_cells`); without a TIN, NaN and no owner.
    A point band counts the tile's ``points`` (x, y, z rows) in each cell: the points of
    the core's cells are all held. With constraints it counts those the tile's TIN keeps
    (inside the boundary, outside holes and lakes, not under a hard vertex): a rule per
    point and the rings, the same in every tile and in the global TIN."""
    mesh = None if tin is None else tin.mesh
    binned = (points, points[:, 2])
    if spec.point_band and ctx.constraints is not None and tin is not None:
        binned = tin.band_points  # those the constrained TIN keeps, by the same rule
    cells = band_cells(mesh, spec, ctx.tiles.output, window, ctx.max_edge, binned)
    return cells.values, cells.owner, cells.scanned


def _certified(
    ctx: TileContext,
    tin: TIN | None,
    held: Region,
    owner: np.ndarray,
    scanned: Window,
    window: Window,
    spec: RasterSpec,
    holds_all: bool,
    need: np.ndarray,
    points: np.ndarray,
    unsure: np.ndarray | None = None,
) -> np.ndarray:
    """Which cells of ``window`` have certified values of this band (``need`` gets the
    bins the uncertified triangles may need; ``unsure`` flags the triangles that never
    certify a cell)."""
    if holds_all or not ctx.certify:
        return np.ones(window[2:], dtype=bool)
    if spec.point_band:  # a point band's cells hold held points only
        constrained = ctx.constraints is not None
        return np.full(window[2:], tin is not None or not constrained, dtype=bool)
    if ctx.constraints is not None:
        far = _outside_boundary(ctx, owner, scanned)
    else:
        far = _far_cells(ctx, held, owner, scanned, points, need)
    if far.any():  # nodata in both runs: their triangles need no certificate
        owner = np.where(far, np.int32(-1), owner)
    mesh = None if tin is None else tin.mesh
    grid, hull = ctx.tiles.local(ctx.frame), (ctx.hull_x, ctx.hull_y)
    if spec.method in ("natural", "laplace"):  # refused with constraints
        ok = natural_cells_certified(mesh, held, owner, scanned, local_grid=grid, hull=hull,
                                     need=need)  # fmt: skip
    else:
        ok = certified_cells(mesh, held, owner, scanned, local_grid=grid, hull=hull, need=need,
                             blockers=_blockers(ctx))  # fmt: skip
    if unsure is not None:
        tri = np.where(owner <= -2, -2 - owner, owner)
        ok &= ~((tri >= 0) & unsure[np.maximum(tri, 0)])
    return window_certified(ok | far, scanned, window, spec.horn)


def _blockers(ctx: TileContext) -> Blockers | None:
    """With constraints, the segments that hide points from a tile's triangles (see
    :class:`tin.tiling.certify.Blockers`)."""
    if ctx.constraints is None:
        return None
    from tin.tiling.constrained import blocking_segments

    return blocking_segments(ctx.constraints)


def _centres(
    ctx: TileContext, rows: np.ndarray, cols: np.ndarray, scanned: Window
) -> tuple[np.ndarray, np.ndarray]:
    """The centres (CRS units) of the cells ``rows, cols`` of the window ``scanned``."""
    t = ctx.tiles
    cx = t.grid.left + (cols + scanned[1] + 0.5) * t.xres
    cy = t.grid.top - (rows + scanned[0] + 0.5) * t.yres
    return cx, cy


def _outside_boundary(ctx: TileContext, owner: np.ndarray, scanned: Window) -> np.ndarray:
    """The scanned cells without a triangle whose centre lies outside the boundary or in
    a hole (:func:`tin.tiling.constrained.outside_kept`): nodata in both runs."""
    from tin.tiling.constrained import outside_kept

    assert ctx.constraints is not None
    out = np.zeros(owner.shape, dtype=bool)
    rows, cols = np.nonzero(owner == -1)
    cx, cy = _centres(ctx, rows, cols, scanned)
    cell = min(ctx.tiles.xres, ctx.tiles.yres)
    out[rows, cols] = outside_kept(ctx.constraints, cx, cy, cell)
    return out


def _far_cells(
    ctx: TileContext,
    held: Region,
    owner: np.ndarray,
    scanned: Window,
    points: np.ndarray,
    need: np.ndarray,
) -> np.ndarray:
    """The scanned cells without a kept triangle in the tile that certainly have none in
    the global run either (:func:`tin.tiling.certify.nodata_cells`): nodata in both.
    Not with constraints: a kept triangle with constrained edges (exempt from
    ``max_edge``) may hold a centre far from all its corners."""
    far = np.zeros(owner.shape, dtype=bool)
    if ctx.max_edge is None:
        return far
    rows, cols = np.nonzero(owner < 0)
    if rows.size == 0:
        return far
    cx, cy = _centres(ctx, rows, cols, scanned)
    far[rows, cols] = nodata_cells(held, points, cx, cy, ctx.max_edge, need)
    return far


def _pending_window(core: Window, pending: np.ndarray) -> tuple[Window, int, int]:
    """The smallest window of the grid holding a band's pending cells, and its offset in
    the core."""
    rr, cc = np.nonzero(pending)
    i0, j0 = int(rr.min()), int(cc.min())
    window = Window(core[0] + i0, core[1] + j0, int(rr.max()) - i0 + 1, int(cc.max()) - j0 + 1)
    return window, i0, j0


def _in_core(ctx: TileContext, window: Window, points: np.ndarray) -> np.ndarray:
    """Which ``points`` lie in the core of the tile ``window``: its left and bottom sides
    closed, its right and top sides open except on the grid's edge, so that each point of
    the grid is in the core of exactly one tile."""
    t = ctx.tiles
    box = t.bounds_of(window)
    x, y = points[:, 0], points[:, 1]
    last_col = window[1] + window[3] == t.ncols
    right = x <= box.right if last_col else x < box.right
    top = y <= box.top if window[0] == 0 else y < box.top
    return np.asarray((x >= box.left) & right & (y >= box.bottom) & top, dtype=bool)


def _attempt(
    ctx: TileContext, source: PointSource, out: TileOutput, held: Region, need: np.ndarray
) -> int:
    """One try with the points ``held`` holds: fill the certified pending cells of every
    band (and the mesh); returns the number of points used."""
    points = source.read_region(held)
    if out.attempts == 0:
        out.core_points = int(np.count_nonzero(_in_core(ctx, out.window, points)))
    surface_pending = any(
        (ctx.constraints is not None or not o.point_band) and p.any()
        for o, p in zip(ctx.bands, out.pending, strict=True)
    )  # point bands count the points: no TIN for a run of those alone, unless constrained
    holds_all = points.shape[0] >= ctx.total_points
    tin, unsure = (
        _tile_tin(ctx, points, held, holds_all, need)
        if surface_pending or out.mesh_pending
        else (None, None)
    )
    for spec, values, pending in zip(ctx.bands, out.values, out.pending, strict=True):
        if not pending.any():
            continue
        window, i0, j0 = _pending_window(out.window, pending)
        cells, owner, scanned = _band_cells(ctx, tin, points, spec, window)
        ok = _certified(
            ctx, tin, held, owner, scanned, window, spec, holds_all, need, points, unsure
        )
        sub = pending[i0 : i0 + window[2], j0 : j0 + window[3]]
        take = sub & ok
        values[i0 : i0 + window[2], j0 : j0 + window[3]][take] = cells[take]
        sub &= ~ok
        _note_uncovered(ctx, out, sub, owner, scanned, window)
    if out.mesh_pending and tin is not None:
        _try_mesh(ctx, tin, out, held, holds_all, need, unsure)
    elif out.mesh_pending and holds_all:  # no triangle at all: an empty share
        out.mesh, out.mesh_pending = _empty_mesh(), False
    return int(points.shape[0])


def _note_uncovered(
    ctx: TileContext,
    out: TileOutput,
    pending: np.ndarray,
    owner: np.ndarray,
    scanned: Window,
    window: Window,
    most: int = 16,
) -> None:
    """Keep the centres (CRS units) of up to ``most`` pending cells that no triangle of
    the tile covers: the tile grows toward the points around them."""
    r, c = window[0] - scanned[0], window[1] - scanned[1]
    own = owner[r : r + window[2], c : c + window[3]]
    rows, cols = np.nonzero(pending & (own == -1))
    if rows.size == 0:
        return
    pick = np.linspace(0, rows.size - 1, min(most, rows.size)).astype(np.int64)
    t = ctx.tiles
    for i, j in zip(rows[pick] + window[0], cols[pick] + window[1], strict=True):
        out.uncovered.append((t.grid.left + (j + 0.5) * t.xres, t.grid.top - (i + 0.5) * t.yres))


def _bins_seen_from(held: Region, centres: list[tuple[float, float]], rays: int = 16) -> np.ndarray:
    """The first non-empty bins not yet held along ``rays`` directions from each centre,
    and their non-empty neighbours: the points whose triangles cover an empty area.

    Each ray is stepped by half a bin until it leaves the grid (it never comes back: the
    grid is a rectangle); all the steps of a centre's rays are computed at once."""
    grid = held.grid
    ncols, nrows = grid.counts.shape
    found = np.zeros(grid.counts.shape, dtype=bool)
    step = 0.5 * grid.size
    k = np.arange(1, int(2 * (ncols + nrows)) + 2, dtype=np.float64)
    angles = np.linspace(0.0, 2 * np.pi, rays, endpoint=False)
    dx, dy = step * np.cos(angles)[:, None], step * np.sin(angles)[:, None]
    wanted = (grid.counts > 0) & ~held.extra
    for cx, cy in centres:
        c = np.floor((cx + k * dx - grid.x0) / grid.size).astype(np.int64) - grid.col0
        r = np.floor((cy + k * dy - grid.y0) / grid.size).astype(np.int64) - grid.row0
        inside = (c >= 0) & (c < ncols) & (r >= 0) & (r < nrows)
        left = np.where(inside.all(axis=1), k.size, np.argmin(inside, axis=1))
        hit = np.zeros(inside.shape, dtype=bool)
        hit[inside] = wanted[c[inside], r[inside]]
        hit &= np.arange(k.size) < left[:, None]  # steps after the ray left the grid
        for ray in np.flatnonzero(hit.any(axis=1)):
            first = int(np.argmax(hit[ray]))
            hc, hr = int(c[ray, first]), int(r[ray, first])
            found[max(hc - 1, 0) : hc + 2, max(hr - 1, 0) : hr + 2] = True
    return found & (grid.counts > 0)


def _empty_mesh() -> TileMesh:
    return TileMesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0), np.zeros(0))


def _try_mesh(
    ctx: TileContext,
    tin: TIN,
    out: TileOutput,
    held: Region,
    holds_all: bool,
    need: np.ndarray,
    unsure: np.ndarray | None = None,
) -> None:
    """The tile's share of the global mesh, once every star of a core vertex is certified
    (simplified: once every triangle meeting the closed core square is). With constraints
    the stars of the kept triangles, with the hull edges of the tile's whole CDT
    (:func:`tin.tiling.certify.stars_certified`); ``unsure`` flags the triangles with a
    vertex of unknown height."""
    if ctx.mesh_error is not None:
        _try_simplified_mesh(ctx, tin, out, held, holds_all, need, unsure)
        return
    in_core = _in_core(ctx, out.window, tin.vertices)
    if not holds_all and ctx.certify:
        hull = (ctx.hull_x, ctx.hull_y)
        outline = None
        if ctx.constraints is not None:
            from tin.tiling.constrained import whole_hull_edges

            edges = whole_hull_edges(tin)
            at_core = _in_core(ctx, out.window, edges.xy[:, 0]) | _in_core(
                ctx, out.window, edges.xy[:, 1]
            )
            outline = (edges, at_core)
        if not stars_certified(tin.mesh, in_core, held, hull=hull, need=need,
                               blockers=_blockers(ctx), unsure=unsure,
                               outline=outline):  # fmt: skip
            return
    chosen = lowest_vertex_in(tin.mesh, in_core)
    faces = tin.triangles[chosen]
    used, renumbered = np.unique(faces, return_inverse=True)
    out.mesh = TileMesh(
        tin.vertices[used], renumbered.reshape(faces.shape), tin.slope("degrees")[chosen],
        tin.aspect()[chosen],
    )  # fmt: skip
    out.mesh_pending = False


def _try_simplified_mesh(
    ctx: TileContext,
    tin: TIN,
    out: TileOutput,
    held: Region,
    holds_all: bool,
    need: np.ndarray,
    unsure: np.ndarray | None = None,
) -> None:
    """The simplified mesh of the tile's square, once every triangle meeting the closed
    square is certified (with constraints: every kept one, with its heights, and the hull
    of the tile's whole CDT there is the global one; see
    :func:`tin.tiling.seams.square_certified`)."""
    from tin.tiling.seams import meets_box, simplified_square, square_certified, triangles_meeting

    assert ctx.mesh_error is not None
    box = ctx.tiles.bounds_of(out.window)
    mesh = tin.mesh
    constrained = getattr(mesh, "constrained", None) if ctx.constraints is not None else None
    if not holds_all and ctx.certify:
        outline = None
        if ctx.constraints is not None:
            from tin.tiling.constrained import whole_hull_edges, whole_triangulation

            xy, triangles, _ = whole_triangulation(tin)
            outline = (whole_hull_edges(tin), meets_box(xy, triangles, box))
        used = square_certified(
            mesh, box, held, frame=ctx.frame, hull=(ctx.hull_x, ctx.hull_y), need=need,
            blockers=_blockers(ctx), unsure=unsure, outline=outline,
        )  # fmt: skip
        if used is None:
            return
    else:  # the tile's TIN is the global one
        used = triangles_meeting(mesh, box)
    square = simplified_square(mesh, used, box, ctx.mesh_error, constrained)
    in_core = int(np.count_nonzero(_in_core(ctx, out.window, tin.vertices)))
    out.mesh = TileMesh(
        square.vertices, square.triangles, square.slope, square.aspect, square.max_error,
        in_core,
    )  # fmt: skip
    out.mesh_pending = False


def compute_tile(
    ctx: TileContext, source: PointSource, window: Window, first_buffer: float
) -> TileOutput:
    """Certified values of every band on the core ``window``, starting from a buffer of
    ``first_buffer`` (CRS units) around it.

    After each try the tile holds more points: the whole bins that the circumdisks of its
    uncertified triangles may meet or, when there are none (cells no triangle covers
    yet), a rectangle of twice the buffer. It ends at the latest when it holds every
    point (whose TIN is the global one)."""
    shape = window[2:]
    out = TileOutput(window, [np.full(shape, np.nan) for _ in ctx.bands])
    out.pending = [np.ones(shape, dtype=bool) for _ in ctx.bands]
    out.mesh_pending = ctx.mesh
    core = ctx.tiles.bounds_of(window)
    buffer = first_buffer
    held = Region.rectangle(_grown(core, buffer), ctx.bins)
    reach = 2  # bins: how far beyond the box a step may add bins (doubles as needed)
    while True:
        need = np.zeros(ctx.bins.counts.shape, dtype=bool)
        out.most_points = max(out.most_points, _attempt(ctx, source, out, held, need))
        out.attempts += 1
        if out.done:
            out.buffer = _reach(core, held, buffer)
            out.growth_steps = out.attempts - 1
            out.pending = []
            return out
        new = need & ~held.extra
        if not new.any() and out.uncovered:
            new = _bins_seen_from(held, out.uncovered) & ~held.extra
        out.uncovered = []
        if new.any():
            new, reach = _nearest(held, new, reach)
            held.extra |= new
        else:
            buffer *= 2.0
            held.box = _grown(core, buffer)


def _nearest(held: Region, new: np.ndarray, reach: int) -> tuple[np.ndarray, int]:
    """The bins of ``new`` within ``reach`` bins of the held box, doubling ``reach`` until
    there are some: the slivers on a tile's own hull have huge circumdisks, and the tile
    should grow toward the points that break them, not to everything those disks meet."""
    cols, rows = held.grid.meeting(held.box)
    ncols, nrows = new.shape
    while True:
        near = np.zeros_like(new)
        near[max(cols.start - reach, 0) : min(cols.stop + reach, ncols),
             max(rows.start - reach, 0) : min(rows.stop + reach, nrows)] = True  # fmt: skip
        if (new & near).any():
            return new & near, reach * 2
        reach *= 2


def _reach(core: BoundingBox, held: Region, buffer: float) -> float:
    """How far beyond the core the held points may lie: the box's ``buffer``, or farther
    where whole bins beyond the box were added (their far edges)."""
    cc, rr = np.nonzero(held.extra)
    if cc.size == 0:
        return buffer
    grid = held.grid
    left = grid.x0 + (cc.min() + grid.col0) * grid.size
    right = grid.x0 + (cc.max() + grid.col0 + 1) * grid.size
    bottom = grid.y0 + (rr.min() + grid.row0) * grid.size
    top = grid.y0 + (rr.max() + grid.row0 + 1) * grid.size
    beyond = (core.left - left, right - core.right, core.bottom - bottom, top - core.top)
    return float(max(buffer, *beyond))


def _grown(core: BoundingBox, buffer: float) -> BoundingBox:
    return BoundingBox(
        core.left - buffer, core.bottom - buffer, core.right + buffer, core.top + buffer
    )

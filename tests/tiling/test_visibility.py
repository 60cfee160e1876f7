"""The visibility-restricted certificate of constrained tiles (tin.tiling.certify.Blockers):
a triangle of a tile's constrained Delaunay triangulation (CDT) that it certifies is a
triangle of the global CDT (``tin.triangulate`` of all the points with the same segments,
the reference), points hidden behind a segment no longer make a tile read their bins, and
a point beside a segment's end, which the triangle sees, still does."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tin import triangulate
from tin.raster.raster import BoundingBox
from tin.tiling.certify import BinGrid, Blockers, Region, certified_triangles


def bins_of(xy, size, x0=0.0, y0=0.0):
    col = np.floor((xy[:, 0] - x0) / size).astype(np.int64)
    row = np.floor((xy[:, 1] - y0) / size).astype(np.int64)
    keys, counts = np.unique(np.column_stack([col, row]), axis=0, return_counts=True)
    table = [(int(c), int(r), int(n)) for (c, r), n in zip(keys, counts, strict=True)]
    return BinGrid.of(x0, y0, size, table)


def triangle_set(tri):
    """Each triangle of a triangulation as a frozenset of its corners' XY."""
    xy = np.asarray(tri.points)[:, :2]
    return {frozenset(map(tuple, xy[t])) for t in np.asarray(tri.triangles)}


def tile_and_global(points, vertices, segments, box):
    """The CDT of the points in ``box`` plus every constraint vertex (what a tile holds:
    the run's constraints are in every tile), and that of all of them."""
    inside = (
        (points[:, 0] >= box.left) & (points[:, 0] <= box.right)
        & (points[:, 1] >= box.bottom) & (points[:, 1] <= box.top)
    )  # fmt: skip
    n, m = points.shape[0], int(inside.sum())
    whole = triangulate(np.vstack([points, vertices]), segments + n)
    tile = triangulate(np.vstack([points[inside], vertices]), segments + m)
    return tile, whole


def certify(tile, grid, box, segments_xy):
    xy = np.asarray(tile.points)[:, :2]
    corners = xy[np.asarray(tile.triangles)]
    region = Region.rectangle(box, grid)
    need = np.zeros(grid.counts.shape, dtype=bool)
    plain = certified_triangles(corners, region)
    seen = certified_triangles(corners, region, need, Blockers.of(segments_xy))
    return corners, plain, seen, need


def lens_field():
    """Points above a 100 m constrained edge on y = 0, a few just below it."""
    rng = np.random.default_rng(3)
    above = np.column_stack([rng.uniform(-20, 120, 1500), rng.uniform(0.4, 40, 1500)])
    below = np.column_stack([rng.uniform(-20, 120, 300), rng.uniform(-40, -0.2, 300)])
    return np.round(np.vstack([above, below]), 3)


def test_a_point_just_beyond_a_constrained_edge_is_hidden():
    """The thin triangle on a long constrained edge has a disk reaching far below it:
    the points there (not held) do not keep it from being certified, and it is global."""
    points = lens_field()
    vertices = np.array([[0.0, 0.0], [100.0, 0.0]])
    segments = np.array([[0, 1]])
    box = BoundingBox(-30.0, -0.1, 130.0, 50.0)  # holds nothing below the edge
    tile, whole = tile_and_global(points, vertices, segments, box)
    grid = bins_of(points, 5.0)
    corners, plain, seen, need = certify(tile, grid, box, vertices.reshape(1, 4))
    on_edge = [
        k for k, c in enumerate(corners)
        if {(0.0, 0.0), (100.0, 0.0)} <= set(map(tuple, c))
    ]  # fmt: skip
    assert len(on_edge) == 1
    k = on_edge[0]
    assert not plain[k] and seen[k]
    assert frozenset(map(tuple, corners[k])) in triangle_set(whole)
    assert np.all(plain <= seen)
    assert seen.sum() > plain.sum()
    global_set = triangle_set(whole)
    assert all(frozenset(map(tuple, c)) in global_set for c in corners[seen])


def test_a_point_beside_a_segment_end_is_seen():
    """A point just beyond a segment's line but past its end is visible: the triangles
    whose disks hold it are not certified (and are not global); with the segment long
    enough to hide it they are."""
    rng = np.random.default_rng(5)
    above = np.round(np.column_stack([rng.uniform(-5, 25, 400), rng.uniform(0.3, 8, 400)]), 3)
    q = np.array([[20.6, -0.05]])  # beyond the line y = 0, past the end at x = 20
    points = np.vstack([above, q])
    box = BoundingBox(-10.0, 0.0, 30.0, 10.0)
    grid = bins_of(points, 2.0)
    short = np.array([[0.0, 0.0], [20.0, 0.0]])
    tile, whole = tile_and_global(points, short, np.array([[0, 1]]), box)
    corners, plain, seen, need = certify(tile, grid, box, short.reshape(1, 4))
    global_set = triangle_set(whole)
    broken = [k for k, c in enumerate(corners) if frozenset(map(tuple, c)) not in global_set]
    assert broken  # q breaks some of the tile's triangles
    assert not seen[broken].any()
    assert need[tuple(np.floor((q[0] - [grid.x0, grid.y0]) / grid.size).astype(int)
                      - [grid.col0, grid.row0])]  # fmt: skip
    long = np.array([[0.0, 0.0], [30.0, 0.0]])  # now q is behind the segment
    tile, whole = tile_and_global(points, long, np.array([[0, 1]]), box)
    corners, plain, seen, need = certify(tile, grid, box, long.reshape(1, 4))
    global_set = triangle_set(whole)
    assert all(frozenset(map(tuple, c)) in global_set for c in corners[seen])
    near_q = np.hypot(*(corners.mean(axis=1) - q[0]).T) < 3.0
    assert seen[near_q].any() and not plain[near_q].all()


def test_a_long_boundary_side_hides_the_far_side_from_its_neighbours():
    """Beside a long boundary side with data beyond it, the long thin triangles along it
    (their own edges are not the side) see nothing beyond the side: the bins beyond it
    are not needed, only those along it."""
    rng = np.random.default_rng(11)
    points = np.round(rng.uniform(-60, 260, (6000, 2)), 2)
    points = points[np.abs(points[:, 1]) > 0.05]
    vertices = np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 200.0], [0.0, 200.0]])
    ring = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    segments_xy = np.hstack([vertices[ring[:, 0]], vertices[ring[:, 1]]])
    box = BoundingBox(80.0, -0.5, 120.0, 40.0)  # a tile on the side, a little beyond held
    tile, whole = tile_and_global(points, vertices, ring, box)
    grid = bins_of(points, 10.0)  # the side is on the bins' edges
    corners, plain, seen, need = certify(tile, grid, box, segments_xy)
    global_set = triangle_set(whole)
    assert all(frozenset(map(tuple, c)) in global_set for c in corners[seen])
    centre = corners.mean(axis=1)
    along = (centre[:, 1] < 5.0) & (centre[:, 0] > 85) & (centre[:, 0] < 115)
    assert seen[along].sum() > plain[along].sum()
    # the triangles inside (those outside are clipped away): the bins they need
    inside = corners[centre[:, 1] > 0]
    region = Region.rectangle(box, grid)
    plain_need, need = np.zeros_like(need), np.zeros_like(need)
    certified_triangles(inside, region, plain_need)
    certified_triangles(inside, region, need, Blockers.of(segments_xy))
    rows = np.nonzero(need)[1] + grid.row0
    assert (np.nonzero(plain_need)[1] + grid.row0 < 0).any()  # the plain disks see beyond
    assert rows.size and (rows >= 0).all()  # only bins inside the boundary


def test_no_segments_is_the_plain_certificate():
    rng = np.random.default_rng(2)
    points = np.round(rng.uniform(0, 50, (400, 2)), 2)
    tri = triangulate(points)
    corners = points[np.asarray(tri.triangles)]
    region = Region.rectangle(BoundingBox(10.0, 10.0, 40.0, 40.0), bins_of(points, 5.0))
    a = certified_triangles(corners, region)
    b = certified_triangles(corners, region, None, Blockers.of(np.zeros((0, 4))))
    assert np.array_equal(a, b) and a.any() and not a.all()


# ---------------------------------------------------------------- adversarial
@st.composite
def fields(draw):
    """Points on a coarse lattice (ties and points exactly on segments are common) or
    random; a few segments, some long, some crossing; a held box and a bin size."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(20, 250))
    lattice = draw(st.booleans())
    if lattice:
        points = rng.integers(0, 21, (n, 2)).astype(np.float64)
    else:
        points = np.round(rng.uniform(0, 20, (n, 2)), 2)
    k = draw(st.integers(1, 8))
    ends = rng.integers(0, 21, (2 * k, 2)).astype(np.float64)
    if not lattice:
        ends = np.round(ends + rng.uniform(-0.5, 0.5, ends.shape), 2)
    corners = np.array([[-1.0, -1.0], [21.0, -1.0], [21.0, 21.0], [-1.0, 21.0]])
    vertices = np.vstack([ends, corners])
    segments = np.arange(2 * k).reshape(k, 2)
    if draw(st.booleans()):  # the hull is a ring too
        segments = np.vstack([segments, 2 * k + np.array([[0, 1], [1, 2], [2, 3], [3, 0]])])
    same = (vertices[segments[:, 0]] == vertices[segments[:, 1]]).all(axis=1)
    segments = segments[~same]
    x0, y0 = rng.uniform(-2, 14, 2).round(1)
    box = BoundingBox(x0, y0, x0 + rng.uniform(3, 10), y0 + rng.uniform(3, 10))
    size = float(draw(st.sampled_from([0.5, 1.0, 2.5, 4.0])))
    return points, vertices, segments, box, size


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fields())
def test_every_certified_triangle_is_global(field):
    points, vertices, segments, box, size = field
    if segments.shape[0] == 0:
        return
    tile, whole = tile_and_global(points, vertices, segments, box)
    grid = bins_of(points, size, -3.0, -3.0)
    segments_xy = np.hstack([vertices[segments[:, 0]], vertices[segments[:, 1]]])
    corners, plain, seen, _ = certify(tile, grid, box, segments_xy)
    assert np.all(plain <= seen)
    global_set = triangle_set(whole)
    wrong = [c for c in corners[seen] if frozenset(map(tuple, c)) not in global_set]
    assert not wrong


@pytest.mark.parametrize("side", [1e-3, 1.0, 1e3])
def test_blockers_index_finds_every_segment(side):
    """The index (which only orders the search) holds each segment in the cells it
    crosses, at any scale."""
    rng = np.random.default_rng(1)
    seg = rng.uniform(0, 100 * side, (50, 4))
    b = Blockers.of(seg)
    for k in range(seg.shape[0]):
        cells = [c for c in range(b.ncols * b.nrows) if k in b.items[b.start[c] : b.start[c + 1]]]
        assert cells
        for t in (0.0, 0.37, 1.0):
            x = seg[k, 0] + t * (seg[k, 2] - seg[k, 0])
            y = seg[k, 1] + t * (seg[k, 3] - seg[k, 1])
            c = min(int((x - b.x0) / b.size), b.ncols - 1)
            r = min(int((y - b.y0) / b.size), b.nrows - 1)
            assert r * b.ncols + c in cells

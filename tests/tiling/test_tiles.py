"""Tiled runs (tin.tiling.rasterize_tiled) against one global TIN: the same bits, always.

Every comparison is exact: np.array_equal with NaNs in the same cells, and the raw bytes.
The cases that need certification are also run with it switched off (the private
``certify=False``) to show they differ then: each test could fail.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tin.errors import DegenerateInputError
from tin.mesh import LocalFrame, local_frame
from tin.raster.raster import BoundingBox
from tin.surface import TIN
from tin.tiling import rasterize_tiled
from tin.tiling.certify import BinGrid, Region, certified_triangles, convex_hull

UTM = np.array([500_000.0, 5_000_000.0])
TIN_KEYS = ("origin", "duplicate_policy")
TILE_KEYS = ("buffer", "certify")


def single_and_tiled(xyz, resolution, tile_size, **kw):
    """(global raster data, tiled raster, report) for one set of options."""
    tin_kw = {k: kw[k] for k in TIN_KEYS if k in kw}
    raster_kw = {k: v for k, v in kw.items() if k not in TIN_KEYS + TILE_KEYS}
    single = TIN.from_points(xyz, **tin_kw).rasterize(resolution, **raster_kw)
    tiled, report = rasterize_tiled(xyz, resolution, tile_size=tile_size, **kw)
    assert tiled.transform == single.transform
    return single.data, tiled, report


def identical(a, b):
    return (
        a.shape == b.shape
        and np.array_equal(a, b, equal_nan=True)
        and np.array_equal(np.isnan(a), np.isnan(b))
        and a.tobytes() == b.tobytes()
    )


def assert_seamless(xyz, resolution, tile_size, min_tiles=16, **kw):
    single, tiled, report = single_and_tiled(xyz, resolution, tile_size, **kw)
    assert report.tiles >= min_tiles
    assert identical(tiled.data, single), np.argwhere(
        ~((tiled.data == single) | (np.isnan(tiled.data) & np.isnan(single)))
    )[:10]
    return single, report


def differs_without_certification(xyz, resolution, tile_size, **kw):
    single, tiled, _ = single_and_tiled(xyz, resolution, tile_size, certify=False, **kw)
    return not identical(tiled.data, single)


def terrain(xy):
    x, y = xy[:, 0] - xy[:, 0].min(), xy[:, 1] - xy[:, 1].min()
    return 3.0 * np.sin(x / 9.0) + 0.02 * y + 0.5 * np.cos(x * y / 50.0)


def utm_points(n, size, seed):
    """``n`` points over a size x size square at UTM offsets, quantised to 1 cm."""
    rng = np.random.default_rng(seed)
    xy = np.round(rng.uniform(0.0, size, (n, 2)) * 100.0) / 100.0 + UTM
    return np.column_stack([xy, terrain(xy)])


def cluster_and_sparse(seed=3):
    """A dense cluster beside a sparse area: small first buffers see no global triangles."""
    rng = np.random.default_rng(seed)
    dense = rng.uniform([0.0, 0.0], [30.0, 60.0], (3000, 2))
    sparse = rng.uniform([30.0, 0.0], [60.0, 60.0], (25, 2))
    xy = np.vstack([dense, sparse]) + UTM
    return np.column_stack([xy, terrain(xy)])


# ---------------------------------------------------------------- seamless runs
@pytest.mark.parametrize(
    ("band", "slope_method"),
    [("elevation", "tin"), ("slope", "tin"), ("slope", "horn"), ("aspect", "tin")],
)
def test_random_utm_points_tile_seamlessly(band, slope_method):
    xyz = utm_points(2500, 80.0, seed=1)
    assert_seamless(xyz, 1.0, 12.0, band=band, slope_method=slope_method)
    assert differs_without_certification(xyz, 1.0, 12.0, band=band, slope_method=slope_method)


def test_hillshade_and_percent_slope_with_options():
    xyz = utm_points(1500, 60.0, seed=2)
    assert_seamless(xyz, 1.0, 10.0, band="hillshade", z_factor=2.0, azimuth=100.0, altitude=30.0)
    assert_seamless(xyz, 1.0, 10.0, band="slope", units="percent", nodata=-9999.0)


def test_dense_cluster_beside_sparse_area_grows_the_buffer():
    xyz = cluster_and_sparse()
    _, report = assert_seamless(xyz, 1.0, 10.0, buffer=2.0)
    assert report.tiles_grown > 0 and report.max_buffer > report.buffer
    assert report.max_points < xyz.shape[0]  # no tile needed everything
    _, report = assert_seamless(xyz, 1.0, 10.0, band="slope", buffer=2.0)
    assert report.tiles_grown > 0
    assert differs_without_certification(xyz, 1.0, 10.0, buffer=2.0)
    assert differs_without_certification(xyz, 1.0, 10.0, band="slope", buffer=2.0)


def test_points_on_tile_boundaries_and_corners():
    rng = np.random.default_rng(4)
    edges = np.arange(0.0, 81.0, 16.0)  # tile edges of tile_size 16 on a grid from 0
    on_lines = np.column_stack([rng.choice(edges, 300), rng.uniform(0.0, 80.0, 300)])
    on_rows = np.column_stack([rng.uniform(0.0, 80.0, 300), rng.choice(edges, 300)])
    corners = np.array(np.meshgrid(edges, edges)).reshape(2, -1).T
    inner = rng.uniform(0.0, 80.0, (600, 2))
    xy = np.vstack([on_lines, on_rows, corners, inner])
    xyz = np.column_stack([xy, terrain(xy)])
    assert_seamless(xyz, 1.0, 16.0, bounds=(0.0, 0.0, 80.0, 80.0))
    assert_seamless(xyz, 1.0, 16.0, bounds=(0.0, 0.0, 80.0, 80.0), band="slope")
    kw = {"bounds": (0.0, 0.0, 80.0, 80.0), "band": "slope", "buffer": 1.0}
    assert_seamless(xyz, 1.0, 16.0, **kw)
    assert differs_without_certification(xyz, 1.0, 16.0, **kw)


def test_empty_tiles_and_tiles_with_fewer_than_three_points():
    rng = np.random.default_rng(5)
    left = rng.uniform([0.0, 0.0], [20.0, 80.0], (800, 2))
    right = rng.uniform([60.0, 0.0], [80.0, 80.0], (800, 2))
    lonely = np.array([[35.0, 41.0], [44.0, 12.0], [45.5, 13.0]])  # 1 and 2 in two tiles
    xy = np.vstack([left, right, lonely])
    xyz = np.column_stack([xy, terrain(xy)])
    single, report = assert_seamless(xyz, 1.0, 10.0, buffer=1.0)
    assert report.tiles_grown > 0
    assert np.isfinite(single[40, 30:50]).all()  # the gap is inside the hull: values
    assert differs_without_certification(xyz, 1.0, 10.0, buffer=1.0)


def test_cells_outside_the_hull_are_nodata():
    """A triangle of points: half the grid is outside the hull, certified as nodata.

    (Tiles along the diagonal side grow to all the points: the certificate knows the
    points' bounding box, not their hull, and the empty half lies inside that box.)"""
    rng = np.random.default_rng(6)
    u = rng.uniform(0.0, 1.0, (4000, 2))
    u = u[u.sum(axis=1) <= 1.0] * 64.0
    corners = np.array([[0.0, 0.0], [64.0, 0.0], [0.0, 64.0]])
    xy = np.vstack([u, corners]) + UTM
    xyz = np.column_stack([xy, terrain(xy)])
    single, report = assert_seamless(xyz, 1.0, 8.0)
    assert np.isnan(single).sum() > 0.4 * single.size
    assert report.tiles_grown < report.tiles // 2


def test_integer_grid_full_of_cocircular_ties():
    """Every square of the lattice is a cocircular tie; cell centres fall on lattice points
    (resolution 1, grid offset by half a cell) and on edges (resolution 0.5)."""
    rng = np.random.default_rng(7)
    g = np.arange(0.0, 40.0)
    xy = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    xyz = np.column_stack([xy, rng.integers(0, 50, xy.shape[0]).astype(float)])
    xyz = xyz[rng.permutation(xyz.shape[0])]
    assert_seamless(xyz, 1.0, 8.0)
    assert_seamless(xyz, 1.0, 8.0, bounds=(-0.5, -0.5, 39.5, 39.5), band="slope")
    assert_seamless(xyz, 0.5, 4.0, bounds=(0.0, 0.0, 39.0, 39.0))
    assert_seamless(xyz, 0.5, 4.0, bounds=(0.0, 0.0, 39.0, 39.0), band="slope", buffer=0.5)
    # centres on the lattice points that bound each tile's points: the hull-only rule
    kw = {"bounds": (-0.5, -0.5, 39.5, 39.5), "band": "slope", "buffer": 0.25}
    _, report = assert_seamless(xyz, 1.0, 8.0, **kw)
    assert report.tiles_grown > 0
    assert differs_without_certification(xyz, 1.0, 8.0, **kw)


def test_utm_offsets_with_a_given_origin_and_duplicates():
    xyz = utm_points(2000, 64.0, seed=8)
    dup = xyz[:200].copy()
    dup[:, 2] += 1.0
    xyz = np.vstack([xyz, dup])
    origin = (499_990.0, 4_999_980.0)
    for policy in ("first", "last", "mean", "highest"):
        assert_seamless(xyz, 0.5, 8.0, origin=origin, duplicate_policy=policy)
    assert_seamless(xyz, 1.0, 8.0, origin=origin, band="slope", slope_method="horn")
    assert differs_without_certification(xyz, 0.5, 8.0, origin=origin, buffer=1.0)


def test_max_edge():
    xyz = cluster_and_sparse(seed=9)
    single, report = assert_seamless(xyz, 1.0, 10.0, max_edge=6.0)
    assert np.isnan(single).sum() > np.isnan(TIN.from_points(xyz).rasterize(1.0).data).sum()
    assert_seamless(xyz, 1.0, 10.0, max_edge=6.0, band="slope", buffer=2.0)
    assert_seamless(xyz, 1.0, 10.0, max_edge=6.0, band="slope", slope_method="horn")
    assert differs_without_certification(xyz, 1.0, 10.0, max_edge=6.0, buffer=2.0)


def test_one_tile_and_tiles_larger_than_the_grid():
    xyz = utm_points(500, 20.0, seed=10)
    assert_seamless(xyz, 1.0, 64.0, min_tiles=1)
    assert_seamless(xyz, 1.0, 7.0, min_tiles=9, band="slope")


# ---------------------------------------------------------------- properties
lattice_or_random = st.tuples(
    st.integers(min_value=0, max_value=2**31 - 1),
    st.sampled_from(["random", "lattice", "clustered"]),
    st.integers(min_value=2, max_value=9),
    st.sampled_from([0.5, 1.0, 2.0]),
    st.sampled_from(["elevation", "slope"]),
)


# 10 examples (was 25): one example with 1 m tiles is ~600 tiles, and the test took 154 s
# of the suite; the fixed cases above cover each kind of seam on every run
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lattice_or_random)
def test_property_tiled_equals_single(case):
    seed, kind, tile_cells, resolution, band = case
    rng = np.random.default_rng(seed)
    if kind == "lattice":
        step = float(rng.choice([0.5, 1.0, 2.0]))
        g = np.arange(0.0, 24.0, step)
        xy = np.array(np.meshgrid(g, g)).reshape(2, -1).T
        xy = xy[rng.random(xy.shape[0]) < 0.8]
    elif kind == "clustered":
        centres = rng.uniform(0.0, 24.0, (4, 2))
        xy = (centres[rng.integers(0, 4, 400)] + rng.normal(0.0, 1.5, (400, 2))).round(2)
    else:
        xy = rng.uniform(0.0, 24.0, (int(rng.integers(10, 400)), 2)).round(3)
    xy = xy + UTM
    xyz = np.column_stack([xy, np.round(rng.normal(0.0, 5.0, xy.shape[0]), 2)])
    if convex_hull(xyz[:, 0], xyz[:, 1]).size < 3:
        return
    buffer = float(rng.choice([0.25, 1.0])) if rng.random() < 0.5 else "auto"
    assert_seamless(xyz, resolution, resolution * tile_cells, 1, band=band, buffer=buffer)


# ---------------------------------------------------------------- the pieces
def held(box, data):
    """The region ``box`` of a run whose points fill the square ``data`` (one bin)."""
    grid = BinGrid.of(data.left, data.bottom, data.right - data.left, [(0, 0, 1)])
    return Region.rectangle(box, grid)


def certified(tri, box, data):
    return certified_triangles(tri, held(box, data))


def test_certified_triangles_are_conservative_and_exact_on_easy_cases():
    tri = np.array([[[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]]])  # circumcircle centre (1, 1), r √2
    data = BoundingBox(-100.0, -100.0, 100.0, 100.0)
    assert certified(tri, BoundingBox(-0.5, -0.5, 2.5, 2.5), data).all()
    assert not certified(tri, BoundingBox(-0.3, -0.5, 2.5, 2.5), data).any()
    # the disk crosses the held box's left side, but there is no data beyond it
    assert certified(tri, BoundingBox(-0.3, -0.5, 2.5, 2.5), BoundingBox(0, 0, 100, 100)).all()
    # touching exactly is undecided, hence not certified
    touch = 1.0 - np.sqrt(2.0)
    assert not certified(tri, BoundingBox(touch, -0.5, 2.5, 2.5), data).any()
    sliver = np.array([[[0.0, 0.0], [1.0, 1e-17], [2.0, 0.0]]])  # a huge, ill-known circle
    far = BoundingBox(-1e4, -1e4, 1e4, 1e4)
    assert not certified(sliver, BoundingBox(-1e3, -1e3, 1e3, 1e3), far).any()
    # holding the whole data box certifies anything
    assert certified(sliver, BoundingBox(-1e3, -1e3, 1e3, 1e3), data).all()


def test_convex_hull_drops_collinear_points():
    x = np.array([0.0, 1.0, 2.0, 2.0, 0.0, 1.0, 1.0])
    y = np.array([0.0, 0.0, 0.0, 2.0, 2.0, 1.0, 2.0])
    hull = convex_hull(x, y)
    assert sorted(zip(x[hull], y[hull], strict=True)) == [(0, 0), (0, 2), (2, 0), (2, 2)]


def test_degenerate_input_raises_like_triangulate():
    line = np.column_stack([np.arange(10.0), np.arange(10.0), np.zeros(10)])
    with pytest.raises(DegenerateInputError):
        rasterize_tiled(line, 1.0, tile_size=4.0)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"tile_size": 2.5}, "tile_size"),
        ({"tile_size": 0.0}, "tile_size"),
        ({"tile_size": 4.0, "buffer": "big"}, "buffer"),
        ({"tile_size": 4.0, "buffer": -1.0}, "buffer"),
        ({"tile_size": 4.0, "band": "curvature"}, "band"),
        ({"tile_size": 4.0, "duplicate_policy": "any"}, "duplicate_policy"),
    ],
)
def test_bad_arguments(kw, match):
    xyz = utm_points(50, 10.0, seed=11)
    with pytest.raises(ValueError, match=match):
        rasterize_tiled(xyz, 1.0, **kw)


# ---------------------------------------------------------------- canonical evaluation
def test_triangles_start_at_their_smallest_vertex_and_keep_ccw():
    tin = TIN.from_points(utm_points(300, 10.0, seed=12))
    xy = tin.vertices[:, :2][tin.triangles]
    first = xy[:, 0]
    for k in (1, 2):
        other = xy[:, k]
        same_x = first[:, 0] == other[:, 0]
        assert ((first[:, 0] < other[:, 0]) | (same_x & (first[:, 1] < other[:, 1]))).all()
    d1, d2 = xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]
    assert (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] > 0).all()
    for k in range(3):  # neighbors[t, k] is across the edge opposite vertex k
        t = np.flatnonzero(tin.neighbors[:, k] >= 0)
        a, b = tin.triangles[t, (k + 1) % 3], tin.triangles[t, (k + 2) % 3]
        across = tin.triangles[tin.neighbors[t, k]]
        assert ((across == a[:, None]).any(axis=1) & (across == b[:, None]).any(axis=1)).all()


def test_facet_gradients_do_not_depend_on_row_order():
    xyz = utm_points(400, 10.0, seed=13)
    perm = np.random.default_rng(0).permutation(xyz.shape[0])
    frame = local_frame(xyz[:, :2], xyz[:, 2])
    grads = []
    for pts in (xyz, xyz[perm]):
        tin = TIN.from_points(pts, frame=frame)
        key = [tuple(map(tuple, tin.vertices[t, :2])) for t in tin.triangles]
        gx, gy = tin.mesh.gradients()
        grads.append(dict(zip(key, zip(gx.tolist(), gy.tolist(), strict=True), strict=True)))
    assert grads[0] == grads[1]


def test_frame_and_origin_arguments():
    xyz = utm_points(100, 10.0, seed=14)
    tin = TIN.from_points(xyz, origin=(499_000.0, 4_999_000.0))
    assert tin.origin == (499_000.0, 4_999_000.0)
    assert tin.frame == LocalFrame(499_000.0, 4_999_000.0, 1.0, 1.0)
    assert TIN.from_points(xyz).frame == local_frame(xyz[:, :2], xyz[:, 2])
    with pytest.raises(ValueError, match="not both"):
        TIN.from_points(xyz, origin=(0.0, 0.0), frame=(0.0, 0.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="powers of two"):
        TIN.from_points(xyz, frame=(0.0, 0.0, 3.0, 1.0))
    tiny = xyz * [1e-70, 1e-70, 1e-70]  # scaled frames are decided from the run's points
    assert local_frame(tiny[:, :2], tiny[:, 2]).xy_scale != 1.0


def test_a_window_equals_those_cells_of_the_whole_grid():
    from tin.surface.bands import RasterSpec
    from tin.surface.cells import band_cells

    tin = TIN.from_points(utm_points(1500, 40.0, seed=15))
    grid = tin.grid(0.7)
    for band, method in (("elevation", "tin"), ("slope", "tin"), ("hillshade", "horn")):
        spec = RasterSpec(band=band, slope_method=method)
        whole = band_cells(tin.mesh, spec, grid, grid.full, 5.0).values
        part = band_cells(tin.mesh, spec, grid, (7, 11, 13, 17), 5.0).values
        assert identical(part, whole[7:20, 11:28])


def test_an_empty_part_of_the_hull_needs_no_tile_of_all_points():
    """Points in an L (an empty square inside their hull, as a project of 3 LiDAR tiles
    has): the big triangles across the gap are certified from the bins around them,
    and no tile holds every point."""
    rng = np.random.default_rng(21)
    xy = rng.random((6000, 2)) * 200.0
    xy = xy[~((xy[:, 0] > 100) & (xy[:, 1] > 100))] + UTM
    xyz = np.column_stack([xy, terrain(xy)])
    _, report = assert_seamless(xyz, 2.0, 40.0)
    assert report.max_points < 0.6 * len(xyz), report


def test_tiles_on_the_data_edge_need_no_growth():
    """Points filling a square: the slivers along its sides have huge circumdisks that
    meet the squares of the edge bins beyond the held box, but not the points in them.
    With each bin's bounding box of points no tile grows (the squares alone grew 4 of
    the 25 tiles here), and the cells are still the global ones."""
    rng = np.random.default_rng(2)
    xy = np.round(rng.uniform(0.0, 200.0, (40000, 2)) * 100.0) / 100.0 + UTM
    xyz = np.column_stack([xy, terrain(xy)])
    _, report = assert_seamless(xyz, 1.0, 40.0, max_edge=8.0)
    assert report.tiles == 25 and report.tiles_grown == 0, report

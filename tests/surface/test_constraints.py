"""TIN.from_points with breaklines, a boundary, holes and lakes (tin.surface.constraints).

References: Triangle (``-p``) for the clipped triangle set, shapely for the inside of
polygons and the shoreline/edge crossings, analytic planes for breakline heights, the
unconstrained TIN for what each feature changes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tin import TIN
from tin.mesh.lifted import LiftedMesh

shapely = pytest.importorskip("shapely")
DATA = Path(__file__).resolve().parents[2] / "data_samples"


def _points(n: int = 1500, seed: int = 3, size: float = 100.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, size, (n, 2))
    z = 0.05 * xy[:, 0] + np.sin(xy[:, 1] / 9.0) + 10.0
    return np.column_stack([xy, z])


BOUNDARY = np.array([[5, 5], [95, 5], [95, 50], [50, 55], [60, 95], [5, 95.0]])  # concave
HOLE = np.array([[30, 30], [45, 28], [42, 44], [28, 40.0]])
LAKE = np.array([[10, 30], [25, 31], [24, 56], [11, 55.0]])  # across the dip at y = 42.4


def _centres(r) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.indices(r.data.shape)
    t = r.transform
    return t.c + (cols + 0.5) * t.a, t.f + (rows + 0.5) * t.e


def _xy_triangles(xy: np.ndarray, triangles: np.ndarray) -> set[frozenset[tuple[float, float]]]:
    return {frozenset(map(tuple, xy[t].tolist())) for t in triangles}


# ---------------------------------------------------------------- boundary and holes
def test_boundary_and_holes_clip_as_triangle_does():
    triangle = pytest.importorskip("triangle")
    xyz = _points()
    tin = TIN.from_points(xyz, boundary=BOUNDARY, holes=[HOLE])
    verts = np.vstack([xyz[:, :2], BOUNDARY, HOLE])
    n, b = len(xyz), len(BOUNDARY)
    ring = lambda start, k: np.column_stack([np.arange(k), (np.arange(k) + 1) % k]) + start  # noqa: E731
    segs = np.vstack([ring(n, b), ring(n + b, len(HOLE))])
    ref = triangle.triangulate(
        {"vertices": verts, "segments": segs, "holes": [HOLE.mean(axis=0)]}, "p"
    )
    expected = _xy_triangles(ref["vertices"], ref["triangles"])
    got = _xy_triangles(tin.vertices[:, :2], tin.triangles)
    assert got == expected
    # the constrained edges are the rings' edges (no points lie on them)
    assert len(tin.segments) == len(BOUNDARY) + len(HOLE)
    assert tin.constrained


def test_cells_outside_the_boundary_and_inside_holes_are_nodata():
    xyz = _points()
    tin = TIN.from_points(xyz, boundary=BOUNDARY, holes=[HOLE])
    r = tin.rasterize(1.0)
    x, y = _centres(r)
    region = shapely.Polygon(BOUNDARY).difference(shapely.Polygon(HOLE))
    inside = shapely.contains_xy(region.buffer(-1e-6), x, y)
    outside = ~shapely.contains_xy(region.buffer(1e-6), x, y)
    assert np.isfinite(r.data[inside]).all()
    assert np.isnan(r.data[outside]).all()
    # the unconstrained TIN has data there: this test fails without the boundary
    plain = TIN.from_points(xyz).rasterize(1.0, bounds=r.bounds)
    assert np.isfinite(plain.data[outside]).sum() > 1000
    # interpolate agrees, also at points on the cut (kept triangles hold them)
    assert np.isnan(tin.interpolate(37.0, 36.0))
    assert np.isfinite(tin.interpolate(*BOUNDARY[2])) and np.isfinite(tin.interpolate(*HOLE[0]))
    mid = (HOLE[0] + HOLE[1]) / 2
    assert np.isfinite(tin.interpolate(*mid))


def test_point_bands_count_only_points_inside():
    xyz = _points()
    tin = TIN.from_points(xyz, boundary=BOUNDARY, holes=[HOLE])
    count = tin.rasterize(5.0, band="count", bounds=(0, 0, 100, 100))
    region = shapely.Polygon(BOUNDARY).difference(shapely.Polygon(HOLE))
    expected = shapely.contains_xy(region, xyz[:, 0], xyz[:, 1]).sum()
    assert np.nansum(count.data) == expected < len(xyz)


# ---------------------------------------------------------------- breaklines
def test_hard_breakline_is_followed_by_the_dem():
    # points on the plane z = x; a ridge at z = 100 along y = 50.5 (cell centres on it)
    g = np.arange(0.0, 101.0, 2.0)
    gx, gy = np.meshgrid(g, g)
    xyz = np.column_stack([gx.ravel(), gy.ravel(), gx.ravel()])
    ridge = np.array([[1.0, 50.5, 100.0], [99.0, 50.5, 100.0]])
    tin = TIN.from_points(xyz, breaklines=[ridge])
    r = tin.rasterize(1.0, bounds=(0, 0, 100, 100))
    row = int((100 - 50.5) // 1.0)  # the centre row at y = 50.5
    x, y = _centres(r)
    assert np.all(y[row] == 50.5)
    on = (x[row] > 1.0) & (x[row] < 99.0)
    np.testing.assert_allclose(r.data[row][on], 100.0, rtol=0, atol=1e-9)
    plain = TIN.from_points(xyz).rasterize(1.0, bounds=(0, 0, 100, 100))
    assert np.abs(plain.data[row][on] - 100.0).min() > 1.0  # the unconstrained DEM misses it
    # the two edges of the ridge are TIN edges
    assert len(tin.segments) >= 1
    ends = tin.vertices[tin.segments][:, :, :2]
    assert np.allclose(ends[:, :, 1], 50.5)


def test_soft_breakline_takes_the_points_heights_and_is_an_edge():
    xyz = _points()
    soft = np.array([[10.0, 12.0], [80.0, 70.0], [90.0, 20.0]])
    tin = TIN.from_points(xyz, breaklines=soft)
    base = TIN.from_points(xyz)
    keep = np.isin(tin.vertices[:, 0], soft[:, 0]) & np.isin(tin.vertices[:, 1], soft[:, 1])
    np.testing.assert_array_equal(
        tin.vertices[keep, 2], base.interpolate(tin.vertices[keep, 0], tin.vertices[keep, 1])
    )
    # coverage: the constrained edges cover each input segment exactly
    ends = tin.vertices[tin.segments][:, :, :2]
    length = np.hypot(*(ends[:, 1] - ends[:, 0]).T).sum()
    assert length == pytest.approx(np.hypot(*np.diff(soft, axis=0).T).sum(), rel=1e-12)


def test_crossing_of_hard_and_soft_takes_the_hard_height():
    xyz = _points()
    hard = np.array([[10.0, 10.0, 50.0], [90.0, 90.0, 60.0]])
    soft = np.array([[10.0, 90.0], [90.0, 10.0]])
    tin = TIN.from_points(xyz, breaklines=[hard, soft])
    crossing = tin.triangulation.points[len(tin.triangulation.points) - 1]
    np.testing.assert_allclose(crossing, [50.0, 50.0], atol=1e-12)
    assert tin.interpolate(*crossing) == pytest.approx(55.0, abs=1e-9)
    other = np.array([[10.0, 90.0, 0.0], [90.0, 10.0, 0.0]])
    with pytest.raises(ValueError, match="two hard breaklines cross .* different heights"):
        TIN.from_points(xyz, breaklines=[hard, other])


def test_max_edge_ignores_constrained_edges():
    g = np.arange(0.0, 21.0, 1.0)
    gx, gy = np.meshgrid(g, g)
    xyz = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    line = np.array([[0.5, 10.5, 3.0], [19.5, 10.5, 3.0]])
    tin = TIN.from_points(xyz, breaklines=[line])
    assert tin.mesh.keep(12.0).all()
    # the plain rule (every edge counts) would remove the two triangles on the line
    assert (~LiftedMesh.keep(tin.mesh, 12.0)).sum() == 2
    r = tin.rasterize(0.25, max_edge=12.0, bounds=(0, 0, 20, 20))
    assert np.isfinite(r.data).all()
    contours = tin.contours(levels=[1.5], max_edge=12.0)
    assert len(contours) > 0


# ---------------------------------------------------------------- lakes
def _shoreline_minimum(base: TIN, ring: np.ndarray) -> float:
    """Independent reference: shapely intersections of the shoreline with every edge."""
    shore = shapely.LinearRing(ring)
    t = base.triangles
    edges = np.unique(
        np.sort(np.vstack([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1), axis=0
    )
    lines = shapely.linestrings(base.vertices[edges][:, :, :2])
    hits = shapely.intersection(lines, shore)
    pts = shapely.get_coordinates(hits[~shapely.is_empty(hits)])
    zs = np.r_[base.interpolate(pts[:, 0], pts[:, 1]), base.interpolate(ring[:, 0], ring[:, 1])]
    return float(np.nanmin(zs))


def test_lake_is_flat_at_the_lowest_shoreline_height():
    xyz = _points()
    tin = TIN.from_points(xyz, lakes=[LAKE])
    base = TIN.from_points(xyz)
    level = tin.lake_levels[0]
    assert level == pytest.approx(_shoreline_minimum(base, LAKE), abs=1e-9)
    assert level < base.interpolate(LAKE[:, 0], LAKE[:, 1]).min()  # a crossing is lower
    r = tin.rasterize(0.5)
    x, y = _centres(r)
    inside = shapely.contains_xy(shapely.Polygon(LAKE), x, y)
    assert inside.sum() > 1000
    assert np.all(r.data[inside] == level)  # bit for bit
    plain = TIN.from_points(xyz).rasterize(0.5)
    assert not np.all(plain.data[inside] == level)
    # no input point inside the lake is a vertex
    assert not shapely.contains_xy(shapely.Polygon(LAKE), *tin.vertices[:, :2].T).any()
    # slope is zero inside
    s = tin.rasterize(0.5, band="slope")
    assert np.all(s.data[inside] == 0)


def test_lake_level_from_its_z_attribute(tmp_path):
    pyogrio = pytest.importorskip("pyogrio")
    path = tmp_path / "lakes.gpkg"
    geom = shapely.to_wkb(np.array([shapely.Polygon(LAKE)], dtype=object))
    pyogrio.raw.write(
        str(path), geom, [np.array([11.25])], ["z"], driver="GPKG", geometry_type="Polygon",
        crs="EPSG:32610",
    )  # fmt: skip
    xyz = _points()
    tin = TIN.from_points(xyz, lakes=str(path), crs="EPSG:32610")
    assert tin.lake_levels.tolist() == [11.25]
    r = tin.rasterize(0.5)
    x, y = _centres(r)
    inside = shapely.contains_xy(shapely.Polygon(LAKE), x, y)
    assert np.all(r.data[inside] == 11.25)
    with pytest.raises(OSError, match="crs"):
        TIN.from_points(xyz, lakes=str(path))  # the points have no CRS


def test_lake_and_boundary_and_breaklines_together():
    xyz = _points()
    hard = np.array([[60.0, 10.0, 20.0], [60.0, 45.0, 20.0]])
    tin = TIN.from_points(xyz, breaklines=[hard], boundary=BOUNDARY, holes=[HOLE], lakes=[LAKE])
    r = tin.rasterize(0.5)
    x, y = _centres(r)
    inside = shapely.contains_xy(shapely.Polygon(LAKE), x, y)
    assert np.all(r.data[inside] == tin.lake_levels[0])
    vals = tin.interpolate(np.full(20, 60.0), np.linspace(11, 44, 20))
    np.testing.assert_allclose(vals, 20.0, atol=1e-9)


# ---------------------------------------------------------------- bands and export
def test_natural_and_other_methods_are_refused():
    tin = TIN.from_points(_points(300), boundary=BOUNDARY * 0.5 + 25)
    for method in ("natural", "laplace", "idw", "nearest"):
        with pytest.raises(ValueError, match="does not honour a constrained TIN"):
            tin.rasterize(5.0, method=method)
        with pytest.raises(ValueError, match="does not honour"):
            tin.interpolate(50.0, 50.0, method=method)


def test_slope_hillshade_contours_and_export_honour_the_clip(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    xyz = _points()
    tin = TIN.from_points(xyz, boundary=BOUNDARY, holes=[HOLE])
    region = shapely.Polygon(BOUNDARY).difference(shapely.Polygon(HOLE))
    for band in ("slope", "aspect", "hillshade"):
        r = tin.rasterize(1.0, band=band)
        x, y = _centres(r)
        outside = ~shapely.contains_xy(region.buffer(1e-6), x, y)
        nodata = np.isnan(r.data) if np.isnan(r.nodata) else r.data == r.nodata
        assert nodata[outside].all(), band
    lines = tin.contours(interval=0.5)
    coords = lines.xy
    assert shapely.contains_xy(region.buffer(1e-6), coords[:, 0], coords[:, 1]).all()
    mesh = trimesh.load(tin.export(tmp_path / "clip.ply"), process=False)
    assert len(mesh.faces) == tin.n_triangles
    edges = {tuple(sorted(e)) for e in mesh.edges.tolist()}
    assert all(tuple(s) in edges for s in tin.segments.tolist())
    assert mesh.area_faces.sum() == pytest.approx(region.area, rel=0.05)  # 3D >= 2D
    assert tin.area.planimetric == pytest.approx(region.area, rel=1e-12)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"boundary": np.array([[0, 0], [90, 90], [90, 0], [0, 50.0]])},
            r"boundary.*crosses itself",
        ),
        ({"holes": [np.array([[20, 20], [40, 40], [40, 20], [20, 30.0]])]}, r"holes\[0\].*crosses"),
        ({"lakes": [LAKE + 500]}, r"lakes\[0\].*outside the points' convex hull"),
        ({"breaklines": [np.array([[0, 0, 1], [1, np.nan, 2.0]])]}, r"breaklines\[0\].*NaN"),
        ({"breaklines": [np.array([[10, 10], [200, 10.0]])]}, r"breaklines\[0\].*outside"),
        (
            {"breaklines": [np.array([[15, 40, 99.0], [20, 45, 99.0]])], "lakes": [LAKE]},
            r"breaklines\[0\].*lakes\[0\].*cannot enter a flat lake",
        ),
        (
            {
                "breaklines": [
                    np.array([[20, 20, 1.0], [30, 30, 1.0]]),
                    np.array([[30, 30, 2.0], [40, 20, 2.0]]),
                ]
            },
            r"share one XY at different heights",
        ),
    ],
)
def test_bad_input_names_the_feature(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TIN.from_points(_points(300), **kwargs)


# ---------------------------------------------------------------- hypothesis
PLANE = (0.3, -0.2, 7.0)


def _plane(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return PLANE[0] * x + PLANE[1] * y + PLANE[2]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    offset=st.sampled_from([(0.0, 0.0), (500000.0, 5000000.0), (637000.0, 849000.0)]),
    lines=st.lists(
        st.lists(st.tuples(st.integers(0, 8), st.integers(0, 8)), min_size=2, max_size=4),
        min_size=1,
        max_size=4,
    ),
    halves=st.booleans(),
)
def test_hard_breaklines_on_a_grid(offset, lines, halves):
    """Grid points (all cocircular), breaklines on grid nodes or half-nodes (collinear,
    overlapping, through points, crossing), at UTM offsets: every breakline is covered by
    constrained edges and the TIN along it is the plane its heights lie on."""
    ox, oy = offset
    g = np.arange(0.0, 9.0)
    gx, gy = np.meshgrid(g, g)
    x, y = gx.ravel() + ox, gy.ravel() + oy
    rng = np.random.default_rng(len(lines))
    xyz = np.column_stack([x, y, rng.uniform(-50, 50, x.size)])  # not the plane
    step = 0.5 if halves else 1.0
    polylines = []
    for line in lines:
        v = np.asarray(line, dtype=float) * step
        v = v[np.r_[True, (np.diff(v, axis=0) != 0).any(axis=1)]]
        if len(v) < 2:
            continue
        lx, ly = v[:, 0] + ox, v[:, 1] + oy
        polylines.append(np.column_stack([lx, ly, _plane(v[:, 0], v[:, 1])]))
    if not polylines:
        return
    tin = TIN.from_points(xyz, breaklines=polylines)
    for line in polylines:
        a, b = line[:-1], line[1:]
        for f in (0.0, 0.25, 0.5, 1.0):
            p = a + f * (b - a)
            got = tin.interpolate(p[:, 0], p[:, 1])
            np.testing.assert_allclose(got, p[:, 2], rtol=0, atol=1e-7)
    # coverage: each input segment is a union of constrained edges
    ends = tin.vertices[tin.segments][:, :, :2]
    for line in polylines:
        for a, b in zip(line[:-1, :2], line[1:, :2], strict=True):
            d = b - a
            pa, pb = ends[:, 0] - a, ends[:, 1] - a
            cross_a = np.abs(pa[:, 0] * d[1] - pa[:, 1] * d[0])
            cross_b = np.abs(pb[:, 0] * d[1] - pb[:, 1] * d[0])
            t0 = (pa @ d) / (d @ d)
            t1 = (pb @ d) / (d @ d)
            on = (cross_a < 1e-6) & (cross_b < 1e-6)
            lo, hi = np.minimum(t0, t1)[on], np.maximum(t0, t1)[on]
            inside = (lo >= -1e-12) & (hi <= 1 + 1e-12)
            covered = (np.minimum(hi[inside], 1) - np.maximum(lo[inside], 0)).sum()
            assert covered == pytest.approx(1.0, abs=1e-9)


# ---------------------------------------------------------------- real data
def test_autzen_contours_as_hard_breaklines():
    from tin.io import read_lines, read_text

    cloud = read_text(DATA / "autzen_ground.csv", crs="EPSG:2994")
    path = DATA / "autzen_breaklines.gpkg"
    tin = TIN.from_points(cloud, breaklines=str(path))
    assert tin.crs.to_epsg() == 2994
    lines = read_lines(path, crs="EPSG:2994")
    assert len(lines) == 8
    plain = TIN.from_points(cloud)
    worst_plain = 0.0
    for line in lines:
        level = line.coords[0, 2]
        assert np.all(line.coords[:, 2] == level)
        v = line.coords
        # each vertex is a TIN vertex at the level, exactly
        key = {
            tuple(p): z
            for p, z in zip(tin.vertices[:, :2].tolist(), tin.vertices[:, 2], strict=True)
        }
        assert all(key[tuple(p)] == level for p in v[:, :2].tolist())
        # the surface on the line is the level, to rounding (slivers between contour
        # vertices a few hundredths of a foot apart cost up to 1e-6 ft)
        at_vertices = tin.interpolate(v[:, 0], v[:, 1])
        np.testing.assert_allclose(at_vertices, level, rtol=0, atol=1e-5)
        mid = (v[:-1, :2] + v[1:, :2]) / 2
        np.testing.assert_allclose(tin.interpolate(mid[:, 0], mid[:, 1]), level, rtol=0, atol=1e-5)
        worst_plain = max(worst_plain, float(np.nanmax(np.abs(plain.interpolate(*mid.T) - level))))
    assert worst_plain > 0.1  # the unconstrained TIN does not follow the contours
    # the DEM: cells whose centre lies within 0.01 ft of a line are at its level to
    # 0.05 ft (the facets there are steeper than 1:5 nowhere near the lines)
    r = tin.rasterize(1.0)
    t = r.transform
    near_cells = 0
    for line in lines:
        for a, b in zip(line.coords[:-1], line.coords[1:], strict=True):
            lo, hi = np.minimum(a[:2], b[:2]) - 0.01, np.maximum(a[:2], b[:2]) + 0.01
            cols = np.arange(int((lo[0] - t.c) // t.a), int((hi[0] - t.c) // t.a) + 1)
            rows = np.arange(int((hi[1] - t.f) // t.e), int((lo[1] - t.f) // t.e) + 1)
            cc, rr = np.meshgrid(cols, rows)
            x, y = t.c + (cc + 0.5) * t.a, t.f + (rr + 0.5) * t.e
            d = shapely.distance(shapely.LineString([a[:2], b[:2]]), shapely.points(x, y))
            near = d <= 0.01
            near_cells += int(near.sum())
            np.testing.assert_allclose(r.data[rr[near], cc[near]], a[2], rtol=0, atol=0.05)
    assert near_cells > 10


def test_vector_file_in_another_crs_is_reprojected(tmp_path):
    pyogrio = pytest.importorskip("pyogrio")
    pyproj = pytest.importorskip("pyproj")
    from tin.io import read_lines, read_text

    cloud = read_text(DATA / "autzen_ground.csv", crs="EPSG:2994")
    line = read_lines(DATA / "autzen_breaklines.gpkg", crs="EPSG:2994")[4].coords
    to_geo = pyproj.Transformer.from_crs("EPSG:2994", "EPSG:4326", always_xy=True)
    lon, lat = to_geo.transform(line[:, 0], line[:, 1])
    path = tmp_path / "geo.gpkg"
    geom = shapely.to_wkb(np.array([shapely.LineString(np.column_stack([lon, lat, line[:, 2]]))]))
    pyogrio.raw.write(
        str(path), geom, [], [], driver="GPKG", geometry_type="LineString Z", crs="EPSG:4326"
    )
    tin = TIN.from_points(cloud, breaklines=[str(path)])
    back = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:2994", always_xy=True)
    x, y = back.transform(lon, lat)
    np.testing.assert_allclose(np.column_stack([x, y]), line[:, :2], atol=1e-4)  # round trip
    np.testing.assert_allclose(tin.interpolate(np.asarray(x), np.asarray(y)), line[0, 2], atol=1e-5)
    with pytest.raises(OSError, match="crs"):
        TIN.from_points(cloud.xyz, breaklines=str(path))  # the points have no CRS


def test_overlapping_hard_breaklines_must_agree():
    xyz = _points(400)
    a = np.array([[20.0, 50.0, 5.0], [80.0, 50.0, 5.0]])
    inside = np.array([[40.0, 50.0, 5.0], [60.0, 50.0, 5.0]])  # collinear, overlapping
    tin = TIN.from_points(xyz, breaklines=[a, inside])
    np.testing.assert_allclose(tin.interpolate(np.linspace(21, 79, 30), np.full(30, 50.0)), 5.0)
    higher = np.array([[40.0, 50.0, 9.0], [60.0, 50.0, 9.0]])
    with pytest.raises(ValueError, match="different heights"):
        TIN.from_points(xyz, breaklines=[a, higher])
    soft = np.array([[50.0, 20.0], [50.0, 50.0], [50.0, 80.0]])  # a soft vertex on a
    tin = TIN.from_points(xyz, breaklines=[a, soft])
    assert tin.interpolate(50.0, 50.0) == pytest.approx(5.0, abs=1e-12)

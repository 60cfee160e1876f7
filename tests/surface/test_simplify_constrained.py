"""TIN.simplify on a constrained TIN (issue 20 with issue 18's breaklines, boundary,
holes and lakes): every constrained vertex and edge kept, the result the CDT of the
vertices kept, clipped as the source.

References: the bound is re-measured by interpolating the simplified TIN at every source
vertex; the mesh is compared with TIN.from_points / tin.triangulate of the kept vertices
and the same constraints (a fresh build, not the greedy kernel) and with Triangle
(``-p``); the lakes with their levels; shapely for the inside of the removed regions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import tin
from tin import TIN

DATA = Path(__file__).resolve().parents[2] / "data_samples"

BOUNDARY = np.array([[5, 5], [95, 5], [95, 50], [50, 55], [60, 95], [5, 95.0]])  # concave
HOLE = np.array([[30, 30], [45, 28], [42, 44], [28, 40.0]])
LAKE = np.array([[10, 30], [25, 31], [24, 56], [11, 55.0]])
HARD = np.array([[8.0, 60.0, 12.0], [50.0, 70.0, 14.0], [90.0, 20.0, 11.0]])
SOFT = np.array([[15.0, 10.0], [40.0, 90.0]])  # crosses the hard line and the lake


def _points(n: int = 1500, seed: int = 3, size: float = 100.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, size, (n, 2))
    z = 0.05 * xy[:, 0] + np.sin(xy[:, 1] / 9.0) + 0.4 * np.cos(xy[:, 0] / 5.0) + 10.0
    return np.column_stack([xy, z])


FEATURES = {
    "breaklines": dict(breaklines=[HARD, SOFT]),
    "clipped": dict(breaklines=[HARD, SOFT], boundary=BOUNDARY, holes=[HOLE], lakes=[LAKE]),
    "lake": dict(lakes=[LAKE]),
}


def _xy_triangles(xy: np.ndarray, triangles: np.ndarray) -> set[frozenset[tuple[float, float]]]:
    return {frozenset(map(tuple, xy[t].tolist())) for t in triangles}


def _xy_edges(xy: np.ndarray, pairs: np.ndarray) -> set[frozenset[tuple[float, float]]]:
    return {frozenset(map(tuple, xy[p].tolist())) for p in np.asarray(pairs)}


def _mesh_edges(t: TIN) -> set[frozenset[tuple[float, float]]]:
    tri = t.triangles
    pairs = np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    return _xy_edges(t.vertices[:, :2], pairs)


def _measured(source: TIN, simple: TIN) -> float:
    v = source.vertices
    z = simple.interpolate(v[:, 0], v[:, 1])
    assert np.isfinite(z).all(), "a source vertex fell outside the simplified TIN"
    return float(np.abs(z - v[:, 2]).max())


def _check(source: TIN, max_error: float, features: dict, **limits: int) -> TIN:
    simple = source.simplify(max_error, **limits)
    record = simple.simplification
    assert record is not None and record.source_vertices == source.n_vertices
    # the certified bound is the measured one, at every source vertex of the kept region
    assert _measured(source, simple) == pytest.approx(simple.max_error, rel=1e-9, abs=1e-9)
    if record.stopped_by == "max_error":
        assert simple.max_error <= max_error
    # vertices: a subset of the source's with their z; every constrained vertex kept
    src = {tuple(p) for p in source.vertices.tolist()}
    assert all(tuple(p) in src for p in simple.vertices.tolist())
    kept = {tuple(p) for p in simple.vertices.tolist()}
    constrained = source.vertices[np.unique(source.segments)]
    assert all(tuple(p) in kept for p in constrained.tolist())
    # the same constrained edges, and each is an edge of the mesh
    assert simple.constrained
    sxy, vxy = source.vertices[:, :2], simple.vertices[:, :2]
    assert _xy_edges(vxy, simple.segments) == _xy_edges(sxy, source.segments)
    assert _xy_edges(sxy, source.segments) <= _mesh_edges(simple)
    # the mesh is the constrained Delaunay TIN of the kept vertices, clipped the same way:
    # a fresh build from them with the same features
    assert simple.crs == source.crs
    ref = TIN.from_points(simple.vertices, crs=source.crs, **features)
    assert _xy_triangles(vxy, simple.triangles) == _xy_triangles(ref.vertices[:, :2], ref.triangles)
    return simple


@pytest.mark.parametrize("name", sorted(FEATURES))
@pytest.mark.parametrize("max_error", [0.3, 0.05])
def test_constrained_simplify_is_the_cdt_of_the_kept_vertices(name, max_error):
    features = FEATURES[name]
    source = TIN.from_points(_points(), **features)
    simple = _check(source, max_error, features)
    assert simple.n_vertices < source.n_vertices
    assert simple.simplification.stopped_by == "max_error"
    np.testing.assert_array_equal(simple.lake_levels, source.lake_levels)
    assert simple.constraint_stats == source.constraint_stats


def test_removed_regions_stay_removed_and_lakes_stay_flat():
    shapely = pytest.importorskip("shapely")
    features = FEATURES["clipped"]
    source = TIN.from_points(_points(), **features)
    simple = source.simplify(0.2)
    g = np.linspace(0.5, 99.5, 120)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    pts = shapely.points(x, y)
    inside = shapely.contains(shapely.Polygon(BOUNDARY), pts) & ~shapely.intersects(
        shapely.Polygon(HOLE), pts
    )
    outside = ~shapely.intersects(shapely.Polygon(BOUNDARY), pts) | shapely.contains(
        shapely.Polygon(HOLE), pts
    )
    z = simple.interpolate(x, y)
    assert np.isnan(z[outside]).all()
    assert np.isfinite(z[inside]).all()
    # the same cells are nodata as in the source
    np.testing.assert_array_equal(np.isnan(z), np.isnan(source.interpolate(x, y)))
    lake = shapely.contains(shapely.Polygon(LAKE), pts)
    assert lake.sum() > 50
    assert np.all(z[lake] == simple.lake_levels[0])
    # the facets inside the lake are exactly flat, as in the DEM
    r = simple.rasterize(1.0)
    cx = r.transform.c + (np.arange(r.data.shape[1]) + 0.5) * r.transform.a
    cy = r.transform.f + (np.arange(r.data.shape[0]) + 0.5) * r.transform.e
    xx, yy = np.meshgrid(cx, cy)
    in_lake = shapely.contains(shapely.Polygon(LAKE), shapely.points(xx, yy))
    assert np.all(r.data[in_lake] == simple.lake_levels[0])


def test_deterministic():
    features = FEATURES["clipped"]
    source = TIN.from_points(_points(), **features)
    a, b = source.simplify(0.1), source.simplify(0.1)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.triangles, b.triangles)
    np.testing.assert_array_equal(a.segments, b.segments)
    assert a.max_error == b.max_error


def test_plane_keeps_only_the_constraints_and_the_hull():
    """On a plane nothing but the constrained vertices and the hull's corners is needed."""
    x, y = np.meshgrid(np.arange(0.0, 41.0), np.arange(0.0, 31.0))
    xyz = np.column_stack([x.ravel(), y.ravel(), (0.3 * x - 0.2 * y + 4.0).ravel()])
    line = np.array([[3.5, 2.5], [20.25, 17.5], [37.5, 6.5]])  # soft: heights of the plane
    source = TIN.from_points(xyz, breaklines=[line])
    simple = _check(source, 1e-9, {"breaklines": [line]})
    assert simple.n_vertices == 4 + 3
    assert simple.max_error < 1e-12


def test_triangulation_with_segments_matches_triangle():
    """A TIN of tin.triangulate(points, segments) directly; the reference is Triangle's
    CDT of the kept vertices and the segments (``-pc``; random points: no cocircular ties)."""
    triangle = pytest.importorskip("triangle")
    xyz = _points(800, seed=11)
    rng = np.random.default_rng(5)
    segs = rng.choice(len(xyz), size=(12, 2), replace=False)
    tri = tin.triangulate(xyz[:, :2], segments=segs)
    z = np.concatenate([xyz[:, 2], np.full(tri.points.shape[0] - len(xyz), np.nan)])
    if tri.points.shape[0] > len(xyz):  # crossing points: the height of the plain TIN
        plain = TIN.from_points(xyz)
        extra = tri.points[len(xyz) :]
        z[len(xyz) :] = plain.interpolate(extra[:, 0], extra[:, 1])
    source = TIN(tri, z)
    simple = source.simplify(0.1)
    assert _measured(source, simple) == pytest.approx(simple.max_error, rel=1e-9, abs=1e-9)
    assert simple.max_error <= 0.1
    sxy = np.asarray(tri.points)
    vxy = simple.vertices[:, :2]
    row = {p: i for i, p in enumerate(map(tuple, vxy.tolist()))}
    pieces = np.array([[row[tuple(sxy[a])], row[tuple(sxy[b])]] for a, b in tri.segments])
    ref = triangle.triangulate({"vertices": vxy, "segments": pieces}, "pc")
    assert len(ref["vertices"]) == len(vxy)
    assert _xy_triangles(vxy, simple.triangles) == _xy_triangles(ref["vertices"], ref["triangles"])
    out = simple.triangulation
    assert _xy_edges(np.asarray(out.points), out.segments) == _xy_edges(sxy, tri.segments)


def test_limits_count_from_the_constraints():
    features = FEATURES["clipped"]
    source = TIN.from_points(_points(), **features)
    start = source.simplify(1e9)  # the constraints and the hull alone
    with pytest.raises(ValueError, match=r"smallest possible max_triangles is \d+") as info:
        source.simplify(0.01, max_triangles=start.n_triangles - 1)
    assert f"is {start.n_triangles}" in str(info.value)
    assert "constraints" in str(info.value)
    with pytest.raises(ValueError, match=f"smallest possible max_vertices is {start.n_vertices}"):
        source.simplify(0.01, max_vertices=start.n_vertices - 1)
    assert source.simplify(0.01, max_triangles=start.n_triangles).n_triangles == start.n_triangles
    capped = _check(source, 0.001, features, max_triangles=start.n_triangles + 40)
    assert capped.simplification.stopped_by == "max_triangles"
    assert start.n_triangles + 39 <= capped.n_triangles <= start.n_triangles + 40
    capped = _check(source, 0.001, features, max_vertices=start.n_vertices + 15)
    assert capped.simplification.stopped_by == "max_vertices"
    assert capped.n_vertices == start.n_vertices + 15


def test_autzen_contours_as_breaklines():
    from tin.io import read_text

    cloud = read_text(DATA / "autzen_ground.csv", crs="EPSG:2994")
    features = {"breaklines": str(DATA / "autzen_breaklines.gpkg")}
    source = TIN.from_points(cloud, **features)
    simple = _check(source, 0.5, features)
    assert simple.n_vertices < source.n_vertices / 2


segments_case = st.tuples(
    st.lists(
        st.tuples(st.integers(0, 12), st.integers(0, 12), st.integers(-30, 30)),
        min_size=8,
        max_size=60,
        unique_by=lambda p: (p[0], p[1]),
    ),
    st.lists(st.tuples(st.integers(0, 59), st.integers(0, 59)), min_size=1, max_size=8),
    st.sampled_from([0.01, 0.5, 3.0]),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(segments_case)
# three segments crossing near (131/19, 124/19): two crossing points one unit in the last
# place apart, a sliver whose float plane missed its vertices by 0.0175 (tin.mesh.gradients)
@example(
    (
        [(0, 5, 0), (1, 0, 0), (1, 4, 1), (8, 7, 0), (11, 12, 0), (6, 11, 0), (0, 0, 0),
         (7, 6, 0), (2, 0, 0)],
        [(0, 1), (13, 26), (29, 39), (43, 59)],
        0.01,
    )
)  # fmt: skip
def test_hypothesis_grids_with_segments(case):
    """Integer grids (collinear points, cocircular ties) with crossing, touching and
    collinear segments: the bound holds and the mesh is tin.triangulate's CDT of the
    kept vertices and the source's constrained edges."""
    raw, pairs, max_error = case
    xyz = np.array(raw, dtype=np.float64)
    n = len(xyz)
    segs = np.array([(a % n, b % n) for a, b in pairs if a % n != b % n], dtype=np.int64)
    if segs.size == 0:
        return
    try:
        tri = tin.triangulate(xyz[:, :2], segments=segs)
    except tin.DegenerateInputError:
        return
    extra = tri.points[n:]
    z = xyz[:, 2]
    if len(extra):  # crossing points: interpolated along the first segment through them
        plain = TIN(tin.triangulate(xyz[:, :2]), xyz[:, 2])
        z = np.concatenate([z, plain.interpolate(extra[:, 0], extra[:, 1])])
    source = TIN(tri, z)
    simple = source.simplify(max_error)
    assert _measured(source, simple) == pytest.approx(simple.max_error, rel=1e-9, abs=1e-9)
    assert simple.max_error <= max_error
    sxy = np.asarray(tri.points)
    vxy = simple.vertices[:, :2]
    row = {p: i for i, p in enumerate(map(tuple, vxy.tolist()))}
    pieces = np.array([[row[tuple(sxy[a])], row[tuple(sxy[b])]] for a, b in tri.segments])
    ref = tin.triangulate(vxy, segments=pieces)
    assert ref.points.shape[0] == len(vxy)
    assert _xy_triangles(vxy, simple.triangles) == _xy_triangles(vxy, ref.triangles)
    out = simple.triangulation
    assert _xy_edges(np.asarray(out.points), out.segments) == _xy_edges(sxy, tri.segments)


def test_the_simplified_triangulation_takes_inserts():
    """The kernel's mesh is a working constrained Triangulation: insert() keeps its
    segments and gives the CDT of all its points (a fresh tin.triangulate)."""
    source = TIN.from_points(_points(400), breaklines=[HARD, SOFT])
    tri = source.simplify(0.3).triangulation
    segments = np.array(tri.segments)
    tri.insert(np.array([[33.3, 44.4], [71.1, 12.2], [50.5, 50.5]]))
    xy = np.asarray(tri.points)
    assert _xy_edges(xy, tri.segments) == _xy_edges(xy, segments)
    ref = tin.triangulate(xy, segments=segments)
    assert _xy_triangles(xy, tri.triangles) == _xy_triangles(xy, ref.triangles)

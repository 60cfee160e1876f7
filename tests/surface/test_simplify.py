"""TIN.simplify: greedy insertion with a certified vertical error (issue 20).

References: the bound is re-checked by interpolating the simplified TIN at every source
vertex (TIN.interpolate, an independent code path); the mesh is compared with
tin.triangulate of the kept vertices; the vertex sequence with a brute-force greedy that
re-triangulates from scratch and takes the globally worst vertex at every step.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tin
from tin.io.raster_points import read_raster_points


def _measured_error(source: tin.TIN, simple: tin.TIN) -> float:
    """Largest |z| gap at the source vertices, by interpolating the simplified TIN."""
    v = source.vertices
    z = simple.interpolate(v[:, 0], v[:, 1])
    assert np.isfinite(z).all(), "a source vertex fell outside the simplified hull"
    return float(np.abs(z - v[:, 2]).max())


def _triangle_set(xy: np.ndarray, triangles: np.ndarray) -> set[tuple[tuple[float, float], ...]]:
    return {tuple(sorted(map(tuple, xy[t]))) for t in triangles}


def _check(source: tin.TIN, max_error: float, **limits: int) -> tin.TIN:
    simple = source.simplify(max_error, **limits)
    measured = _measured_error(source, simple)
    assert simple.max_error is not None
    # the certified figure is the measured one, to rounding
    assert measured == pytest.approx(simple.max_error, rel=1e-9, abs=1e-9)
    if simple.simplification.stopped_by == "max_error":
        assert simple.max_error <= max_error
    # the vertices are a subset of the source's, and the mesh is their Delaunay
    src = {tuple(p) for p in source.vertices.tolist()}
    assert all(tuple(p) in src for p in simple.vertices.tolist())
    xy = simple.vertices[:, :2]
    ref = tin.triangulate(xy)
    assert _triangle_set(xy, simple.triangles) == _triangle_set(xy, ref.triangles)
    return simple


def _brute_force_greedy(xyz: np.ndarray, max_error: float, corners: list[int]) -> list[int]:
    """Insert the globally worst point until none is worse than max_error."""
    kept = list(corners)
    while True:
        k = np.array(kept)
        t = tin.TIN.from_points(xyz[k])
        err = np.abs(t.interpolate(xyz[:, 0], xyz[:, 1]) - xyz[:, 2])
        err[k] = -1.0
        worst = int(np.argmax(err))
        if err[worst] <= max_error:
            return sorted(kept)
        kept.append(worst)


def test_plane_simplifies_to_two_triangles():
    x, y = np.meshgrid(np.arange(30.0), np.arange(20.0))
    z = 0.25 * x - 0.5 * y + 7.0
    source = tin.TIN.from_points(np.column_stack([x.ravel(), y.ravel(), z.ravel()]))
    simple = _check(source, 1e-9)
    assert simple.n_vertices == 4 and simple.n_triangles == 2
    assert simple.simplification.stopped_by == "max_error"
    assert simple.max_error < 1e-12


@pytest.mark.parametrize("max_error", [0.05, 0.02])
def test_paraboloid_matches_brute_force_greedy(max_error):
    rng = np.random.default_rng(3)
    xy = rng.uniform(-1, 1, (200, 2))
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    xy = np.vstack([square, xy])
    xyz = np.column_stack([xy, (xy**2).sum(axis=1)])
    source = tin.TIN.from_points(xyz)
    simple = _check(source, max_error)
    # z = x^2 + y^2 lies below every chord: the interpolant is never below the surface
    z = simple.interpolate(xyz[:, 0], xyz[:, 1])
    assert (z - xyz[:, 2] >= -1e-12).all()
    expected = _brute_force_greedy(xyz, max_error, [0, 1, 2, 3])
    got = sorted(map(tuple, simple.vertices[:, :2].tolist()))
    assert got == sorted(map(tuple, xyz[expected, :2].tolist()))
    assert simple.n_vertices == len(expected)


def test_autzen_dem_cells(sample_dem):
    cloud = read_raster_points(sample_dem)
    source = tin.TIN.from_points(cloud)
    for max_error in (2.0, 0.5):
        simple = _check(source, max_error)
        assert simple.n_vertices < source.n_vertices
        assert simple.crs == source.crs and simple.frame == source.frame


def test_autzen_ground_points(sample_ground_csv):
    xyz = np.loadtxt(sample_ground_csv, delimiter=",", skiprows=1)
    source = tin.TIN.from_points(xyz)
    simple = _check(source, 0.3)
    assert simple.n_vertices < source.n_vertices // 2


def test_limits_stop_first_and_are_reported(sample_ground_csv):
    xyz = np.loadtxt(sample_ground_csv, delimiter=",", skiprows=1)
    source = tin.TIN.from_points(xyz)
    by_tri = _check(source, 0.01, max_triangles=500)
    assert by_tri.n_triangles <= 500
    assert by_tri.n_triangles >= 499  # it stops when one more vertex would pass 500
    assert by_tri.simplification.stopped_by == "max_triangles"
    assert not by_tri.simplification.met and by_tri.max_error > 0.01
    by_vert = _check(source, 0.01, max_vertices=300)
    assert by_vert.n_vertices == 300
    assert by_vert.simplification.stopped_by == "max_vertices"
    # the same greedy sequence: the first 300 vertices are a prefix of the longer run
    longer = source.simplify(0.01, max_vertices=400)
    assert {tuple(p) for p in by_vert.vertices.tolist()} <= {
        tuple(p) for p in longer.vertices.tolist()
    }


def test_deterministic(sample_ground_csv):
    xyz = np.loadtxt(sample_ground_csv, delimiter=",", skiprows=1)
    a = tin.TIN.from_points(xyz).simplify(0.5)
    b = tin.TIN.from_points(xyz[::-1].copy()).simplify(0.5)  # rows in another order
    assert a.max_error == b.max_error
    assert _triangle_set(a.vertices, a.triangles) == _triangle_set(b.vertices, b.triangles)


def test_unsimplified_tin_has_no_max_error():
    source = tin.TIN.from_points([[0, 0, 0], [1, 0, 0], [0, 1, 1]])
    assert source.max_error is None and source.simplification is None


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), "0.1", None, True, float("inf")])
def test_bad_max_error(bad):
    source = tin.TIN.from_points([[0, 0, 0], [1, 0, 0], [0, 1, 1], [1, 1, 3]])
    with pytest.raises(ValueError, match="max_error"):
        source.simplify(bad)


def test_limits_below_the_hull():
    x, y = np.meshgrid(np.arange(5.0), np.arange(5.0))
    source = tin.TIN.from_points(np.column_stack([x.ravel(), y.ravel(), (x * y).ravel()]))
    with pytest.raises(ValueError, match=r"max_triangles=1 .*smallest possible max_triangles is 2"):
        source.simplify(0.1, max_triangles=1)
    with pytest.raises(ValueError, match=r"smallest possible max_vertices is 4"):
        source.simplify(0.1, max_vertices=3)
    with pytest.raises(ValueError, match="max_triangles must be an integer"):
        source.simplify(0.1, max_triangles=2.5)
    hull_only = source.simplify(1e6, max_triangles=2)
    assert hull_only.n_triangles == 2


terrain = st.integers(3, 9).flatmap(
    lambda n: st.tuples(
        st.just(n),
        st.lists(st.integers(-20, 20), min_size=n * n, max_size=n * n),
        st.sampled_from([0.01, 0.5, 2.0, 7.5]),
        st.booleans(),
    )
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(terrain)
def test_hypothesis_terrains(case):
    """Integer heights on a grid (ties and cocircular quads everywhere), optionally
    jittered into scattered points."""
    n, heights, max_error, jitter = case
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    xy = np.column_stack([x.ravel(), y.ravel()])
    if jitter:
        xy = xy + np.random.default_rng(n).uniform(-0.3, 0.3, xy.shape)
    xyz = np.column_stack([xy, np.array(heights, float) * 0.37])
    source = tin.TIN.from_points(xyz)
    simple = _check(source, max_error)
    again = source.simplify(max_error)
    assert np.array_equal(again.vertices, simple.vertices)
    assert np.array_equal(again.triangles, simple.triangles)


# ---------------------------------------------------------------------------- from_raster
def _raster(n_rows: int, n_cols: int, seed: int = 0) -> tin.Raster:
    from affine import Affine

    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:n_rows, 0:n_cols]
    data = 10 * np.sin(c / 7.0) * np.cos(r / 5.0) + rng.normal(0, 0.2, (n_rows, n_cols))
    return tin.Raster(data, Affine(2.0, 0, 636000.0, 0, -2.0, 850000.0), crs="EPSG:26910")


def test_from_raster_full_grid_equals_simplify_of_the_full_tin():
    grid = _raster(40, 55)
    full = tin.TIN.from_raster(grid)
    assert full.n_vertices == 40 * 55 and full.max_error is None
    direct = tin.TIN.from_raster(grid, 0.3)
    via_full = full.simplify(0.3)
    # the grid scan keeps the same vertices, in the same mesh, as the point kernel
    assert _triangle_set(direct.vertices, direct.triangles) == _triangle_set(
        via_full.vertices, via_full.triangles
    )
    assert direct.max_error == pytest.approx(via_full.max_error, rel=1e-9)
    assert _measured_error(full, direct) == pytest.approx(direct.max_error, rel=1e-9)
    assert direct.max_error <= 0.3 and direct.crs == full.crs
    xy = direct.vertices[:, :2]
    assert _triangle_set(xy, direct.triangles) == _triangle_set(xy, tin.triangulate(xy).triangles)


def test_from_raster_autzen_dem_with_nodata(sample_dem):
    full = tin.TIN.from_raster(sample_dem)
    valid = read_raster_points(sample_dem)
    assert full.n_vertices == valid.xyz.shape[0]
    simple = tin.TIN.from_raster(sample_dem, 0.5)
    assert simple.simplification.source_vertices == full.n_vertices
    assert _measured_error(full, simple) == pytest.approx(simple.max_error, rel=1e-9, abs=1e-9)
    assert simple.max_error <= 0.5 and simple.n_vertices < full.n_vertices
    by_tri = tin.TIN.from_raster(sample_dem, 0.01, max_triangles=200)
    assert by_tri.n_triangles <= 200 and by_tri.simplification.stopped_by == "max_triangles"


def test_from_raster_errors():
    grid = _raster(6, 6)
    with pytest.raises(ValueError, match="max_error"):
        tin.TIN.from_raster(grid, 0)
    with pytest.raises(ValueError, match="smallest possible max_triangles is 2"):
        tin.TIN.from_raster(grid, 0.1, max_triangles=1)
    sparse = tin.Raster(np.full((4, 4), np.nan), grid.transform)
    sparse.data[0, 0] = sparse.data[2, 3] = 1.0
    with pytest.raises(tin.DegenerateInputError, match="2 valid cell"):
        tin.TIN.from_raster(sparse, 0.5)
    with pytest.raises(TypeError, match="DEM path or a tin.Raster"):
        tin.TIN.from_raster(42, 0.5)

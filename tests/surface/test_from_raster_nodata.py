"""TIN.from_raster on DEMs with nodata (issue 20): holes stay holes, and the grid kernel.

References: shapely (GEOS) decides independently whether a triangle covers a nodata cell
centre (closed triangles: a centre on an edge counts) and which triangle holds each valid
cell; the elevation there is interpolated here with barycentric weights in numpy, not by
the TIN. The grid kernel's integer scan is compared with its exact-predicate scan on the
same grid (``exact=False``), which must give the same mesh bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from affine import Affine
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tin
from tin.delaunay.greedy import exact_grid_centres, greedy_grid_triangulation


def _dem(n_rows: int = 40, n_cols: int = 50, seed: int = 0) -> tin.Raster:
    """A wavy DEM with a round nodata hole, a nodata border on two sides and a notch."""
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:n_rows, 0:n_cols]
    data = 10 * np.sin(c / 7.0) * np.cos(r / 5.0) + rng.normal(0, 0.2, (n_rows, n_cols))
    data[(r - 20) ** 2 + (c - 25) ** 2 < 40] = np.nan
    data[:3, :] = np.nan
    data[:, :2] = np.nan
    data[(r + c) < 12] = np.nan
    return tin.Raster(data, Affine(2.0, 0, 636000.0, 0, -2.0, 850000.0), crs="EPSG:26910")


def _centres(grid: tin.Raster) -> tuple[np.ndarray, np.ndarray]:
    x, y = grid.cell_centers()
    r, c = np.mgrid[0 : grid.shape[0], 0 : grid.shape[1]]
    return x[c].ravel(), y[r].ravel()


def _covering(t: tin.TIN, px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(point, triangle) pairs: each triangle of ``t`` that covers a point (shapely)."""
    polys = shapely.polygons(t.vertices[t.triangles][:, :, :2])
    pairs = shapely.STRtree(polys).query(shapely.points(px, py), predicate="intersects")
    return pairs[0], pairs[1]


def _errors_at_valid_cells(t: tin.TIN, grid: tin.Raster) -> np.ndarray:
    """|surface - z| at every valid cell (NaN where no triangle covers it), the surface
    interpolated with barycentric weights in a triangle that shapely finds."""
    px, py = _centres(grid)
    z = grid.data.ravel()
    ok = np.flatnonzero(~np.isnan(z))
    pt, tri = _covering(t, px[ok], py[ok])
    v = t.vertices[t.triangles[tri]]
    (x1, y1, z1), (x2, y2, z2), (x3, y3, z3) = (v[:, k].T for k in range(3))
    qx, qy = px[ok][pt], py[ok][pt]
    det = (y2 - y3) * (x1 - x3) + (x3 - x2) * (y1 - y3)
    w1 = ((y2 - y3) * (qx - x3) + (x3 - x2) * (qy - y3)) / det
    w2 = ((y3 - y1) * (qx - x3) + (x1 - x3) * (qy - y3)) / det
    zi = w1 * z1 + w2 * z2 + (1 - w1 - w2) * z3
    out = np.full(ok.size, np.nan)
    err = np.abs(zi - z[ok][pt])
    out[pt] = err  # a cell on a shared edge: both planes agree there to rounding
    return out


def _nodata_covered(t: tin.TIN, grid: tin.Raster) -> int:
    px, py = _centres(grid)
    bad = np.isnan(grid.data.ravel())
    pt, _ = _covering(t, px[bad], py[bad])
    return int(pt.size)


@pytest.mark.parametrize("max_error", [None, 0.5, 0.1])
def test_nodata_hole_and_border_stay_holes(max_error):
    grid = _dem()
    t = tin.TIN.from_raster(grid, max_error)
    assert _nodata_covered(t, grid) == 0
    err = _errors_at_valid_cells(t, grid)
    assert not np.isnan(err).any(), "a valid cell is in no triangle"
    if max_error is None:
        assert t.n_vertices == int((~np.isnan(grid.data)).sum())
        assert err.max() < 1e-9
    else:
        assert t.simplification.stopped_by == "max_error"
        assert t.max_error <= max_error
        # certified = computed: the largest error at the valid cells, to rounding
        assert err.max() == pytest.approx(t.max_error, rel=1e-9, abs=1e-12)
        assert t.n_vertices < int((~np.isnan(grid.data)).sum())
    # the TIN's own point queries agree: every valid cell inside, every hole centre out
    px, py = _centres(grid)
    bad = np.isnan(grid.data.ravel())
    assert (t.locate(px[~bad], py[~bad]) >= 0).all()
    assert np.isnan(t.interpolate(px[bad], py[bad])).all()


@pytest.mark.parametrize("max_error", [0.5, 0.1])
def test_simplify_of_a_tin_with_nodata_holes_keeps_them(max_error):
    """TIN.simplify of the full TIN of a DEM with nodata keeps its holes and border (it
    filled them, over the convex hull, before): the outline is kept as constrained
    edges, and the bound holds at every valid cell."""
    grid = _dem()
    full = tin.TIN.from_raster(grid)
    small = full.simplify(max_error)
    assert _nodata_covered(small, grid) == 0
    err = _errors_at_valid_cells(small, grid)
    assert not np.isnan(err).any(), "a valid cell is in no triangle"
    assert small.max_error <= max_error
    assert err.max() <= small.max_error * (1 + 1e-9) + 1e-12
    assert small.n_vertices < full.n_vertices


def test_nodata_limit_stop_keeps_holes():
    grid = _dem()
    t = tin.TIN.from_raster(grid, 0.01, max_triangles=60)
    assert t.simplification.stopped_by == "max_triangles"
    assert t.n_triangles <= 60
    assert _nodata_covered(t, grid) == 0
    err = _errors_at_valid_cells(t, grid)
    if np.isnan(err).any():  # cells left uncovered: no finite bound holds there
        assert t.max_error == np.inf
    else:
        assert err.max() == pytest.approx(t.max_error, rel=1e-9)


def test_lone_valid_cell_is_left_out():
    grid = _dem()
    grid.data[20, 25] = 3.0  # one valid cell in the middle of the hole
    for max_error in (None, 0.5):
        t = tin.TIN.from_raster(grid, max_error)
        assert _nodata_covered(t, grid) == 0
        x, y = grid.cell_centers()
        assert t.locate([x[25]], [y[20]])[0] == -1


def test_exact_grid_centres():
    assert exact_grid_centres(500000.5 + np.arange(100.0), 4100099.5 - np.arange(80.0))
    assert exact_grid_centres(636001.0 + 2.0 * np.arange(9), 849999.0 - 2.0 * np.arange(7))
    # 0.1 is not a binary fraction: the centres are rounded, not an exact lattice
    assert not exact_grid_centres(0.05 + 0.1 * np.arange(50), 5.0 - 0.1 * np.arange(40))
    assert not exact_grid_centres(np.arange(5.0)[::-1], -np.arange(5.0))  # x decreasing


def _both_scans(z2d: np.ndarray, max_error: float) -> None:
    rows, cols = z2d.shape
    x = 500000.5 + np.arange(cols, dtype=np.float64)
    y = 4100000.5 + rows - np.arange(rows, dtype=np.float64)
    assert exact_grid_centres(x, y)
    z = z2d.ravel()
    out = [greedy_grid_triangulation(x, y, z, max_error, exact=e) for e in (True, False)]
    assert np.array_equal(out[0].order, out[1].order)
    assert out[0].error == out[1].error
    assert np.array_equal(out[0].triangulation.triangles, out[1].triangulation.triangles)


def test_integer_scan_equals_exact_predicate_scan():
    rng = np.random.default_rng(3)
    r, c = np.mgrid[0:90, 0:120]
    terrain = 20 * np.sin(c / 11.0) + 0.1 * r + rng.normal(0, 0.3, r.shape)
    _both_scans(terrain, 0.5)
    _both_scans(np.round(terrain), 0.5)  # many ties between cells


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rows=st.integers(35, 60),
    cols=st.integers(35, 60),
    levels=st.integers(1, 6),
    seed=st.integers(0, 2**31 - 1),
    max_error=st.sampled_from([0.0, 0.5, 1.0]),
)
def test_integer_scan_equals_exact_predicate_scan_hypothesis(rows, cols, levels, seed, max_error):
    # a few integer levels: plateaus and terraces, where many cells tie on the error
    rng = np.random.default_rng(seed)
    z = rng.integers(0, levels + 1, (rows, cols)).astype(np.float64)
    z = np.cumsum(z, axis=int(rng.integers(0, 2))) / (rows + cols)
    _both_scans(np.round(z * levels) / levels, max_error)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rows=st.integers(6, 30),
    cols=st.integers(6, 30),
    density=st.floats(0.05, 0.4),
    seed=st.integers(0, 2**31 - 1),
    max_error=st.sampled_from([None, 0.05, 0.5]),
)
def test_random_nodata_masks(rows, cols, density, seed, max_error):
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:rows, 0:cols]
    data = np.sin(c / 3.0) + np.cos(r / 4.0) + rng.normal(0, 0.05, (rows, cols))
    data[rng.random((rows, cols)) < density] = np.nan
    grid = tin.Raster(data, Affine(1.0, 0, 1000.0, 0, -1.0, 2000.0))
    try:
        t = tin.TIN.from_raster(grid, max_error)
    except tin.DegenerateInputError:
        return  # too few valid cells, all collinear, or no triangle free of nodata
    assert _nodata_covered(t, grid) == 0
    err = _errors_at_valid_cells(t, grid)
    covered = ~np.isnan(err)
    if max_error is None:
        assert err[covered].max() < 1e-9
    elif t.simplification.stopped_by == "max_error":
        assert err[covered].max() <= max_error + 1e-9
        assert err[covered].max() == pytest.approx(t.max_error, rel=1e-9, abs=1e-12)


def _exact_grid_reference(x: np.ndarray, y: np.ndarray) -> bool:
    """exact_grid_centres in fractions, value by value."""
    from fractions import Fraction

    if x.size < 2 or y.size < 2:
        return False
    fx = [Fraction(float(v)) for v in x]
    fy = [Fraction(float(v)) for v in y]
    dx, dy = fx[1] - fx[0], fy[0] - fy[1]
    if dx <= 0 or dy <= 0:
        return False
    return all(v == fx[0] + i * dx for i, v in enumerate(fx)) and all(
        v == fy[0] - i * dy for i, v in enumerate(fy)
    )


@settings(max_examples=200, deadline=None)
@given(
    x0=st.sampled_from([0.0, 0.05, -3.25, 500000.5, 1e16, 2.0**-1070]),
    step=st.sampled_from([1.0, 0.5, 2.0, 0.1, 1 / 3, 30.0, -1.0, 1e-300, 2.0**-60]),
    nx=st.integers(1, 9),
    ny=st.integers(1, 9),
    nudge=st.integers(-1, 8),
)
def test_exact_grid_centres_agrees_with_fractions(x0, step, nx, ny, nudge):
    x = x0 + step * np.arange(nx)
    y = x0 + 7.0 - step * np.arange(ny)
    if 0 <= nudge < nx:
        x[nudge] = np.nextafter(x[nudge], np.inf)  # one ulp off the lattice
    assert exact_grid_centres(x, y) == _exact_grid_reference(x, y)


def test_raster_nodata_value_and_source_left_alone():
    grid = _dem(30, 36)
    nan_data = grid.data.copy()
    sentinel = np.where(np.isnan(nan_data), -9999.0, nan_data)
    other = tin.Raster(sentinel.copy(), grid.transform, crs=grid.crs, nodata=-9999.0)
    a = tin.TIN.from_raster(grid, 0.2)
    b = tin.TIN.from_raster(other, 0.2)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.triangles, b.triangles)
    assert a.max_error == b.max_error
    # the sources are read, never written (the NaN one is not even copied)
    assert np.array_equal(grid.data, nan_data, equal_nan=True)
    assert np.array_equal(other.data, sentinel)

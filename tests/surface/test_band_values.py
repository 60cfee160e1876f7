"""band_values: rasterize's cells without owners. The IDW elevation skips the exact scan
(tin.mesh.footprint gives the inside cells): the same bits as band_cells (the scan and
the KD-tree), and the cKDTree formula where the k nearest are well defined."""

from __future__ import annotations

import numpy as np
import pytest
from _bits import mismatch, numba_threads

import tin
from tin.surface.bands import RasterSpec
from tin.surface.cells import band_cells, band_values

X0, Y0 = 500_000.0, 5_000_000.0


def _lidar(n: int, seed: int) -> np.ndarray:
    """LiDAR-like rows over 100 x 80 m: 1 cm lattice at UTM offsets, 2 % duplicates, a
    dense corner and a lake without points (long edges: holes with ``max_edge``)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, [100.0, 80.0], size=(n, 2))
    xy = xy[np.hypot(xy[:, 0] - 60.0, xy[:, 1] - 40.0) > 12.0]
    xy = np.concatenate([xy, rng.uniform(2.0, 12.0, size=(n // 3, 2))])
    xy = np.round(xy + [X0, Y0], 2)
    xy = np.concatenate([xy, xy[rng.integers(0, xy.shape[0], n // 50)]])
    z = 100.0 + 4.0 * np.sin((xy[:, 0] - X0) / 7.0) + 0.1 * (xy[:, 1] - Y0)
    return np.column_stack([xy, z + rng.normal(0.0, 0.05, xy.shape[0])])


def _integer_grid() -> np.ndarray:
    g = np.mgrid[0:30, 0:21].reshape(2, -1).T.astype(np.float64)
    g = g[np.random.default_rng(3).permutation(g.shape[0])]
    return np.column_stack([g, 0.3 * g[:, 0] - 0.2 * g[:, 1] + np.abs(g[:, 0] - 15.0)])


CASES = [
    ("lidar", 1.0, None, None),
    ("lidar", 0.37, (X0 + 1.0, Y0 + 30.0, X0 + 1.0 + 0.37 * 240, Y0 + 30.0 + 0.37 * 30), None),
    ("lidar", 0.5, None, 3.0),
    ("lidar", 2.0, (X0 - 20.0, Y0 - 10.0, X0 + 120.0, Y0 + 90.0), 5.0),
    ("grid", 1.0, (-0.5, -0.5, 29.5, 20.5), None),  # centres on vertices and hull edges
    ("grid", 0.5, (-1.0, -1.0, 30.0, 21.0), 1.2),
]
OPTIONS = [
    {"idw_k": 12},
    {"idw_k": 1},
    {"idw_k": 65, "idw_power": 3.0},
    {"idw_k": 8, "idw_radius": 1.5},
    {"idw_k": None, "idw_radius": 2.0},
]


@pytest.fixture(scope="module")
def surfaces() -> dict[str, tin.TIN]:
    lidar, grid = tin.TIN.from_points(_lidar(3000, 1)), tin.TIN.from_points(_integer_grid())
    return {"lidar": lidar, "grid": grid}


@pytest.mark.parametrize("case", CASES)
def test_idw_elevation_same_bits_as_the_scan_path(surfaces, case) -> None:  # type: ignore[no-untyped-def]
    name, res, bounds, max_edge = case
    surface = surfaces[name]
    grid = surface.grid(res, bounds)
    windows = [grid.full, (grid.rows // 3, grid.cols // 5, grid.rows // 2, grid.cols // 2)]
    for options in OPTIONS:
        spec = RasterSpec(method="idw", max_edge=max_edge, **options)
        for window in windows:
            want = band_cells(surface.mesh, spec, grid, window, max_edge).values
            got = band_values(surface.mesh, spec, grid, window, max_edge)
            assert mismatch(got, want) is None, (options, window, mismatch(got, want))
            if window == grid.full and bounds is None:  # cells outside the TIN, and inside
                assert np.isnan(got).any() and not np.isnan(got).all()


def test_other_bands_and_methods_are_band_cells(surfaces) -> None:  # type: ignore[no-untyped-def]
    surface = surfaces["lidar"]
    grid = surface.grid(1.0)
    for spec in (RasterSpec(method="linear"), RasterSpec(method="idw", band="slope")):
        want = band_cells(surface.mesh, spec, grid, grid.full, None).values
        assert mismatch(band_values(surface.mesh, spec, grid, grid.full, None), want) is None


@pytest.mark.parametrize("threads", [0, 1])
def test_rasterize_idw_equals_the_ckdtree_formula(surfaces, threads) -> None:  # type: ignore[no-untyped-def]
    """An independent reference: the TIN's hull cells (linear's non-NaN cells) and
    scipy's cKDTree with the IDW formula, where the 12th and 13th nearest are not equally
    far (elsewhere the choice is a tie)."""
    cKDTree = pytest.importorskip("scipy.spatial").cKDTree
    surface = surfaces["lidar"]
    with numba_threads(threads):
        got = surface.rasterize(0.7, method="idw", idw_k=12, nodata=np.nan).data
        linear = surface.rasterize(0.7, nodata=np.nan).data
    np.testing.assert_array_equal(np.isnan(got), np.isnan(linear))
    grid = surface.grid(0.7)
    gx, gy = np.meshgrid(*grid.cell_centers())
    inside = ~np.isnan(linear)
    q = np.column_stack([gx[inside], gy[inside]]) - [X0, Y0]
    v = surface.mesh
    d, i = cKDTree(v.xy - [X0, Y0]).query(q, k=13)
    tie = np.abs(d[:, 11] - d[:, 12]) <= 1e-9
    d, i = d[:, :12], i[:, :12]
    with np.errstate(divide="ignore"):
        w = np.where((d == 0).any(axis=1, keepdims=True), (d == 0) * 1.0, 1.0 / d**2)
    want = (w * v.z[i]).sum(axis=1) / w.sum(axis=1)
    assert tie.sum() < 0.01 * tie.size
    np.testing.assert_allclose(got[inside][~tie], want[~tie], rtol=1e-12, atol=0)

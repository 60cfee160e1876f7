"""tin.mesh.footprint: the mask is ``owner >= 0`` of the exact scan, cell for cell.

The reference is :meth:`LiftedMesh.scan` itself (its own tests check it against
fractions and Triangle). Cases: random points on a 1 cm lattice, the integer grid whose
cell centres fall on vertices, edges and hull edges (cocircular squares), a rotated
lattice with centres on diagonal hull edges, holes of ``max_edge``, windows, and
hypothesis on small integer coordinates (every kind of tie).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tin.mesh.footprint import footprint
from tin.surface import TIN


def _check(tin: TIN, res: float, bounds=None, max_edge=None, windows=True):  # type: ignore[no-untyped-def]
    mesh = tin.mesh
    grid = tin.grid(res, bounds)
    keep = mesh.keep(max_edge)
    owner, _ = mesh.scan(grid, grid.full, keep)
    got = footprint(mesh, grid, grid.full, keep)
    assert got.dtype == bool and got.shape == owner.shape
    bad = np.argwhere(got != (owner >= 0))
    assert bad.size == 0, f"{len(bad)} cells differ, first {bad[:5].tolist()}"
    if windows and grid.rows > 3 and grid.cols > 3:
        r, c = grid.rows // 3, grid.cols // 4
        window = (r, c, grid.rows - r - 1, grid.cols - 2 * c)
        part = footprint(mesh, grid, window, keep)
        want, _ = mesh.scan(grid, window, keep)
        np.testing.assert_array_equal(part, want >= 0)
    return got


def _lattice_tin(n: int, seed: int) -> TIN:
    rng = np.random.default_rng(seed)
    xy = np.round(rng.uniform(0.0, 100.0, (n, 2)), 2) + [500_000.0, 5_000_000.0]
    return TIN.from_points(np.column_stack([xy, rng.random(n)]))


def test_random_lattice_points() -> None:
    tin = _lattice_tin(3000, 1)
    for res in (1.0, 0.37, 2.5, 10.0):
        got = _check(tin, res)
        assert got.any() and (res > 5.0 or not got.all())  # the hull cuts the fine grids


def test_integer_grid_centres_on_vertices_edges_and_hull() -> None:
    side = 12
    i, j = np.meshgrid(np.arange(side), np.arange(side))
    xyz = np.column_stack([i.ravel(), j.ravel(), (i * j).ravel()]).astype(float)
    tin = TIN.from_points(xyz)
    for res in (1.0, 0.5, 0.25, 2.0, 3.0):
        # centres on multiples of res (vertices, hull edges), then between them
        n = int(np.ceil((side - 1) / res)) + 1
        _check(tin, res, (-0.5 * res, -0.5 * res, (n - 0.5) * res, (n - 0.5) * res))
        _check(tin, res, (0.0, 0.0, (n - 1) * res, (n - 1) * res))
    for max_edge in (1.0, 1.2, 1.5):
        _check(tin, 0.5, (-0.25, -0.25, side - 0.75, side - 0.75), max_edge=max_edge)


def test_rotated_lattice_diagonal_hull_edges() -> None:
    i, j = np.meshgrid(np.arange(-6, 7), np.arange(-6, 7))
    keep = np.abs(i) + np.abs(j) <= 6  # a diamond: its hull edges run at 45 degrees
    xyz = np.column_stack([i[keep], j[keep], np.zeros(keep.sum())]).astype(float)
    tin = TIN.from_points(xyz)
    for res in (1.0, 0.5, 0.25):
        _check(tin, res, (-6.0 - 0.5 * res, -6.0 - 0.5 * res, 6.0 + 0.5 * res, 6.0 + 0.5 * res))


def test_max_edge_holes() -> None:
    rng = np.random.default_rng(7)
    xy = rng.uniform(0.0, 100.0, (4000, 2))
    centre = np.hypot(xy[:, 0] - 50.0, xy[:, 1] - 50.0)
    xy = xy[(centre > 15.0) & ((xy[:, 0] < 70.0) | (xy[:, 1] > 20.0) | (xy[:, 0] > 85.0))]
    tin = TIN.from_points(np.column_stack([xy, np.zeros(len(xy))]))
    for max_edge in (2.0, 4.0, 8.0, None):
        got = _check(tin, 0.5, max_edge=max_edge)
        if max_edge == 2.0:
            assert not got[100, 100]  # the hole at the centre (50, 50)


def test_no_triangle_kept_and_empty_window() -> None:
    tin = _lattice_tin(200, 3)
    got = _check(tin, 1.0, max_edge=1e-6)
    assert not got.any()
    grid = tin.grid(1.0)
    keep = tin.mesh.keep(None)
    assert footprint(tin.mesh, grid, (0, 0, 0, grid.cols), keep).shape == (0, grid.cols)


@pytest.mark.parametrize("threads", [1, 2])
def test_threads_do_not_matter(threads: int) -> None:
    import numba

    tin = _lattice_tin(2000, 5)
    saved = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        _check(tin, 0.5, windows=False)
    finally:
        numba.set_num_threads(saved)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 8), st.integers(0, 8)), min_size=3, max_size=40),
    st.sampled_from([1.0, 0.5, 0.25, 2.0, 0.625]),
    st.sampled_from([0.0, 0.25, 0.5, -0.5]),
    st.sampled_from([None, 1.0, 1.5, 2.9]),
)
def test_small_integer_sets(points, res, shift, max_edge) -> None:  # type: ignore[no-untyped-def]
    xy = np.unique(np.array(points, dtype=float), axis=0)
    xyz = np.column_stack([xy, np.zeros(len(xy))])
    try:
        tin = TIN.from_points(xyz)
    except Exception:  # collinear or too few distinct points: nothing to test
        return
    bounds = (-1.0 + shift, -1.0 + shift, 9.0 + shift, 9.0 + shift)
    _check(tin, res, bounds, max_edge=max_edge)

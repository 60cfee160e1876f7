"""Insertion and query orders: permutations, determinism, and hostile spreads of points.

Issue 8 ("Hostile inputs"), items 1 and 2. The Hilbert order used to be laid over the
bounding box, so one stray point far from a tile collapsed the tile into one grid cell
(walks of hundreds of steps per point), and ``locate`` answered queries in the caller's
order (a random order made every walk cross the mesh). Speed is measured by the
benchmark; the tests here use deterministic measures of the work instead: the walk
steps of the build (``stats["walk_steps"]``) and the length of the tour through the
queries in the order they are handed to the locate kernel.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from _bits import numba_threads
from exact import check_delaunay

import tin
from tin.ordering import MIN_SORTED_QUERIES, brio_order, in_query_order, query_order

UTM = np.array([500_000.0, 5_000_000.0])


def lidar_like(n: int, seed: int) -> np.ndarray:
    """n points uniform over 1000 m at UTM offsets, on a 1 cm lattice."""
    rng = np.random.default_rng(seed)
    return np.round(rng.uniform(0.0, 1000.0, (n, 2)) + UTM, 2)


def with_outliers(xy: np.ndarray, kind: str, seed: int) -> np.ndarray:
    """``xy`` with <= 0.1 % of its rows replaced by hostile points (shuffled in)."""
    rng = np.random.default_rng(seed)
    xy = xy.copy()
    n = xy.shape[0]
    if kind == "origin":  # one stray point at (0, 0)
        xy[n // 2] = 0.0
    elif kind == "far":  # 0.1 % on a circle 50 km away, and one at (0, 0)
        k = n // 1000
        angle = rng.uniform(0.0, 2 * np.pi, k)
        centre = UTM + 500.0
        xy[:k] = np.round(centre + 50_000.0 * np.column_stack([np.cos(angle), np.sin(angle)]), 2)
        xy[k] = 0.0
        xy = xy[rng.permutation(n)]
    else:
        raise ValueError(kind)
    return xy


def cluster(n: int, seed: int) -> np.ndarray:
    """90 % of n points in 1 % of the area (a 100 m square in a 1000 m square field)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 1000.0, (n, 2))
    k = int(0.9 * n)
    xy[:k] = rng.uniform(400.0, 500.0, (k, 2))
    return xy[rng.permutation(n)]


def steps_per_point(xy: np.ndarray) -> float:
    return tin.triangulate(xy, locate="walk").stats["walk_steps"] / xy.shape[0]


# --------------------------------------------------------------------------- brio_order
@pytest.mark.parametrize("n", [0, 1, 2, 3, 7, 64, 1000, 50_000])
def test_brio_order_is_a_permutation_of_the_rows(n):
    xy = np.random.default_rng(n).uniform(0.0, 1.0, (n + 5, 2))
    rows = np.arange(5, n + 5, dtype=np.int32)  # a subset of the rows of xy
    order = brio_order(xy, rows, seed=3)
    assert order.dtype == np.int32
    assert np.array_equal(np.sort(order), rows)


def test_brio_order_is_deterministic_for_a_seed_and_any_thread_count():
    xy = with_outliers(lidar_like(30_000, 1), "far", 2)
    rows = np.arange(xy.shape[0], dtype=np.int32)
    with numba_threads(0):  # every thread there is
        a = brio_order(xy, rows, seed=7)
    with numba_threads(1):
        single = brio_order(xy, rows, seed=7)
    assert np.array_equal(a, brio_order(xy, rows, seed=7))
    assert not np.array_equal(a, brio_order(xy, rows, seed=8))
    assert np.array_equal(a, single)


def test_brio_order_keeps_the_rounds_and_locality():
    """Later rounds are larger (BRIO), and inside the last round consecutive points are
    close: far closer than a random order would put them."""
    n = 1 << 16
    xy = np.random.default_rng(4).uniform(0.0, 1.0, (n, 2))
    order = brio_order(xy, np.arange(n, dtype=np.int32), seed=0)
    step = np.hypot(*np.diff(xy[order], axis=0).T)
    # the last round (about half of the points) is one Hilbert sweep of the square
    tail = step[n // 2 + n // 8 :]
    assert np.median(tail) < 4.0 / np.sqrt(n)  # random pairs are ~0.5 apart
    assert step.sum() < 20 * np.sqrt(n) * np.log2(n)


# --------------------------------------------------------------- item 1: stray points
@pytest.fixture(scope="module")
def clean_steps():
    return steps_per_point(lidar_like(200_000, 0))


@pytest.mark.parametrize("kind", ["origin", "far"])
def test_outliers_do_not_lengthen_the_walk(kind, clean_steps):
    """One point at (0, 0) beside a UTM tile made the walk 90x longer (373 steps per
    point at 2e5 points instead of 4.1); 0.1 % of points 50 km away did the same."""
    hostile = steps_per_point(with_outliers(lidar_like(200_000, 0), kind, 1))
    assert hostile < 1.5 * clean_steps, (hostile, clean_steps)


def test_a_dense_cluster_beside_a_sparse_field_keeps_the_walk_short(clean_steps):
    """Bounding-box cells held ~20 cluster points each: 1.3x the clean walk (now 1.09x)."""
    assert steps_per_point(cluster(200_000, 3)) < 1.2 * clean_steps


@pytest.mark.parametrize("kind", ["origin", "far"])
def test_triangulations_with_outliers_are_exactly_delaunay(kind):
    xy = with_outliers(lidar_like(3000, 5), kind, 6)
    tri = tin.triangulate(xy)
    counts = check_delaunay(tri)
    assert counts["triangles"] > 2 * 2900


def test_cluster_triangulation_is_exactly_delaunay():
    check_delaunay(tin.triangulate(cluster(3000, 7)))


# --------------------------------------------------------------------- query_order
@pytest.mark.parametrize("n", [1, 63, 64, 1000, 40_000])
def test_query_order_is_a_deterministic_permutation(n):
    rng = np.random.default_rng(n)
    qx, qy = rng.uniform(0.0, 1.0, (2, n))
    perm = query_order(qx, qy)
    assert perm.dtype == np.int32 and np.array_equal(np.sort(perm), np.arange(n))
    assert np.array_equal(perm, query_order(qx, qy))


def test_query_order_accepts_nan_and_inf():
    rng = np.random.default_rng(1)
    qx, qy = rng.uniform(0.0, 1.0, (2, 500))
    qx[::7] = np.nan
    qy[3::11] = np.inf
    qx[5::13] = -np.inf
    assert np.array_equal(np.sort(query_order(qx, qy)), np.arange(500))
    qx[:] = np.nan  # nothing finite at all
    assert np.array_equal(np.sort(query_order(qx, qy)), np.arange(500))


@pytest.mark.parametrize("n", [0, 5, MIN_SORTED_QUERIES, 5000])
def test_in_query_order_restores_the_callers_order(n):
    rng = np.random.default_rng(2)
    qx, qy = rng.uniform(-1.0, 1.0, (2, n))
    seen = []

    def answer(a, b):
        seen.append(a.copy())
        return 3.0 * a - b

    assert np.array_equal(in_query_order(answer, qx, qy), 3.0 * qx - qy)
    sorted_internally = n >= MIN_SORTED_QUERIES
    assert sorted_internally != np.array_equal(seen[0], qx) or n <= 1


# ------------------------------------------------------------- item 2: unsorted queries
def query_tour(monkeypatch, query, qx, qy) -> tuple[np.ndarray, float]:
    """Answers of ``query(qx, qy)`` and the length of the tour through the queries in the
    order the locate kernel received them (the walk from one answer to the next is about
    that long), recorded by wrapping the kernel's ``locate_many`` (the module that
    ``Triangulation.locate`` calls it on; ``TIN`` uses the same one)."""
    kernel = sys.modules["tin.delaunay._locate"]
    original = kernel.locate_many
    tours = []

    def recording(points, triangles, neighbors, x, y, *start):  # start: the walk grid
        tours.append(float(np.hypot(np.diff(x), np.diff(y)).sum()))
        return original(points, triangles, neighbors, x, y, *start)

    monkeypatch.setattr(kernel, "locate_many", recording)
    answers = query(qx, qy)
    monkeypatch.setattr(kernel, "locate_many", original)
    assert tours, "the locate kernel was not called"
    return answers, sum(tours)


@pytest.fixture(scope="module")
def mesh():
    xy = lidar_like(20_000, 11)
    z = 100.0 + 0.01 * (xy[:, 0] - UTM[0]) - 0.02 * (xy[:, 1] - UTM[1])
    return tin.triangulate(xy), tin.TIN.from_points(np.column_stack([xy, z]))


@pytest.fixture(scope="module")
def random_queries():
    rng = np.random.default_rng(12)
    q = rng.uniform(-20.0, 1020.0, (30_000, 2)) + UTM  # a few outside the hull
    return q[:, 0].copy(), q[:, 1].copy()


@pytest.mark.parametrize("method", ["Triangulation.locate", "TIN.locate", "TIN.interpolate"])
def test_random_queries_are_walked_in_a_short_tour(monkeypatch, mesh, random_queries, method):
    """In the caller's random order the tour is ~0.5 km per query (15,600 km here); in a
    Hilbert order about one query spacing (~6 m)."""
    tri, surface = mesh
    query = {
        "Triangulation.locate": tri.locate,
        "TIN.locate": getattr(surface, "locate", None),
        "TIN.interpolate": surface.interpolate,
    }[method]
    assert query is not None, f"{method} is missing"
    qx, qy = random_queries
    _, tour = query_tour(monkeypatch, query, qx, qy)
    side = 1040.0
    assert tour < 3.0 * side * np.sqrt(qx.size), tour  # random order: ~0.52 side n


@pytest.mark.parametrize("which", ["triangulation", "tin"])
def test_sorted_locate_equals_one_query_at_a_time(mesh, random_queries, which):
    obj = mesh[0] if which == "triangulation" else mesh[1]
    qx, qy = (v[:3000] for v in random_queries)
    found = obj.locate(qx, qy)
    one_by_one = np.array([obj.locate(x, y) for x, y in zip(qx, qy, strict=True)])
    assert found.dtype == one_by_one.dtype and np.array_equal(found, one_by_one)
    assert (found == -1).any() and (found >= 0).mean() > 0.9


def test_locate_keeps_shapes_scalars_and_nan(mesh, random_queries):
    tri, surface = mesh
    qx, qy = (v[:4000].reshape(40, 100) for v in random_queries)
    qx = qx.copy()
    qx[3, ::9] = np.nan
    flat = tri.locate(qx.ravel(), qy.ravel())
    for obj in (tri, surface):
        found = obj.locate(qx, qy)
        assert found.shape == (40, 100) and np.array_equal(found.ravel(), flat)
        assert (found[3, ::9] == -1).all()
        assert np.ndim(obj.locate(qx[0, 0], qy[0, 0])) == 0
    assert np.array_equal(surface.locate(qx, qy), tri.locate(qx, qy))


def test_interpolate_in_random_order_matches_the_plane(mesh, random_queries):
    _, surface = mesh
    qx, qy = random_queries
    z = surface.interpolate(qx, qy)
    inside = surface.locate(qx, qy) >= 0
    plane = 100.0 + 0.01 * (qx - UTM[0]) - 0.02 * (qy - UTM[1])
    assert np.array_equal(np.isnan(z), ~inside)
    np.testing.assert_allclose(z[inside], plane[inside], rtol=0, atol=1e-6)

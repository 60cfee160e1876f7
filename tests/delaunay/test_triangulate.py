"""Correctness of tin.triangulate against independent references.

References: scipy.spatial.Delaunay (Qhull) where it is reliable (small coordinates,
general position), and exact integer/rational arithmetic (tests/exact.py) everywhere.
"""

from __future__ import annotations

import numpy as np
import pytest
from exact import check_delaunay
from scipy.spatial import Delaunay

import tin

MODES = ("walk", "dag")


def triangle_set(triangles) -> set[tuple[int, int, int]]:
    return set(map(tuple, np.sort(np.asarray(triangles), axis=1).tolist()))


# --------------------------------------------------------------------------- data sets
def random_points(n, seed):
    return np.random.default_rng(seed).random((n, 2))


def clustered_points(n, seed):
    rng = np.random.default_rng(seed)
    centres = rng.random((8, 2)) * 100
    pts = centres[rng.integers(0, 8, n)] + rng.normal(scale=0.5, size=(n, 2))
    return pts


def grid_points(side, seed):
    g = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2).astype(float)
    return np.random.default_rng(seed).permutation(g)


def near_collinear_points(n, seed):
    rng = np.random.default_rng(seed)
    t = rng.random(n) * 1000
    pts = np.stack([t, 0.5 * t + 3.0], axis=1)
    # nudge a third of them by one ulp off the line
    k = rng.random(n) < 0.33
    pts[k, 1] = np.nextafter(pts[k, 1], np.inf)
    pts[:3] = [[0, 3.0], [1000, 503.0], [500, 253.0000001]]
    return pts


def utm_points(n, seed):
    rng = np.random.default_rng(seed)
    pts = np.stack([rng.uniform(500_000, 500_050, n), rng.uniform(5_000_000, 5_000_050, n)], 1)
    return np.round(pts, 2)


# --------------------------------------------------------------------------- vs scipy
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("n,seed", [(3, 0), (4, 1), (10, 2), (100, 3), (1000, 4), (5000, 5)])
def test_equals_scipy_on_random_points(mode, n, seed):
    pts = random_points(n, seed)
    tri = tin.triangulate(pts, locate=mode, seed=seed)
    assert triangle_set(tri.triangles) == triangle_set(Delaunay(pts).simplices)


def test_walk_and_dag_identical_in_general_position():
    pts = random_points(3000, 11)
    walk = tin.triangulate(pts, locate="walk", seed=1)
    dag = tin.triangulate(pts, locate="dag", seed=2)
    assert triangle_set(walk.triangles) == triangle_set(dag.triangles)


# --------------------------------------------------------------------------- exact checks
DATASETS = {
    "random": lambda: random_points(1500, 21),
    "clustered": lambda: clustered_points(1500, 22),
    "grid": lambda: grid_points(30, 23),
    "near_collinear": lambda: near_collinear_points(300, 24),
    "utm_1cm": lambda: utm_points(1500, 25),
}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", sorted(DATASETS))
def test_every_edge_locally_delaunay_exactly(name, mode):
    pts = DATASETS[name]()
    tri = tin.triangulate(pts, locate=mode, seed=7)
    counts = check_delaunay(tri)
    assert counts["interior_edges_checked"] > 0
    assert tri.stats["locate_fallbacks"] == 0  # every point found without the guard


def test_grid_hull_counts_collinear_boundary_points():
    tri = tin.triangulate(grid_points(20, 1))
    assert len(tri.hull) == 4 * 19  # every boundary lattice point
    assert tri.n_triangles == 2 * 400 - 76 - 2 == 2 * 19 * 19


@pytest.mark.parametrize("mode", MODES)
def test_grid_is_deterministic_for_a_seed(mode):
    pts = grid_points(25, 3)
    a = tin.triangulate(pts, locate=mode, seed=5)
    b = tin.triangulate(pts, locate=mode, seed=5)
    assert np.array_equal(a.triangles, b.triangles)


def test_utm_offsets_match_local_coordinates():
    """Shifting by a UTM-size offset (exact in float64 here) must not change the result."""
    rng = np.random.default_rng(9)
    # multiples of 2**-7 m (< 1 cm), so that adding the offset is exact
    local = np.unique(rng.integers(0, 6400, (2000, 2)) / 128.0, axis=0)
    offset = np.array([500_000.0, 5_000_000.0])
    shifted = local + offset
    assert np.array_equal(shifted - offset, local)  # the shift is exact for these values
    a = tin.triangulate(local)
    b = tin.triangulate(shifted)
    check_delaunay(b)
    # exact predicates see the same geometry, and insertion orders are equal (the Hilbert
    # grid is relative to the bounding box), so even cocircular ties are split alike
    assert np.array_equal(a.triangles, b.triangles)


# --------------------------------------------------------------------------- duplicates
@pytest.mark.parametrize("mode", MODES)
def test_exact_duplicates_keep_the_first_row(mode):
    rng = np.random.default_rng(3)
    base = rng.random((200, 2))
    dup_rows = rng.integers(0, 200, 60)
    pts = np.concatenate([base, base[dup_rows]])
    pts = np.concatenate([pts[:100][::-1], pts[100:]])  # kept rows are not always first inserted
    order = rng.permutation(len(pts))
    pts = pts[order]
    tri = tin.triangulate(pts, locate=mode)
    # reference: first row of every XY group
    first = {}
    expected = np.empty(len(pts), np.int32)
    for i, p in enumerate(map(tuple, pts)):
        expected[i] = first.setdefault(p, i)
    assert np.array_equal(tri.duplicates, expected)
    assert tri.stats["duplicates"] == len(pts) - len(first)
    merged = np.flatnonzero(expected != np.arange(len(pts)))
    assert not np.isin(tri.triangles, merged).any()
    check_delaunay(tri)


def test_duplicate_of_the_highest_point():
    pts = np.array([[0, 0], [1, 0], [0.5, 2], [0.5, 2], [0.4, 0.5], [0.5, 2]])
    tri = tin.triangulate(pts)
    assert tri.duplicates.tolist() == [0, 1, 2, 2, 4, 2]
    check_delaunay(tri)


# --------------------------------------------------------------------------- errors
def test_nan_names_the_row():
    pts = random_points(10, 0)
    pts[6, 1] = np.nan
    x = float(pts[6, 0])  # the plain number, not numpy's repr np.float64(...)
    with pytest.raises(ValueError, match=rf"row 6 is not finite: x={x!r}, y=nan \("):
        tin.triangulate(pts)


def test_inf_names_the_row():
    pts = random_points(10, 0)
    pts[3, 0] = np.inf
    with pytest.raises(ValueError, match=r"row 3 is not finite: x=inf, y=\d"):
        tin.triangulate(pts)


@pytest.mark.parametrize("pts", [[], [[0, 0]], [[0, 0], [1, 1]]])
def test_fewer_than_three_points(pts):
    with pytest.raises(tin.DegenerateInputError, match="at least 3 distinct points"):
        tin.triangulate(np.array(pts, float).reshape(-1, 2))


def test_fewer_than_three_distinct_points():
    with pytest.raises(tin.DegenerateInputError, match=r"got 2 distinct of 5"):
        tin.triangulate([[0, 0], [1, 1], [0, 0], [1, 1], [0, 0]])


@pytest.mark.parametrize("mode", MODES)
def test_collinear_points(mode):
    t = np.arange(50, dtype=float)
    with pytest.raises(tin.DegenerateInputError, match="collinear"):
        tin.triangulate(np.stack([t, 2 * t + 1], 1), locate=mode)


def test_degenerate_error_is_a_value_error():
    assert issubclass(tin.DegenerateInputError, ValueError)


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((5, 1)), np.zeros((2, 3, 2))])
def test_bad_shape(bad):
    with pytest.raises(ValueError, match="shape"):
        tin.triangulate(bad)


def test_bad_locate_mode():
    with pytest.raises(ValueError, match="locate must be one of"):
        tin.triangulate(random_points(10, 0), locate="bfs")


def test_uses_only_xy_of_xyz_input():
    pts = np.random.default_rng(1).random((300, 4))
    assert triangle_set(tin.triangulate(pts).triangles) == triangle_set(
        tin.triangulate(pts[:, :2].copy()).triangles
    )


# --------------------------------------------------------------------------- Lemma 2
def test_lemma2_expected_triangles_created_at_most_9n_plus_1():
    n = 10_000
    pts = random_points(n, 2024)
    created = [
        tin.triangulate(pts, locate="dag", seed=s).stats["triangles_created"] for s in range(20)
    ]
    mean = float(np.mean(created))
    assert mean <= 9 * n + 1, f"mean triangles created {mean} > 9n+1"


def test_stats_counters():
    pts = random_points(2000, 5)
    walk = tin.triangulate(pts, locate="walk").stats
    dag = tin.triangulate(pts, locate="dag").stats
    assert walk["walk_steps"] >= len(pts) - 1 and walk["flips"] > 0
    assert dag["dag_nodes"] == dag["triangles_created"]
    # each insertion makes 3 triangles (inside) and each flip 2 more, plus the outer one
    assert dag["triangles_created"] == 1 + 3 * (len(pts) - 1) + 2 * dag["flips"]


# --------------------------------------------------------------------------- locate
def test_locate_matches_exact_containment():
    pts = random_points(500, 8)
    tri = tin.triangulate(pts)
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.2, 1.2, (3000, 2))
    found = tri.locate(q[:, 0], q[:, 1])
    ref = Delaunay(pts).find_simplex(q)
    assert np.array_equal(found >= 0, ref >= 0)
    t = tri.triangles[found[found >= 0]]
    qi = q[found >= 0]
    for k in range(3):
        a, b = pts[t[:, k]], pts[t[:, (k + 1) % 3]]
        o = (b[:, 0] - a[:, 0]) * (qi[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (qi[:, 0] - a[:, 0])
        assert (o >= -1e-12).all()


def test_locate_vertices_and_shape():
    pts = random_points(100, 1)
    tri = tin.triangulate(pts)
    found = tri.locate(pts[:, 0].reshape(10, 10), pts[:, 1].reshape(10, 10))
    assert found.shape == (10, 10) and (found >= 0).all()
    assert tri.locate(5.0, 5.0) == -1


def test_real_lidar_tile_is_exactly_delaunay():
    """All 110,000 Autzen points (7 XY positions hold two points each), raw State Plane
    coordinates in feet: exact Delaunay, the 7 duplicates merged into their first row."""
    laspy = pytest.importorskip("laspy")
    from pathlib import Path

    las = laspy.read(Path(__file__).resolve().parents[2] / "data_samples" / "autzen_trim.laz")
    xy = np.column_stack([las.x, las.y])
    tri = tin.triangulate(xy)
    assert tri.stats["duplicates"] == 7
    merged = np.flatnonzero(tri.duplicates != np.arange(len(xy)))
    assert (tri.duplicates[merged] < merged).all()
    assert (xy[tri.duplicates[merged]] == xy[merged]).all()
    check_delaunay(tri)


def test_locate_fallback_scan_finds_vertices_and_interiors() -> None:
    """The exhaustive fallback of point location (never reached in practice), directly."""
    from tin.delaunay._counters import C_FALLBACKS, new_counters
    from tin.delaunay._locate import INSIDE, ON_VERTEX, OUTSIDE, _locate_by_scan

    xy = np.random.default_rng(3).uniform(0.0, 10.0, (200, 2))
    state = tin.triangulate(xy)._mesh()
    V = state.V
    centroid = xy[V[:3]].mean(axis=0)  # inside real triangle 0
    points = np.vstack([xy, centroid, [50.0, 50.0]])
    counters = new_counters()
    for r in range(0, 200, 7):
        t, kind, c = _locate_by_scan(points, V, state.m, np.int32(r), counters)
        assert t >= 0 and kind == ON_VERTEX and V[c] == r
    t, kind, _ = _locate_by_scan(points, V, state.m, np.int32(200), counters)
    assert (t, kind) == (0, INSIDE)
    t, kind, _ = _locate_by_scan(points, V, state.m, np.int32(201), counters)
    assert (t, kind) == (-1, OUTSIDE)
    assert counters[C_FALLBACKS] == 31

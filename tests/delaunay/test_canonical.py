"""An order-independent triangulation: cocircular ties are broken by the coordinates alone.

Integer grids and quantised LiDAR are full of four points on one circle, where either
diagonal is Delaunay. tin breaks every such tie by a symbolic perturbation that depends
only on the points' coordinates, so the triangle set is the same for every permutation of
the input, every seed and both locate modes (issue 9: bit-identical seams need it).
"""

import numpy as np
from exact import check_delaunay
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_triangulate_properties import frames, lattice_points, not_all_collinear, place

import tin


def triangle_set(tri: tin.Triangulation) -> set[tuple[tuple[float, float], ...]]:
    """The triangles as coordinate triples, each rotated to start at its smallest corner
    (CCW order kept), so that row numbering and rotation do not matter."""
    out = set()
    for t in tri.triangles:
        corners = [tuple(tri.points[i].tolist()) for i in t]
        k = corners.index(min(corners))
        out.add(tuple(corners[k:] + corners[:k]))
    return out


@settings(
    max_examples=120,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(
    points=lattice_points,
    frame=frames,
    order_seed=st.integers(0, 2**31 - 1),
    seed=st.integers(0, 2**31 - 1),
)
def test_every_permutation_seed_and_mode_gives_one_triangle_set(points, frame, order_seed, seed):
    xy = place(points, frame)
    assume(not_all_collinear(xy))
    reference = triangle_set(tin.triangulate(xy, locate="walk", seed=0))
    perm = np.random.default_rng(order_seed).permutation(len(xy))
    for mode in ("walk", "dag"):
        tri = tin.triangulate(xy[perm], locate=mode, seed=seed)
        check_delaunay(tri)
        assert triangle_set(tri) == reference


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(points=lattice_points, extra=lattice_points, frame=frames)
def test_insert_gives_exactly_the_triangulation_of_the_union(points, extra, frame):
    first, more = place(points, frame), place(extra, frame)
    assume(not_all_collinear(first))
    for mode in ("walk", "dag"):
        tri = tin.triangulate(first, locate=mode, seed=5)
        tri.insert(more)
        union = tin.triangulate(np.concatenate([first, more]), locate=mode, seed=9)
        assert triangle_set(tri) == triangle_set(union)


def test_a_cocircular_grid_at_utm_offsets_is_the_same_in_any_order():
    """2,500 points of a 1 cm grid at UTM coordinates: every unit square is a tie."""
    g = np.array([(x, y) for x in range(50) for y in range(50)], dtype=np.float64)
    xy = g * 0.01 + np.array([500_000.0, 5_000_000.0])
    reference = triangle_set(tin.triangulate(xy))
    rng = np.random.default_rng(11)
    for k in range(4):
        perm = rng.permutation(len(xy))
        for mode in ("walk", "dag"):
            assert triangle_set(tin.triangulate(xy[perm], locate=mode, seed=k)) == reference
    # each square is split by the diagonal away from its highest corner (largest y, then
    # x): from the square's top-left to its bottom-right corner
    lower_left = (500_000.0, 5_000_000.0)
    top_left = (500_000.0, 5_000_000.01)
    bottom_right = (500_000.01, 5_000_000.0)
    assert any({lower_left, top_left, bottom_right} == set(t) for t in reference)

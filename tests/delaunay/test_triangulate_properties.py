"""Property-based tests (hypothesis) on adversarial small inputs.

Points come from tiny integer lattices, so duplicates, collinear runs and cocircular
quadruples are everywhere; coordinates are then scaled and shifted to stress huge
offsets and tiny spacing. Every result is checked exactly (tests/exact.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from exact import check_delaunay, exact_integer_coords, orient
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import tin

SETTINGS = dict(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

lattice_points = st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=3, max_size=60)
# (scale, offset): unit lattice, 1 cm lattice at UTM offsets, tiny spacing
frames = st.sampled_from(
    [
        (1.0, (0.0, 0.0)),
        (0.01, (500_000.0, 5_000_000.0)),
        (2.0**-40, (0.0, 0.0)),
        (0.25, (-3.0e6, 7.0e5)),
    ]
)


def place(points, frame):
    scale, (ox, oy) = frame
    p = np.asarray(points, float) * scale
    return p + np.array([ox, oy])


def not_all_collinear(xy) -> bool:
    P = exact_integer_coords(np.unique(xy, axis=0))
    return len(P) >= 3 and any(orient(P[0], P[1], r) != 0 for r in P[2:])


@settings(**SETTINGS)
@given(
    points=lattice_points,
    frame=frames,
    mode=st.sampled_from(["walk", "dag"]),
    seed=st.integers(0, 2**31 - 1),
)
def test_lattice_sets_are_triangulated_exactly(points, frame, mode, seed):
    xy = place(points, frame)
    assume(not_all_collinear(xy))
    tri = tin.triangulate(xy, locate=mode, seed=seed)
    check_delaunay(tri)
    # duplicates map to the first row of each XY group
    first = {}
    for i, p in enumerate(map(tuple, xy.tolist())):
        assert tri.duplicates[i] == first.setdefault(p, i)


@settings(**SETTINGS)
@given(points=lattice_points, frame=frames)
def test_degenerate_sets_raise_clearly(points, frame):
    xy = place(points, frame)
    assume(not not_all_collinear(xy))
    with pytest.raises(tin.DegenerateInputError, match="collinear|at least 3 distinct"):
        tin.triangulate(xy)


@settings(**SETTINGS)
@given(
    points=lattice_points, extra=lattice_points, frame=frames, mode=st.sampled_from(["walk", "dag"])
)
def test_insert_equals_triangulating_the_union(points, extra, frame, mode):
    first, more = place(points, frame), place(extra, frame)
    assume(not_all_collinear(first))
    tri = tin.triangulate(first, locate=mode, seed=3)
    rows = tri.insert(more)
    assert rows.tolist() == list(range(len(first), len(first) + len(more)))
    union = np.concatenate([first, more])
    ref = tin.triangulate(union, locate=mode, seed=3)
    assert np.array_equal(tri.points, union)
    assert np.array_equal(tri.duplicates, ref.duplicates)
    check_delaunay(tri)
    # lattice sets are full of cocircular ties, where any split is Delaunay: compare
    # the parts that are unique - vertex set, hull and triangle count
    assert np.array_equal(np.unique(tri.triangles), np.unique(ref.triangles))
    assert sorted(tri.hull.tolist()) == sorted(ref.hull.tolist())
    assert tri.n_triangles == ref.n_triangles


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(3, 300),
    split=st.floats(0.05, 0.95),
    seed=st.integers(0, 10**6),
    mode=st.sampled_from(["walk", "dag"]),
)
def test_insert_matches_exactly_in_general_position(n, split, seed, mode):
    xy = np.random.default_rng(seed).random((n, 2))
    k = max(3, int(n * split))
    tri = tin.triangulate(xy[:k], locate=mode, seed=seed)
    tri.insert(xy[k:])
    ref = tin.triangulate(xy, locate=mode)
    key = lambda t: set(map(tuple, np.sort(t, axis=1).tolist()))  # noqa: E731
    assert key(tri.triangles) == key(ref.triangles)
    check_delaunay(tri)


def test_insert_above_the_highest_point_and_twice():
    xy = np.random.default_rng(4).random((200, 2))
    tri = tin.triangulate(xy)
    tri.insert([[0.5, 5.0]])  # above p0: the outer triangle moves
    tri.insert(np.random.default_rng(5).random((100, 2)))
    tri.insert(xy[:10])  # pure duplicates
    check_delaunay(tri)
    assert tri.duplicates[-10:].tolist() == list(range(10))
    assert tri.stats["duplicates"] == 10

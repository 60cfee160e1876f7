"""Triangulation.insert() into the existing mesh, in place (issue 8, item 3).

Every insert must leave the public arrays equal to what triangulate() of all rows gives:
the same set of triangles (unique for points in general position), neighbours that match
the triangles, the same hull and duplicates - after single points inside the hull, on
it, outside it (the triangles touching p-1/p-2 become real), exact duplicates, batches
with duplicates among themselves, and a point above the highest one (a rebuild).
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from exact import check_delaunay

import tin
from tin.delaunay._mesh import _tri

MODES = ["walk", "dag"]


def triangle_set(triangles: np.ndarray) -> set[tuple[int, ...]]:
    return set(map(tuple, np.sort(np.asarray(triangles), axis=1).tolist()))


def neighbors_from_triangles(triangles: np.ndarray) -> np.ndarray:
    """The neighbour table computed from the triangles alone (an independent check)."""
    T = np.asarray(triangles)
    owner = {}
    for t, row in enumerate(T.tolist()):
        for k in range(3):
            owner[(row[(k + 1) % 3], row[(k + 2) % 3])] = t
    out = np.full(T.shape, -1, np.int32)
    for t, row in enumerate(T.tolist()):
        for k in range(3):
            out[t, k] = owner.get((row[(k + 2) % 3], row[(k + 1) % 3]), -1)
    return out


def check_state(tri: tin.Triangulation) -> None:
    """The kernel's invariants: [0, m) real, [m, n_slots) touching p-1/p-2, twins mutual."""
    s = tri._state
    V = s.V[: 3 * s.n_slots].reshape(-1, 3)
    H = s.H[: 3 * s.n_slots]
    assert (V[: s.m] >= 0).all()
    assert (V[s.m :] < 0).any(axis=1).all()
    linked = np.flatnonzero(H >= 0)
    assert (H[H[linked]] == linked).all()
    if s.use_dag:
        nodes, node_slot, leaf = s.dag
        assert (node_slot[leaf[: s.n_slots]] == np.arange(s.n_slots)).all()
    assert _tri(3 * s.n_slots - 1) == s.n_slots - 1


def check_equals_fresh(tri: tin.Triangulation, mode: str) -> None:
    """tri equals triangulate() of its points; its arrays agree with each other."""
    ref = tin.triangulate(np.array(tri.points), locate=mode)
    assert triangle_set(tri.triangles) == triangle_set(ref.triangles)
    np.testing.assert_array_equal(tri.duplicates, ref.duplicates)
    np.testing.assert_array_equal(tri.neighbors, neighbors_from_triangles(tri.triangles))
    assert sorted(tri.hull.tolist()) == sorted(ref.hull.tolist())
    assert tri.stats["duplicates"] == ref.stats["duplicates"]
    check_state(tri)


# ------------------------------------------------------------ the regression: no O(n) work
def test_one_insert_reallocates_nothing_of_the_mesh_size():
    """Before the fix every insert() allocated new V, H, DAG leaves and dup_of arrays and
    concatenated all points (3.2 MB here): this failed at the check of V."""
    rng = np.random.default_rng(0)
    tri = tin.triangulate(rng.random((200_000, 2)))
    assert tri.neighbors.size  # the neighbour table is kept up to date from now on
    tri.insert([[0.5, 0.5]])  # may grow the point buffer (once)
    state = tri._state
    mesh = (state.V, state.H, state.dup_of)
    tracemalloc.start()
    try:
        for p in rng.random((20, 2)) * 0.9:
            tri.insert(p[None, :])
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert tri._state is state
    assert state.V is mesh[0] and state.H is mesh[1] and state.dup_of is mesh[2]
    assert peak < 100_000, f"{peak} bytes allocated by 20 single-point inserts"
    buffers = (state.xy, state.duplicates, state.neighbors)
    tri.insert(rng.random((20, 2)) * 0.9)
    after = (state.xy, state.duplicates, state.neighbors)
    assert all(a is b for a, b in zip(after, buffers, strict=True))
    assert tri.n_points == 200_041


# ------------------------------------------------------------ insert() equals triangulate()
@pytest.mark.parametrize("mode", MODES)
def test_single_inserts_inside_on_and_outside_the_hull(mode):
    rng = np.random.default_rng(1)
    base = np.vstack([rng.random((300, 2)), [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]])
    tri = tin.triangulate(base, locate=mode)
    assert tri.neighbors.size  # kept incrementally from here
    new = [
        [0.25, 0.0],  # on the hull edge y = 0
        [0.75, 0.0],
        [0.5, -0.5],  # outside: a new hull vertex
        [1.5, 0.2],
        [-1.0, 0.5],
        [0.0, 0.0],  # exact duplicate of a hull vertex
        base[17],  # exact duplicate of an interior vertex
    ] + (rng.random((40, 2)) * 1.2 - 0.1).tolist()
    for p in new:
        rows = tri.insert([p])
        assert rows.tolist() == [tri.n_points - 1]
        assert tri.neighbors.shape == tri.triangles.shape
        np.testing.assert_array_equal(tri.neighbors, neighbors_from_triangles(tri.triangles))
    check_equals_fresh(tri, mode)
    check_delaunay(tri)
    assert tri.duplicates[303 + 5] == 300 and tri.duplicates[303 + 6] == 17


@pytest.mark.parametrize("mode", MODES)
def test_batches_with_duplicates_among_themselves(mode):
    """Rows equal to each other in one batch meet in insertion order, not row order: the
    mesh vertex must end up the group's first row (it is renamed if need be)."""
    rng = np.random.default_rng(2)
    base = rng.random((400, 2))
    tri = tin.triangulate(base, locate=mode)
    assert tri.neighbors.size  # ask for the neighbour table: kept up to date from now on
    fresh = rng.random((60, 2))
    batch = np.vstack([fresh, fresh, fresh, base[:10]])[rng.permutation(190)]
    tri.insert(batch)
    check_equals_fresh(tri, mode)
    for _ in range(3):  # and again, into the grown mesh, with old rows duplicated
        more = rng.random((30, 2))
        tri.insert(np.vstack([more, more[::-1], tri.points[rng.integers(0, 400, 5)]]))
        check_equals_fresh(tri, mode)
    check_delaunay(tri)


@pytest.mark.parametrize("mode", MODES)
def test_a_point_above_the_highest_rebuilds_and_inserts_go_on(mode):
    rng = np.random.default_rng(3)
    tri = tin.triangulate(rng.random((200, 2)), locate=mode)
    old_state = tri._state
    tri.insert([[0.5, 3.0]])  # above p0: the outer triangle must move (O(n) rebuild)
    assert tri._state is not old_state
    check_equals_fresh(tri, mode)
    assert tri.neighbors.size  # ask for the neighbour table: kept up to date from now on
    for p in rng.random((30, 2)):
        tri.insert([p])
    tri.insert([[2.0, 3.0]])  # equal y, larger x: lexicographically above too
    tri.insert(rng.random((50, 2)))
    check_equals_fresh(tri, mode)
    check_delaunay(tri)


@pytest.mark.parametrize("mode", MODES)
def test_many_single_inserts_match_the_fresh_build(mode):
    """Into a small mesh, one point at a time until it has grown fivefold (the buffers
    grow several times; the grid of walk starts is rebuilt)."""
    rng = np.random.default_rng(4)
    xy = rng.random((1000, 2))
    tri = tin.triangulate(xy[:200], locate=mode)
    for i in range(200, 1000):
        tri.insert(xy[i : i + 1])
    assert triangle_set(tri.triangles) == triangle_set(tin.triangulate(xy).triangles)
    np.testing.assert_array_equal(tri.points, xy)
    check_equals_fresh(tri, mode)
    created = tri.stats["triangles_created"]
    assert created > 800 * 3  # accumulated over every insert


def test_neighbors_asked_for_late_and_large_batches():
    rng = np.random.default_rng(5)
    tri = tin.triangulate(rng.random((100, 2)))
    tri.insert(rng.random((500, 2)))  # larger than the mesh: no incremental work
    assert tri.neighbors.size  # ask for the neighbour table: kept up to date from now on
    tri.insert(rng.random((500, 2)))  # neighbours refilled whole
    check_equals_fresh(tri, "walk")
    tri.insert(rng.random((3, 2)))  # small: updated around the new vertices
    check_equals_fresh(tri, "walk")


# ------------------------------------------------------------ what a caller may rely on
def test_arrays_read_before_an_insert():
    rng = np.random.default_rng(6)
    xy = rng.random((300, 2))
    tri = tin.triangulate(xy)
    points, triangles, duplicates = tri.points, tri.triangles, tri.duplicates
    neighbors = tri.neighbors
    m = triangles.shape[0]
    tri.insert(rng.random((5, 2)) * 0.5 + 0.2)
    assert tri.triangles.shape[0] == m + 10 and triangles.shape[0] == m
    assert neighbors.shape[0] == m and tri.neighbors.shape[0] == m + 10
    np.testing.assert_array_equal(points, xy)  # old rows keep their values
    np.testing.assert_array_equal(duplicates, np.arange(300))
    for arr in (tri.points, tri.triangles, tri.duplicates, tri.neighbors):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0


def test_the_input_array_is_never_written():
    rng = np.random.default_rng(7)
    xy = rng.random((100, 2))
    keep = xy.copy()
    tri = tin.triangulate(xy)
    tri.insert(rng.random((100, 2)))
    np.testing.assert_array_equal(xy, keep)
    np.testing.assert_array_equal(tri.points[:100], keep)


def test_insert_rejects_bad_points_and_keeps_the_mesh():
    tri = tin.triangulate(np.random.default_rng(8).random((50, 2)))
    before = triangle_set(tri.triangles)
    with pytest.raises(ValueError, match="not finite"):
        tri.insert([[0.5, np.nan]])
    with pytest.raises(ValueError, match="points must be real numbers"):
        tri.insert(np.array([[0.5 + 1j, 0.5]]))
    assert triangle_set(tri.triangles) == before and tri.n_points == 50
    assert tri.insert(np.empty((0, 2))).tolist() == []


def test_too_many_points_are_refused_before_the_mesh_changes(monkeypatch):
    from tin.delaunay import _build

    tri = tin.triangulate(np.random.default_rng(9).random((50, 2)))
    monkeypatch.setattr(_build, "MAX_POINTS", 60)
    with pytest.raises(ValueError, match="more than the 60"):
        tri.insert(np.random.default_rng(10).random((20, 2)) * 0.5)
    assert tri.n_points == 50
    tri.insert([[0.5, 0.5]])  # still usable
    check_equals_fresh(tri, "walk")


@pytest.mark.parametrize("scale, offset", [(1e200, 0.0), (1e-300, 0.0), (1.0, 5e6), (1e-9, 1.0)])
def test_single_inserts_at_extreme_magnitudes(scale, offset):
    """The grid of walk starts divides by the extent: it must cope with any magnitude."""
    rng = np.random.default_rng(11)
    xy = rng.random((400, 2)) * scale + offset
    tri = tin.triangulate(xy[:150])
    assert tri.neighbors.size
    for i in range(150, 400):
        tri.insert(xy[i : i + 1])
    check_equals_fresh(tri, "walk")

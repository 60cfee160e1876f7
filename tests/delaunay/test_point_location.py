"""Point location that does not depend on where the last point was (issue 19, item 3).

``insert()`` and ``locate()`` start their walks from a coarse grid of triangle slots
(:mod:`tin.delaunay._grid`) after a jump. The grid only chooses where a walk starts, so
nothing it holds (stale, symbolic or moved slots) may change a result: the triangles
after any sequence of inserts are those of ``triangulate`` of all points (and of scipy's
Qhull and Triangle on points in general position), every located point lies in the
triangle returned, and no walk loops forever, even on a corrupted mesh.

Most tests shrink the grid's cells to about one triangle each
(``TRIANGLES_PER_CELL = 1``) so that small meshes have many cells, most walks jump and
most entries go stale.
"""

from __future__ import annotations

from contextlib import contextmanager
from fractions import Fraction

import numpy as np
import pytest
import triangle as triangle_lib
from exact import check_delaunay, orient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import Delaunay

import tin
from tin.delaunay import _grid
from tin.delaunay._counters import C_FALLBACKS, C_STEPS, new_counters
from tin.delaunay._locate import OUTSIDE, _descend_ahead, _locate_many, _walk

SETTINGS = dict(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def triangle_set(triangles: np.ndarray) -> set[tuple[int, ...]]:
    return set(map(tuple, np.sort(np.asarray(triangles), axis=1).tolist()))


@contextmanager
def fine_grid():
    """Grids of walk starts with about one triangle per cell (many cells on small data)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_grid, "TRIANGLES_PER_CELL", 1)
        yield


def one_at_a_time(tri: tin.Triangulation, xy: np.ndarray) -> None:
    for i in range(xy.shape[0]):
        tri.insert(xy[i : i + 1])


def assert_equals_fresh(tri: tin.Triangulation, segments=None) -> None:
    ref = tin.triangulate(np.array(tri.points), segments)
    assert triangle_set(tri.triangles) == triangle_set(ref.triangles)
    np.testing.assert_array_equal(tri.duplicates, ref.duplicates)


def exact_sign(p, q, r) -> int:
    """The sign of orient(p, q, r) in exact rational arithmetic (the reference)."""
    value = orient(*[(Fraction(float(a[0])), Fraction(float(a[1]))) for a in (p, q, r)])
    return (value > 0) - (value < 0)


def assert_located(tri: tin.Triangulation, qx: np.ndarray, qy: np.ndarray, got) -> None:
    """Each query inside (or on) the triangle returned, exactly; -1 only outside the hull."""
    P, T = tri.points, tri.triangles
    hull = P[tri.hull].tolist()
    for x, y, t in zip(qx.tolist(), qy.tolist(), np.ravel(got).tolist(), strict=True):
        if t < 0:  # strictly outside some hull edge
            pairs = zip(hull, hull[1:] + hull[:1], strict=True)
            assert any(exact_sign(a, b, (x, y)) < 0 for a, b in pairs), (x, y)
            continue
        a, b, c = P[T[t]].tolist()
        for u, v in ((a, b), (b, c), (c, a)):
            assert exact_sign(u, v, (x, y)) >= 0, (x, y, t)


# ------------------------------------------------------------ insert(): the same triangles
def test_random_single_inserts_equal_triangulate_scipy_and_triangle():
    """3,000 single inserts at random positions into 2,000 points: the triangles equal a
    fresh build, scipy's Qhull and Triangle (points in general position: unique)."""
    rng = np.random.default_rng(0)
    xy = rng.random((5000, 2)) * 1000.0
    tri = tin.triangulate(xy[:2000])
    one_at_a_time(tri, xy[2000:])
    assert tri.stats["locate_fallbacks"] == 0
    got = triangle_set(tri.triangles)
    assert got == triangle_set(tin.triangulate(xy).triangles)
    assert got == triangle_set(Delaunay(xy).simplices)
    assert got == triangle_set(triangle_lib.triangulate({"vertices": xy})["triangles"])
    check_delaunay(tri)


def test_random_inserts_walk_a_few_steps_each():
    """Each walk starts from the grid, not where the last point was (that is about
    sqrt(n) steps, some 160 here): a handful of steps per insert."""
    rng = np.random.default_rng(1)
    tri = tin.triangulate(rng.random((40_000, 2)))
    tri.insert([[0.5, 0.5]])  # makes the grid
    before = tri.stats["walk_steps"]
    one_at_a_time(tri, rng.random((400, 2)) * 0.98 + 0.01)
    per_insert = (tri.stats["walk_steps"] - before) / 400
    assert per_insert < 20, per_insert


def test_small_batches_and_constrained_inserts_jump_too():
    """A batch of a few far-apart points, and inserts into a constrained mesh: walks
    start from the grid (the constrained walk used to start from the last point)."""
    rng = np.random.default_rng(2)
    xy = rng.random((3000, 2))
    segs = np.array([[0, 1], [2, 3], [4, 5]])
    tri = tin.triangulate(xy, segs)
    extra = rng.random((150, 2)) * 0.98 + 0.01
    with fine_grid():
        tri.insert([[0.5, 0.5]])
        assert tri._state.grid is not None
        for i in range(0, 150, 3):
            tri.insert(extra[i : i + 3])
    assert_equals_fresh(tri, segs)


@pytest.mark.parametrize("mode", ["walk", "dag"])
def test_inserts_with_a_fine_grid_match_the_fresh_build(mode):
    """Every cell about one triangle: most walks jump, most entries go stale (slots
    rewritten by flips, moved by the partition of real and symbolic slots)."""
    rng = np.random.default_rng(3)
    xy = rng.random((1500, 2))
    with fine_grid():
        tri = tin.triangulate(xy[:300], locate=mode)
        assert tri.neighbors.size  # the neighbour table is updated from the grid too
        one_at_a_time(tri, xy[300:900])
        for i in range(900, 1500, 5):
            tri.insert(xy[i : i + 5])
    assert_equals_fresh(tri)
    from test_insert import check_state, neighbors_from_triangles

    np.testing.assert_array_equal(tri.neighbors, neighbors_from_triangles(tri.triangles))
    check_state(tri)


# ------------------------------------------------------------ hypothesis: adversarial input
lattice = st.lists(st.tuples(st.integers(0, 9), st.integers(0, 9)), min_size=3, max_size=60)
frames = st.sampled_from(
    [
        (1.0, (0.0, 0.0)),
        (0.01, (500_000.0, 5_000_000.0)),  # UTM offsets, 1 cm lattice
        (2.0**-40, (0.0, 0.0)),
        (1e150, (0.0, 0.0)),
        (0.25, (-3.0e12, 7.0e12)),  # huge offsets
    ]
)


def place(points, frame) -> np.ndarray:
    scale, (ox, oy) = frame
    return np.asarray(points, float) * scale + np.array([ox, oy])


@settings(**SETTINGS)
@given(base=lattice, extra=lattice, frame=frames, batch=st.sampled_from([1, 2, 7]))
def test_inserts_on_lattices_equal_triangulate(base, extra, frame, batch):
    """Lattice points: duplicates (within the base, the new points and between them),
    collinear runs, cocircular quadruples, points outside the hull; any magnitude."""
    xy = place(base + extra, frame)
    n = len(base)
    try:
        tri = tin.triangulate(xy[:n])
    except tin.DegenerateInputError:
        return
    with fine_grid():
        for i in range(n, xy.shape[0], batch):
            tri.insert(xy[i : i + batch])
    assert_equals_fresh(tri)
    check_delaunay(tri)


@settings(**SETTINGS)
@given(base=lattice, extra=lattice, frame=frames, seg=st.data())
def test_inserts_after_segments_keep_them(base, extra, frame, seg):
    """With constrained segments: each one stays a chain of constrained edges, split by
    new points on it; the result is the CDT of all points (segments between input
    points that cross no other segment: no crossing points, see Triangulation.insert)."""
    xy = place(base + extra, frame)
    n = len(base)
    try:
        plain = tin.triangulate(xy[:n])
    except tin.DegenerateInputError:
        return
    edges = plain.edges()
    picks = seg.draw(st.lists(st.integers(0, len(edges) - 1), max_size=4, unique=True))
    segs = edges[picks]  # Delaunay edges of the base: they cross nothing
    tri = tin.triangulate(xy[:n], segs)
    with fine_grid():
        one_at_a_time(tri, xy[n:])
    assert_equals_fresh(tri, segs)
    P = tri.points
    edges_kept = tri.segments.tolist()
    for a, b in segs.tolist():
        # the constrained edges on this segment's line and within it join a to b
        on = [
            (u, v)
            for u, v in edges_kept
            if exact_sign(P[a], P[b], P[u]) == 0 and exact_sign(P[a], P[b], P[v]) == 0
        ]
        ends = {w for e in on for w in e}
        assert int(tri.duplicates[a]) in ends and int(tri.duplicates[b]) in ends


@settings(**SETTINGS)
@given(base=lattice, frame=frames, queries=lattice)
def test_locate_is_exact_with_any_grid(base, frame, queries):
    """locate() of lattice points (on vertices, on edges, outside the hull) with no
    grid, a small one made for the call and insert()'s grid with stale entries."""
    xy = place(base, frame)
    try:
        tri = tin.triangulate(xy)
    except tin.DegenerateInputError:
        return
    # on vertices, on edges (half steps), inside triangles (quarter steps), outside
    shifts = np.array([[0, 0], [0.5, 0], [0.5, 0.5], [0.25, 0.5]])
    q = place(np.asarray(queries, float) + shifts[np.arange(len(queries)) % 4], frame)
    qx, qy = q[:, 0], q[:, 1]
    got = tin.delaunay.locate_points(tri.points, tri.triangles, tri.neighbors, qx, qy)
    assert_located(tri, qx, qy, got)
    with fine_grid():
        tri.insert(xy[:1] * 0.5 + xy[-1:] * 0.5)  # makes insert()'s grid, then stale
        one_at_a_time(tri, q[: len(q) // 2])
        for x, y in zip(qx.tolist(), qy.tolist(), strict=True):
            assert_located(tri, np.array([x]), np.array([y]), tri.locate(x, y))
        assert_located(tri, qx, qy, tri.locate(qx, qy))


# ------------------------------------------------------------ locate(): O(1), exact
def test_locate_of_one_point_uses_a_grid_and_is_exact():
    rng = np.random.default_rng(4)
    tri = tin.triangulate(rng.random((30_000, 2)))
    q = rng.random((300, 2)) * 1.2 - 0.1  # some outside the hull
    for x, y in q.tolist():
        t = tri.locate(x, y)
        assert_located(tri, np.array([x]), np.array([y]), t)
    # after the small grids of enough calls the mesh's own grid is made, and used
    assert tri._state.grid is not None
    got = tri.locate(q[:, 0], q[:, 1])
    assert_located(tri, q[:, 0], q[:, 1], got)
    ref = Delaunay(np.array(tri.points)).find_simplex(q)
    np.testing.assert_array_equal(got < 0, ref < 0)


def test_small_grid_sizes():
    m = 2_000_000
    assert _grid.small_grid_cells(1, m) == 50
    assert 0 < _grid.small_grid_cells(1000, m) <= _grid.full_cells(m)
    assert _grid.small_grid_cells(m // 16, m) == 0  # dense queries: the Hilbert walk
    assert _grid.small_grid_cells(1, 10) == 0


def test_grid_cells_all_get_a_slot():
    """Cells without a sample take a neighbour's slot: no cell is left empty."""
    rng = np.random.default_rng(5)
    xy = np.vstack([rng.random((3000, 2)), rng.random((3000, 2)) * 0.01 + 5.0])  # two blobs
    tri = tin.triangulate(xy)
    s = tri._state
    grid, frame = _grid.new_grid(s.xy[: s.n_points], s.V, s.m)
    assert grid.size >= 100 and (grid >= 0).all() and (grid < s.m).all()


# ------------------------------------------------------------ never loop forever
def _cycling_mesh():
    """Triangles A, B, C whose neighbour links form a cycle A -> B -> C -> A on every
    edge, and D that no link reaches (a corrupted mesh: a walk that trusted the links
    would go round forever towards a point in D or outside)."""
    xy = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [2, 0], [2, 1], [3, 0], [5, 5]], float)
    tri = np.array([[0, 1, 2], [1, 3, 2], [1, 4, 3], [4, 6, 5]], np.int32)
    nbr = np.array([[1, 1, 1], [2, 2, 2], [0, 0, 0], [-1, -1, -1]], np.int32)
    return xy, tri, nbr


def test_locate_terminates_on_a_cycling_mesh():
    xy, tri, nbr = _cycling_mesh()
    qx = np.array([0.2, 1.5, 2.2, 9.0])
    qy = np.array([0.2, 0.2, 0.2, 9.0])
    got = _locate_many(xy, tri, nbr, qx, qy, _grid.NO_GRID, _grid.NO_FRAME)
    # A and C are reached; for D and the far point the walk goes round A, B, C until
    # its step bound, then the exhaustive search answers
    assert got.tolist() == [0, 2, 3, -1]


def test_insert_walk_terminates_on_a_cycling_mesh():
    xy, tri, _ = _cycling_mesh()
    V = tri[:3].reshape(-1).copy()
    H = np.empty_like(V)  # each corner's twin: a corner of the next triangle in the cycle
    for t in range(3):
        for k in range(3):
            H[3 * t + k] = 3 * ((t + 1) % 3) + k
    for r in (7, 6):  # (5, 5) and (3, 0): beyond an edge of each of A, B and C
        counters = new_counters()
        t, kind, _ = _walk(xy, V, H, 0, r, 100, counters)
        assert counters[C_STEPS] <= 100  # it stops, at the bound at the latest
        assert counters[C_FALLBACKS] == 0
        if counters[C_STEPS] == 100:
            assert (t, kind) == (-1, OUTSIDE)


def test_dag_descent_with_prefetching_changes_no_decision():
    """The DAG descent prefetches its children's records and runs the descents of the
    next points alongside (issue 19, item 5): neither may change a decision. Lemma 2's
    counters and the triangles of a dag build are the ones recorded from the code
    before both (main at ab3aa2c), on points in general position and on a cocircular
    lattice."""
    rng = np.random.default_rng(19)
    uniform = rng.uniform(0.0, 100.0, (3000, 2))
    lattice = np.stack(np.meshgrid(np.arange(30.0), np.arange(30.0)), -1).reshape(-1, 2)
    for pts, created, flips in ((uniform, 26932, 8967), (lattice, 7146, 1938)):
        dag = tin.triangulate(pts, locate="dag", seed=5)
        stats = dag.stats
        assert (stats["triangles_created"], stats["flips"]) == (created, flips)
        assert stats["dag_nodes"] == created
        walk = tin.triangulate(pts[::-1], locate="walk")  # canonical: the same triangles
        rows = pts.shape[0] - 1 - np.asarray(walk.triangles)
        assert triangle_set(dag.triangles) == triangle_set(rows)


def test_interleaved_descents_end_in_the_leaf_holding_each_point():
    """However many descents run together (``len(ahead)``, one to more than the points
    left), each ends in the same leaf, and that leaf's triangle holds its point (exact
    orientation tests in fractions; a point on the hull may end in a triangle touching
    p-1 or p-2, which are not checked here)."""
    rng = np.random.default_rng(23)
    pts = rng.uniform(0.0, 10.0, (400, 2))
    state = tin.triangulate(pts, locate="dag", seed=3)._state
    nodes, node_slot, _ = state.dag
    order = rng.permutation(pts.shape[0]).astype(np.int32)
    found = []
    for width in (1, 3, 8, 1000):
        ahead = np.zeros(width, np.int32)
        slots = []
        for i in range(order.shape[0]):
            slots.append(int(_descend_ahead(state.xy, nodes, node_slot, order, i, ahead)))
            ahead[i % width] = 0
        found.append(slots)
    assert found[1:] == found[:1] * 3
    exact_xy = [(Fraction(x), Fraction(y)) for x, y in pts.tolist()]
    checked = 0
    for r, s in zip(order.tolist(), found[0], strict=True):
        if s < state.m:
            a, b, c = state.V[3 * s : 3 * s + 3].tolist()
            for u, v in ((a, b), (b, c), (c, a)):
                assert orient(exact_xy[u], exact_xy[v], exact_xy[r]) >= 0
            checked += 1
    assert checked > 300


def test_prefetch_past_the_end_of_an_array_is_harmless():
    """``prefetch`` is a hint: it reads no value, so an index far past the end (a leaf's
    child -1, the lines after the last record) neither faults nor changes anything."""
    from numba import njit

    from tin.delaunay._dag import prefetch

    @njit
    def touch(a, i):
        prefetch(a, i)
        return a.sum()

    a = np.arange(16, dtype=np.int32)
    for i in (0, 15, 16, 10**6, -8):
        assert touch(a, i) == 120
    np.testing.assert_array_equal(a, np.arange(16))

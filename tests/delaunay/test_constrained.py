"""Constrained Delaunay triangulation: ``tin.triangulate(points, segments)`` (issue 18).

References: Triangle (``triangle.triangulate(..., "pc")``: the CDT of the vertices and
segments inside their convex hull) for identical triangle sets where no cocircular
ties exist; an exact integer check (``_cdt_check``, after ``exact``) that every
unconstrained edge is locally Delaunay and every input segment is covered by a chain
of constrained edges.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from _cdt_check import check_cdt

import tin


def triangle_set(tri) -> set[frozenset[tuple[float, float]]]:
    """The triangles as sets of point coordinates (independent of row numbers)."""
    xy = np.asarray(tri.points)
    return {frozenset(map(tuple, xy[t].tolist())) for t in np.asarray(tri.triangles)}


def _proper_cross(p, q, r, s) -> bool:
    def o(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    return o(p, q, r) * o(p, q, s) < 0 and o(r, s, p) * o(r, s, q) < 0


def non_crossing_segments(xy: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Up to k random segments between rows of ``xy`` that neither cross nor share an
    endpoint (random float points: none passes exactly through a point)."""
    chosen: list[tuple[int, int]] = []
    used: set[int] = set()
    for _ in range(20 * k):
        a, b = (int(v) for v in rng.integers(0, xy.shape[0], 2))
        if a == b or a in used or b in used:
            continue
        if any(_proper_cross(xy[a], xy[b], xy[c], xy[d]) for c, d in chosen):
            continue
        chosen.append((a, b))
        used.update((a, b))
        if len(chosen) == k:
            break
    return np.array(chosen, np.int64).reshape(-1, 2)


def triangle_cdt(xy: np.ndarray, segments: np.ndarray) -> set[frozenset[tuple[float, float]]]:
    import triangle

    out = triangle.triangulate({"vertices": xy, "segments": segments}, "pcQ")
    verts = np.asarray(out["vertices"])
    return {frozenset(map(tuple, verts[t].tolist())) for t in np.asarray(out["triangles"])}


# ------------------------------------------------------------------ against Triangle
@pytest.mark.parametrize("seed", range(6))
def test_matches_triangle_without_ties(seed: int) -> None:
    pytest.importorskip("triangle")
    rng = np.random.default_rng(seed)
    n = 400
    xy = rng.uniform(0.0, 1000.0, (n, 2))
    if seed % 2:
        xy += np.array([500_000.0, 5_000_000.0])  # raw UTM offsets
    segments = non_crossing_segments(xy, 40, rng)
    tri = tin.triangulate(xy, segments)
    assert triangle_set(tri) == triangle_cdt(xy, segments)
    assert triangle_set(tri) != triangle_set(tin.triangulate(xy))  # the segments matter
    check_cdt(tri, n, segments)


def test_long_segment_across_many_triangles_matches_triangle() -> None:
    pytest.importorskip("triangle")
    rng = np.random.default_rng(7)
    xy = rng.uniform(0.0, 100.0, (3000, 2))
    xy = np.vstack([xy, [[-1.0, 3.0], [101.0, 97.0], [-1.0, 60.0], [101.0, 50.0]]])
    segments = np.array([[3000, 3001], [3002, 3003]])  # they cross: compare one at a time
    for seg in segments:
        tri = tin.triangulate(xy, seg[None, :])
        assert triangle_set(tri) == triangle_cdt(xy, seg[None, :])
        info = check_cdt(tri, xy.shape[0], seg[None, :])
        assert info["covered_pieces"] == 1


def test_segments_between_vertices_above_65536_match_triangle() -> None:
    # the segment keys are (min << 32) | max: from vertex 2^16 on they need all four
    # 16-bit passes of the radix sort (a fifth, shifting by 64 bits, never ended)
    pytest.importorskip("triangle")
    rng = np.random.default_rng(11)
    xy = rng.uniform(0.0, 1000.0, (70_000, 2))
    plain = tin.triangulate(xy)
    t = np.asarray(plain.triangles)
    segments = np.unique(np.sort(t[::7, :2], axis=1), axis=0)  # Delaunay edges: no crossings
    assert segments.min(axis=1).max() >= 1 << 16
    tri = tin.triangulate(xy, segments)
    assert triangle_set(tri) == triangle_cdt(xy, segments) == triangle_set(plain)
    got = {tuple(sorted(map(int, e))) for e in np.asarray(tri.segments)}
    assert got == {tuple(map(int, e)) for e in segments}


# ------------------------------------------------------------------ exact checks
def test_grid_with_segments_is_a_cdt() -> None:
    g = np.array([(i, j) for i in range(15) for j in range(15)], float)
    rng = np.random.default_rng(3)
    segments = rng.integers(0, g.shape[0], (30, 2))
    segments = segments[segments[:, 0] != segments[:, 1]]
    tri = tin.triangulate(g, segments)
    check_cdt(tri, g.shape[0], segments)
    assert tri.stats["segment_crossings"] > 0 and tri.stats["segment_splits"] > 0


def test_segment_through_points_is_split_there() -> None:
    g = np.array([(i, j) for j in range(5) for i in range(5)], float)  # row = 5 j + i
    tri = tin.triangulate(g, [[0, 24], [20, 4]])  # both diagonals through (2, 2)
    assert tri.n_points == 25  # the crossing is the grid point 12: no new row
    diag = {(0, 6), (6, 12), (12, 18), (18, 24), (4, 8), (8, 12), (12, 16), (16, 20)}
    assert {tuple(map(int, e)) for e in tri.segments} == diag
    assert tri.stats["segment_splits"] == 6
    check_cdt(tri, 25, [[0, 24], [20, 4]])


def test_overlapping_collinear_segments_merge() -> None:
    line = np.array([[float(i), 0.0] for i in range(6)] + [[2.5, 3.0], [2.5, -3.0]])
    tri = tin.triangulate(line, [[0, 3], [1, 5], [2, 4], [0, 3]])
    assert tri.segments.tolist() == [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]]
    assert tri.stats["segments_dropped"] == 1  # [0, 3] twice
    check_cdt(tri, 8, [[0, 3], [1, 5], [2, 4]])


def test_crossing_point_is_a_new_row_near_the_exact_crossing() -> None:
    xy = np.array([[0.0, 0.0], [3.0, 1.0], [0.1, 1.0], [2.0, -0.7], [1.0, 3.0], [1.5, -2.0]])
    tri = tin.triangulate(xy, [[0, 1], [2, 3]])
    assert tri.n_points == 7 and tri.stats["segment_crossings"] == 1
    # the exact crossing, rounded once (float(Fraction) rounds to nearest)
    a, b, c, d = (tuple(map(Fraction, xy[i].tolist())) for i in range(4))
    den = (b[0] - a[0]) * (d[1] - c[1]) - (b[1] - a[1]) * (d[0] - c[0])
    t = ((c[0] - a[0]) * (d[1] - c[1]) - (c[1] - a[1]) * (d[0] - c[0])) / den
    exact = (float(a[0] + t * (b[0] - a[0])), float(a[1] + t * (b[1] - a[1])))
    got = tri.points[6]
    for g, e in zip(got, exact, strict=True):
        assert abs(g - e) <= 2 * np.spacing(e)
    assert {tuple(map(int, e)) for e in tri.segments} == {(0, 6), (1, 6), (2, 6), (3, 6)}
    check_cdt(tri, 6, [[0, 1], [2, 3]])


def test_star_of_crossing_segments() -> None:
    rng = np.random.default_rng(11)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 16))
    ends = np.column_stack([np.cos(ang), np.sin(ang)]) * 50.0 + 50.0
    xy = np.vstack([rng.uniform(0, 100, (300, 2)), ends])
    segments = np.array([[300 + i, 300 + (i + 8) % 16] for i in range(8)])
    tri = tin.triangulate(xy, segments)
    assert tri.stats["segment_crossings"] == 28  # 8 chords near one centre, C(8, 2) pairs
    check_cdt(tri, xy.shape[0], segments)


def test_zero_length_and_duplicate_segments_are_dropped() -> None:
    xy = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0], [4.0, 0.0], [1.0, 2.0]])
    # row 4 duplicates row 1: [1, 4] has zero length, [4, 3] is [1, 3] again
    tri = tin.triangulate(xy, [[1, 4], [1, 3], [4, 3], [3, 1], [0, 2]])
    assert tri.stats["segments_dropped"] == 3
    assert tri.stats["duplicates"] == 1
    # the two diagonals of the square cross at (2, 2): row 6
    assert tri.points[6].tolist() == [2.0, 2.0]
    assert {tuple(map(int, e)) for e in tri.segments} == {(0, 6), (1, 6), (2, 6), (3, 6)}
    check_cdt(tri, 6, [[1, 3], [0, 2]])


def test_segment_between_duplicates_maps_to_the_kept_row() -> None:
    xy = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0], [4.0, 4.0], [3.0, 1.0]])
    tri = tin.triangulate(xy, [[0, 4]])  # row 4 is a copy of row 2
    assert 4 not in tri.segments
    assert tri.duplicates[4] == 2
    check_cdt(tri, 6, [[0, 2]])


def test_no_segments_is_the_plain_triangulation() -> None:
    xy = np.random.default_rng(0).uniform(0, 1, (500, 2))
    plain = tin.triangulate(xy)
    empty = tin.triangulate(xy, np.empty((0, 2), np.int64))
    assert np.array_equal(plain.triangles, tin.triangulate(xy, None).triangles)
    assert triangle_set(empty) == triangle_set(plain)
    assert plain.segments.shape == (0, 2) and empty.segments.shape == (0, 2)


# ------------------------------------------------------------------ order independence
def _permuted(xy, segments, rng):
    perm = rng.permutation(xy.shape[0])
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(perm.size)
    segs = inverse[np.asarray(segments)][rng.permutation(len(segments))]
    flip = rng.random(len(segs)) < 0.5
    segs[flip] = segs[flip][:, ::-1]
    return xy[perm], segs


@pytest.mark.parametrize("locate", ["walk", "dag"])
def test_order_of_points_and_segments_does_not_matter(locate: str) -> None:
    rng = np.random.default_rng(5)
    g = np.array([(i, j) for i in range(12) for j in range(12)], float)  # cocircular ties
    segments = rng.integers(0, g.shape[0], (25, 2))
    segments = segments[segments[:, 0] != segments[:, 1]]
    reference = triangle_set(tin.triangulate(g, segments))
    for seed in range(4):
        xy, segs = _permuted(g, segments, rng)
        tri = tin.triangulate(xy, segs, locate=locate, seed=seed)
        assert triangle_set(tri) == reference
        check_cdt(tri, xy.shape[0], segs)


def test_crossing_rows_are_in_canonical_order() -> None:
    rng = np.random.default_rng(8)
    xy = rng.uniform(0, 10, (60, 2))
    segments = np.array([[i, i + 30] for i in range(12)])
    a = tin.triangulate(xy, segments)
    xy2, segs2 = _permuted(xy, segments, rng)
    b = tin.triangulate(xy2, segs2)
    assert a.n_points > 60 and a.n_points == b.n_points
    assert np.array_equal(a.points[60:], b.points[60:])
    order = np.lexsort((a.points[60:, 1], a.points[60:, 0]))
    assert np.array_equal(order, np.arange(a.n_points - 60))


# ------------------------------------------------------------------ after the build
def test_insert_after_constraints_keeps_them() -> None:
    rng = np.random.default_rng(2)
    xy = rng.uniform(0, 64, (200, 2))
    xy[:4] = [[0.0, 0.0], [64.0, 64.0], [0.0, 64.0], [64.0, 0.5]]
    segments = np.array([[0, 1], [2, 3]])
    tri = tin.triangulate(xy, segments)
    assert tri.n_points == 201  # the two segments cross
    new = np.vstack([rng.uniform(0, 64, (50, 2)), [[16.0, 16.0], [48.0, 48.0]]])  # on 0-1
    rows = tri.insert(new)
    assert rows.tolist() == list(range(tri.n_points - 52, tri.n_points))
    all_xy = np.asarray(tri.points)
    fresh = tin.triangulate(all_xy[:200], segments)
    fresh.insert(all_xy[201:])
    again = tin.triangulate(all_xy, segments)
    assert triangle_set(tri) == triangle_set(again) == triangle_set(fresh)
    seg = {tuple(map(int, e)) for e in tri.segments}
    on_diagonal = [int(r) for r in rows[-2:]]
    assert all(any(r in e for e in seg) for r in on_diagonal)
    check_cdt(tri, 200, segments, crossings_end=201)


def test_insert_above_the_top_point_rebuilds_with_the_constraints() -> None:
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 10, (100, 2))
    segments = np.array([[0, 1], [2, 3], [4, 5]])
    tri = tin.triangulate(xy, segments)
    crossings_end = tri.n_points
    before = {tuple(tri.points[list(e)].ravel()) for e in tri.segments}
    tri.insert([[5.0, 20.0], [3.0, 4.0]])  # above every point: a rebuild
    after = {tuple(tri.points[list(e)].ravel()) for e in tri.segments}
    assert before == after  # no new point lies on a segment
    check_cdt(tri, 100, segments, crossings_end)
    assert triangle_set(tri) == triangle_set(tin.triangulate(tri.points, segments))


def test_locate_and_neighbors_on_a_cdt() -> None:
    rng = np.random.default_rng(6)
    xy = rng.uniform(0, 1, (300, 2))
    tri = tin.triangulate(xy, non_crossing_segments(xy, 20, rng))
    centroids = tri.points[tri.triangles].mean(axis=1)
    assert np.array_equal(tri.locate(centroids[:, 0], centroids[:, 1]), np.arange(tri.n_triangles))
    assert tri.locate(5.0, 5.0) == -1
    nb = tri.neighbors
    for t in range(tri.n_triangles):
        for k in range(3):
            s = nb[t, k]
            if s >= 0:
                assert t in nb[s]


def test_voronoi_with_constraints_is_the_plain_voronoi() -> None:
    rng = np.random.default_rng(9)
    xy = rng.uniform(0, 1, (200, 2))
    segments = np.array([[0, 1], [2, 3], [4, 5], [6, 7]])
    cdt = tin.triangulate(xy, segments)
    plain = tin.triangulate(cdt.points)
    a = cdt.voronoi()
    b = plain.voronoi()
    assert np.array_equal(a.sites, b.sites)
    assert len(a.sites) == cdt.n_points  # crossing points are sites too


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("segments", "message"),
    [
        ([[0, 1], [2, 9]], "segments row 1 = \\[2, 9\\] has an index out of range"),
        ([[0, 1], [-1, 2]], "segments row 1 = \\[-1, 2\\] has an index out of range"),
        ([[0, 1], [1, 2], [3, 3]], "segments row 2 = \\[3, 3\\] joins point 3 to itself"),
        ([[0.0, 1.0]], "integer row indices.*float64"),
        ([0, 1, 2], "shape \\(k, 2\\)"),
        ([[0, 1, 2]], "shape \\(k, 2\\)"),
        ([["a", "b"]], "integer row indices"),
    ],
)
def test_bad_segments_name_the_problem(segments, message: str) -> None:
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.2]])
    with pytest.raises(ValueError, match=message):
        tin.triangulate(xy, segments)


def test_nan_point_with_segments_names_the_row() -> None:
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [np.nan, 1.0], [1.0, 1.0]])
    with pytest.raises(ValueError, match="points row 2 is not finite"):
        tin.triangulate(xy, [[0, 1]])

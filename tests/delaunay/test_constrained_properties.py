"""Property-based tests (hypothesis) of the constrained Delaunay triangulation.

Points come from tiny integer lattices (duplicates, collinear runs and cocircular
quadruples everywhere), scaled and shifted (raw UTM offsets, tiny spacing); segments
join random rows, so they overlap, run along collinear points, pass through points and
cross. Every result is checked exactly (``_cdt_check``), and permuting the points and
the segments must give the same triangles.
"""

from __future__ import annotations

import numpy as np
from _cdt_check import check_cdt
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import tin
from tin.errors import DegenerateInputError

SETTINGS = dict(
    max_examples=120,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

lattice_points = st.lists(st.tuples(st.integers(0, 7), st.integers(0, 7)), min_size=3, max_size=50)
frames = st.sampled_from(
    [
        (1.0, (0.0, 0.0)),
        (0.01, (500_000.0, 5_000_000.0)),
        (2.0**-40, (0.0, 0.0)),
        (0.25, (-3.0e6, 7.0e5)),
    ]
)


def place(points, frame) -> np.ndarray:
    scale, (ox, oy) = frame
    return np.asarray(points, float) * scale + np.array([ox, oy])


def segment_pairs(n: int):
    return st.lists(
        st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda p: p[0] != p[1]),
        min_size=1,
        max_size=12,
    )


def triangle_set(tri) -> set[frozenset[tuple[float, float]]]:
    xy = np.asarray(tri.points)
    return {frozenset(map(tuple, xy[t].tolist())) for t in np.asarray(tri.triangles)}


def build(xy, segments, **kwargs):
    try:
        return tin.triangulate(xy, segments, **kwargs)
    except DegenerateInputError:
        assume(False)
        raise


@settings(**SETTINGS)
@given(data=st.data(), points=lattice_points, frame=frames)
def test_lattice_cdt_is_exact(data, points, frame) -> None:
    xy = place(points, frame)
    segments = np.array(data.draw(segment_pairs(len(points))))
    tri = build(xy, segments)
    check_cdt(tri, xy.shape[0], segments)


@settings(**SETTINGS)
@given(data=st.data(), points=lattice_points, frame=frames, seed=st.integers(0, 2**32))
def test_order_of_points_and_segments_does_not_matter(data, points, frame, seed) -> None:
    xy = place(points, frame)
    segments = np.array(data.draw(segment_pairs(len(points))))
    tri = build(xy, segments)
    rng = np.random.default_rng(seed)
    perm = rng.permutation(xy.shape[0])
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(perm.size)
    segs = inverse[segments][rng.permutation(len(segments))][:, ::-1]
    other = build(xy[perm], segs, locate=str(rng.choice(["walk", "dag"])), seed=seed)
    assert triangle_set(other) == triangle_set(tri)
    assert np.array_equal(other.points[xy.shape[0] :], tri.points[xy.shape[0] :])


@settings(**SETTINGS)
@given(
    data=st.data(),
    line=st.lists(st.integers(0, 30), min_size=3, max_size=20, unique=True),
    off=st.lists(st.tuples(st.integers(0, 30), st.integers(-5, 5)), min_size=1, max_size=8),
    frame=frames,
)
def test_collinear_and_overlapping_segments(data, line, off, frame) -> None:
    points = [(x, 0) for x in line] + off
    xy = place(points, frame)
    k = len(line)
    segments = np.array(
        data.draw(
            st.lists(
                st.tuples(st.integers(0, k - 1), st.integers(0, k - 1)).filter(
                    lambda p: p[0] != p[1]
                ),
                min_size=1,
                max_size=8,
            )
        )
    )
    tri = build(xy, segments)
    check_cdt(tri, xy.shape[0], segments)
    assert tri.n_points == xy.shape[0]  # collinear segments never cross


@settings(**SETTINGS)
@given(
    n_chords=st.integers(2, 9),
    seed=st.integers(0, 2**32),
    frame=frames,
)
def test_star_of_crossing_chords(n_chords, seed, frame) -> None:
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.choice(360, 2 * n_chords, replace=False)) * (np.pi / 180)
    ends = np.round(np.column_stack([np.cos(ang), np.sin(ang)]) * 1000.0) + 1000.0
    inner = rng.integers(500, 1500, (20, 2)).astype(float)
    xy = place(np.vstack([ends, inner]), frame)
    segments = np.array([[i, i + n_chords] for i in range(n_chords)])
    tri = build(xy, segments)
    check_cdt(tri, xy.shape[0], segments)


@settings(**SETTINGS)
@given(data=st.data(), points=lattice_points, frame=frames, extra=lattice_points)
def test_insert_after_constraints(data, points, frame, extra) -> None:
    xy = place(points, frame)
    segments = np.array(data.draw(segment_pairs(len(points))))
    tri = build(xy, segments)
    crossings_end = tri.n_points
    tri.insert(place(extra, frame))
    # a new point exactly on an input segment splits it only where its constrained
    # edge is straight: a piece ending at a rounded crossing point is not on the
    # segment's line (documented in Triangulation.insert), so coverage is checked
    # only without crossings
    crossed = tri.stats["segment_crossings"] > 0
    check_cdt(tri, xy.shape[0], None if crossed else segments, crossings_end)

"""The seams of simplified tile meshes (:mod:`tin.tiling.seams`), in process: the 1D
simplification against an exact (fractions) recomputation, the sections of a plane, the
same seam from two numberings of one TIN, and on hypothesis-made lattice terrains (many
vertices on the sides, cocircular points) squares that join watertight with the bound at
every vertex."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from tin.raster.raster import BoundingBox
from tin.surface import TIN
from tin.tiling.seams import (
    Side,
    seam,
    section,
    simplified_square,
    simplify_section,
    square_sides,
    triangles_meeting,
)


def _exact_errors(s, z, keep):
    """|z - polyline of the kept points| at every point, in rationals."""
    ks = [Fraction(float(v)) for v in s[keep]]
    kz = [Fraction(float(v)) for v in z[keep]]
    out = []
    for si, zi in zip(s, z, strict=True):
        fs, fz = Fraction(float(si)), Fraction(float(zi))
        k = max(i for i in range(len(ks)) if ks[i] <= fs)
        k = min(k, len(ks) - 2)
        w = (fs - ks[k]) / (ks[k + 1] - ks[k])
        out.append(abs(fz - (kz[k] + w * (kz[k + 1] - kz[k]))))
    return out


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=2, max_size=40, unique=True),
    st.lists(st.floats(-50, 50, allow_nan=False), min_size=40, max_size=40),
    st.sampled_from([0.0, 1e-3, 0.1, 1.0, 10.0]),
)
def test_the_1d_seam_is_within_the_tolerance_at_every_breakpoint(s, z, tol):
    s = np.sort(np.asarray(s))
    z = np.asarray(z[: s.size])
    keep = simplify_section(s, z, tol)
    assert keep[0] and keep[-1]
    errors = _exact_errors(s, z, keep)
    assert max(errors) <= Fraction(tol) + Fraction(1e-9) * (1 + max(abs(z)))
    assert (simplify_section(s, z, tol) == keep).all()  # deterministic


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=3, max_size=30, unique=True),
    st.lists(st.floats(-50, 50, allow_nan=False), min_size=30, max_size=30),
    st.lists(st.booleans(), min_size=30, max_size=30),
    st.sampled_from([1e-3, 0.1, 10.0]),
)
def test_forced_breakpoints_are_kept_and_the_tolerance_holds(s, z, forced, tol):
    """The crossings of constrained edges (forced) stay seam vertices; the seam is still
    within the tolerance at every breakpoint (exact), and a large tolerance keeps
    nothing else."""
    s = np.sort(np.asarray(s))
    z, forced = np.asarray(z[: s.size]), np.asarray(forced[: s.size])
    keep = simplify_section(s, z, tol, forced)
    assert keep[forced].all() and keep[0] and keep[-1]
    errors = _exact_errors(s, z, keep)
    assert max(errors) <= Fraction(tol) + Fraction(1e-9) * (1 + max(abs(z)))
    if tol == 10.0 and max(abs(z)) < 4.0:
        ends = forced.copy()
        ends[[0, -1]] = True
        assert (keep == ends).all()


def _plane_tin(rng, n=300):
    xy = rng.uniform(0, 100, (n, 2)).round(2)
    xy = np.vstack([xy, [[0, 0], [100, 0], [100, 100], [0, 100], [50, 20], [20, 50]]])
    return TIN.from_points(np.column_stack([xy, 3.0 + 0.25 * xy[:, 0] - 0.5 * xy[:, 1]]))


def test_a_plane_gives_two_vertex_seams_and_two_triangles():
    tin = _plane_tin(np.random.default_rng(1))
    box = BoundingBox(20.0, 30.0, 60.0, 70.0)
    used = triangles_meeting(tin.mesh, box)
    for side in square_sides(box):
        s, z, _, _ = section(tin.mesh, used, side, None, None)
        x, y = (np.full_like(s, side.c), s) if side.vertical else (s, np.full_like(s, side.c))
        assert s.size > 3
        np.testing.assert_allclose(z, 3.0 + 0.25 * x - 0.5 * y, atol=1e-9)
        # with the corners' heights given, the seam is its two ends
        lo, hi = side.point(side.lo), side.point(side.hi)
        plane = [3.0 + 0.25 * p[0] - 0.5 * p[1] for p in (lo, hi)]
        sm = seam(tin.mesh, used, side, plane[0], plane[1], 1e-6)
        assert sm.xyz.shape == (2, 3) and sm.error < 1e-9
    square = simplified_square(tin.mesh, used, box, 1e-6)
    assert square.triangles.shape[0] == 2 and square.max_error < 1e-9
    corners = {(float(x), float(y)) for x, y in square.vertices[:, :2]}
    assert corners == {(20.0, 30.0), (60.0, 30.0), (20.0, 70.0), (60.0, 70.0)}


def test_one_seam_from_two_numberings_of_the_tin():
    """The seam is decided from the TIN alone: two tiles number its vertices differently
    (here: the points in another order) and get the same bits."""
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 100, (400, 2)).round(2)
    xyz = np.column_stack([xy, np.sin(xy[:, 0] / 9) * 5 + np.cos(xy[:, 1] / 7) * 3])
    a = TIN.from_points(xyz)
    b = TIN.from_points(xyz[rng.permutation(len(xyz))], frame=a.frame)
    side = Side(True, 50.0, 10.0, 90.0)
    box_a, box_b = BoundingBox(10.0, 10.0, 50.0, 90.0), BoundingBox(50.0, 10.0, 90.0, 90.0)
    seams = []
    for tin, box in ((a, box_a), (b, box_b)):
        used = triangles_meeting(tin.mesh, box)
        seams.append(seam(tin.mesh, used, side, None, None, 0.05))
    assert seams[0].xyz.tobytes() == seams[1].xyz.tobytes()
    assert seams[0].xyz.shape[0] > 2 and seams[0].error <= 0.05


@st.composite
def lattice_terrains(draw):
    """Points on a coarse lattice (many on the squares' sides, cocircular quadruples),
    heights of a few levels (flat parts, steps)."""
    n = draw(st.integers(12, 60))
    cells = draw(st.lists(st.tuples(st.integers(0, 8), st.integers(0, 8)), min_size=n,
                          max_size=n, unique=True))  # fmt: skip
    levels = draw(st.lists(st.sampled_from([0.0, 0.5, 1.0, 2.5, 7.0]), min_size=n, max_size=n))
    xy = np.asarray(cells, dtype=np.float64) * 5.0
    return np.column_stack([xy, np.asarray(levels)])


# a seam crossing rounds onto the top side of square (0, 20)-(20, 40): a triangle flat in
# the local frame, whose plane divided by zero inside the greedy kernel
_FLAT_IN_FRAME = np.array([[0, 0, 0], [0, 5, 0], [0, 10, 0], [5, 0, 0], [5, 5, 0], [5, 10, 0],
                           [5, 15, 0], [5, 25, 0], [10, 0, 0], [10, 5, 0], [10, 10, 0],
                           [10, 40, 0.5]], dtype=np.float64)  # fmt: skip


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lattice_terrains(), st.sampled_from([0.01, 0.3, 1.0]))
@example(_FLAT_IN_FRAME, 0.01)
def test_squares_of_a_lattice_terrain_join_watertight(xyz, max_error):
    from tin.errors import DegenerateInputError

    try:
        tin = TIN.from_points(xyz)
    except DegenerateInputError:
        return
    boxes = [BoundingBox(x, y, x + 20.0, y + 20.0) for x in (0.0, 20.0) for y in (0.0, 20.0)]
    squares = [
        simplified_square(tin.mesh, triangles_meeting(tin.mesh, b), b, max_error) for b in boxes
    ]
    for sq in squares:
        assert sq.max_error <= max_error
    # every open edge of a square is shared by another square or lies on the hull
    count: dict[bytes, int] = {}
    for sq in squares:
        for f in sq.triangles:
            for i, j in ((0, 1), (1, 2), (2, 0)):
                p, q = sorted([sq.vertices[f[i]].tobytes(), sq.vertices[f[j]].tobytes()])
                count[p + q] = count.get(p + q, 0) + 1
    hull_edges = set()
    tri, nbr = tin.triangles, tin.neighbors
    for t, k in zip(*np.nonzero(nbr < 0), strict=True):
        hull_edges.add((tri[t, (k + 1) % 3], tri[t, (k + 2) % 3]))
    v = tin.vertices
    for key, c in count.items():
        assert c <= 2
        if c == 1:
            p = np.frombuffer(key[:24]), np.frombuffer(key[24:])
            mid = (p[0][:2] + p[1][:2]) / 2
            on_hull = any(_on_segment(mid, v[a, :2], v[b, :2]) for a, b in hull_edges)
            assert on_hull, (p, "an open edge inside the hull: a gap or a T-junction")
    # the bound at every vertex, on the square that holds it
    for sq, box in zip(squares, boxes, strict=True):
        inside = (v[:, 0] >= box.left) & (v[:, 0] <= box.right)
        inside &= (v[:, 1] >= box.bottom) & (v[:, 1] <= box.top)
        if sq.triangles.shape[0] == 0:
            continue
        err = _errors(sq.vertices, sq.triangles, v[inside])
        assert not np.isnan(err).any()  # every vertex of the closed square is covered
        assert err.max() <= sq.max_error + 1e-9


def _errors(vertices, triangles, pts):
    """The largest |z - mesh| at each point over the triangles holding it (barycentric),
    NaN where none does."""
    err = np.full(pts.shape[0], np.nan)
    for f in triangles:
        a, b, c = vertices[f]
        det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
        l1 = ((pts[:, 0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (pts[:, 1] - a[1])) / det
        l2 = ((b[0] - a[0]) * (pts[:, 1] - a[1]) - (pts[:, 0] - a[0]) * (b[1] - a[1])) / det
        inside = (l1 >= -1e-12) & (l2 >= -1e-12) & (l1 + l2 <= 1 + 1e-12)
        e = np.abs(pts[:, 2] - (a[2] + l1 * (b[2] - a[2]) + l2 * (c[2] - a[2])))
        err[inside] = np.fmax(err[inside], e[inside])
    return err


def _on_segment(p, a, b) -> bool:
    cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
    dot = (p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1])
    return abs(cross) < 1e-9 and 0 <= dot <= (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2


@pytest.mark.parametrize("max_error", [0.05, 0.5])
def test_a_square_outside_the_hull_is_empty(max_error):
    tin = _plane_tin(np.random.default_rng(2))
    box = BoundingBox(200.0, 200.0, 220.0, 220.0)
    used = triangles_meeting(tin.mesh, box)
    assert used.size == 0
    assert simplified_square(tin.mesh, used, box, max_error).triangles.shape[0] == 0

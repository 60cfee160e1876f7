"""Facet gradients (tin.mesh.gradients) against exact rational arithmetic, slivers too."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tin.mesh.gradients import facet_gradients


def exact_gradient(p: np.ndarray) -> tuple[float, float]:
    (xa, ya, za), (xb, yb, zb), (xc, yc, zc) = ([Fraction(v) for v in row] for row in p)
    dx1, dy1, dz1 = xb - xa, yb - ya, zb - za
    dx2, dy2, dz2 = xc - xa, yc - ya, zc - za
    det = dx1 * dy2 - dx2 * dy1
    return float((dz1 * dy2 - dz2 * dy1) / det), float((dz2 * dx1 - dz1 * dx2) / det)


def gradient(p: np.ndarray) -> tuple[float, float]:
    gx, gy = facet_gradients(p[:, 0].copy(), p[:, 1].copy(), p[:, 2].copy(), np.array([[0, 1, 2]]))
    return float(gx[0]), float(gy[0])


def test_a_sliver_of_two_vertices_one_unit_apart_keeps_its_plane():
    """Two crossing points of a constrained triangulation rounded one unit in the last
    place apart, and a vertex 1 higher: the float determinant (about 5e-15 from products
    of about 15) was 1.8 % off, and the plane missed its own low vertices by 0.0175."""
    y = 6.526315789473684
    p = np.array(
        [[1.0, 4.0, 1.0], [6.894736842105264, y, 0.0], [6.894736842105264, np.nextafter(y, 9), 0.0]]
    )
    gx, gy = gradient(p)
    assert (gx, gy) == exact_gradient(p)
    value = p[0, 2] + gx * (p[1, 0] - p[0, 0]) + gy * (p[1, 1] - p[0, 1])
    assert abs(value) < 1e-12


coordinate = st.floats(1.0, 1e3).map(lambda v: round(v, 3))


@settings(max_examples=200, deadline=None)
@given(
    coordinate,
    coordinate,
    coordinate,
    coordinate,
    st.floats(-100, 100).map(lambda v: round(v, 3)),
    st.integers(1, 8),
)
def test_a_sliver_near_a_vertex_keeps_the_exact_plane(xa, ya, xb, yb, za, ulps):
    """Two vertices of one height ``ulps`` units in the last place apart in y and a
    third anywhere, with exact coordinate differences: the gradient is the exact one to a
    relative 1e-9 of its size."""
    if xa == xb:  # on the line through the other two: no plane
        return
    yc = yb
    for _ in range(ulps):
        yc = float(np.nextafter(yc, np.inf))
    p = np.array([[xa, ya, za], [xb, yb, 0.0], [xb, yc, 0.0]])
    if any(Fraction(u - v) != Fraction(u) - Fraction(v) for u, v in ((xb, xa), (yb, ya), (yc, ya))):
        return  # the differences round: the sliver itself is lost before any determinant
    want = exact_gradient(p)
    got = gradient(p)
    scale = max(abs(want[0]), abs(want[1]))
    assert abs(got[0] - want[0]) <= 1e-9 * scale and abs(got[1] - want[1]) <= 1e-9 * scale

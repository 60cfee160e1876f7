"""Exact rational checks of a triangulation, independent of tin's predicates.

Every float64 is a dyadic rational, so scaling all coordinates by the largest
denominator turns them into Python integers; the predicates below are then exact
integer arithmetic (equivalent to ``fractions.Fraction`` but much faster).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np


def exact_integer_coords(xy: np.ndarray) -> list[tuple[int, int]]:
    """Coordinates as exact integers, all scaled by one common power of two."""
    fracs = [(Fraction(float(x)), Fraction(float(y))) for x, y in xy]
    den = 1
    for fx, fy in fracs:
        den = max(den, fx.denominator, fy.denominator)  # all powers of two
    return [(int(fx * den), int(fy * den)) for fx, fy in fracs]


def orient(p, q, r) -> int:
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])


def incircle(a, b, c, d) -> int:
    """> 0 if d is inside the circle through CCW a, b, c."""
    adx, ady = a[0] - d[0], a[1] - d[1]
    bdx, bdy = b[0] - d[0], b[1] - d[1]
    cdx, cdy = c[0] - d[0], c[1] - d[1]
    return (
        (adx * adx + ady * ady) * (bdx * cdy - cdx * bdy)
        - (bdx * bdx + bdy * bdy) * (adx * cdy - cdx * ady)
        + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady)
    )


def check_delaunay(tri, xy=None) -> dict:
    """Assert that ``tri`` is a valid Delaunay triangulation of its distinct points.

    Checks, exactly: every triangle strictly CCW; neighbours consistent; every interior
    edge locally Delaunay (the opposite vertex not strictly inside the circumcircle);
    the hull convex and closed; every distinct input point used; the triangle count
    equal to 2n - h - 2. Returns a few counts.
    """
    xy = tri.points if xy is None else xy
    P = exact_integer_coords(xy)
    T = np.asarray(tri.triangles)
    N = np.asarray(tri.neighbors)
    m = T.shape[0]
    assert T.dtype == np.int32 and T.shape[1] == 3
    for t in range(m):
        a, b, c = (P[v] for v in T[t])
        assert orient(a, b, c) > 0, f"triangle {t} {T[t]} is not strictly CCW"
    n_checked = 0
    for t in range(m):
        for k in range(3):
            u = N[t, k]
            if u < 0:
                continue
            edge = {T[t, (k + 1) % 3], T[t, (k + 2) % 3]}
            back = [j for j in range(3) if N[u, j] == t]
            assert back, f"neighbour {u} of {t} does not point back"
            j = back[0]
            assert {T[u, (j + 1) % 3], T[u, (j + 2) % 3]} == edge, "neighbour edge mismatch"
            a, b, c = (P[v] for v in T[t])
            d = P[T[u, j]]
            assert incircle(a, b, c, d) <= 0, (
                f"edge {sorted(edge)} is not locally Delaunay: vertex {T[u, j]} is inside "
                f"the circumcircle of triangle {T[t]}"
            )
            n_checked += 1
    hull = np.asarray(tri.hull)
    h = len(hull)
    for i in range(h):
        assert orient(P[hull[i]], P[hull[(i + 1) % h]], P[hull[(i + 2) % h]]) >= 0, (
            "hull is not convex / not CCW"
        )
    kept = np.flatnonzero(np.asarray(tri.duplicates) == np.arange(len(xy)))
    used = np.unique(T)
    assert np.array_equal(used, kept), "some distinct points are missing from the mesh"
    assert m == 2 * len(kept) - h - 2, f"{m} triangles, expected 2n-h-2 = {2 * len(kept) - h - 2}"
    return {"triangles": m, "interior_edges_checked": n_checked // 2, "hull": h}

"""The symbolic outer vertices p-1 and p-2 and the predicates that include them.

Seed step: *the outer triangle p0 p-1 p-2* (de Berg et al.; Lemma 2, step 1), whose
vertices p-1 and p-2 "are treated symbolically to test illegal edges".

p0 is the lexicographically highest input point (largest y, then largest x; see
:func:`lex_max_row`); p-1 and p-2 are stored as the vertex ids -1 and -2. p-1 lies
infinitely far to the right (slightly down), p-2 infinitely farther to the left (slightly
up), so that

* a real point b is left of the line a -> p-1 iff b is lexicographically larger than a;
* b is left of a -> p-2 iff b is lexicographically smaller than a;
* every real point is left of p-2 -> p-1;

and neither symbolic vertex lies in a circle through real points (p-2 not in one through
p-1 either). Legality of an edge with a symbolic vertex then depends only on indices
(de Berg's rule, edge i-j with opposite vertices k, l: legal iff min(k, l) < min(i, j)),
applied only where the quadrilateral is strictly convex (where it is not, the edge cannot
flip). Triangles touching p-1 or p-2 are dropped at the end (:mod:`._finish`); what
remains is exactly the Delaunay triangulation of the input, hull included.

Every decision on real points uses the exact predicates of :mod:`tin.predicates`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from tin.predicates import incircle, orient2d

P_MINUS_1 = -1
P_MINUS_2 = -2


@nb.njit(cache=True, inline="always")
def _lex_less(xy, a, b):
    """True if point a is lexicographically smaller than b (by y, then x)."""
    ya = xy[a, 1]
    yb = xy[b, 1]
    return ya < yb or (ya == yb and xy[a, 0] < xy[b, 0])


@nb.njit(cache=True, inline="always")
def orient_sym(xy, a, b, c):
    """Sign (+1 CCW, -1 CW, 0 collinear) of vertices a, b, c, symbolic ones included."""
    if a >= 0 and b >= 0 and c >= 0:
        o = orient2d(xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], xy[c, 0], xy[c, 1])
        if o > 0.0:
            return 1
        if o < 0.0:
            return -1
        return 0
    return _orient_symbolic(xy, a, b, c)


@nb.njit(cache=True)
def orient_sym_call(xy, a, b, c):
    """:func:`orient_sym` as a plain call, for callers off the hot paths.

    Each ``inline="always"`` use is typed and lowered again inside its caller; the
    callers that test a triangle's three edges or a quadrilateral's convexity (rare in
    walk mode) share this one compile instead: about 0.5 s less of a cold compile.
    """
    return orient_sym(xy, a, b, c)


@nb.njit(cache=True)
def _orient_symbolic(xy, a, b, c):
    """orient_sym when at least one of a, b, c is p-1 or p-2 (the rules above)."""
    n_sym = (a < 0) + (b < 0) + (c < 0)
    if n_sym == 1:
        # rotate (orientation is invariant under rotation) so the symbolic one is last
        if a < 0:
            a, b, c = b, c, a
        elif b < 0:
            a, b, c = c, a, b
        if xy[a, 0] == xy[b, 0] and xy[a, 1] == xy[b, 1]:
            return 0
        if c == P_MINUS_1:
            return 1 if _lex_less(xy, b, a) else -1
        return 1 if _lex_less(xy, a, b) else -1
    # two symbolic vertices: rotate so the real one is last -> (s, t, real)
    if a >= 0:
        s, t = b, c
    elif b >= 0:
        s, t = c, a
    else:
        s, t = a, b
    return 1 if (s == P_MINUS_2 and t == P_MINUS_1) else -1


@nb.njit(cache=True, inline="always")
def _is_illegal(xy, u, v, p, q, px, py):
    """Should edge u-v be flipped? Triangles (u, v, p) and (v, u, q) are CCW; p is real
    and (px, py) are its coordinates."""
    if u >= 0 and v >= 0:
        if q < 0:
            return False  # a symbolic vertex lies outside every real circle
        d = incircle(xy[u, 0], xy[u, 1], xy[v, 0], xy[v, 1], px, py, xy[q, 0], xy[q, 1])
        if d != 0.0:
            return d > 0.0
        return _cocircular_tie_is_illegal(xy, u, v, p, q)
    return _is_illegal_symbolic(xy, u, v, p, q)


@nb.njit(cache=True)
def _cocircular_tie_is_illegal(xy, u, v, p, q):
    r"""_is_illegal when u, v, p, q lie exactly on one circle: a canonical tie-break.

    Simulation of simplicity (Edelsbrunner & Mücke) on the lifting map: each point is
    lifted to the paraboloid z = x² + y², then raised by an infinitesimal that is larger
    the lexicographically higher the point is (by y, then x: :func:`_lex_less`). The
    highest point T of the four moves "outside" the circle of the other three, so the
    diagonal that avoids T wins::

              v                 T = u or v  ->  flip to p-q   (u-v is illegal)
             /|\               T = p or q  ->  keep u-v      (u-v is legal)
            p | q
             \|/
              u

    The outcome depends only on the coordinates: never on insertion order, row order or
    ``seed``, so every tile of a tiled run, and every permutation of the input, breaks the
    same ties the same way. The four points are distinct and no three of them are
    collinear (three distinct points of a circle never are), so it always decides.
    """
    top = u
    if _lex_less(xy, top, v):
        top = v
    if _lex_less(xy, top, p):
        top = p
    if _lex_less(xy, top, q):
        top = q
    return top == u or top == v


@nb.njit(cache=True)
def _is_illegal_symbolic(xy, u, v, p, q):
    """_is_illegal for an edge that touches p-1 or p-2 (de Berg's index rule)."""
    # flippable only if the quadrilateral is strictly convex
    if orient_sym_call(xy, p, u, q) <= 0 or orient_sym_call(xy, p, q, v) <= 0:
        return False
    return min(p, q) > min(u, v)


def lex_max_row(xy: np.ndarray) -> int:
    """Row of the lexicographically highest point (largest y, ties: largest x, first row).

    That row is p0, the real vertex of the outer triangle.
    """
    ymax = xy[:, 1].max()
    rows = np.flatnonzero(xy[:, 1] == ymax)
    return int(rows[np.argmax(xy[rows, 0])])


@nb.njit(cache=True)
def no_row_above(xy, x0, y0):
    """True if no row of ``xy`` is lexicographically higher than the point (x0, y0).

    With (x0, y0) the point p0 of an existing outer triangle p0 p-1 p-2, that triangle
    still encloses the rows ``xy`` exactly then; a point above p0 means the triangulation
    must be rebuilt around a new p0.
    """
    for i in range(xy.shape[0]):
        y = xy[i, 1]
        if y > y0 or (y == y0 and xy[i, 0] > x0):
            return False
    return True

"""Exact checks of a constrained Delaunay triangulation, independent of tin's predicates.

``check_cdt(tri, n_input, segments)`` asserts, in exact integer arithmetic (every
float64 is a dyadic rational: :mod:`tests.exact`), that ``tri`` is a valid CDT:

* every triangle strictly counter-clockwise, the neighbours consistent, the hull convex;
* every distinct point a vertex, and the count of triangles 2n - h - 2;
* ``tri.segments`` are edges of the mesh, each once, sorted;
* every edge that is not constrained is locally Delaunay: the vertex across it is not
  strictly inside the circumcircle (constrained edges are exempt);
* every input segment (rows into the input points) is covered by constrained edges:
  the vertices on it - exactly on it, or crossing points (rows >= ``n_input``) within
  rounding of it - sorted along it, consecutive ones joined by a constrained edge.
"""

from __future__ import annotations

import numpy as np
from exact import exact_integer_coords, incircle, orient


def _edge_key(u: int, v: int) -> tuple[int, int]:
    return (u, v) if u < v else (v, u)


def check_cdt(tri, n_input: int, segments) -> dict:
    xy = np.asarray(tri.points)
    P = exact_integer_coords(xy)
    T = np.asarray(tri.triangles)
    N = np.asarray(tri.neighbors)
    S = np.asarray(tri.segments)
    m = T.shape[0]
    for t in range(m):
        a, b, c = (P[v] for v in T[t])
        assert orient(a, b, c) > 0, f"triangle {t} {T[t]} is not strictly CCW"
    edges: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for t in range(m):
        for k in range(3):
            u, v = int(T[t, (k + 1) % 3]), int(T[t, (k + 2) % 3])
            edges.setdefault(_edge_key(u, v), []).append((t, k))
    constrained = {(int(u), int(v)) for u, v in S}
    assert len(constrained) == S.shape[0], "a constrained edge is listed twice"
    assert all(u < v for u, v in constrained)
    if S.shape[0]:
        assert (np.lexsort((S[:, 1], S[:, 0])) == np.arange(S.shape[0])).all(), "unsorted"
    for e in constrained:
        assert e in edges, f"constrained edge {e} is not an edge of the mesh"
    hull_edges = 0
    checked = 0
    for e, sides in edges.items():
        assert len(sides) in (1, 2), f"edge {e} has {len(sides)} triangles"
        if len(sides) == 1:
            hull_edges += 1
            t, k = sides[0]
            assert N[t, k] == -1
            continue
        (t, k), (s, j) = sides
        assert N[t, k] == s and N[s, j] == t, f"neighbours of edge {e} inconsistent"
        if e in constrained:
            continue
        a, b, c = (P[v] for v in T[t])
        d = P[T[s, j]]
        assert incircle(a, b, c, d) <= 0, f"unconstrained edge {e} is not locally Delaunay"
        checked += 1
    # the hull: convex, and every distinct point used
    used = np.unique(T)
    kept = np.flatnonzero(np.asarray(tri.duplicates) == np.arange(xy.shape[0]))
    assert set(used.tolist()) == set(kept.tolist()), "a distinct point is not a vertex"
    h = hull_edges
    assert m == 2 * used.size - h - 2, "triangle count is not 2n - h - 2"
    hull = np.asarray(tri.hull)
    for i in range(hull.size):
        a, b, c = (P[hull[(i + k) % hull.size]] for k in range(3))
        assert orient(a, b, c) >= 0, "hull not convex"
    covered = _check_coverage(tri, P, xy, n_input, segments, constrained)
    return {"triangles": m, "checked_edges": checked, "covered_pieces": covered}


def _check_coverage(tri, P, xy, n_input, segments, constrained) -> int:
    """Every input segment is a chain of constrained edges (see the module doc)."""
    if segments is None or len(segments) == 0:
        return 0
    dup = np.asarray(tri.duplicates)
    kept = np.flatnonzero(dup == np.arange(xy.shape[0]))
    crossing_rows = kept[kept >= n_input]
    pieces = 0
    for a, b in np.asarray(segments):
        a, b = int(dup[a]), int(dup[b])
        if a == b:
            continue
        pa, pb = P[a], P[b]
        dx, dy = pb[0] - pa[0], pb[1] - pa[1]
        length2 = dx * dx + dy * dy
        on = []
        for v in kept:
            pv = P[v]
            o = orient(pa, pb, pv)
            t = (pv[0] - pa[0]) * dx + (pv[1] - pa[1]) * dy
            if not 0 <= t <= length2:
                continue
            if o == 0:
                on.append((t, int(v)))
            elif v >= n_input:
                # a crossing point: within rounding of the segment (relative 1e-12)
                dist = abs(o) / length2**0.5
                scale = max(abs(c) for c in (*pa, *pb, *pv))
                if dist <= 1e-12 * scale:
                    on.append((t, int(v)))
        on.sort()
        chain = [v for _, v in on]
        assert chain[0] == a and chain[-1] == b, f"segment {a}-{b}: ends not on the chain"
        for u, v in zip(chain[:-1], chain[1:], strict=True):
            assert _edge_key(u, v) in constrained, (
                f"segment {a}-{b}: the piece {u}-{v} is not a constrained edge"
            )
            pieces += 1
    del crossing_rows
    return pieces

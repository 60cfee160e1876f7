"""Exact checks of a constrained Delaunay triangulation, independent of tin's predicates.

``check_cdt(tri, n_input, segments)`` asserts, in exact integer arithmetic (every
float64 is a dyadic rational: :mod:`tests.exact`), that ``tri`` is a valid CDT:

* every triangle strictly counter-clockwise, the neighbours consistent, the hull convex;
* every distinct point a vertex, and the count of triangles 2n - h - 2;
* ``tri.segments`` are edges of the mesh, each once, sorted;
* every edge that is not constrained is locally Delaunay: the vertex across it is not
  strictly inside the circumcircle (constrained edges are exempt);
* every input segment (rows into the input points) is covered by constrained edges:
  the vertices on it - exactly on it, or within rounding of it and either a crossing
  point (rows ``n_input`` to ``crossings_end``, by default to the end) or a vertex of a
  constrained edge (a crossing that rounded onto a vertex) - sorted along it,
  consecutive ones joined by a constrained edge.
"""

from __future__ import annotations

import numpy as np
from exact import exact_integer_coords, incircle, orient


def _edge_key(u: int, v: int) -> tuple[int, int]:
    return (u, v) if u < v else (v, u)


def check_cdt(tri, n_input: int, segments, crossings_end: int | None = None) -> dict:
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
    end = xy.shape[0] if crossings_end is None else crossings_end
    covered = _check_coverage(tri, P, xy, n_input, end, segments, constrained)
    return {"triangles": m, "checked_edges": checked, "covered_pieces": covered}


def _near(pa, pb, pv, o, length2) -> bool:
    """Is pv within rounding (relative 1e-12 of the coordinates) of the line pa-pb?"""
    dist = abs(o) / length2**0.5
    scale = max(abs(c) for c in (*pa, *pb, *pv))
    return dist <= 1e-12 * scale


def _chain_length(on, a, b, constrained) -> int:
    """Edges of a chain of constrained edges from a to b through the candidates ``on``
    ((t, required, vertex) sorted along the segment), in order, skipping no required
    vertex (those exactly on the segment); AssertionError if there is none."""
    verts = [v for _, _, v in on]
    required = [r for _, r, _ in on]
    assert verts[0] == a and verts[-1] == b, f"segment {a}-{b}: ends not on the chain"
    best = [-1] * len(verts)  # edges of a chain from a to candidate i, -1: none
    best[0] = 0
    for i in range(len(verts)):
        if best[i] < 0:
            continue
        for j in range(i + 1, len(verts)):
            if _edge_key(verts[i], verts[j]) in constrained:
                best[j] = max(best[j], best[i] + 1)
            if required[j]:
                break  # a chain cannot skip a vertex exactly on the segment
    assert best[-1] > 0, f"segment {a}-{b}: no chain of constrained edges covers it"
    return best[-1]


def _check_coverage(tri, P, xy, n_input, end, segments, constrained) -> int:
    """Every input segment is a chain of constrained edges (see the module doc)."""
    if segments is None or len(segments) == 0:
        return 0
    dup = np.asarray(tri.duplicates)
    kept = np.flatnonzero(dup == np.arange(xy.shape[0]))
    on_constraint = {v for e in constrained for v in e}
    pieces = 0
    for a, b in np.asarray(segments):
        a, b = int(dup[a]), int(dup[b])
        if a == b:
            continue
        pa, pb = P[a], P[b]
        dx, dy = pb[0] - pa[0], pb[1] - pa[1]
        length2 = dx * dx + dy * dy
        on = []  # (t along the segment, must be on the chain, vertex)
        for v in kept:
            pv = P[v]
            o = orient(pa, pb, pv)
            t = (pv[0] - pa[0]) * dx + (pv[1] - pa[1]) * dy
            if not 0 <= t <= length2:
                continue
            if o == 0:
                on.append((t, True, int(v)))
            elif (n_input <= v < end or v in on_constraint) and _near(pa, pb, pv, o, length2):
                # a crossing point, or a vertex a crossing point rounded onto
                on.append((t, False, int(v)))
        on.sort(key=lambda item: (item[0], item[2] == b, item[2] != a))  # ties: a first, b last
        pieces += _chain_length(on, a, b, constrained)
    return pieces

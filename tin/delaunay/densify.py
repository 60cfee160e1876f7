"""Progressive TIN densification (Axelsson 2000) on this package's incremental kernel
(:mod:`tin.delaunay._densify`): the TIN of a ground filter grown from seed points by
rounds of a distance and angle test, then every query point measured against it.

:func:`progressive_densification` is the core of :func:`tin.ground.progressive_tin`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from tin.delaunay._build import _check_size
from tin.delaunay._dag import no_dag
from tin.delaunay._densify import ERR_LOCATE, densify
from tin.delaunay._symbolic import P_MINUS_1, P_MINUS_2, lex_max_row

__all__ = ["DensifyResult", "progressive_densification"]


class DensifyResult(NamedTuple):
    """What :func:`progressive_densification` returns.

    ``kept``: the rows that are vertices of the final TIN, in insertion order (the fixed
    rows first); ``rounds``: how many rows each round inserted; ``dz``: each query row's
    vertical height above the facet of the final TIN that holds it (NaN where none does);
    ``gradient``: that facet's gradient (rise over run, 0 where none)."""

    kept: np.ndarray
    rounds: list[int]
    dz: np.ndarray
    gradient: np.ndarray


def progressive_densification(
    xy: np.ndarray,
    z: np.ndarray,
    fixed: np.ndarray,
    candidates: np.ndarray,
    *,
    max_distance: float,
    max_angle: float,
    max_rounds: int,
    queries: np.ndarray,
) -> DensifyResult:
    """Grow the Delaunay TIN of the rows ``fixed`` of ``xy`` (n, 2), heights ``z`` (n,),
    by rows of ``candidates``.

    ``fixed`` must hold the lexicographically highest row (largest y, then x) of ``xy``
    and enclose every other row in its convex hull (a frame of corners outside the data
    does). Each round tests the candidates of every triangle that changed in the round
    before (all in the first): distance to the triangle's plane at most
    ``max_distance`` and angles between the plane and the lines to its three vertices at
    most ``max_angle`` (degrees); each triangle inserts its passing candidate nearest the
    plane. Rounds stop when none passes, or after ``max_rounds``. Candidates equal in XY
    to a vertex are never inserted. ``queries`` are the rows measured against the final
    TIN. Rows in a spatially coherent order (``candidates``, ``queries``) make the walks
    short. Deterministic.
    """
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    z = np.ascontiguousarray(z, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2 or z.shape != (xy.shape[0],):
        raise ValueError(f"xy must be (n, 2) and z (n,), got {xy.shape} and {z.shape}")
    fixed = np.ascontiguousarray(fixed, dtype=np.int32)
    candidates = np.ascontiguousarray(candidates, dtype=np.int32)
    queries = np.ascontiguousarray(queries, dtype=np.int32)
    _check_size(xy.shape[0], False)
    p0 = lex_max_row(xy)
    if not np.any(fixed == p0):
        raise ValueError("fixed must hold the lexicographically highest row of xyz")
    fixed = np.concatenate([[p0], fixed[fixed != p0]]).astype(np.int32)
    slots = 2 * (fixed.size + candidates.size) + 1
    V = np.empty(3 * slots, np.int32)
    H = np.empty(3 * slots, np.int32)
    V[0], V[1], V[2] = p0, P_MINUS_2, P_MINUS_1
    H[0], H[1], H[2] = -1, -1, -1
    sin_angle = float(np.sin(np.radians(max_angle)))
    status, bad, kept, n_kept, rounds, n_rounds, _, dz, grad = densify(
        xy,
        z,
        fixed,
        candidates,
        float(max_distance),
        sin_angle,
        int(max_rounds),
        queries,
        V,
        H,
        no_dag(),
    )
    if status == ERR_LOCATE:
        raise RuntimeError(
            f"internal error: densification could not place row {bad}; please report this input"
        )
    return DensifyResult(np.array(kept[:n_kept]), rounds[:n_rounds].tolist(), dz, grad)

"""The kernel's counters, among them Lemma 2's count of created triangles.

Seed step: *Lemma 2* - "the expected number of triangles created by the algorithm is at
most 9n + 1". ``counters[C_CREATED]`` counts them as the seed does: 1 for the outer
triangle p0 p-1 p-2, 3 per split of a triangle, 4 per split of an edge, 2 per flip
(triangles touching p-1/p-2 included). It is reported as ``stats["triangles_created"]``.

The counters are one int64 array that the numba loop updates in place.
"""

from __future__ import annotations

import numpy as np

C_CREATED = 0  # triangles created (Lemma 2)
C_FLIPS = 1  # edge flips while legalizing
C_STEPS = 2  # triangles visited by the visibility walks (walk mode)
C_FALLBACKS = 3  # exhaustive searches after a walk or a DAG descent failed (never expected)
N_COUNTERS = 4


def new_counters() -> np.ndarray:
    """Zeroed counters for one run of the insertion loop."""
    return np.zeros(N_COUNTERS, np.int64)


def stats_of(counters: np.ndarray, use_dag: bool, n_nodes: int) -> dict[str, int]:
    """The ``Triangulation.stats`` entries the kernel measures (duplicates are added by
    :mod:`tin.delaunay.triangulation`)."""
    stats = {
        "triangles_created": int(counters[C_CREATED]),
        "flips": int(counters[C_FLIPS]),
        "locate_fallbacks": int(counters[C_FALLBACKS]),
    }
    if use_dag:
        stats["dag_nodes"] = int(n_nodes)
    else:
        stats["walk_steps"] = int(counters[C_STEPS])
    return stats

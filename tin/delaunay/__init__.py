"""The XY Delaunay triangulation: the randomized incremental algorithm, exact and compiled.

* :mod:`tin.delaunay.triangulation` — :func:`triangulate` and :class:`Triangulation`, the
  public face (validation, the flat arrays, queries, insert);
* :mod:`tin.delaunay.ordering` — insertion orders (BRIO along a Hilbert curve, random);
* the numba kernel, one module per step of the algorithm: ``_build`` (the driver:
  fresh build or extension, outer triangle p0 p-1 p-2, insertion order), ``_mesh`` (the
  corner/half-edge arrays), ``_symbolic`` (p-1, p-2 and the predicates that include
  them), ``_locate`` (walk, DAG descent, fallback scan), ``_dag`` (the history DAG D),
  ``_insert`` (split 1 -> 3, split 2 -> 4, flip, legalize, the insertion loop),
  ``_finish`` (drop the outer triangle, duplicates, neighbours, hull) and ``_counters``
  (Lemma 2's count of created triangles).

``docs/algorithm.md`` explains the algorithm and maps each step to the function that
does it.
"""

from tin.delaunay.triangulation import LOCATE_MODES, Triangulation, triangulate

__all__ = ["LOCATE_MODES", "Triangulation", "triangulate"]

"""The XY Delaunay triangulation: the randomized incremental algorithm, exact and compiled.

* :mod:`tin.delaunay.triangulation` — :func:`triangulate` and :class:`Triangulation`, the
  public face (validation, the flat arrays, queries, insert);
* :mod:`tin.delaunay.voronoi` — the dual: :class:`VoronoiDiagram` and
  :func:`voronoi_cells` (behind :meth:`Triangulation.voronoi` and :meth:`tin.TIN.voronoi`),
  kernels in ``_voronoi``;
* insertion orders (BRIO along a Hilbert curve) come from :mod:`tin.ordering`;
* the numba kernel, one module per step of the algorithm (``docs/algorithm.md``):
  ``_build`` (the driver: fresh build or extension, outer triangle p0 p-1 p-2,
  insertion order), ``_mesh`` (the corner/half-edge arrays), ``_symbolic`` (p-1, p-2
  and the predicates that include them), ``_locate`` (walk, DAG descent, fallback
  scan), ``_dag`` (the history DAG D),
  ``_insert`` (split 1 -> 3, split 2 -> 4, flip, legalize, the insertion loop),
  ``_finish`` (drop the outer triangle, duplicates, neighbours, hull) and ``_counters``
  (Lemma 2's count of created triangles).

``docs/algorithm.md`` explains the algorithm and maps each step to the function that
does it.
"""

from tin.delaunay.triangulation import LOCATE_MODES, Triangulation, locate_points, triangulate

__all__ = ["LOCATE_MODES", "Triangulation", "locate_points", "triangulate"]

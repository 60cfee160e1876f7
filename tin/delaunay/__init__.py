"""The XY Delaunay triangulation: the randomized incremental algorithm, exact and compiled.

* :mod:`tin.delaunay.triangulation` — :func:`triangulate` and :class:`Triangulation`, the
  public face (validation, the flat arrays, queries, insert);
* :mod:`tin.delaunay.ordering` — insertion orders (BRIO along a Hilbert curve, random);
* ``_kernel`` — the numba kernel: outer triangle p0 p-1 p-2, locate, split, legalize.

``docs/architecture.md`` maps each step of the algorithm to the function that does it.
"""

from tin.delaunay.triangulation import LOCATE_MODES, Triangulation, triangulate

__all__ = ["LOCATE_MODES", "Triangulation", "triangulate"]

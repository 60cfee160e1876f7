"""The 2.5D surface: a :class:`TIN` over a Delaunay triangulation, lifted by z.

* :mod:`tin.surface.model` — the :class:`TIN` class (z per vertex, duplicate policies,
  slope/aspect/normals, interpolation, rasterizing, export);
* :mod:`tin.surface.gradients` — the one plane-gradient formula every part shares;
* :mod:`tin.surface.terrain` — slope, aspect, hillshade and Horn's gradient (gdaldem
  conventions);
* :mod:`tin.surface.mesh` — PLY/OBJ/trimesh export;
* ``_interpolate``, ``_scan``, ``_numbering`` — the compiled kernels behind them.
"""

from tin.surface.model import TIN, Area, resolve_duplicates

__all__ = ["TIN", "Area", "resolve_duplicates"]

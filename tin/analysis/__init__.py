"""Analysis on the triangulation: its dual (the Voronoi diagram) and TIN contours.

* :mod:`tin.delaunay.voronoi` — :class:`VoronoiDiagram`, :func:`voronoi_cells` (behind
  :meth:`tin.Triangulation.voronoi`); kernels in ``_voronoi``;
* :mod:`tin.analysis.contours` — :class:`Contours`, :func:`contour_lines` (behind
  :meth:`tin.TIN.contours`); kernels in ``_contours``;
* :mod:`tin.analysis.vector` — GeoPackage / GeoJSON / Shapefile output of both.
"""

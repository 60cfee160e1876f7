"""The Voronoi diagram of a TIN's vertices (:meth:`tin.TIN.voronoi`).

An unconstrained TIN is a Delaunay triangulation: its cells come from its own triangles'
circumcentres (:func:`tin.delaunay.voronoi.voronoi_cells`). A constrained TIN is not one
(a breakline keeps edges that are not Delaunay, a boundary or a hole removes triangles),
so its circumcentres do not make cells. Its diagram is then:

* the ordinary Voronoi diagram of its vertices (the input points kept, the features'
  vertices, the crossing points), from a fresh unconstrained triangulation of their XY:
  breaklines do not bend the cells (the constrained Voronoi diagram, whose cells stop at
  constraints, is not offered); clipped to ``bounds`` as every diagram is;
* for a TIN clipped by a boundary or holes, each cell intersected with the TIN's domain,
  the union of its triangles (a lake is part of it): no cell reaches outside the
  boundary or into a hole, and the cells tile the domain. Such a cell may be non-convex,
  and one the domain cuts apart (a cell across a notch of the boundary narrower than the
  point spacing) comes as one entry per part, each with the site. A cell has no holes:
  every vertex of a hole's ring is a site of its own.

As CGAL and Tinfour do for theirs, a diagram is the Voronoi diagram of the points; the
domain clip is what a terrain model asks of its cells (a polygon layer of cells should
cover the surveyed area, not the box around it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from tin.delaunay.voronoi import VoronoiDiagram, voronoi_cells

if TYPE_CHECKING:
    from tin.surface.model import TIN

__all__ = ["tin_voronoi"]


def tin_voronoi(tin: TIN, bounds: Any = None) -> VoronoiDiagram:
    """The Voronoi diagram of ``tin``'s vertices (``sites`` are rows of
    :attr:`tin.TIN.vertices`) as the module docstring says."""
    xy = tin.mesh.xy
    if not tin.constrained:
        return voronoi_cells(xy, tin.triangles, tin.neighbors, np.arange(tin.n_vertices), bounds)
    from tin.delaunay import triangulate

    diagram = triangulate(xy).voronoi(bounds)  # the vertices are distinct: sites are rows
    if getattr(tin.mesh, "locator", None) is None:  # not clipped: the domain is the hull
        return diagram
    return clip_cells(diagram, domain(xy, tin.triangles, tin.locate))


def domain(xy: np.ndarray, triangles: np.ndarray, locate: Any) -> Any:
    """The union of the triangles (rows of ``xy``) as a shapely (Multi)Polygon.

    Made from the boundary edges only (those with no triangle on their other side), which
    meet at shared vertices and nowhere else: ``shapely.polygonize`` finds the faces they
    bound, and the faces inside the mesh (``locate`` of a point in the face, -1 outside
    it) are kept - a hole's face is not.
    """
    import shapely

    t = np.asarray(triangles, dtype=np.int64)
    a = t.ravel()
    b = t[:, [1, 2, 0]].ravel()
    n = np.int64(xy.shape[0])
    boundary = ~np.isin(a * n + b, b * n + a)
    lines = shapely.linestrings(np.stack([xy[a[boundary]], xy[b[boundary]]], axis=1))
    faces = shapely.get_parts(shapely.polygonize(lines))
    inside = shapely.point_on_surface(faces)
    keep = np.asarray(locate(shapely.get_x(inside), shapely.get_y(inside))) >= 0
    return shapely.union_all(faces[keep])


def clip_cells(diagram: VoronoiDiagram, region: Any) -> VoronoiDiagram:
    """``diagram`` with each cell intersected with the shapely polygon ``region``: a cell
    cut apart is one entry per part (each with its site), counter-clockwise as every cell;
    a cell wholly outside keeps its entry, without vertices. Cells inside ``region`` are
    copied as they are; only the others are intersected (those along its boundary)."""
    import shapely

    cells = diagram.to_shapely()
    shapely.prepare(region)
    cut = np.flatnonzero(~shapely.contains(region, cells))
    old_counts = np.diff(diagram.offsets)
    chunks: list[np.ndarray] = []  # vertices, in the order of the entries
    counts: list[np.ndarray] = []  # vertex counts of the entries
    cell_of: list[np.ndarray] = []  # the old cell of each entry
    done = 0  # cells before this one are in the chunks
    for i in cut:
        lo, hi = diagram.offsets[done], diagram.offsets[i]
        chunks.append(diagram.vertices[lo:hi])  # the whole cells since the last cut one
        counts.append(old_counts[done:i])
        cell_of.append(np.arange(done, i))
        pieces = shapely.get_parts(shapely.intersection(cells[i], region))
        polygons = pieces[(shapely.get_type_id(pieces) == 3) & (shapely.area(pieces) > 0)]
        parts = [
            shapely.get_coordinates(shapely.get_exterior_ring(p))[:-1]
            for p in shapely.orient_polygons(polygons)
        ] or [np.empty((0, 2))]
        chunks.extend(parts)
        counts.append(np.array([len(part) for part in parts], dtype=np.int64))
        cell_of.append(np.full(len(parts), i))
        done = int(i) + 1
    chunks.append(diagram.vertices[diagram.offsets[done] :])
    counts.append(old_counts[done:])
    cell_of.append(np.arange(done, len(diagram)))
    entry_cell = np.concatenate(cell_of).astype(np.int64)
    offsets = np.zeros(entry_cell.size + 1, dtype=np.int64)
    np.cumsum(np.concatenate(counts), out=offsets[1:])
    return VoronoiDiagram(
        np.ascontiguousarray(np.concatenate(chunks), dtype=np.float64),
        offsets,
        diagram.sites[entry_cell],
        diagram.site_xy[entry_cell],
        diagram.bounds,
        diagram.origin,
    )

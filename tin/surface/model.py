"""`TIN`: a 2.5D triangulated irregular network, the XY Delaunay triangulation lifted by z.

The TIN is a facade: it owns a frozen :class:`~tin.mesh.LiftedMesh` (``TIN.mesh``) and
the input rows it was built from, and delegates every computation —
:mod:`tin.interpolate` for values at points, :mod:`tin.surface.cells` for raster cells,
:mod:`tin.analysis` for contours, :mod:`tin.delaunay.voronoi` for the dual,
:mod:`tin.surface.export` for meshes.

Conventions
-----------
* Vertices are the distinct XY positions of the input (XY duplicates merged into one
  vertex, see ``duplicate_policy``); ``triangles`` index them and are counter-clockwise
  seen from above, so face normals point up (positive z).
* XY and z should share a unit (metres, or feet as in many US LiDAR tiles): slope is only
  meaningful then. Every length (``resolution``, ``max_edge``, bounds) is in CRS units.
* Precision: all geometry is computed in the mesh's local frame
  (:mod:`tin.mesh.frame`): relative to an integer origin, scaled by powers of two only
  for extreme magnitudes, so UTM coordinates keep full float64 precision.
* Canonical arithmetic: each triangle is stored from its lexicographically smallest vertex,
  so with one frame a triangle's gradient and the values it gives cells are the same bits
  in any TIN that holds it (what a seamless tiled run relies on).
* Slope, aspect and hillshade follow GDAL's ``gdaldem`` conventions; see
  :mod:`tin.raster.terrain`.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from tin.crs import as_crs
from tin.mesh.frame import LocalFrame
from tin.mesh.lifted import LiftedMesh
from tin.raster import terrain
from tin.raster.grid import Grid, resolution_pair
from tin.raster.raster import BoundingBox, Raster
from tin.surface import constraints, export
from tin.surface.bands import IDW_DEFAULTS, POINT_BANDS, RasterSpec, auto_max_edge
from tin.surface.cells import band_values
from tin.surface.duplicates import check_policy, resolve_duplicates

if TYPE_CHECKING:
    from collections.abc import Callable

    import trimesh
    from numpy.typing import ArrayLike

    from tin.analysis.contours import Contours
    from tin.delaunay import Triangulation
    from tin.delaunay.voronoi import VoronoiDiagram
    from tin.io.points import PointCloud
    from tin.progress import ProgressCallback
    from tin.surface.simplify import Simplification

__all__ = ["Area", "TIN"]

_PER = ("face", "vertex")

# Memory budget of one block of write_raster(): the grids of RasterSpec.bytes_per_cell
# plus the writer's copies (filled, stored and re-read values, the valid mask).
BLOCK_BYTES = 64 * 2**20
WRITER_BYTES_PER_CELL = 32


class Area(NamedTuple):
    """Total area of a TIN: ``planimetric`` (projected on XY) and ``surface`` (3D)."""

    planimetric: float
    surface: float


def _unit_rows(vectors: np.ndarray) -> np.ndarray:
    """Each row divided by its length; rows are first divided by their largest component,
    so the squares in the length cannot overflow."""
    big = np.abs(vectors).max(axis=1, keepdims=True)
    v = vectors / np.where(big > 0, big, 1.0)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


class TIN:
    """A 2.5D TIN over a :class:`tin.Triangulation`.

    Parameters
    ----------
    triangulation : tin.Triangulation
        The XY Delaunay triangulation (from :func:`tin.triangulate`). The TIN copies the
        mesh it needs: a later ``triangulation.insert()`` does not change this TIN (build
        a new one to see the new points).
    z : array-like, shape (n,)
        Elevation of every input row of the triangulation (duplicates included).
    crs : optional
        Anything :func:`tin.as_crs` accepts (``"EPSG:2994"``, an EPSG code, WKT, a
        :class:`pyproj.CRS` or rasterio CRS); held as a :class:`pyproj.CRS` and carried to
        every raster and mesh written.
    duplicate_policy : {"first", "last", "lowest", "highest", "mean"}
        Which z a vertex takes when several input rows share its XY: the first or last row
        in input order, the lowest or highest z, or their mean
        (``Triangulation.duplicates`` is the array of kept rows).
    origin : (float, float), optional
        Local origin ``(x0, y0)`` of all computation, in CRS units; by default the floor of
        the minimum x and y. The scales are still decided from this TIN's own points.
    frame : LocalFrame, optional
        The whole arithmetic frame (origin and power-of-two scales), usually
        :func:`tin.mesh.local_frame` of every point of a run. Two TINs with one frame
        evaluate a triangle they share to the same bits, whatever else each holds: tiles
        of a tiled run pass the run's frame. Not with ``origin``.

    Attributes
    ----------
    mesh : tin.mesh.LiftedMesh
        The frozen mesh every computation reads (the contract of :mod:`tin.interpolate`,
        :mod:`tin.analysis` and :mod:`tin.tiling`).
    vertices : (v, 3) float64
        x, y, z of each vertex, in input coordinates.
    triangles : (m, 3) int32
        CCW vertex indices; row ``t`` is triangle ``t`` of the triangulation, rotated so
        that its lexicographically smallest vertex (by x, then y) comes first; ``neighbors``
        is rotated with it (``neighbors[t, k]`` is across the edge opposite vertex ``k``).
    vertex_rows : (v,) int
        The input row each vertex came from (the row the triangulation kept). Vertices are
        numbered in the order the triangles first use them, for memory locality, so this
        is not sorted: ``xyz[tin.vertex_rows]`` are the input rows of the vertices.
    origin : (float, float)
        Local origin used for all computation.
    frame : LocalFrame
        Origin and scales of all computation.
    duplicates_merged : int
        Number of input rows merged into another row with the same XY.
    crs : pyproj.CRS or None
    triangulation : tin.Triangulation
        The triangulation passed in, as given. It is the caller's: an ``insert()`` into it
        changes it, never this TIN, which reads only its own arrays.
    """

    def __init__(
        self,
        triangulation: Triangulation,
        z: ArrayLike,
        crs: Any = None,
        *,
        duplicate_policy: str = "first",
        origin: tuple[float, float] | None = None,
        frame: LocalFrame | tuple[float, float, float, float] | None = None,
    ) -> None:
        policy = check_policy(duplicate_policy)
        if origin is not None and frame is not None:
            raise ValueError("give origin or frame, not both (a frame holds its origin)")
        points = np.asarray(triangulation.points, dtype=np.float64)
        z = self._check_z(z, points.shape[0])
        kept = np.asarray(triangulation.duplicates)
        # Every input row's XY and z (duplicates included), for the point bands. ``points``
        # is a view whose rows [0, n) a later ``triangulation.insert()`` never changes
        # (see Triangulation.insert), so it is the TIN's own snapshot at no copy cost.
        self._input_xy = points
        self._input_z = np.ascontiguousarray(z)
        self.triangulation = triangulation
        self.mesh, self.vertex_rows = LiftedMesh.from_triangulation(
            triangulation.triangles,
            triangulation.neighbors,
            points,
            resolve_duplicates(z, kept, policy),
            frame=frame,
            origin=origin,
            frame_z=z,
        )
        self.triangles = self.mesh.triangles
        self.neighbors = self.mesh.neighbors
        self.frame = self.mesh.frame
        self.origin = (self.frame.origin_x, self.frame.origin_y)
        self.duplicates_merged = int(np.count_nonzero(kept != np.arange(kept.size)))
        self.duplicate_policy = policy
        self.crs = as_crs(crs)
        self.simplification: Simplification | None = None

    @classmethod
    def from_points(
        cls,
        xyz: ArrayLike | PointCloud,
        *,
        breaklines: Any = None,
        boundary: Any = None,
        holes: Any = None,
        lakes: Any = None,
        crs: Any = None,
        duplicate_policy: str = "first",
        origin: tuple[float, float] | None = None,
        frame: LocalFrame | tuple[float, float, float, float] | None = None,
        progress: ProgressCallback | None = None,
    ) -> TIN:
        """Triangulate the XY of ``xyz`` (n, 3) and lift it by its z column.

        ``xyz`` may be a :class:`tin.PointCloud` (what the readers return): its
        coordinates are used and its CRS, unless ``crs`` is given. ``duplicate_policy``
        chooses the z of XY duplicates; ``origin`` and ``frame`` the arithmetic frame (see
        :class:`TIN`); ``progress(done, total)`` gets the points triangulated so far (see
        :func:`tin.triangulate`).

        Constraints make it a constrained Delaunay TIN (:mod:`tin.surface.constraints`
        states every rule). Each is a path to a vector file (GeoPackage, Shapefile,
        GeoJSON, FlatGeobuf; reprojected to the points' CRS, refused when one of the two
        CRSs is missing), an array, a shapely geometry, or a list of these (see
        :mod:`tin.io.vectors`):

        * ``breaklines``: lines whose edges become TIN edges. An (n, 3) line (3D geometry)
          is *hard*: its vertices keep their z. An (n, 2) one is *soft*: its vertices take
          the height of the TIN of the points.
        * ``boundary``: polygons; triangles outside them are removed (raster cells there
          are nodata), their rings are constrained edges.
        * ``holes``: polygons whose inside is removed.
        * ``lakes``: polygons flattened to one level (their ``z`` attribute, else the
          lowest height of the points' TIN along the shoreline); points inside are
          dropped and every raster cell inside has the level exactly.

        A constrained TIN is evaluated with ``method="linear"`` only (the other methods
        are refused with a ``ValueError``: their weights reach across constrained
        edges); ``max_edge`` counts only unconstrained edges.
        """
        from tin.delaunay import triangulate
        from tin.io.points import PointCloud

        if isinstance(xyz, PointCloud):
            crs = xyz.crs if crs is None else crs
            xyz = xyz.xyz
        arr = np.asarray(xyz)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise ValueError(f"xyz must have shape (n, 3); got {arr.shape}")
        check_policy(duplicate_policy)
        if constraints.has_constraints(breaklines, boundary, holes, lakes):
            return constraints.constrained_tin(
                cls,
                arr,
                crs=crs,
                breaklines=breaklines,
                boundary=boundary,
                holes=holes,
                lakes=lakes,
                duplicate_policy=duplicate_policy,
                origin=origin,
                frame=frame,
                progress=progress,
            )
        return cls(
            triangulate(arr[:, :2], progress=progress),
            arr[:, 2],
            crs=crs,
            duplicate_policy=duplicate_policy,
            origin=origin,
            frame=frame,
        )

    @classmethod
    def from_raster(
        cls,
        source: str | os.PathLike[str] | Raster,
        max_error: float | None = None,
        *,
        max_triangles: int | None = None,
        max_vertices: int | None = None,
        crs: Any = None,
    ) -> TIN:
        """A TIN of the cell centres of a DEM (a GeoTIFF path or a :class:`tin.Raster`),
        nodata cells left out; ``crs`` for a file without one.

        With ``max_error`` (and optionally ``max_triangles`` / ``max_vertices``, as in
        :meth:`simplify`) it is simplified while it is built, without a TIN of every cell
        first; :attr:`max_error` is then the bound certified at every valid cell. No
        triangle holds a nodata cell centre: nodata holes and borders stay holes (see
        :mod:`tin.surface.dem`).
        """
        from tin.surface.dem import (
            clipped_tin,
            dem_grid,
            dem_triangulation,
            full_triangles_over_nodata,
        )

        grid = dem_grid(source, crs)
        if max_error is None:
            if max_triangles is not None or max_vertices is not None:
                raise ValueError("max_triangles and max_vertices need max_error")
            valid = ~np.isnan(grid.data)
            x, y = grid.cell_centers()
            r, c = np.nonzero(valid)
            xyz = np.column_stack([x[c], y[r], grid.data[valid]])
            full = cls.from_points(xyz, crs=grid.crs)
            keep = full_triangles_over_nodata(grid, full.triangulation)
            if keep is None:
                return full
            return clipped_tin(cls, full.triangulation, xyz[:, 2], keep, grid.crs, full.frame)
        triangulation, z, frame, record, keep = dem_triangulation(
            grid, max_error, max_triangles, max_vertices
        )
        if keep is None:
            out = cls(triangulation, z, crs=grid.crs, frame=frame)
        else:
            out = clipped_tin(cls, triangulation, z, keep, grid.crs, frame)
        out.simplification = record
        return out

    @staticmethod
    def _check_z(z: ArrayLike, n: int) -> np.ndarray:
        if np.iscomplexobj(z):
            raise ValueError("z must be real numbers, got complex values")
        try:
            z = np.asarray(z, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"z must be numeric: {exc}") from None
        if z.shape != (n,):
            raise ValueError(
                f"z must have shape ({n},), one value per triangulation point; got {z.shape}"
            )
        bad = ~np.isfinite(z)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"z of row {row} is not finite ({float(z[row])!r}); {int(bad.sum())} row(s) in all"
            )
        return z

    # ------------------------------------------------------------------ constraints
    _segments: np.ndarray = constraints.NO_SEGMENTS
    _lake_levels: np.ndarray = constraints.NO_LEVELS
    _constraint_stats: dict[str, int] = {}  # noqa: RUF012 (never changed: replaced)

    @property
    def segments(self) -> np.ndarray:
        """(s, 2) int32, read-only: the constrained edges of the TIN (breaklines, boundary,
        hole and lake rings, split at vertices and crossings) as pairs of rows of
        :attr:`vertices`, ``i < j``, sorted; empty for an unconstrained TIN."""
        return self._segments

    @property
    def lake_levels(self) -> np.ndarray:
        """(k,) float64, read-only: the flat level of each lake given to
        :meth:`from_points`, in z units (the CRS's vertical unit: feet for Autzen), in
        input order (one per polygon part); empty without lakes."""
        return self._lake_levels

    @property
    def constraint_stats(self) -> dict[str, int]:
        """Counts of a constrained build: ``points_in_lakes`` (input points dropped inside or
        on a shoreline), ``points_under_constraints`` (points dropped at the XY of a hard or
        lake vertex), ``constraint_vertices`` (distinct XY of the features' vertices) and
        ``crossings`` (new vertices where constraints cross); empty otherwise. A copy."""
        return dict(self._constraint_stats)

    @property
    def constrained(self) -> bool:
        """True when the TIN was built with breaklines, a boundary, holes or lakes."""
        return self._segments.shape[0] > 0 or isinstance(self.mesh, constraints.ConstrainedMesh)

    # ------------------------------------------------------------------ sizes
    @functools.cached_property
    def vertices(self) -> np.ndarray:
        """(v, 3) float64: each vertex's x, y (CRS units) and z, in the mesh's order; made
        on first use (a tiled run's tiles never ask for it)."""
        return np.column_stack([self.mesh.xy, self.mesh.z])

    @property
    def n_vertices(self) -> int:
        return self.mesh.n_vertices

    @property
    def n_triangles(self) -> int:
        return self.mesh.n_triangles

    def __repr__(self) -> str:
        crs = self.crs.to_string() if self.crs is not None else None
        return (
            f"TIN(vertices={self.n_vertices}, triangles={self.n_triangles}, "
            f"duplicates_merged={self.duplicates_merged} ({self.duplicate_policy!r}), "
            f"crs={crs!r})"
        )

    def _repr_png_(self) -> bytes:
        """A small preview for notebooks: the elevation raster of the TIN at about
        :data:`tin.raster.plot.PREVIEW_PIXELS` cells along its longer side, shaded."""
        from tin.raster.plot import PREVIEW_PIXELS

        box = self.bounds
        side = max(box.right - box.left, box.top - box.bottom)
        resolution = side / PREVIEW_PIXELS if side > 0 else 1.0
        return self.rasterize(resolution)._repr_png_()

    # ------------------------------------------------------------------ geometry
    @property
    def bounds(self) -> BoundingBox:
        """XY extent of the vertices ``(left, bottom, right, top)``, a
        :class:`tin.BoundingBox` in CRS units."""
        lo, hi = self.mesh.xy.min(axis=0), self.mesh.xy.max(axis=0)
        return BoundingBox(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def _face_cross(self) -> np.ndarray:
        """Un-normalised face normals ``(b - a) x (c - a)`` of the TIN scaled by the XY
        scale in all three axes (the true shape); their length is twice the scaled area."""

        def compute() -> np.ndarray:
            m, t = self.mesh, self.triangles
            z = m.local_z * (m.frame.xy_scale / m.frame.z_scale)
            p = np.column_stack([m.local_x, m.local_y, z])
            return np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])

        return self.mesh.cached("cross", compute)

    @property
    def face_normals(self) -> np.ndarray:
        """(m, 3) unit normal of each face, pointing up (z > 0)."""
        return _unit_rows(self._face_cross())

    @property
    def vertex_normals(self) -> np.ndarray:
        """(v, 3) unit vertex normals: the area-weighted mean of the incident face normals."""
        cross = self._face_cross()
        acc = np.zeros((self.n_vertices, 3))
        for k in range(3):
            for c in range(3):
                acc[:, c] += np.bincount(
                    self.triangles[:, k], weights=cross[:, c], minlength=self.n_vertices
                )
        return _unit_rows(acc)

    def _gradient_per(self, per: str) -> tuple[np.ndarray, np.ndarray]:
        if per not in _PER:
            raise ValueError(f"per must be one of {_PER}, got {per!r}")
        if per == "face":
            return self.mesh.gradients()
        n = self.vertex_normals  # the plane with this normal has gradient (-nx/nz, -ny/nz)
        return -n[:, 0] / n[:, 2], -n[:, 1] / n[:, 2]

    def _require_projected(self, band: str) -> None:
        """:class:`tin.errors.UnitsError` for a slope, aspect or hillshade of a TIN whose
        CRS is geographic (XY in degrees): the gradient would mix degrees and metres."""
        from tin.units import require_projected_points

        if band not in POINT_BANDS:
            require_projected_points(self.crs, band, self.mesh.xy)

    def slope(self, units: str = "degrees", *, per: str = "face") -> np.ndarray:
        """Slope of each face (``per="face"``) or vertex (``per="vertex"``, from the vertex
        normal), in ``"degrees"`` (0-90) or ``"percent"`` (100 * rise / run).

        Raises :class:`tin.errors.UnitsError` when the CRS is geographic (degrees)."""
        terrain.check_units(units)
        self._require_projected("slope")
        return terrain.slope_from_gradient(*self._gradient_per(per), units)

    def aspect(self, *, per: str = "face", flat: float = np.nan) -> np.ndarray:
        """Downhill direction of each face or vertex, degrees clockwise from north in
        ``[0, 360)`` (GDAL's convention). Flat faces get ``flat`` (NaN by default; ``gdaldem``
        uses -9999, or 0 with ``-zero_for_flat``). A geographic CRS is an error, as for
        :meth:`slope`."""
        self._require_projected("aspect")
        return terrain.aspect_from_gradient(*self._gradient_per(per), flat=flat)

    @property
    def area(self) -> Area:
        """Total planimetric (XY) and surface (3D) area, in squared CRS units."""
        cross = self._face_cross()
        to_true = 1.0 / (2.0 * self.frame.xy_scale**2)
        return Area(
            float(cross[:, 2].sum() * to_true), float(np.linalg.norm(cross, axis=1).sum() * to_true)
        )

    def edge_lengths(self) -> np.ndarray:
        """(m, 3) XY length of the edge opposite each vertex of each triangle."""
        return self.mesh.edge_lengths()

    # ------------------------------------------------------------------ interpolation
    def locate(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Index of the TIN triangle holding each point ``(x, y)``, -1 outside the hull.

        Same shape as ``x`` and ``y``. Triangle ids are rows of :attr:`triangles` (equal to
        those of the triangulation the TIN was built from, as it was then). A point on an
        edge or vertex gets one of the triangles touching it. Any order of queries is fast:
        they are answered in a Hilbert order internally.
        """
        return self.mesh.locate(x, y)

    def interpolate(
        self,
        x: ArrayLike,
        y: ArrayLike,
        method: str = "linear",
        *,
        strict: bool = False,
        idw_power: float = IDW_DEFAULTS[0],
        idw_radius: float | None = IDW_DEFAULTS[1],
        idw_k: int | None = IDW_DEFAULTS[2],
    ) -> np.ndarray:
        """Elevation of the TIN at points ``(x, y)`` (array-likes of one shape, or scalars).

        ``method="linear"`` evaluates the facet under each point (reproduces any plane
        exactly up to rounding); ``"nearest"`` takes the z of the nearest vertex in XY;
        ``"natural"`` is Sibson's natural-neighbour interpolation and ``"laplace"`` the
        non-Sibsonian one (both smooth away from the vertices and exact on planes; see
        :mod:`tin.interpolate.natural`). Neither changes the triangulation. ``"idw"`` is
        inverse distance weighting of the vertices (``1 / d**idw_power`` over the
        ``idw_k`` nearest within ``idw_radius``, CRS units; None for no limit; see
        :mod:`tin.interpolate.idw`), as gdal_grid's ``invdistnn``. The options are
        spelled as in :meth:`rasterize` and the pipeline.
        Points outside the convex hull give NaN, or raise ``ValueError`` if ``strict``.
        """
        from tin.interpolate.methods import interpolate

        spec = RasterSpec(method=method, idw_power=idw_power, idw_radius=idw_radius, idw_k=idw_k)
        if self.constrained:
            constraints.refuse_method(spec.method, "method")
        return interpolate(self.mesh, x, y, spec.method, strict=strict, idw=spec.idw)

    # ------------------------------------------------------------------ rasters
    def rasterize(
        self,
        resolution: float | tuple[float, float],
        *,
        bounds: tuple[float, float, float, float] | None = None,
        spec: RasterSpec | None = None,
        **options: Any,
    ) -> Raster:
        """Sample the TIN on a north-up grid, at cell centres.

        ``resolution`` is the cell size, or ``(xres, yres)``, in CRS units. ``bounds``
        (left, bottom, right, top) are the outer edges of the grid, each side a whole
        number of cells; by default the grid covers the hull's bounding box, with edges
        on multiples of the cell size. The band and how it is made are a
        :class:`~tin.surface.bands.RasterSpec`: pass ``spec=``, or its options as
        keywords (``band="slope"``, ``method="natural"``, ``max_edge="auto"``, ``units``,
        ``slope_method``, ``azimuth``, ``altitude``, ``z_factor``, ``nodata``,
        ``idw_power``, ``idw_radius``, ``idw_k``; keywords override ``spec``).

        Slope, aspect and hillshade of a TIN whose CRS is geographic (XY in degrees) raise
        :class:`tin.errors.UnitsError` (reproject the points first: ``crs_out`` of the
        readers). Cell centres exactly on an edge shared by two triangles belong to the
        one on their +x side (above, for a horizontal edge); centres on the hull boundary
        are inside. The scan runs on numba's threads (``numba.set_num_threads``,
        ``NUMBA_NUM_THREADS``), in bands of rows; the result does not depend on the
        number of threads.
        """
        spec = self._spec(spec, options)
        grid = self.grid(resolution, bounds)
        rows, cols = grid.check_memory(
            spec.bytes_per_cell,
            hint="TIN.write_raster() writes a GeoTIFF of any size in blocks of rows",
        )
        limit = self.max_edge_length(spec)
        data = band_values(self.mesh, spec, grid, grid.full, limit, self.band_points)
        data = np.where(np.isnan(data), spec.nodata, data)
        return Raster(
            data, grid.transform, crs=self.crs, nodata=spec.nodata, band=spec.band, units=spec.unit
        )

    def write_raster(
        self,
        path: str | os.PathLike[str],
        resolution: float | tuple[float, float],
        *,
        bounds: tuple[float, float, float, float] | None = None,
        dtype: str = "float32",
        cog: bool = False,
        overwrite: bool = False,
        progress: Callable[[int, int], None] | None = None,
        spec: RasterSpec | None = None,
        **options: Any,
    ) -> Path:
        """Rasterize the TIN straight into a GeoTIFF, block of rows by block of rows.

        The file is the one ``self.rasterize(resolution, ...).to_geotiff(path, dtype,
        cog=cog, overwrite=overwrite)`` writes (the same cells, bit for bit, Horn's 3x3
        windows across block edges included; the statistics may differ in the last
        digits, as they are summed per block), but memory stays near 64 MiB of cells
        plus GDAL's block cache whatever the grid size, so a raster larger than memory
        can be written. ``bounds``, ``spec`` and the band options are those of
        :meth:`rasterize`; ``dtype``, ``cog`` and ``overwrite`` those of
        :meth:`tin.Raster.to_geotiff`. ``progress(rows_done, rows)`` is called after
        each block. The file appears only when complete (see
        :class:`tin.raster.geotiff.GeoTiffWriter`). Returns the path written.
        """
        from tin.raster.geotiff import GeoTiffWriter

        spec = self._spec(spec, options)
        grid = self.grid(resolution, bounds)
        limit = self.max_edge_length(spec)  # a bad one fails before the file exists
        nrows, ncols = grid.check_geotiff()
        with GeoTiffWriter(
            path,
            width=ncols,
            height=nrows,
            transform=grid.transform,
            crs=self.crs,
            dtype=dtype,
            nodata=spec.nodata,
            band=spec.band,
            units=spec.unit,
            cog=cog,
            overwrite=overwrite,
        ) as writer:
            points = self.band_points
            for window in grid.blocks(spec.bytes_per_cell + WRITER_BYTES_PER_CELL, BLOCK_BYTES):
                data = band_values(self.mesh, spec, grid, window, limit, points)
                writer.write(window.row_off, window.col_off, data)
                if progress is not None and window.col_off + window.cols == ncols:
                    progress(window.row_off + window.rows, nrows)
        return writer.path

    def _spec(self, spec: RasterSpec | None, options: dict[str, Any]) -> RasterSpec:
        """The raster spec, checked, and a band this TIN's CRS can give (UnitsError for a
        slope, aspect or hillshade in degrees)."""
        spec = RasterSpec.of(spec, **options)
        self._require_projected(spec.band)
        if self.constrained and not spec.point_band:
            constraints.refuse_method(spec.method, "method")
        return spec

    @property
    def band_points(self) -> tuple[np.ndarray, np.ndarray]:
        """What the point bands (``count``, ``density``, ``min``, ``max``, ``mean``) bin:
        the input rows' XY (n, 2, CRS units) and z (n,, z units), duplicates included; for
        a constrained TIN the rows it kept (inside the boundary, outside the holes and
        lakes, not under a hard or lake vertex)."""
        return self._input_xy, self._input_z

    def grid(
        self,
        resolution: float | tuple[float, float],
        bounds: tuple[float, float, float, float] | None = None,
    ) -> Grid:
        """The grid :meth:`rasterize` samples: ``bounds`` checked, or the vertices'
        bounding box pushed out to multiples of the cell size."""
        xres, yres = resolution_pair(resolution)
        return Grid.of(bounds, self.mesh.xy, xres, yres)

    def auto_max_edge(self) -> float | None:
        """The length ``max_edge="auto"`` stands for (CRS units): 10 times the mean point
        spacing ``sqrt(hull area / vertices)``; input rows merged into a vertex with the
        same XY do not count (see :func:`tin.surface.bands.auto_max_edge`)."""
        return auto_max_edge(self.n_vertices, self.area.planimetric)

    def max_edge_length(self, spec: RasterSpec) -> float | None:
        """``spec.max_edge`` as a length for this TIN (``"auto"`` resolved), or None."""
        return spec.max_edge_length(self.auto_max_edge)

    # ------------------------------------------------------------------ analysis
    def contours(
        self,
        interval: float | None = None,
        base: float = 0.0,
        levels: ArrayLike | None = None,
        *,
        max_edge: float | str | None = None,
    ) -> Contours:
        """Contour lines cut exactly from the facets, every ``interval`` from ``base`` (z
        units) or at the given ``levels``; see :mod:`tin.analysis.contours`.

        Each line vertex lies on a TIN edge at the exact height; lines are closed where
        they close and open at the hull or at triangles left out by ``max_edge`` (CRS
        units or ``"auto"``, as in :meth:`rasterize`). A vertex exactly on a level counts
        as slightly above it, so nothing is duplicated or lost there.
        """
        from tin.analysis.contours import contour_lines

        keep = self.mesh.keep(self.max_edge_length(RasterSpec(max_edge=max_edge)))
        return contour_lines(self.mesh, interval, base, levels, keep)

    def voronoi(self, bounds: tuple[float, float, float, float] | None = None) -> VoronoiDiagram:
        """The Voronoi cells of the TIN's vertices (``sites`` are rows of
        :attr:`vertices`), clipped to ``bounds``; see :meth:`tin.Triangulation.voronoi`.

        A constrained TIN gives the ordinary Voronoi diagram of its vertices (breaklines do
        not bend cells), and a TIN clipped by a boundary or holes gives those cells
        intersected with its triangles' union: none reaches outside the boundary or into
        a hole; a cell may then be non-convex, and a cell the clip cuts apart is one entry
        per part with the same site. See :mod:`tin.surface.voronoi`.
        """
        from tin.surface.voronoi import tin_voronoi

        return tin_voronoi(self, bounds)

    # ------------------------------------------------------------------ simplification
    def simplify(
        self,
        max_error: float,
        *,
        max_triangles: int | None = None,
        max_vertices: int | None = None,
    ) -> TIN:
        """A new TIN on a subset of these vertices, within ``max_error`` (z units)
        vertically of every vertex of this one: greedy insertion (Garland & Heckbert) from
        the corners of the convex hull, each step inserting the vertex farthest from the
        surface so far, until none is farther than ``max_error``.

        The result is the Delaunay triangulation of the vertices kept (what
        :func:`tin.triangulate` gives for them), in this TIN's frame and CRS, and the
        same for the same input. Its :attr:`max_error` is the bound reached, computed at
        every vertex of this TIN; ``max_triangles`` / ``max_vertices`` stop it earlier
        (the bound may then be larger than asked: see ``simplification.stopped_by``).
        ``ValueError`` for a ``max_error`` that is not a positive number, or a limit below
        what the hull alone needs (the message gives the smallest possible count); see
        :mod:`tin.surface.simplify`.

        A constrained TIN stays one: it starts from the CDT of its constrained vertices
        and edges (and the hull's corners), keeps every one of them, is the constrained
        Delaunay TIN of the vertices kept with the same segments, and is clipped as this
        one is (removed regions stay removed, lakes flat at their level); the limits then
        count from that start.
        """
        from tin.surface.simplify import simplify

        return simplify(self, max_error, max_triangles, max_vertices)

    @property
    def max_error(self) -> float | None:
        """For a TIN made by :meth:`simplify`: the largest vertical distance (z units)
        between a vertex of the TIN it was made from and this TIN's surface, computed at
        every such vertex. None for a TIN that was not simplified."""
        return None if self.simplification is None else self.simplification.max_error

    # ------------------------------------------------------------------ meshes
    def to_trimesh(self, offset: Any = None) -> trimesh.Trimesh:
        """The TIN as a :class:`trimesh.Trimesh`; see :mod:`tin.surface.export` for
        ``offset``."""
        return export.to_trimesh(self, offset=offset)

    def export(
        self, path: str | os.PathLike[str], offset: Any = None, *, overwrite: bool = False
    ) -> Path:
        """Write a binary ``.ply`` (with elevation, slope and aspect), an ``.obj`` or a
        glTF binary ``.glb`` (y-up, float32, relative to an origin kept in its extras).

        ``offset=None`` writes coordinates at full precision (a ``.glb``: relative to the
        TIN's origin); ``"origin"`` or ``(ox, oy, oz)`` shifts them and records the offset
        in the file (see :mod:`tin.surface.export`).
        """
        return export.export(self, path, offset=offset, overwrite=overwrite)

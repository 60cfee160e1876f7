"""`TIN`: a 2.5D triangulated irregular network, the XY Delaunay triangulation lifted by z.

Conventions
-----------
* Vertices are the distinct XY positions of the input (XY duplicates merged into one
  vertex, see ``duplicates``); ``triangles`` index them and are counter-clockwise seen from
  above, so face normals point up (positive z).
* XY and z should share a unit (metres, or feet as in many US LiDAR tiles): slope is only
  meaningful then. Every length (``resolution``, ``max_edge``, bounds) is in CRS units.
* Precision: all geometry is computed in *local* coordinates, relative to ``origin`` (the
  floor of the minimum x and y). For projected coordinates such as UTM, subtracting this
  integer origin is exact, so interpolation and slopes keep full float64 precision.
* Slope, aspect and hillshade follow GDAL's ``gdaldem`` conventions; see :mod:`tin.terrain`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numba
import numpy as np
from affine import Affine

from tin._checks import available_memory, format_bytes, real_number
from tin._deprecation import UNSET, renamed_keyword
from tin.crs import as_crs
from tin.raster import Bounds, Raster
from tin.surface import _interpolate, _scan, mesh, terrain
from tin.surface._numbering import first_reference_order
from tin.surface.gradients import facet_gradients
from tin.surface.options import (
    BANDS,
    DUPLICATE_POLICIES,
    INTERPOLATION_METHODS,
    SLOPE_METHODS,
    is_whole_cells,
)

if TYPE_CHECKING:
    import trimesh
    from numpy.typing import ArrayLike

    from tin.delaunay import Triangulation

__all__ = ["Area", "TIN", "DUPLICATE_POLICIES"]

_PER = ("face", "vertex")
_MAX_CELLS = 2_000_000_000  # int32 triangle index per cell plus float64 value: ~24 GB


class Area(NamedTuple):
    """Total area of a TIN: ``planimetric`` (projected on XY) and ``surface`` (3D)."""

    planimetric: float
    surface: float


def _choice(value: Any, allowed: tuple[str, ...], what: str) -> str:
    if value not in allowed:
        raise ValueError(f"{what} must be one of {allowed}, got {value!r}")
    return value


def resolve_duplicates(z: np.ndarray, duplicates: np.ndarray, policy: str) -> np.ndarray:
    """z kept for each input row, given ``duplicates[i]`` = the row kept for row ``i``.

    Only the rows that keep a group (``duplicates[i] == i``) matter in the result; their z
    is chosen from the group by ``policy`` (``first``/``last`` by input order, ``lowest``,
    ``highest``, ``mean``).
    """
    _choice(policy, DUPLICATE_POLICIES, "duplicate_policy")
    rows = np.arange(z.shape[0])
    merged = duplicates != rows
    out = z.copy()
    if not merged.any():
        return out
    in_group = merged.copy()
    in_group[duplicates[merged]] = True
    members = np.flatnonzero(in_group)
    members = members[np.argsort(duplicates[members], kind="stable")]  # by group, row order
    keeper = duplicates[members]
    starts = np.flatnonzero(np.r_[True, keeper[1:] != keeper[:-1]])
    values = z[members]
    if policy == "first":
        chosen = values[starts]
    elif policy == "last":
        chosen = values[np.r_[starts[1:], len(members)] - 1]
    elif policy == "lowest":
        chosen = np.minimum.reduceat(values, starts)
    elif policy == "highest":
        chosen = np.maximum.reduceat(values, starts)
    else:
        chosen = np.add.reduceat(values, starts) / np.diff(np.r_[starts, len(members)])
    out[keeper[starts]] = chosen
    return out


# Coordinates whose magnitude lies outside [2**-64, 2**64] are scaled by a power of two
# (exact) into that range for computing: products of two such numbers, as in a gradient,
# then neither overflow nor lose bits to subnormals. Inside it nothing is scaled, so usual
# data (UTM, degrees, millimetres) computes exactly as given.
_SAFE_EXPONENT = 64


def _safe_scale(magnitude: float) -> float:
    """A power of two that brings ``magnitude`` near 1 if it is extreme, else 1.0."""
    if magnitude == 0.0 or not math.isfinite(magnitude):
        return 1.0
    exponent = math.frexp(magnitude)[1]
    return 1.0 if abs(exponent) <= _SAFE_EXPONENT else math.ldexp(1.0, -exponent)


# Bytes per cell that rasterize() holds at its peak: the owner (int32) and elevation
# (float64) grids, then for derived bands two gradient grids and the band itself.
_BYTES_PER_CELL = {"elevation": 4 + 8 + 8, "derived": 4 + 8 + 3 * 8 + 8}


def _grid_shape(grid: Bounds, xres: float, yres: float, band: str) -> tuple[int, int]:
    """``(rows, cols)`` of the grid, after checking that it fits in int32 cell counts and
    in the memory available now; the error gives cells, bytes and the finest resolution
    that would fit."""
    rows_f = float(grid.top - grid.bottom) / yres
    cols_f = float(grid.right - grid.left) / xres
    cells = rows_f * cols_f  # a float: huge grids must not become 600-digit integers
    per_cell = _BYTES_PER_CELL["elevation" if band == "elevation" else "derived"]
    available = available_memory()
    fit = _MAX_CELLS if available is None else min(_MAX_CELLS, available // per_cell)
    if cells > fit:
        finest = max(xres, yres) * math.sqrt(rows_f) * math.sqrt(cols_f / max(fit, 1)) * 1.001
        why = (
            f"limit {_MAX_CELLS:.3g} cells"
            if fit == _MAX_CELLS
            else f"{format_bytes(available or 0)} of memory available"
        )
        size = (
            f"{cells:.3g} cells, {format_bytes(cells * per_cell)}"
            if math.isfinite(cells * per_cell)
            else "more than 1e308 cells"
        )
        raise ValueError(
            f"a {rows_f:.6g} x {cols_f:.6g} grid ({size}) is too large to rasterize ({why}); "
            f"use a resolution of {finest:.4g} or coarser, or smaller bounds"
        )
    return int(round(rows_f)), int(round(cols_f))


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
        in input order, the lowest or highest z, or their mean. (``duplicates=`` is the
        deprecated name of this keyword; ``Triangulation.duplicates`` is the array of
        kept rows.)

    Attributes
    ----------
    vertices : (v, 3) float64
        x, y, z of each vertex, in input coordinates.
    triangles : (m, 3) int32
        CCW vertex indices; row ``t`` is triangle ``t`` of the triangulation.
    vertex_rows : (v,) int
        The input row each vertex came from (the row the triangulation kept). Vertices are
        numbered in the order the triangles first use them, for memory locality, so this
        is not sorted: ``xyz[tin.vertex_rows]`` are the input rows of the vertices.
    origin : (float, float)
        Local origin used for all computation.
    duplicates_merged : int
        Number of input rows merged into another row with the same XY.
    crs : pyproj.CRS or None
    """

    def __init__(
        self,
        triangulation: Triangulation,
        z: ArrayLike,
        crs: Any = None,
        *,
        duplicate_policy: str = "first",
        duplicates: Any = UNSET,
    ) -> None:
        policy = renamed_keyword("duplicates", duplicates, "duplicate_policy", duplicate_policy)
        _choice(policy, DUPLICATE_POLICIES, "duplicate_policy")
        points = np.asarray(triangulation.points, dtype=np.float64)
        z = self._check_z(z, points.shape[0])
        kept = np.asarray(triangulation.duplicates)
        z_kept = resolve_duplicates(z, kept, policy)
        tri = np.asarray(triangulation.triangles)

        # Vertices are numbered in order of first use by the triangles (see
        # tin.surface._numbering): nearby triangles then read nearby memory.
        to_vertex = first_reference_order(np.ascontiguousarray(tri), points.shape[0])
        n_used = int(to_vertex.max()) + 1
        self.vertex_rows = np.empty(n_used, dtype=np.int64)
        used = to_vertex >= 0
        self.vertex_rows[to_vertex[used]] = np.flatnonzero(used)

        # The TIN owns its mesh: triangles, neighbors and vertex XY are copies, so a later
        # triangulation.insert() (which changes the triangulation's arrays) cannot leave
        # the TIN reading triangle ids of another mesh.
        self.triangulation = triangulation
        self.triangles = np.ascontiguousarray(to_vertex[tri], dtype=np.int32)
        self.neighbors = np.array(triangulation.neighbors, dtype=np.int32, order="C", copy=True)
        xy = points[self.vertex_rows]
        self._xy = np.ascontiguousarray(xy)
        self.vertices = np.column_stack([xy, z_kept[self.vertex_rows]])
        self.origin = (float(np.floor(xy[:, 0].min())), float(np.floor(xy[:, 1].min())))
        local_x, local_y = xy[:, 0] - self.origin[0], xy[:, 1] - self.origin[1]
        self._xy_scale = _safe_scale(max(float(local_x.max()), float(local_y.max())))
        self._z_scale = _safe_scale(float(np.abs(self.vertices[:, 2]).max()))
        self._x = np.ascontiguousarray(local_x * self._xy_scale)
        self._y = np.ascontiguousarray(local_y * self._xy_scale)
        self._z = np.ascontiguousarray(self.vertices[:, 2] * self._z_scale)
        self.duplicates_merged = int(np.count_nonzero(kept != np.arange(kept.size)))
        self.duplicate_policy = policy
        self.crs = as_crs(crs)
        self._cache: dict[str, Any] = {}

    @classmethod
    def from_points(
        cls,
        xyz: ArrayLike,
        *,
        crs: Any = None,
        duplicate_policy: str = "first",
        duplicates: Any = UNSET,
    ) -> TIN:
        """Triangulate the XY of ``xyz`` (n, 3) and lift it by its z column.

        ``duplicate_policy`` chooses the z of XY duplicates (see :class:`TIN`).
        """
        from tin.delaunay import triangulate

        policy = renamed_keyword("duplicates", duplicates, "duplicate_policy", duplicate_policy)
        arr = np.asarray(xyz)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise ValueError(f"xyz must have shape (n, 3); got {arr.shape}")
        _choice(policy, DUPLICATE_POLICIES, "duplicate_policy")
        return cls(triangulate(arr[:, :2]), arr[:, 2], crs=crs, duplicate_policy=policy)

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

    # ------------------------------------------------------------------ sizes
    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    def __repr__(self) -> str:
        crs = self.crs.to_string() if self.crs is not None else None
        return (
            f"TIN(vertices={self.n_vertices}, triangles={self.n_triangles}, "
            f"duplicates_merged={self.duplicates_merged} ({self.duplicate_policy!r}), "
            f"crs={crs!r})"
        )

    # ------------------------------------------------------------------ geometry
    def _cached(self, key: str, compute: Callable[[], Any]) -> Any:
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    def _local_gradients(self) -> tuple[np.ndarray, np.ndarray]:
        """Facet gradients in the kernels' (local, scaled) coordinates."""
        return self._cached(
            "local_gradients", lambda: facet_gradients(self._x, self._y, self._z, self.triangles)
        )

    def _gradients(self) -> tuple[np.ndarray, np.ndarray]:
        """Facet gradients ``(dz/dx, dz/dy)`` in z units per XY unit."""
        gx, gy = self._local_gradients()
        ratio = self._xy_scale / self._z_scale  # dz/dx = (dz'/dx') * (xy scale / z scale)
        return (gx, gy) if ratio == 1.0 else (gx * ratio, gy * ratio)

    def _face_cross(self) -> np.ndarray:
        """Un-normalised face normals ``(b - a) x (c - a)`` of the TIN scaled by the XY
        scale in all three axes (the true shape); their length is twice the scaled area."""

        def compute() -> np.ndarray:
            t = self.triangles
            z = self._z * (self._xy_scale / self._z_scale)
            p = np.column_stack([self._x, self._y, z])
            return np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])

        return self._cached("cross", compute)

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
        _choice(per, _PER, "per")
        if per == "face":
            return self._gradients()
        n = self.vertex_normals  # the plane with this normal has gradient (-nx/nz, -ny/nz)
        return -n[:, 0] / n[:, 2], -n[:, 1] / n[:, 2]

    def slope(self, units: str = "degrees", *, per: str = "face") -> np.ndarray:
        """Slope of each face (``per="face"``) or vertex (``per="vertex"``, from the vertex
        normal), in ``"degrees"`` (0-90) or ``"percent"`` (100 * rise / run)."""
        terrain.check_units(units)
        return terrain.slope_from_gradient(*self._gradient_per(per), units)

    def aspect(self, *, per: str = "face", flat: float = np.nan) -> np.ndarray:
        """Downhill direction of each face or vertex, degrees clockwise from north in
        ``[0, 360)`` (GDAL's convention). Flat faces get ``flat`` (NaN by default; ``gdaldem``
        uses -9999, or 0 with ``-zero_for_flat``)."""
        return terrain.aspect_from_gradient(*self._gradient_per(per), flat=flat)

    @property
    def area(self) -> Area:
        """Total planimetric (XY) and surface (3D) area, in squared CRS units."""
        cross = self._face_cross()
        to_true = 1.0 / (2.0 * self._xy_scale**2)
        return Area(
            float(cross[:, 2].sum() * to_true), float(np.linalg.norm(cross, axis=1).sum() * to_true)
        )

    def edge_lengths(self) -> np.ndarray:
        """(m, 3) XY length of the edge opposite each vertex of each triangle."""

        def compute() -> np.ndarray:
            t = self.triangles
            out = np.empty(t.shape, dtype=np.float64)
            for k in range(3):
                a, b = t[:, (k + 1) % 3], t[:, (k + 2) % 3]
                out[:, k] = np.hypot(self._x[b] - self._x[a], self._y[b] - self._y[a])
            if self._xy_scale != 1.0:
                out /= self._xy_scale
            return out

        return self._cached("edge_lengths", compute)

    # ------------------------------------------------------------------ interpolation
    def locate(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Index of the TIN triangle holding each point ``(x, y)``, -1 outside the hull.

        Same shape as ``x`` and ``y``. Triangle ids are rows of :attr:`triangles` (equal to
        those of the triangulation the TIN was built from, as it was then). A point on an
        edge or vertex gets one of the triangles touching it. Any order of queries is fast:
        they are answered in a Hilbert order internally.
        """
        from tin.delaunay.triangulation import locate_points

        return locate_points(self._xy, self.triangles, self.neighbors, x, y)

    def interpolate(
        self, x: ArrayLike, y: ArrayLike, method: str = "linear", *, strict: bool = False
    ) -> np.ndarray:
        """Elevation of the TIN at points ``(x, y)`` (array-likes of one shape, or scalars).

        ``method="linear"`` evaluates the facet under each point (reproduces any plane
        exactly up to rounding); ``"nearest"`` takes the z of the nearest vertex in XY.
        Points outside the convex hull give NaN, or raise ``ValueError`` if ``strict``.
        """
        _choice(method, INTERPOLATION_METHODS, "method")
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        where = np.ascontiguousarray(self.locate(x, y).ravel(), dtype=np.int64)
        outside = where < 0
        if strict and outside.any():
            k = int(np.flatnonzero(outside)[0])
            raise ValueError(
                f"{int(outside.sum())} of {where.size} point(s) are outside the "
                f"TIN's convex hull, the first at index {k}: "
                f"x={float(x.ravel()[k])!r}, y={float(y.ravel()[k])!r}"
            )
        qx = np.ascontiguousarray((x.ravel() - self.origin[0]) * self._xy_scale)
        qy = np.ascontiguousarray((y.ravel() - self.origin[1]) * self._xy_scale)
        out = np.empty(where.size, dtype=np.float64)
        if method == "linear":
            gx, gy = self._local_gradients()
            _interpolate.linear(
                self._x, self._y, self._z, self.triangles, gx, gy, where, qx, qy, out
            )
        else:
            start, adj = self._adjacency()
            _interpolate.nearest(
                self._x, self._y, self._z, self.triangles, start, adj, where, qx, qy, out
            )
        if self._z_scale != 1.0:
            out /= self._z_scale
        return out.reshape(x.shape)

    def _adjacency(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex adjacency of the triangulation in CSR form ``(start, neighbours)``."""

        def compute() -> tuple[np.ndarray, np.ndarray]:
            t = self.triangles
            a = np.concatenate([t[:, 0], t[:, 1], t[:, 2]])
            b = np.concatenate([t[:, 1], t[:, 2], t[:, 0]])
            src = np.concatenate([a, b]).astype(np.int64)  # both directions of every edge
            dst = np.concatenate([b, a]).astype(np.int64)
            key = np.unique(src * self.n_vertices + dst)
            src, dst = key // self.n_vertices, key % self.n_vertices
            start = np.zeros(self.n_vertices + 1, dtype=np.int64)
            np.cumsum(np.bincount(src, minlength=self.n_vertices), out=start[1:])
            return start, np.ascontiguousarray(dst)

        return self._cached("adjacency", compute)

    # ------------------------------------------------------------------ rasters
    def rasterize(
        self,
        resolution: float | tuple[float, float],
        *,
        bounds: tuple[float, float, float, float] | None = None,
        band: str = "elevation",
        max_edge: float | None = None,
        nodata: float = np.nan,
        slope_method: str = "tin",
        units: str = "degrees",
        azimuth: float = 315.0,
        altitude: float = 45.0,
        z_factor: float = 1.0,
    ) -> Raster:
        """Sample the TIN on a north-up grid, at cell centres.

        Parameters
        ----------
        resolution : float or (float, float)
            Cell size, or ``(xres, yres)``, in CRS units.
        bounds : (left, bottom, right, top), optional
            Outer edges of the grid; each side must be a whole number of cells. By default
            the grid covers the hull's bounding box, with edges on multiples of the cell size.
        band : {"elevation", "slope", "aspect", "hillshade"}
        max_edge : float, optional
            Triangles with an XY edge longer than this are not rasterized (LAStools
            ``-kill``, PDAL ``max_triangle_edge_length``); their cells are nodata.
        nodata : float
            Value of cells with no data: outside the hull, in a removed triangle, flat cells
            of the ``aspect`` band (as ``gdaldem aspect``), and with ``slope_method="horn"``
            cells whose 3x3 window is incomplete.
        slope_method : {"tin", "horn"}
            Gradient used by the slope, aspect and hillshade bands: ``"tin"`` takes the facet
            under the cell centre; ``"horn"`` applies Horn's 3x3 method to the elevation grid
            (the formulas of ``gdaldem slope/aspect/hillshade`` on that grid, in float64
            where gdaldem sums in float32).
        units : {"degrees", "percent"}
            Units of the slope band.
        azimuth, altitude : float
            Sun position for the hillshade band, in degrees (``gdaldem`` defaults).
        z_factor : float
            Vertical exaggeration applied to gradients for slope and hillshade (``gdaldem
            -z``; the reciprocal of ``gdaldem slope -s``).

        Cell centres exactly on an edge shared by two triangles belong to the one on their
        +x side (above, for a horizontal edge); centres on the hull boundary are inside.
        The scan runs on numba's threads (``numba.set_num_threads``, ``NUMBA_NUM_THREADS``),
        in bands of rows; the result does not depend on the number of threads.
        """
        _choice(band, BANDS, "band")
        _choice(slope_method, SLOPE_METHODS, "slope_method")
        terrain.check_units(units)
        z_factor = real_number("z_factor", z_factor, positive=True)
        nodata = real_number("nodata", nodata, allow_nan=True)
        azimuth = real_number("azimuth", azimuth)
        altitude = real_number("altitude", altitude, low=0.0, high=90.0)
        xres, yres = self._resolution(resolution)
        grid = self._grid_bounds(bounds, xres, yres)
        nrows, ncols = _grid_shape(grid, xres, yres, band)

        owner, elevation = self._scan(grid, xres, yres, nrows, ncols, self._keep(max_edge))
        if band == "elevation":
            data = elevation
        else:
            gx, gy = self._cell_gradients(slope_method, owner, elevation, xres, yres)
            data = self._band_from_gradient(band, gx, gy, units, azimuth, altitude, z_factor)
        data = np.where(np.isnan(data), nodata, data)
        transform = Affine(xres, 0.0, grid.left, 0.0, -yres, grid.top)
        return Raster(data, transform, crs=self.crs, nodata=nodata, band=band)

    def _cell_gradients(
        self, slope_method: str, owner: np.ndarray, elevation: np.ndarray, xres: float, yres: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Gradient per cell: the facet's under the centre (``"tin"``) or Horn's 3x3."""
        if slope_method == "horn":
            return terrain.horn_gradient(elevation, xres, yres)
        fgx, fgy = self._gradients()
        return np.where(owner >= 0, fgx[owner], np.nan), np.where(owner >= 0, fgy[owner], np.nan)

    @staticmethod
    def _band_from_gradient(
        band: str,
        gx: np.ndarray,
        gy: np.ndarray,
        units: str,
        azimuth: float,
        altitude: float,
        z_factor: float,
    ) -> np.ndarray:
        if band == "slope":
            return terrain.slope_from_gradient(gx * z_factor, gy * z_factor, units)
        if band == "aspect":
            return terrain.aspect_from_gradient(gx, gy, flat=np.nan)
        return terrain.hillshade_from_gradient(gx * z_factor, gy * z_factor, azimuth, altitude)

    @staticmethod
    def _resolution(resolution: Any) -> tuple[float, float]:
        """``(xres, yres)`` from a number or a pair, both positive and finite."""
        try:
            res = np.atleast_1d(np.asarray(resolution, dtype=np.float64))
        except (TypeError, ValueError):
            res = None
        if res is not None and res.shape == (1,):
            res = np.repeat(res, 2)
        if res is None or res.shape != (2,) or not (np.isfinite(res).all() and (res > 0).all()):
            raise ValueError(
                f"resolution must be a positive number or (xres, yres), got {resolution!r}"
            )
        if isinstance(resolution, str | bytes):
            raise ValueError(f"resolution must be a number, got {resolution!r} (str)")
        return float(res[0]), float(res[1])

    def _grid_bounds(self, bounds: Any, xres: float, yres: float) -> Bounds:
        if bounds is None:
            lo = self.vertices[:, :2].min(axis=0)
            hi = self.vertices[:, :2].max(axis=0)
            return Bounds(
                np.floor(lo[0] / xres) * xres,
                np.floor(lo[1] / yres) * yres,
                np.ceil(hi[0] / xres) * xres,
                np.ceil(hi[1] / yres) * yres,
            )
        try:
            left, bottom, right, top = (real_number("bounds", v) for v in bounds)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"bounds must be (left, bottom, right, top), four finite numbers; got "
                f"{bounds!r}" + (f" ({exc})" if "bounds" in str(exc) else "")
            ) from None
        if not (left < right and bottom < top):
            raise ValueError(f"bounds must have left < right and bottom < top, got {bounds!r}")
        for name, span, res in (("width", right - left, xres), ("height", top - bottom, yres)):
            cells = span / res
            if not is_whole_cells(cells):
                raise ValueError(
                    f"bounds {name} {span!r} is not a whole number of cells of "
                    f"size {res!r} ({cells:.6f} cells)"
                )
        return Bounds(left, bottom, right, top)

    def _keep(self, max_edge: float | None) -> np.ndarray:
        if max_edge is None:
            return np.ones(self.n_triangles, dtype=bool)
        limit = real_number("max_edge", max_edge, positive=True)
        return self.edge_lengths().max(axis=1) <= limit

    def _scan(
        self, grid: Bounds, xres: float, yres: float, nrows: int, ncols: int, keep: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Triangle owning each cell centre (-1 for none) and the elevation there (NaN)."""
        owner = np.full((nrows, ncols), -1, dtype=np.int32)
        elevation = np.full((nrows, ncols), np.nan)
        _scan.scan_triangles(
            self._x,
            self._y,
            self._z,
            self.triangles,
            self.neighbors,
            keep,
            (grid.left - self.origin[0]) * self._xy_scale,
            (grid.top - self.origin[1]) * self._xy_scale,
            xres * self._xy_scale,
            yres * self._xy_scale,
            owner,
            elevation,
            max(1, min(numba.get_num_threads(), nrows)),
        )
        if self._z_scale != 1.0:
            elevation /= self._z_scale
        return owner, elevation

    # ------------------------------------------------------------------ meshes
    def to_trimesh(self, offset: Any = None) -> trimesh.Trimesh:
        """The TIN as a :class:`trimesh.Trimesh`; see :mod:`tin.surface.mesh` for ``offset``."""
        return mesh.to_trimesh(self, offset=offset)

    def export(
        self, path: str | os.PathLike[str], offset: Any = None, *, overwrite: bool = False
    ) -> Path:
        """Write a binary ``.ply`` (with elevation, slope and aspect) or an ``.obj``.

        ``offset=None`` writes coordinates at full precision; ``"origin"`` or ``(ox, oy, oz)``
        shifts them and records the offset in the file (see :mod:`tin.surface.mesh`).
        """
        return mesh.export(self, path, offset=offset, overwrite=overwrite)

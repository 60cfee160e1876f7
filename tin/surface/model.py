"""`TIN`: a 2.5D triangulated irregular network, the XY Delaunay triangulation lifted by z.

Conventions
-----------
* Vertices are the distinct XY positions of the input (XY duplicates merged into one
  vertex, see ``duplicates``); ``triangles`` index them and are counter-clockwise seen from
  above, so face normals point up (positive z).
* XY and z should share a unit (metres, or feet as in many US LiDAR tiles): slope is only
  meaningful then. Every length (``resolution``, ``max_edge``, bounds) is in CRS units.
* Precision: all geometry is computed in *local* coordinates, relative to ``origin`` (the
  floor of the minimum x and y unless given). For projected coordinates such as UTM,
  subtracting this integer origin is exact, so interpolation and slopes keep full float64
  precision. Coordinates and z whose magnitudes leave [2**-64, 2**64] are also scaled by a
  power of two (exact); origin and scales form the TIN's :class:`LocalFrame`.
* Canonical arithmetic: each triangle is stored from its lexicographically smallest vertex,
  so with one frame a triangle's gradient and the values it gives cells are the same bits
  in any TIN that holds it (what a seamless tiled run relies on).
* Slope, aspect and hillshade follow GDAL's ``gdaldem`` conventions; see :mod:`tin.terrain`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numba
import numpy as np
from affine import Affine

from tin._checks import available_memory, format_bytes, real_number
from tin._deprecation import UNSET, renamed_keyword
from tin._slices import in_slices
from tin.crs import as_crs
from tin.raster import Bounds, Raster
from tin.surface import _interpolate, _scan, mesh, terrain
from tin.surface._canonical import canonical_mesh
from tin.surface.gradients import facet_gradients
from tin.surface.options import (
    BANDS,
    DUPLICATE_POLICIES,
    IDW_DEFAULTS,
    INTERPOLATION_METHODS,
    POINT_BANDS,
    SLOPE_METHODS,
    is_whole_cells,
)

if TYPE_CHECKING:
    import trimesh
    from numpy.typing import ArrayLike

    from tin.analysis.contours import Contours
    from tin.analysis.voronoi import VoronoiDiagram
    from tin.delaunay import Triangulation
    from tin.io.points import PointCloud
    from tin.progress import ProgressCallback

__all__ = ["Area", "TIN", "DUPLICATE_POLICIES", "LocalFrame", "local_frame"]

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
    if abs(exponent) <= _SAFE_EXPONENT:
        return 1.0
    # 2**1023 is the largest power of two: a subnormal magnitude (down to 2**-1074) is
    # brought to 2**-51 or more, well inside the safe range.
    return math.ldexp(1.0, min(-exponent, 1023))


class LocalFrame(NamedTuple):
    """The arithmetic frame of a TIN: every computation runs on
    ``((x - origin_x) * xy_scale, (y - origin_y) * xy_scale, z * z_scale)``.

    ``origin_*`` are in CRS units; the scales are powers of two (1.0 for usual data), so
    going into and out of the frame is exact. Two TINs with the same frame evaluate a
    triangle they share to the same bits: a tiled run gives every tile the run's frame
    (:func:`local_frame` of all its points).
    """

    origin_x: float
    origin_y: float
    xy_scale: float
    z_scale: float


def _is_power_of_two(value: float) -> bool:
    return math.isfinite(value) and value > 0.0 and math.frexp(value)[0] == 0.5


def local_frame(
    xy: ArrayLike, z: ArrayLike, origin: tuple[float, float] | None = None
) -> LocalFrame:
    """The frame a TIN of these points computes in (see :class:`LocalFrame`).

    ``xy`` (n, 2) and ``z`` (n,) are all the points of a run, in CRS units. ``origin``
    defaults to the floor of the minimum x and y; the XY scale is decided from the largest
    local coordinate, the z scale from the largest ``|z|`` (:func:`_safe_scale`). The
    decision depends on the whole point set, never on one tile's extent.
    """
    xy = np.asarray(xy, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if origin is None:
        x0, y0 = float(np.floor(xy[:, 0].min())), float(np.floor(xy[:, 1].min()))
    else:
        x0, y0 = (real_number("origin", v) for v in origin)
    reach = max(float(np.abs(xy[:, 0] - x0).max()), float(np.abs(xy[:, 1] - y0).max()))
    return LocalFrame(x0, y0, _safe_scale(reach), _safe_scale(float(np.abs(z).max())))


def _check_frame(frame: Any) -> LocalFrame:
    try:
        frame = LocalFrame(*(real_number("frame", v) for v in frame))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"frame must be (origin_x, origin_y, xy_scale, z_scale): {exc}") from None
    if not (_is_power_of_two(frame.xy_scale) and _is_power_of_two(frame.z_scale)):
        raise ValueError(f"the scales of a frame must be powers of two, got {frame!r}")
    return frame


def default_grid_bounds(xy: np.ndarray, xres: float, yres: float) -> Bounds:
    """The grid ``rasterize`` uses without ``bounds``: the points' bounding box, its edges
    pushed out to multiples of the cell size (CRS units)."""
    lo = xy.min(axis=0)
    hi = xy.max(axis=0)
    return Bounds(
        np.floor(lo[0] / xres) * xres,
        np.floor(lo[1] / yres) * yres,
        np.ceil(hi[0] / xres) * xres,
        np.ceil(hi[1] / yres) * yres,
    )


def grid_bounds(bounds: Any, xy: np.ndarray, xres: float, yres: float) -> Bounds:
    """The grid of ``rasterize``: ``bounds`` checked (each side a whole number of cells),
    or :func:`default_grid_bounds` of the points ``xy`` (n, 2) when ``bounds`` is None."""
    if bounds is None:
        return default_grid_bounds(xy, xres, yres)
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
            f"use a resolution of {finest:.4g} or coarser, or smaller bounds; "
            "TIN.write_raster() writes a GeoTIFF of any size in blocks of rows"
        )
    return int(round(rows_f)), int(round(cols_f))


# Memory budget of one block of write_raster(): the grids of _BYTES_PER_CELL plus the
# writer's copies (filled, stored and re-read values, the valid mask), about 32 bytes.
_BLOCK_BYTES = 64 * 2**20
_WRITER_BYTES_PER_CELL = 32
_GEOTIFF_MAX_SIDE = 2**31 - 1  # GDAL counts rows and columns in C ints


def _file_blocks(
    grid: Bounds, xres: float, yres: float, band: str
) -> tuple[int, int, Iterator[tuple[int, int, int, int]]]:
    """``(rows, cols)`` of the grid and the windows ``(row_off, col_off, rows, cols)``
    that ``write_raster`` computes one at a time, in row-major order: full-width blocks
    of rows within :data:`_BLOCK_BYTES` (split into columns only when one row is over
    the budget). No memory check: only the sides must fit a GeoTIFF."""
    rows_f = float(grid.top - grid.bottom) / yres
    cols_f = float(grid.right - grid.left) / xres
    if max(rows_f, cols_f) > _GEOTIFF_MAX_SIDE:
        raise ValueError(
            f"a {rows_f:.6g} x {cols_f:.6g} grid is too large for a GeoTIFF (at most "
            f"{_GEOTIFF_MAX_SIDE:,} rows and columns); use a coarser resolution"
        )
    nrows, ncols = int(round(rows_f)), int(round(cols_f))
    per_cell = _BYTES_PER_CELL["elevation" if band == "elevation" else "derived"]
    cells = max(1, _BLOCK_BYTES // (per_cell + _WRITER_BYTES_PER_CELL))
    block_cols = min(ncols, cells)
    block_rows = max(1, min(nrows, cells // block_cols))
    windows = (
        (row, col, min(block_rows, nrows - row), min(block_cols, ncols - col))
        for row in range(0, nrows, block_rows)
        for col in range(0, ncols, block_cols)
    )
    return nrows, ncols, windows


def _cell_counts(grid: Bounds, xres: float, yres: float) -> tuple[int, int]:
    """``(rows, cols)`` of a grid already checked to be whole cells."""
    return int(round((grid.top - grid.bottom) / yres)), int(round((grid.right - grid.left) / xres))


def point_band_cells(
    xy: np.ndarray,
    z: np.ndarray,
    grid: Bounds,
    xres: float,
    yres: float,
    window: tuple[int, int, int, int],
    band: str,
) -> np.ndarray:
    """One of :data:`POINT_BANDS` of the points ``(xy, z)`` (CRS and z units) on
    ``window = (row_off, col_off, rows, cols)`` of the grid: the statistic of the points
    in each cell, NaN for an empty cell's min, max or mean (see
    :mod:`tin.analysis.binning` for the cell rule); equal to the same cells of the whole
    grid, so tiles and blocks of rows can compute it apart."""
    from tin.analysis.binning import bin_points

    nrows, ncols = _cell_counts(grid, xres, yres)
    return bin_points(
        xy[:, 0],
        xy[:, 1],
        z if band in ("min", "max", "mean") else None,
        left=grid.left,
        top=grid.top,
        xres=xres,
        yres=yres,
        nrows=nrows,
        ncols=ncols,
        band=band,
        window=window,
    )


def _band_unit(options: BandOptions) -> str | None:
    """Unit type of a band's GeoTIFF: slope and aspect angles or percent; ``None`` for
    elevation (the TIN does not know its z unit) and hillshade (a 0-255 brightness)."""
    if options.band == "slope":
        return "degree" if options.units == "degrees" else "percent"
    return "degree" if options.band == "aspect" else None


def _unit_rows(vectors: np.ndarray) -> np.ndarray:
    """Each row divided by its length; rows are first divided by their largest component,
    so the squares in the length cannot overflow."""
    big = np.abs(vectors).max(axis=1, keepdims=True)
    v = vectors / np.where(big > 0, big, 1.0)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _idw_options(
    power: float, radius: float | None, k: int | None
) -> tuple[float, float | None, int | None]:
    """IDW's ``(power, radius, k)``, checked (``ValueError`` naming the bad one)."""
    from tin.analysis.idw import checked_options

    return checked_options(power, radius, k)[:3]


class BandOptions(NamedTuple):
    """A raster band and the options that turn gradients into it (see ``rasterize``)."""

    band: str
    slope_method: str
    units: str
    azimuth: float
    altitude: float
    z_factor: float
    method: str = "linear"
    idw: tuple[float, float | None, int | None] = IDW_DEFAULTS

    @classmethod
    def checked(
        cls,
        band: str,
        slope_method: str = "tin",
        units: str = "degrees",
        azimuth: float = 315.0,
        altitude: float = 45.0,
        z_factor: float = 1.0,
        method: str = "linear",
        idw: tuple[float, float | None, int | None] = IDW_DEFAULTS,
    ) -> BandOptions:
        """The options, after checking each (``ValueError`` naming the bad one)."""
        _choice(band, BANDS, "band")
        _choice(slope_method, SLOPE_METHODS, "slope_method")
        _choice(method, INTERPOLATION_METHODS, "method")
        terrain.check_units(units)
        return cls(
            band,
            slope_method,
            units,
            real_number("azimuth", azimuth),
            real_number("altitude", altitude, low=0.0, high=90.0),
            real_number("z_factor", z_factor, positive=True),
            method,
            _idw_options(*idw),
        )

    def from_gradient(self, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
        """The band from per-cell gradients ``(dz/dx, dz/dy)``; NaN stays NaN."""
        zf = self.z_factor
        if self.band == "slope":
            return terrain.slope_from_gradient(gx * zf, gy * zf, self.units)
        if self.band == "aspect":
            return terrain.aspect_from_gradient(gx, gy, flat=np.nan)
        return terrain.hillshade_from_gradient(gx * zf, gy * zf, self.azimuth, self.altitude)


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
    origin : (float, float), optional
        Local origin ``(x0, y0)`` of all computation, in CRS units; by default the floor of
        the minimum x and y. The scales are still decided from this TIN's own points.
    frame : LocalFrame, optional
        The whole arithmetic frame (origin and power-of-two scales), usually
        :func:`local_frame` of every point of a run. Two TINs with one frame evaluate a
        triangle they share to the same bits, whatever else each holds: tiles of a tiled
        run (:func:`tin.tiling.rasterize_tiled`) pass the run's frame. Not with ``origin``.

    Attributes
    ----------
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
    """

    def __init__(
        self,
        triangulation: Triangulation,
        z: ArrayLike,
        crs: Any = None,
        *,
        duplicate_policy: str = "first",
        duplicates: Any = UNSET,
        origin: tuple[float, float] | None = None,
        frame: LocalFrame | tuple[float, float, float, float] | None = None,
    ) -> None:
        policy = renamed_keyword("duplicates", duplicates, "duplicate_policy", duplicate_policy)
        _choice(policy, DUPLICATE_POLICIES, "duplicate_policy")
        if origin is not None and frame is not None:
            raise ValueError("give origin or frame, not both (a frame holds its origin)")
        points = np.asarray(triangulation.points, dtype=np.float64)
        z = self._check_z(z, points.shape[0])
        kept = np.asarray(triangulation.duplicates)
        z_kept = resolve_duplicates(z, kept, policy)
        self._input_z = np.ascontiguousarray(z)  # every input row's z, for the point bands
        # Each triangle starts at its lexicographically smallest vertex (and its neighbours
        # follow): the arithmetic on a triangle is then the same in any mesh that holds it.
        # Vertices are numbered in order of first use by the triangles (memory locality).
        # The TIN owns its mesh: these are new arrays, so a later triangulation.insert()
        # (which changes the triangulation's arrays) cannot leave the TIN reading triangle
        # ids of another mesh.
        self.triangulation = triangulation
        self.triangles, self.neighbors, self.vertex_rows, xy = canonical_mesh(
            triangulation.triangles, triangulation.neighbors, points
        )
        self._xy = xy
        self.vertices = np.column_stack([xy, z_kept[self.vertex_rows]])
        self.frame = local_frame(xy, z, origin) if frame is None else _check_frame(frame)
        self.origin = (self.frame.origin_x, self.frame.origin_y)
        local_x, local_y = xy[:, 0] - self.origin[0], xy[:, 1] - self.origin[1]
        self._xy_scale, self._z_scale = self.frame.xy_scale, self.frame.z_scale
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
        xyz: ArrayLike | PointCloud,
        *,
        crs: Any = None,
        duplicate_policy: str = "first",
        duplicates: Any = UNSET,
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
        """
        from tin.delaunay import triangulate
        from tin.io.points import PointCloud

        policy = renamed_keyword("duplicates", duplicates, "duplicate_policy", duplicate_policy)
        if isinstance(xyz, PointCloud):
            crs = xyz.crs if crs is None else crs
            xyz = xyz.xyz
        arr = np.asarray(xyz)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise ValueError(f"xyz must have shape (n, 3); got {arr.shape}")
        _choice(policy, DUPLICATE_POLICIES, "duplicate_policy")
        return cls(
            triangulate(arr[:, :2], progress=progress),
            arr[:, 2],
            crs=crs,
            duplicate_policy=policy,
            origin=origin,
            frame=frame,
        )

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

    def _repr_png_(self) -> bytes:
        """A small preview for notebooks: the elevation raster of the TIN at about
        :data:`tin._preview.PREVIEW_PIXELS` cells along its longer side, shaded."""
        from tin._preview import PREVIEW_PIXELS

        box = self.bounds
        side = max(box.right - box.left, box.top - box.bottom)
        resolution = side / PREVIEW_PIXELS if side > 0 else 1.0
        return self.rasterize(resolution)._repr_png_()

    # ------------------------------------------------------------------ geometry
    @property
    def bounds(self) -> Bounds:
        """XY extent of the vertices ``(left, bottom, right, top)``, a
        :class:`tin.BoundingBox` in CRS units."""
        lo, hi = self._xy.min(axis=0), self._xy.max(axis=0)
        return Bounds(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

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

    def _require_projected(self, band: str) -> None:
        """:class:`tin.errors.UnitsError` for a slope, aspect or hillshade of a TIN whose
        CRS is geographic (XY in degrees): the gradient would mix degrees and metres."""
        from tin.units import require_projected_points

        if band not in POINT_BANDS:
            require_projected_points(self.crs, band, self._xy)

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
        self,
        x: ArrayLike,
        y: ArrayLike,
        method: str = "linear",
        *,
        strict: bool = False,
        power: float = IDW_DEFAULTS[0],
        radius: float | None = IDW_DEFAULTS[1],
        k: int | None = IDW_DEFAULTS[2],
    ) -> np.ndarray:
        """Elevation of the TIN at points ``(x, y)`` (array-likes of one shape, or scalars).

        ``method="linear"`` evaluates the facet under each point (reproduces any plane
        exactly up to rounding); ``"nearest"`` takes the z of the nearest vertex in XY;
        ``"natural"`` is Sibson's natural-neighbour interpolation and ``"laplace"`` the
        non-Sibsonian one (both smooth away from the vertices and exact on planes; see
        :mod:`tin.analysis.natural`). Neither changes the triangulation. ``"idw"`` is
        inverse distance weighting of the vertices (``1 / d**power`` over the ``k``
        nearest within ``radius``, CRS units; None for no limit; see
        :mod:`tin.analysis.idw`), as gdal_grid's ``invdistnn``.
        Points outside the convex hull give NaN, or raise ``ValueError`` if ``strict``.
        """
        _choice(method, INTERPOLATION_METHODS, "method")
        if method in ("natural", "laplace"):
            from tin.analysis.natural import interpolate_natural

            return interpolate_natural(self, x, y, method=method, strict=strict)
        if method == "idw":
            return self._idw(x, y, strict, _idw_options(power, radius, k))
        x, y, where, qx, qy = self._queries(x, y, strict)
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

    def _idw(
        self, x: ArrayLike, y: ArrayLike, strict: bool, idw: tuple[float, float | None, int | None]
    ) -> np.ndarray:
        """IDW of the vertices at the queries inside the hull (NaN outside)."""
        x, y, where, _, _ = self._queries(x, y, strict)
        out = np.full(where.size, np.nan)
        inside = np.flatnonzero(where >= 0)
        out[inside] = self._idw_at(x.ravel()[inside], y.ravel()[inside], idw)
        return out.reshape(x.shape)

    def _idw_at(
        self, x: np.ndarray, y: np.ndarray, idw: tuple[float, float | None, int | None]
    ) -> np.ndarray:
        """IDW of the vertices at ``(x, y)`` (CRS units), wherever they are; the KD-tree
        of the vertices is built once per TIN."""
        from tin.analysis.idw import InverseDistance

        tree = self._cached("idw", lambda: InverseDistance(self._xy, self.vertices[:, 2]))
        power, radius, k = idw
        return np.asarray(tree(x, y, power=power, radius=radius, k=k))

    def _queries(
        self, x: ArrayLike, y: ArrayLike, strict: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What every interpolation starts from: ``x`` and ``y`` as float64 arrays, the
        triangle holding each query (flat int64, -1 outside the hull; ``ValueError`` for
        any outside if ``strict``) and the flat queries in the local frame."""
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
        return x, y, where, qx, qy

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
        max_edge: float | str | None = None,
        nodata: float = np.nan,
        slope_method: str = "tin",
        units: str = "degrees",
        azimuth: float = 315.0,
        altitude: float = 45.0,
        z_factor: float = 1.0,
        method: str = "linear",
        idw_power: float = IDW_DEFAULTS[0],
        idw_radius: float | None = IDW_DEFAULTS[1],
        idw_k: int | None = IDW_DEFAULTS[2],
    ) -> Raster:
        """Sample the TIN on a north-up grid, at cell centres.

        Parameters
        ----------
        resolution : float or (float, float)
            Cell size, or ``(xres, yres)``, in CRS units.
        bounds : (left, bottom, right, top), optional
            Outer edges of the grid; each side must be a whole number of cells. By default
            the grid covers the hull's bounding box, with edges on multiples of the cell size.
        band : str
            ``"elevation"``, ``"slope"``, ``"aspect"``, ``"hillshade"`` (the surface at
            cell centres), or ``"count"``, ``"density"`` (per square CRS unit), ``"min"``,
            ``"max"``, ``"mean"`` of the input points in each cell, duplicates included
            (the cell rule of :mod:`tin.analysis.binning`; empty cells 0 for count and
            density, nodata for the others; ``method`` and ``max_edge`` do not apply).
        max_edge : float or "auto", optional
            Triangles with a longer XY edge leave their cells nodata (LAStools ``-kill``,
            PDAL ``max_triangle_edge_length``). None (the default here) keeps them all;
            ``"auto"`` (the pipeline's and CLI's default) is :meth:`auto_max_edge`.
        nodata : float
            Value of cells with no data: outside the hull, in a removed triangle, flat
            ``aspect`` cells (as gdaldem), and Horn cells whose 3x3 window is incomplete.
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
        method : {"linear", "nearest", "natural", "laplace", "idw"}
            How a cell centre's elevation is interpolated (:meth:`interpolate`; IDW with
            ``idw_power``, ``idw_radius``, ``idw_k``), also the elevation Horn's method
            differentiates (``slope_method="tin"`` takes the facet's gradient). The cells
            are the linear TIN's: inside the hull, in triangles ``max_edge`` keeps.

        Slope, aspect and hillshade of a TIN whose CRS is geographic (XY in degrees) raise
        :class:`tin.errors.UnitsError` (reproject the points first: ``crs_out`` of the
        readers). Cell centres exactly on an edge shared by two triangles belong to the one on their
        +x side (above, for a horizontal edge); centres on the hull boundary are inside.
        The scan runs on numba's threads (``numba.set_num_threads``, ``NUMBA_NUM_THREADS``),
        in bands of rows; the result does not depend on the number of threads.
        """
        nodata = real_number("nodata", nodata, allow_nan=True)
        idw = (idw_power, idw_radius, idw_k)
        options = self._band_options(
            band, slope_method, units, azimuth, altitude, z_factor, method, idw
        )
        xres, yres = self._resolution(resolution)
        grid = self._grid_bounds(bounds, xres, yres)
        nrows, ncols = _grid_shape(grid, xres, yres, band)
        limit = self._max_edge_limit(max_edge)
        data, _, _ = self._cells(grid, xres, yres, (0, 0, nrows, ncols), options, limit)
        data = np.where(np.isnan(data), nodata, data)
        transform = Affine(xres, 0.0, grid.left, 0.0, -yres, grid.top)
        return Raster(
            data, transform, crs=self.crs, nodata=nodata, band=band, units=_band_unit(options)
        )

    def write_raster(
        self,
        path: str | os.PathLike[str],
        resolution: float | tuple[float, float],
        *,
        bounds: tuple[float, float, float, float] | None = None,
        band: str = "elevation",
        max_edge: float | str | None = None,
        nodata: float = np.nan,
        dtype: str = "float32",
        cog: bool = False,
        overwrite: bool = False,
        slope_method: str = "tin",
        units: str = "degrees",
        azimuth: float = 315.0,
        altitude: float = 45.0,
        z_factor: float = 1.0,
        method: str = "linear",
        idw_power: float = IDW_DEFAULTS[0],
        idw_radius: float | None = IDW_DEFAULTS[1],
        idw_k: int | None = IDW_DEFAULTS[2],
        progress: Callable[[int, int], None] | None = None,
    ) -> Path:
        """Rasterize the TIN straight into a GeoTIFF, block of rows by block of rows.

        The file is the one ``self.rasterize(resolution, ...).to_geotiff(path, dtype,
        cog=cog, overwrite=overwrite)`` writes (the same cells, bit for bit, Horn's 3x3
        windows across block edges included; the statistics may differ in the last
        digits, as they are summed per block), but memory stays near 64 MiB of cells
        plus GDAL's block cache whatever the grid size, so a raster larger than memory
        can be written. Options are those of :meth:`rasterize`; ``dtype``, ``cog`` and
        ``overwrite`` those of :meth:`tin.Raster.to_geotiff`. ``progress(rows_done,
        rows)`` is called after each block. The file appears only when complete (see
        :class:`tin.io.geotiff.GeoTiffWriter`). Returns the path written.
        """
        from tin.io.geotiff import GeoTiffWriter

        nodata = real_number("nodata", nodata, allow_nan=True)
        idw = (idw_power, idw_radius, idw_k)
        options = self._band_options(
            band, slope_method, units, azimuth, altitude, z_factor, method, idw
        )
        xres, yres = self._resolution(resolution)
        grid = self._grid_bounds(bounds, xres, yres)
        limit = self._max_edge_limit(max_edge)  # a bad one fails before the file exists
        nrows, ncols, windows = _file_blocks(grid, xres, yres, band)
        with GeoTiffWriter(
            path,
            width=ncols,
            height=nrows,
            transform=Affine(xres, 0.0, grid.left, 0.0, -yres, grid.top),
            crs=self.crs,
            dtype=dtype,
            nodata=nodata,
            band=band,
            units=_band_unit(options),
            cog=cog,
            overwrite=overwrite,
        ) as writer:
            for window in windows:
                data, _, _ = self._cells(grid, xres, yres, window, options, limit)
                writer.write(window[0], window[1], data)
                if progress is not None and window[1] + window[3] == ncols:
                    progress(window[0] + window[2], nrows)
        return writer.path

    def _band_options(
        self,
        band: str,
        slope_method: str,
        units: str,
        azimuth: float,
        altitude: float,
        z_factor: float,
        method: str,
        idw: tuple[float, float | None, int | None],
    ) -> BandOptions:
        """The raster options, checked, and a band this TIN's CRS can give (UnitsError
        for a slope, aspect or hillshade in degrees)."""
        options = BandOptions.checked(
            band, slope_method, units, azimuth, altitude, z_factor, method, idw
        )
        self._require_projected(band)
        return options

    def _cells(
        self,
        grid: Bounds,
        xres: float,
        yres: float,
        window: tuple[int, int, int, int],
        options: BandOptions,
        max_edge: float | None,
    ) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int, int]]:
        """The band on ``window = (row_off, col_off, rows, cols)`` of the grid (NaN for no
        data), the owner of every scanned cell (see :mod:`tin.surface._scan`: ``-1`` none,
        ``-2 - t`` triangle ``t`` removed by ``max_edge``) and the scanned window: the
        window itself, or for Horn's method the window and a ring of one cell around it,
        clipped to the grid. The values are bit-identical to those cells of the whole grid.
        """
        row_off, col_off, rows, cols = window
        if options.band in POINT_BANDS:
            return self._binned(grid, xres, yres, window, options.band)
        if options.band != "elevation" and options.slope_method == "horn":
            nrows, ncols = _cell_counts(grid, xres, yres)
            r0, c0 = max(row_off - 1, 0), max(col_off - 1, 0)
            r1, c1 = min(row_off + rows + 1, nrows), min(col_off + cols + 1, ncols)
            scanned = (r0, c0, r1 - r0, c1 - c0)
        else:
            scanned = window
        owner, elevation = self._scan(grid, xres, yres, scanned, self._keep(max_edge))
        if options.method != "linear":
            elevation = self._interpolated_cells(
                grid, xres, yres, scanned, owner, elevation, options
            )
        if options.band == "elevation":
            return elevation, owner, scanned
        gx, gy = self._cell_gradients(options.slope_method, owner, elevation, xres, yres)
        data = options.from_gradient(gx, gy)
        inner = data[row_off - scanned[0] :, col_off - scanned[1] :][:rows, :cols]
        return np.ascontiguousarray(inner), owner, scanned

    def _binned(
        self, grid: Bounds, xres: float, yres: float, window: tuple[int, int, int, int], band: str
    ) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int, int]]:
        """A point band on a window, as :meth:`_cells` returns it: the statistic of the
        input rows (duplicates included) in each cell (see :func:`point_band_cells`), no
        owner (-1) and the window itself."""
        points = self.triangulation.points
        data = point_band_cells(points, self._input_z, grid, xres, yres, window, band)
        return data, np.full(data.shape, -1, dtype=np.int32), window

    def _interpolated_cells(
        self,
        grid: Bounds,
        xres: float,
        yres: float,
        window: tuple[int, int, int, int],
        owner: np.ndarray,
        linear: np.ndarray,
        options: BandOptions,
    ) -> np.ndarray:
        """The elevation of a scanned window by ``method`` (not linear), on the cells the
        scan gave a triangle; ``linear`` is the scan's elevation (z units)."""
        method = options.method
        if method in ("natural", "laplace"):
            from tin.analysis.natural import natural_cells

            s = self._xy_scale
            local = (
                (grid.left - self.origin[0]) * s,
                (grid.top - self.origin[1]) * s,
                xres * s,
                yres * s,
                window[0],
                window[1],
            )
            return natural_cells(self, method, owner, linear, local)
        rows, cols = np.nonzero(owner >= 0)
        out = np.full(owner.shape, np.nan)
        cx = grid.left + (cols + window[1] + 0.5) * xres
        cy = grid.top - (rows + window[0] + 0.5) * yres
        if method == "idw":
            out[rows, cols] = self._idw_at(cx, cy, options.idw)
        else:
            out[rows, cols] = self.interpolate(cx, cy, method)
        return out

    def _cell_gradients(
        self, slope_method: str, owner: np.ndarray, elevation: np.ndarray, xres: float, yres: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Gradient per cell: the facet's under the centre (``"tin"``) or Horn's 3x3."""
        if slope_method == "horn":
            return terrain.horn_gradient(elevation, xres, yres)
        fgx, fgy = self._gradients()
        has = owner >= 0  # -1: no triangle; -2 - t: triangle t removed by max_edge
        at = np.where(has, owner, 0)
        return np.where(has, fgx[at], np.nan), np.where(has, fgy[at], np.nan)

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
        return grid_bounds(bounds, self.vertices[:, :2], xres, yres)

    def auto_max_edge(self) -> float | None:
        """The length ``max_edge="auto"`` stands for (CRS units): 10 times the mean point
        spacing ``sqrt(hull area / points)``, points counting merged duplicates (see
        :func:`tin.surface.options.auto_max_edge`)."""
        from tin.surface.options import auto_max_edge

        return auto_max_edge(self.n_vertices + self.duplicates_merged, self.area.planimetric)

    def _max_edge_limit(self, max_edge: float | str | None) -> float | None:
        """``max_edge`` checked, as a length (``"auto"`` resolved) or None for no limit."""
        if isinstance(max_edge, str) and max_edge == "auto":
            return self.auto_max_edge()
        return None if max_edge is None else real_number("max_edge", max_edge, positive=True)

    def _keep(self, max_edge: float | str | None) -> np.ndarray:
        limit = self._max_edge_limit(max_edge)
        if limit is None:
            return np.ones(self.n_triangles, dtype=bool)
        return self.edge_lengths().max(axis=1) <= limit

    def _scan(
        self,
        grid: Bounds,
        xres: float,
        yres: float,
        window: tuple[int, int, int, int],
        keep: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Triangle owning each cell centre of ``window = (row_off, col_off, rows, cols)``
        (-1 for none, ``-2 - t`` if removed) and the elevation there (NaN for none)."""
        row_off, col_off, nrows, ncols = window
        owner = np.full((nrows, ncols), -1, dtype=np.int32)
        elevation = np.full((nrows, ncols), np.nan)
        threads = numba.get_num_threads()

        def run(r0: int, r1: int) -> None:  # bands of rows of about 0.1 s: Ctrl-C is answered
            _scan.scan_window(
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
                row_off + r0,
                col_off,
                owner[r0:r1],
                elevation[r0:r1],
                max(1, min(threads, r1 - r0)),
            )

        # each band tests every triangle's box: slices of 0.3 s keep that share small
        in_slices(nrows, run, first=max(1, 2**18 // max(ncols, 1)), seconds=0.3)
        if self._z_scale != 1.0:
            elevation /= self._z_scale
        return owner, elevation

    # ------------------------------------------------------------------ analysis
    def contours(
        self,
        interval: float | None = None,
        base: float = 0.0,
        levels: ArrayLike | None = None,
        *,
        max_edge: float | None = None,
    ) -> Contours:
        """Contour lines cut exactly from the facets, every ``interval`` from ``base`` (z
        units) or at the given ``levels``; see :mod:`tin.analysis.contours`.

        Each line vertex lies on a TIN edge at the exact height; lines are closed where
        they close and open at the hull or at triangles left out by ``max_edge`` (CRS
        units, as in :meth:`rasterize`). A vertex exactly on a level counts as slightly
        above it, so nothing is duplicated or lost there.
        """
        from tin.analysis.contours import contour_lines

        return contour_lines(self, interval, base, levels, max_edge)

    def voronoi(self, bounds: tuple[float, float, float, float] | None = None) -> VoronoiDiagram:
        """The Voronoi cells of the TIN's vertices (``sites`` are rows of
        :attr:`vertices`), clipped to ``bounds``; see :meth:`tin.Triangulation.voronoi`."""
        from tin.analysis.voronoi import voronoi_cells

        sites = np.arange(self.n_vertices)
        return voronoi_cells(self._xy, self.triangles, self.neighbors, sites, bounds)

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

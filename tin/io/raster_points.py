"""GeoTIFF (any rasterio raster) DEM to points at cell centres, nodata skipped.

Use it to re-triangulate a raster DEM, or to convert it to a mesh. The raster must be
georeferenced: a file without a CRS is refused unless ``crs`` is given, and a file
without a geotransform is always refused (its "coordinates" would be pixel indices).
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from tin._checks import available_memory, format_bytes
from tin.crs import as_crs
from tin.errors import ReadError, TinWarning
from tin.io.points import (
    PointCloud,
    ReadStats,
    SourceGrid,
    check_window,
    crop_and_scale,
    reproject_xy,
    require_input_file,
)
from tin.progress import ProgressCallback
from tin.raster.blocks import BandBlock, band_blocks
from tin.units import linear_unit, units_of

__all__ = ["read_raster_points", "RASTER_SUFFIXES"]

RASTER_SUFFIXES = (".tif", ".tiff", ".vrt", ".img")


def _band_unit(src: Any, band_index: int) -> tuple[str, float | None, str] | None:
    unit = linear_unit(src.units[band_index - 1] or "") if src.units else None
    if unit is None:
        return None
    return unit[0], unit[1], "raster band"


def read_raster_points(
    path: str | os.PathLike[str],
    *,
    band_index: int = 1,
    crs: Any = None,
    z_factor: float = 1.0,
    bbox: tuple[float, float, float, float] | None = None,
    z_range: tuple[float, float] | None = None,
    progress: ProgressCallback | None = None,
    crs_out: Any = None,
) -> PointCloud:
    """One point per valid cell of band ``band_index`` (1-based): x, y at the cell centre,
    z the cell value.

    Cells equal to the band's nodata value, masked cells and NaN cells are skipped.
    Reading goes window by window (memory: the points plus one window of the band), and
    skips the never-written blocks of a sparse GeoTIFF. ``bbox`` and ``z_range`` filter in
    file units (before ``z_factor``). ``crs`` assigns a CRS to a file that has none (or
    replaces it). A :class:`ReadError` gives the count and the bytes when the valid cells
    are more points than memory can hold. ``crs_out`` reprojects XY to it (Z kept, see
    :func:`tin.io.points.reproject_xy`).
    """
    import rasterio
    from rasterio.errors import RasterioIOError

    path = Path(path)
    check_window(bbox, z_range)
    require_input_file(path)
    try:
        src = rasterio.open(path)
    except RasterioIOError as exc:
        raise ReadError(path, f"not a readable raster ({_first_line(exc)})") from None
    with src:
        if not 1 <= band_index <= src.count:
            raise ReadError(
                path, f"band {band_index} does not exist (the file has {src.count} band(s))"
            )
        if src.transform.is_identity and not src.gcps[0]:
            raise ReadError(
                path, "has no geotransform (it is not georeferenced), so cell positions are unknown"
            )
        the_crs = _raster_crs(src, crs, path)
        try:
            xyz = _cell_points(src, band_index, progress, path)
        except rasterio.errors.RasterioError as exc:
            raise ReadError(path, f"corrupt raster data ({_first_line(exc)})") from None
        vertical = _band_unit(src, band_index)
        width, height = src.width, src.height
        grid = _source_grid(src.transform, width, height, bbox) if crs_out is None else None
    stats = ReadStats(points_in_file=height * width)
    stats.removed["nodata cells"] = height * width - xyz.shape[0]
    xyz = crop_and_scale(xyz, stats, bbox=bbox, z_range=z_range, z_factor=z_factor, path=path)
    stats.notes.append(f"raster {width} x {height} cells, band {band_index}")
    xyz, the_crs, vertical = reproject_xy(xyz, the_crs, crs_out, path, stats, vertical)
    units = units_of(the_crs, vertical=vertical, z_factor=z_factor)
    problem = units.mismatch()
    if problem:
        warnings.warn(f"{path}: {problem}", TinWarning, stacklevel=2)
    return PointCloud(xyz=xyz, crs=the_crs, units=units, source=str(path), stats=stats, grid=grid)


def _source_grid(
    t: Any, width: int, height: int, bbox: tuple[float, float, float, float] | None
) -> SourceGrid | None:
    """The raster's grid (affine transform ``t``), cut to the cells whose centres are in
    ``bbox`` (xmin, ymin, xmax, ymax) if given; None for a rotated or south-up grid, or
    when no cell centre is in ``bbox``."""
    if not (t.b == 0.0 and t.d == 0.0 and t.a > 0.0 and t.e < 0.0):
        return None
    xres, yres = float(t.a), float(-t.e)
    col0, row0, col1, row1 = 0, 0, width, height
    if bbox is not None:
        xmin, ymin, xmax, ymax = bbox
        col0 = max(col0, math.ceil((xmin - t.c) / xres - 0.5))
        col1 = min(col1, math.floor((xmax - t.c) / xres - 0.5) + 1)
        row0 = max(row0, math.ceil((t.f - ymax) / yres - 0.5))
        row1 = min(row1, math.floor((t.f - ymin) / yres - 0.5) + 1)
        if col1 <= col0 or row1 <= row0:
            return None
    return SourceGrid(
        left=float(t.c) + col0 * xres,
        top=float(t.f) - row0 * yres,
        xres=xres,
        yres=yres,
        width=col1 - col0,
        height=row1 - row0,
    )


def _first_line(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _raster_crs(src: Any, crs: Any, path: Path) -> Any:
    """The ``crs`` option if given, else the file's CRS; a file without one is refused."""
    if crs is not None:
        return as_crs(crs)
    if src.crs is not None:
        return as_crs(src.crs.to_wkt())
    raise ReadError(
        path,
        "has no CRS; set the crs option (for example crs = "
        '"EPSG:32610") to say what the coordinates are',
    )


_KEEP_IN_ONE_PASS = 256 * 2**20  # bytes of points gathered before switching to two passes


def _cell_points(
    src: Any, band_index: int, progress: ProgressCallback | None, path: Path
) -> np.ndarray:
    """``(n, 3)`` cell centres and values of the valid cells, read window by window.

    Points are gathered as they are read while they take less than 256 MiB; beyond that
    the first pass only counts the valid cells, the array of points is allocated once
    (a :class:`ReadError` with the count and the bytes if it cannot be) and a second pass
    fills it, so memory holds the points plus one window, never the whole band.
    """
    total = src.height * src.width
    parts: list[np.ndarray] | None = []
    count = cells = 0
    for block in band_blocks(src, band_index):
        count += block.n_valid
        if parts is not None:
            if 24 * count <= _KEEP_IN_ONE_PASS:
                parts.append(_block_points(src.transform, block))
            else:
                parts = None  # too many to gather twice over: count now, fill in pass 2
        cells += block.cells
        if progress:
            progress(cells, total)
    if parts is not None:
        return np.concatenate(parts) if parts else np.zeros((0, 3))
    xyz = _allocate_points(count, path)
    filled = cells = 0
    for block in band_blocks(src, band_index):
        if block.n_valid:
            points = _block_points(src.transform, block)
            xyz[filled : filled + len(points)] = points
            filled += len(points)
        cells += block.cells
        if progress:
            progress(total + cells, 2 * total)
    return xyz


def _allocate_points(count: int, path: Path) -> np.ndarray:
    """An empty ``(count, 3)`` float64 array, or a :class:`ReadError` giving the count and
    the bytes when memory cannot hold it (checked against the memory available first: an
    allocation the system grants lazily could otherwise end in the process being killed)."""
    needed = 24 * count
    available = available_memory()
    problem = None
    if available is not None and needed > available:
        problem = f"only {format_bytes(available)} of memory is available"
    else:
        try:
            return np.empty((count, 3), dtype=np.float64)
        except MemoryError:
            problem = "more memory than can be allocated"
    raise ReadError(
        path,
        f"{count:,} valid cells: their points (x, y, z as float64) need {needed:,} bytes "
        f"({format_bytes(needed)}), {problem}; read a smaller raster or band",
    )


def _block_points(t: Any, block: BandBlock) -> np.ndarray:
    """``(n, 3)`` cell centres (affine transform ``t``) and values of a block's valid cells."""
    if block.valid is None or block.values is None:
        return np.zeros((0, 3))
    r, c = np.nonzero(block.valid)
    rr = r.astype(np.float64) + block.row0 + 0.5
    cc = c.astype(np.float64) + block.col0 + 0.5
    x = t.a * cc + t.b * rr + t.c
    y = t.d * cc + t.e * rr + t.f
    return np.column_stack([x, y, block.values[r, c]])

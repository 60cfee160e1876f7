"""GeoTIFF and VRT output, written window by window: the one code path of tin's rasters.

:class:`GeoTiffWriter` writes a single-band, tiled, deflate-compressed GeoTIFF (or, with
``cog=True``, a Cloud Optimized GeoTIFF) from windows of values given in any order, so a
raster larger than memory can be written a block of rows at a time. Memory stays in
proportion to the largest window written, plus GDAL's block cache, which the writer
bounds to two rows of tiles (at least 64 MiB) while it is open.

Conventions
-----------
* Windows are ``(row_off, col_off)`` plus the shape of the values, rows from the top.
* Values are floats; NaN marks cells without data and is written as ``nodata``. Integer
  sample types get the values rounded to the nearest integer.
* Every cell should be written once: band statistics are accumulated window by window.
  Cells never written hold ``nodata``.
* The file appears only when complete: it is written to a temporary file in the target's
  folder and renamed over the target by :meth:`GeoTiffWriter.close` (see
  :func:`tin._files.atomic_output`: symbolic links are written through, read-only files
  are refused unless ``overwrite``). An exception (Ctrl-C included) inside the ``with``
  block removes the temporary file and leaves any earlier output untouched.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any
from xml.sax.saxutils import escape

import numpy as np

from tin._checks import real_number
from tin._files import atomic_output, link_target
from tin.crs import as_crs, to_rasterio

if TYPE_CHECKING:
    from affine import Affine
    from numpy.typing import ArrayLike, DTypeLike

__all__ = [
    "GEOTIFF_DTYPES",
    "GEOTIFF_SUFFIXES",
    "TILE",
    "BandStatistics",
    "GeoTiffWriter",
    "bigtiff_option",
    "geotiff_dtype",
    "write_vrt",
]

TILE = 256  # GeoTIFF tile size (a multiple of 16, as the format requires)
GEOTIFF_SUFFIXES = (".tif", ".tiff")
# Sample types of GeoTIFF outputs: those every GeoTIFF reader handles (no float16).
GEOTIFF_DTYPES = ("float32", "float64", "int16", "int32", "uint8", "uint16", "uint32")


def geotiff_dtype(dtype: DTypeLike) -> np.dtype:
    """``dtype`` as a numpy dtype, if it is one of :data:`GEOTIFF_DTYPES`."""
    try:
        resolved = np.dtype(dtype)
    except TypeError:
        resolved = None
    if resolved is None or resolved.name not in GEOTIFF_DTYPES:
        raise ValueError(f"dtype must be one of {GEOTIFF_DTYPES}, got {dtype!r}")
    return resolved


_CLASSIC_TIFF_LIMIT = 2**32  # bytes a classic TIFF can address (32-bit offsets)
_TIFF_HEADROOM = 2**20  # header, tags and metadata, beyond the tiles and their tables
# GDAL deflates blocks on this many threads: each block is compressed alone and written
# in order, so the file has the same bytes as with one (a 2000 x 1500 COG copy: 1.23-1.47
# s on one thread, 0.90-0.97 s on two)
_DEFLATE_THREADS = "ALL_CPUS"
_COG_OVERVIEW_SHARE = 1 / 3  # overviews (each level a quarter of the one above) add <= 1/3


def bigtiff_option(width: int, height: int, dtype: DTypeLike, *, cog: bool = False) -> str:
    """GDAL's ``BIGTIFF`` creation option for a ``width`` x ``height`` band of ``dtype``.

    ``"YES"`` when the *uncompressed* size (the samples, their tile offset and size
    tables, the overviews of a COG, and 1 MiB of headroom) needs more than the 4 GiB that
    classic TIFF offsets address: compression usually shrinks elevation grids, but not
    always (noise, or float64), and a classic TIFF cannot grow past the limit once
    started. ``"IF_SAFER"`` otherwise (GDAL's own guess, which never applies here).
    """
    samples = float(width) * float(height) * np.dtype(dtype).itemsize
    tiles = math.ceil(width / TILE) * math.ceil(height / TILE)
    size = samples * (1 + _COG_OVERVIEW_SHARE if cog else 1) + 16.0 * tiles + _TIFF_HEADROOM
    return "YES" if size > _CLASSIC_TIFF_LIMIT else "IF_SAFER"


def small_overview_count(width: int, height: int, block: int) -> int:
    """Overview levels to ask GDAL's COG driver for when the raster fits in one block (it
    makes none then): halvings until the longest side is 64 cells or less, at least one
    for a raster of 2 cells or more; 0 (GDAL's own choice) for larger rasters."""
    side = max(width, height)
    if side > block or side < 2:
        return 0
    levels = 0
    while side > 64 or levels == 0:
        side = (side + 1) // 2
        levels += 1
        if side < 2:
            break
    return levels


@dataclass
class BandStatistics:
    """Running statistics of the valid cells written so far (Chan et al.'s pairwise
    update of the mean and the sum of squared deviations, so they are stable in any
    window order). ``stddev`` is the population standard deviation, as GDAL's."""

    count: int = 0
    mean: float = 0.0
    squares: float = 0.0  # sum of squared deviations from the mean
    minimum: float = math.inf
    maximum: float = -math.inf

    def add(self, values: np.ndarray) -> None:
        """Include ``values`` (a 1-D float64 array of valid cells)."""
        n = int(values.size)
        if n == 0:
            return
        mean = float(values.mean())
        squares = float(np.square(values - mean).sum())
        total = self.count + n
        delta = mean - self.mean
        self.mean += delta * n / total
        self.squares += squares + delta * delta * self.count * n / total
        self.count = total
        self.minimum = min(self.minimum, float(values.min()))
        self.maximum = max(self.maximum, float(values.max()))

    @property
    def stddev(self) -> float:
        return math.sqrt(self.squares / self.count) if self.count else math.nan

    def tags(self, cells: int) -> dict[str, str]:
        """GDAL's ``STATISTICS_*`` band metadata for a band of ``cells`` cells (only the
        valid percentage when no cell is valid)."""
        share = 100.0 * self.count / cells if cells else 0.0
        tags = {"STATISTICS_VALID_PERCENT": repr(share)}
        if self.count:
            tags.update(
                STATISTICS_MINIMUM=repr(self.minimum),
                STATISTICS_MAXIMUM=repr(self.maximum),
                STATISTICS_MEAN=repr(self.mean),
                STATISTICS_STDDEV=repr(self.stddev),
            )
        return tags


def _check_float_range(values: np.ndarray, dtype: np.dtype) -> None:
    """Refuse values that ``dtype`` would turn into infinity."""
    biggest = float(np.finfo(dtype).max)
    finite = values[np.isfinite(values)]
    if finite.size and float(np.abs(finite).max()) > biggest:
        raise ValueError(
            f"values span [{finite.min():.6g}, {finite.max():.6g}], beyond the largest "
            f"{dtype} ({biggest:.6g}); write them with dtype='float64'"
        )


def _check_nodata(fill: float, dtype: np.dtype) -> None:
    """Refuse a nodata value that ``dtype`` cannot hold."""
    if dtype.kind == "f":
        if math.isfinite(fill) and abs(fill) > float(np.finfo(dtype).max):
            raise ValueError(f"nodata {fill!r} does not fit in {dtype}; choose another")
        return
    if math.isnan(fill):
        raise ValueError(
            f"nodata is NaN, which {dtype} cannot hold; pass to_geotiff("
            f"..., nodata=<an integer value>)"
        )
    if fill != np.rint(fill):
        raise ValueError(f"nodata {fill} is not an integer, so {dtype} cannot hold it")


def _as_integers(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """``values`` rounded to the nearest integer, after checking they fit in ``dtype``."""
    info = np.iinfo(dtype)
    rounded = np.rint(values)
    if rounded.size and (rounded.min() < info.min or rounded.max() > info.max):
        raise ValueError(
            f"values span [{rounded.min()}, {rounded.max()}], outside the "
            f"range of {dtype} [{info.min}, {info.max}]"
        )
    return rounded


_CACHE_FLOOR = 64 * 2**20  # bytes of GDAL block cache while writing, at least


@contextlib.contextmanager
def _bounded_cache(width: int, block: int, dtype: np.dtype) -> Iterator[None]:
    """Bound GDAL's block cache to two rows of tiles (at least 64 MiB) meanwhile, then
    put the previous size back. GDAL keeps written tiles in its cache until it is full,
    and its default size is 5% of the RAM: unbounded, a 1 GB raster would stay in
    memory until closed. The cache is process-wide (a reader in another thread shares
    the bound); it is only ever lowered."""
    from rasterio.env import get_gdal_config, set_gdal_config

    previous = get_gdal_config("GDAL_CACHEMAX")
    wanted = int(max(_CACHE_FLOOR, 2 * float(block) * width * dtype.itemsize))
    if isinstance(previous, int) and previous <= wanted:
        yield
        return
    set_gdal_config("GDAL_CACHEMAX", wanted)
    try:
        yield
    finally:
        set_gdal_config("GDAL_CACHEMAX", previous)


class GeoTiffWriter:
    """A single-band GeoTIFF written window by window; use it as a context manager.

    Parameters
    ----------
    path : str or path-like
        Output file (see the module notes for the temporary file, links and read-only
        files).
    width, height : int
        Grid size in cells.
    transform : affine.Affine
        Corner-based, north-up transform (see :mod:`tin.raster`).
    crs : pyproj.CRS, anything :func:`tin.crs.as_crs` takes, or None
    dtype : numpy dtype name
        Sample type, one of :data:`tin.raster.GEOTIFF_DTYPES`.
    nodata : float
        Value of cells without data (NaN by default; integer types need an integer).
    band : str, optional
        Band description (``"elevation"``, ``"slope"``...).
    units : str, optional
        Band unit type (``"metre"``, ``"degree"``...).
    cog : bool
        Write a Cloud Optimized GeoTIFF (GDAL's COG driver, with overviews: averaged for
        float bands, nearest for integer ones).
    overwrite : bool
        Replace ``path`` even if it is read-only.
    block : int
        Tile width and height in cells, a multiple of 16.

    The file has band statistics (``STATISTICS_MINIMUM``, ``_MAXIMUM``, ``_MEAN``,
    ``_STDDEV``, ``_VALID_PERCENT``) of the values as stored, valid cells only.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        width: int,
        height: int,
        transform: Affine,
        crs: Any = None,
        dtype: DTypeLike = "float32",
        nodata: float = math.nan,
        band: str | None = None,
        units: str | None = None,
        cog: bool = False,
        overwrite: bool = False,
        block: int = TILE,
    ) -> None:
        self.dtype = geotiff_dtype(dtype)
        self.nodata = real_number("nodata", nodata, allow_nan=True)
        _check_nodata(self.nodata, self.dtype)
        if int(width) < 1 or int(height) < 1:
            raise ValueError(f"a GeoTIFF needs at least one cell, got {width} x {height}")
        if int(block) < 16 or int(block) % 16:
            raise ValueError(f"block must be a positive multiple of 16, got {block!r}")
        self.width, self.height, self.block = int(width), int(height), int(block)
        self.path, self.cog = Path(path), bool(cog)
        self.statistics = BandStatistics()
        self._band, self._units = band, units
        self._stack = contextlib.ExitStack()
        self._tmp = self._stack.enter_context(atomic_output(self.path, overwrite=overwrite))
        self._stack.enter_context(_bounded_cache(self.width, self.block, self.dtype))
        # ".x.tif.<hex>.tmp.tif" -> ".x.tif.<hex>.gtiff.tmp" (removed with it on failure)
        self._tiff = self._tmp.with_name(self._tmp.name.rsplit(".tmp", 1)[0] + ".gtiff.tmp")
        self._dataset: Any = None
        try:
            self._open(transform, crs)
        except BaseException as exc:
            self._abort(exc)
            raise

    def _open(self, transform: Affine, crs: Any) -> None:
        import rasterio

        profile = {
            "driver": "GTiff",
            "width": self.width,
            "height": self.height,
            "count": 1,
            "dtype": self.dtype.name,
            "crs": to_rasterio(as_crs(crs)),
            "transform": transform,
            "nodata": self.nodata,
            "tiled": True,
            "blockxsize": self.block,
            "blockysize": self.block,
            "compress": "deflate",
            "predictor": 3 if self.dtype.kind == "f" else 2,
            "BIGTIFF": bigtiff_option(self.width, self.height, self.dtype),
            "NUM_THREADS": _DEFLATE_THREADS,
        }
        if self.cog:
            profile["zlevel"] = 1  # an intermediate file: compress it fast
        self._dataset = rasterio.open(self._tiff if self.cog else self._tmp, "w", **profile)

    # ------------------------------------------------------------------ writing
    def write(self, row_off: int, col_off: int, values: ArrayLike) -> None:
        """Write ``values`` (2-D, floats, NaN for no data) with their top-left cell at
        row ``row_off``, column ``col_off`` of the grid."""
        from rasterio.windows import Window

        if self._dataset is None:
            raise ValueError(f"{self.path}: the writer is closed")
        block = np.asarray(values, dtype=np.float64)
        if block.ndim != 2:
            raise ValueError(f"values must be 2-D, got shape {block.shape}")
        rows, cols = block.shape
        if not (
            0 <= row_off
            and 0 <= col_off
            and row_off + rows <= self.height
            and col_off + cols <= self.width
        ):
            raise ValueError(
                f"window of {rows} x {cols} cells at row {row_off}, column {col_off} is "
                f"outside the {self.height} x {self.width} grid"
            )
        stored = self._stored(block)
        self._dataset.write(stored, 1, window=Window(col_off, row_off, cols, rows))
        as_read = stored.astype(np.float64)
        valid = ~np.isnan(as_read) if math.isnan(self.nodata) else as_read != self.nodata
        self.statistics.add(as_read[valid])

    def _stored(self, block: np.ndarray) -> np.ndarray:
        """The values as the file stores them: nodata for NaN, checked, cast."""
        if self.dtype.kind == "f":
            _check_float_range(block, self.dtype)
            filled = np.where(np.isnan(block), self.nodata, block)
        else:
            filled = _as_integers(np.where(np.isnan(block), self.nodata, block), self.dtype)
        return filled.astype(self.dtype)

    # ------------------------------------------------------------------ finishing
    def close(self) -> Path:
        """Finish the file (statistics, description, unit; the COG copy) and rename it
        into place. Returns the path written."""
        if self._dataset is None:
            return self.path
        try:
            self._finish()
        except BaseException as exc:
            self._abort(exc)
            raise
        self._stack.close()  # os.replace(temporary, target)
        return self.path

    def _finish(self) -> None:
        dataset, self._dataset = self._dataset, None
        with dataset:
            dataset.update_tags(1, **self.statistics.tags(self.width * self.height))
            if self._band is not None:
                dataset.set_band_description(1, self._band)
            if self._units is not None:
                dataset.set_band_unit(1, self._units)
        if self.cog:
            self._copy_to_cog()

    def _copy_to_cog(self) -> None:
        import rasterio.shutil

        extra = {}
        small = small_overview_count(self.width, self.height, self.block)
        if small:  # GDAL makes none for a raster within one block; GIS users expect them
            extra["OVERVIEW_COUNT"] = small
        rasterio.shutil.copy(
            self._tiff,
            self._tmp,
            driver="COG",
            BLOCKSIZE=self.block,
            COMPRESS="DEFLATE",
            PREDICTOR="YES",
            RESAMPLING="AVERAGE" if self.dtype.kind == "f" else "NEAREST",
            OVERVIEWS="AUTO",
            BIGTIFF=bigtiff_option(self.width, self.height, self.dtype, cog=True),
            NUM_THREADS=_DEFLATE_THREADS,
            **extra,
        )
        self._remove(self._tiff)

    def _abort(self, exc: BaseException) -> None:
        """Drop the temporary files after ``exc``; the target is left as it was."""
        dataset, self._dataset = self._dataset, None
        if dataset is not None:
            with contextlib.suppress(Exception):
                dataset.close()
        self._remove(self._tiff)
        with contextlib.suppress(BaseException):  # atomic_output re-raises exc: drop it
            self._stack.__exit__(type(exc), exc, exc.__traceback__)

    @staticmethod
    def _remove(path: Path) -> None:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()

    def __enter__(self) -> GeoTiffWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if exc is None:
            self.close()
        elif self._dataset is not None or self._tmp.exists():
            self._abort(exc)


# ---------------------------------------------------------------------------- VRT
_GDAL_TYPES = {
    "uint8": "Byte",
    "int16": "Int16",
    "uint16": "UInt16",
    "int32": "Int32",
    "uint32": "UInt32",
    "float32": "Float32",
    "float64": "Float64",
}


def write_vrt(
    path: str | os.PathLike[str],
    tiles: Sequence[tuple[str | os.PathLike[str], int, int, int, int]],
    *,
    width: int,
    height: int,
    transform: Affine,
    crs: Any = None,
    dtype: DTypeLike = "float32",
    nodata: float = math.nan,
    band: str | None = None,
    units: str | None = None,
    overwrite: bool = False,
) -> Path:
    """Write a GDAL VRT mosaic of single-band GeoTIFF tiles that share one grid.

    ``tiles`` holds ``(tif_path, row_off, col_off, rows, cols)`` per tile: where its
    ``rows`` x ``cols`` cells sit in the ``height`` x ``width`` grid of ``transform``.
    Tile paths are written relative to the VRT's folder (absolute when on another drive).
    Cells no tile covers read as ``nodata``. Written atomically, like a GeoTIFF.
    """
    dtype = geotiff_dtype(dtype)
    nodata = real_number("nodata", nodata, allow_nan=True)
    target = link_target(Path(path))
    t = transform
    lines = [
        f'<VRTDataset rasterXSize="{int(width)}" rasterYSize="{int(height)}">',
        f"  <GeoTransform>{t.c!r}, {t.a!r}, {t.b!r}, {t.f!r}, {t.d!r}, {t.e!r}</GeoTransform>",
    ]
    crs = as_crs(crs)
    if crs is not None:
        wkt = escape(crs.to_wkt())
        lines.append(f'  <SRS dataAxisToSRSAxisMapping="1,2">{wkt}</SRS>')
    lines.append(f'  <VRTRasterBand dataType="{_GDAL_TYPES[dtype.name]}" band="1">')
    if band is not None:
        lines.append(f"    <Description>{escape(band)}</Description>")
    lines.append(f"    <NoDataValue>{_vrt_number(nodata)}</NoDataValue>")
    if units is not None:
        lines.append(f"    <UnitType>{escape(units)}</UnitType>")
    for tif, row_off, col_off, rows, cols in tiles:
        lines += _vrt_source(Path(tif), target.parent, row_off, col_off, rows, cols)
    lines += ["  </VRTRasterBand>", "</VRTDataset>", ""]
    with atomic_output(path, overwrite=overwrite) as tmp:
        tmp.write_text("\n".join(lines), encoding="utf-8")
    return Path(path)


def _vrt_number(value: float) -> str:
    if math.isnan(value):
        return "nan"
    return repr(int(value)) if value == int(value) else repr(value)


def _vrt_source(
    tif: Path, folder: Path, row_off: int, col_off: int, rows: int, cols: int
) -> list[str]:
    """The ``<SimpleSource>`` lines of one tile."""
    try:
        name, relative = Path(os.path.relpath(tif.absolute(), folder.absolute())).as_posix(), 1
    except ValueError:  # another drive (Windows): no relative path
        name, relative = str(tif.absolute()), 0
    size = f'xSize="{int(cols)}" ySize="{int(rows)}"'
    return [
        "    <SimpleSource>",
        f'      <SourceFilename relativeToVRT="{relative}">{escape(name)}</SourceFilename>',
        "      <SourceBand>1</SourceBand>",
        f'      <SrcRect xOff="0" yOff="0" {size}/>',
        f'      <DstRect xOff="{int(col_off)}" yOff="{int(row_off)}" {size}/>',
        "    </SimpleSource>",
    ]

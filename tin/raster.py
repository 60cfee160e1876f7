"""`Raster`: a north-up grid of values with its georeferencing, and GeoTIFF output.

Conventions
-----------
* ``data[i, j]`` is the value at the *centre* of the cell in row ``i`` (from the top) and
  column ``j`` (from the left): ``(left + (j + 0.5) * xres, top - (i + 0.5) * yres)``.
* ``transform`` is the rasterio/GDAL affine transform mapping ``(col, row)`` of a cell's
  *corner* to ``(x, y)``: ``Affine(xres, 0, left, 0, -yres, top)``.
* ``bounds`` are the outer edges of the grid ``(left, bottom, right, top)``, as in rasterio.
* Cells without a value hold ``nodata`` (NaN by default).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from tin._checks import real_number
from tin._deprecation import warn_renamed
from tin._files import atomic_output
from tin.crs import as_crs, to_rasterio

if TYPE_CHECKING:
    from affine import Affine
    from numpy.typing import ArrayLike, DTypeLike

__all__ = ["Bounds", "Raster"]

_TILE = 256  # GeoTIFF tile size (a multiple of 16, as the format requires)
GEOTIFF_SUFFIXES = (".tif", ".tiff")
# Sample types of GeoTIFF outputs: those every GeoTIFF reader handles (no float16).
GEOTIFF_DTYPES = ("float32", "float64", "int16", "int32", "uint8", "uint16", "uint32")


class Bounds(NamedTuple):
    """Outer edges of a grid, in CRS units."""

    left: float
    bottom: float
    right: float
    top: float


def _geotiff_dtype(dtype: DTypeLike) -> np.dtype:
    """``dtype`` as a numpy dtype, if it is one of :data:`GEOTIFF_DTYPES`."""
    try:
        resolved = np.dtype(dtype)
    except TypeError:
        resolved = None
    if resolved is None or resolved.name not in GEOTIFF_DTYPES:
        raise ValueError(f"dtype must be one of {GEOTIFF_DTYPES}, got {dtype!r}")
    return resolved


class Raster:
    """A single-band, north-up raster.

    Attributes
    ----------
    data : (rows, cols) float64
        Values at cell centres; ``nodata`` where there is none.
    transform : affine.Affine
        Corner-based affine transform (see the module notes).
    crs : pyproj.CRS or None
    nodata : float
        The value marking empty cells (NaN by default).
    band : str
        What the values are (``"elevation"``, ``"slope"``, ...), written as the GeoTIFF band
        description.
    """

    def __init__(
        self,
        data: ArrayLike,
        transform: Affine,
        crs: Any = None,
        nodata: float = np.nan,
        band: str = "elevation",
    ) -> None:
        from affine import Affine

        data = np.asarray(data, dtype=np.float64)
        if data.ndim != 2:
            raise ValueError(f"raster data must be 2-D, got shape {data.shape}")
        if not isinstance(transform, Affine):
            raise TypeError(f"transform must be an affine.Affine, got {type(transform).__name__}")
        if transform.b != 0 or transform.d != 0 or transform.a <= 0 or transform.e >= 0:
            raise ValueError(
                f"transform must be north-up (no rotation, a > 0, e < 0): {transform!r}"
            )
        self.data = data
        self.transform = transform
        self.crs = as_crs(crs)
        self.nodata = float(nodata)
        self.band = str(band)

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.data.shape

    @property
    def res(self) -> tuple[float, float]:
        """Cell width and height ``(xres, yres)``, both positive."""
        return self.transform.a, -self.transform.e

    @property
    def bounds(self) -> Bounds:
        rows, cols = self.shape
        left, top = self.transform.c, self.transform.f
        xres, yres = self.res
        return Bounds(left, top - rows * yres, left + cols * xres, top)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Deprecated spelling of :meth:`cell_centers`."""
        warn_renamed("Raster.cell_centres()", "Raster.cell_centers()")
        return self.cell_centers()

    def cell_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """Center x of each column and center y of each row, as two 1-D arrays."""
        rows, cols = self.shape
        xres, yres = self.res
        x = self.transform.c + (np.arange(cols) + 0.5) * xres
        y = self.transform.f - (np.arange(rows) + 0.5) * yres
        return x, y

    @property
    def valid(self) -> np.ndarray:
        """Boolean mask of the cells that hold a value."""
        if np.isnan(self.nodata):
            return ~np.isnan(self.data)
        return self.data != self.nodata

    # ------------------------------------------------------------------ output
    def to_geotiff(
        self,
        path: str | os.PathLike[str],
        dtype: DTypeLike = "float32",
        *,
        nodata: float | None = None,
        overwrite: bool = False,
    ) -> Path:
        """Write the raster as a tiled, deflate-compressed GeoTIFF with CRS and nodata.

        Parameters
        ----------
        path : str or path-like
            Output file. It is written to a temporary file in the same folder and renamed
            over ``path`` only when complete.
        dtype : numpy dtype name
            Sample type of the file (``"float32"`` by default; ``"float64"`` keeps every
            bit). For integer types values are rounded to the nearest integer, and a
            numeric ``nodata`` is needed.
        nodata : float, optional
            Nodata value to write instead of ``self.nodata``; empty cells get it.
        overwrite : bool
            Replace ``path`` even if it is read-only. A symbolic link is written through
            (the file it points to is replaced; the link stays).

        Returns the path written, as a :class:`pathlib.Path`.
        """
        import rasterio

        dtype = _geotiff_dtype(dtype)
        fill = self.nodata if nodata is None else real_number("nodata", nodata, allow_nan=True)
        values = np.where(self.valid, self.data, fill)
        if dtype.kind in "iu":
            values = self._as_integers(values, fill, dtype)
        else:
            self._check_float_range(values, fill, dtype)
        profile = {
            "driver": "GTiff",
            "width": self.shape[1],
            "height": self.shape[0],
            "count": 1,
            "dtype": dtype.name,
            "crs": to_rasterio(self.crs),
            "transform": self.transform,
            "nodata": fill,
            "tiled": True,
            "blockxsize": _TILE,
            "blockysize": _TILE,
            "compress": "deflate",
            "predictor": 3 if dtype.kind == "f" else 2,
            "BIGTIFF": "IF_SAFER",
        }
        path = Path(path)
        with atomic_output(path, overwrite=overwrite) as tmp:
            with rasterio.open(tmp, "w", **profile) as dst:
                dst.write(values.astype(dtype), 1)
                dst.set_band_description(1, self.band)
        return path

    @staticmethod
    def _check_float_range(values: np.ndarray, fill: float, dtype: np.dtype) -> None:
        """Refuse values (or a nodata) that ``dtype`` would turn into infinity."""
        biggest = float(np.finfo(dtype).max)
        finite = values[np.isfinite(values)]
        if finite.size and float(np.abs(finite).max()) > biggest:
            raise ValueError(
                f"values span [{finite.min():.6g}, {finite.max():.6g}], beyond the largest "
                f"{dtype} ({biggest:.6g}); write them with dtype='float64'"
            )
        if math.isfinite(fill) and abs(fill) > biggest:
            raise ValueError(f"nodata {fill!r} does not fit in {dtype}; choose another")

    @staticmethod
    def _as_integers(values: np.ndarray, fill: float, dtype: np.dtype) -> np.ndarray:
        if np.isnan(fill):
            raise ValueError(
                f"nodata is NaN, which {dtype} cannot hold; pass to_geotiff("
                f"..., nodata=<an integer value>)"
            )
        info = np.iinfo(dtype)
        if fill != np.rint(fill):
            raise ValueError(f"nodata {fill} is not an integer, so {dtype} cannot hold it")
        rounded = np.rint(values)
        if rounded.min() < info.min or rounded.max() > info.max:
            raise ValueError(
                f"values span [{rounded.min()}, {rounded.max()}], outside the "
                f"range of {dtype} [{info.min}, {info.max}]"
            )
        return rounded

    def __repr__(self) -> str:
        rows, cols = self.shape
        crs = self.crs.to_string() if self.crs is not None else None
        return (
            f"Raster(band={self.band!r}, shape=({rows}, {cols}), res={self.res}, "
            f"bounds={tuple(self.bounds)}, crs={crs!r}, nodata={self.nodata})"
        )

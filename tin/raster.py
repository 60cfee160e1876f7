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

from pathlib import Path
from typing import NamedTuple

import numpy as np

from tin._files import atomic_output
from tin.crs import as_crs, to_rasterio

__all__ = ["Bounds", "Raster"]

_TILE = 256  # GeoTIFF tile size (a multiple of 16, as the format requires)
GEOTIFF_SUFFIXES = (".tif", ".tiff")
# Sample types offered by the pipeline and the CLI (those every GeoTIFF reader handles).
GEOTIFF_DTYPES = ("float32", "float64", "int16", "int32", "uint8", "uint16", "uint32")


class Bounds(NamedTuple):
    """Outer edges of a grid, in CRS units."""

    left: float
    bottom: float
    right: float
    top: float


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

    def __init__(self, data, transform, crs=None, nodata=np.nan, band="elevation"):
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
        """Centre x of each column and centre y of each row, as two 1-D arrays."""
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
    def to_geotiff(self, path, dtype="float32", *, nodata=None):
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

        Returns the path written, as a :class:`pathlib.Path`.
        """
        import rasterio

        dtype = np.dtype(dtype)
        fill = self.nodata if nodata is None else float(nodata)
        values = np.where(self.valid, self.data, fill)
        if dtype.kind in "iu":
            values = self._as_integers(values, fill, dtype)
        elif dtype.kind != "f":
            raise ValueError(f"dtype must be a float or integer type, got {dtype}")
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
        with atomic_output(path) as tmp:
            with rasterio.open(tmp, "w", **profile) as dst:
                dst.write(values.astype(dtype), 1)
                dst.set_band_description(1, self.band)
        return path

    @staticmethod
    def _as_integers(values, fill, dtype):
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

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

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from tin._checks import real_number
from tin.crs import as_crs

if TYPE_CHECKING:
    from affine import Affine
    from numpy.typing import ArrayLike, DTypeLike

__all__ = ["BoundingBox", "Raster"]


_STRIP_CELLS = 4_000_000  # cells per window to_geotiff hands the writer (32 MB as float64)


class BoundingBox(NamedTuple):
    """A box in CRS units: ``(left, bottom, right, top)``, as rasterio's ``BoundingBox``.

    The one type of every ``bounds`` property in tin (:attr:`Raster.bounds`,
    :attr:`tin.TIN.bounds`, :attr:`tin.PointCloud.bounds`) and of grids; exported as
    ``tin.BoundingBox``.
    """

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
    units : str or None
        Unit of the values (``"degree"``, ``"percent"``...), written as the GeoTIFF band
        unit type; ``None`` when unknown.
    """

    def __init__(
        self,
        data: ArrayLike,
        transform: Affine,
        crs: Any = None,
        nodata: float = np.nan,
        band: str = "elevation",
        units: str | None = None,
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
        self.units = None if units is None else str(units)

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.data.shape

    @property
    def res(self) -> tuple[float, float]:
        """Cell width and height ``(xres, yres)``, both positive."""
        return self.transform.a, -self.transform.e

    @property
    def bounds(self) -> BoundingBox:
        """Outer edges of the grid (see the module notes)."""
        rows, cols = self.shape
        left, top = self.transform.c, self.transform.f
        xres, yres = self.res
        return BoundingBox(left, top - rows * yres, left + cols * xres, top)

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
        cog: bool = False,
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
        cog : bool
            Write a Cloud Optimized GeoTIFF (with overviews), see
            :class:`tin.raster.geotiff.GeoTiffWriter`.

        The band gets ``self.band`` as description, ``self.units`` (if any) as unit type
        and its statistics. Returns the path written, as a :class:`pathlib.Path`.
        """
        from tin.raster.geotiff import TILE, GeoTiffWriter

        fill = self.nodata if nodata is None else real_number("nodata", nodata, allow_nan=True)
        rows, cols = self.shape
        valid = self.valid
        with GeoTiffWriter(
            path,
            width=cols,
            height=rows,
            transform=self.transform,
            crs=self.crs,
            dtype=dtype,
            nodata=fill,
            band=self.band,
            units=self.units,
            cog=cog,
            overwrite=overwrite,
        ) as writer:
            step = max(TILE, _STRIP_CELLS // max(cols, 1) // TILE * TILE)
            for row in range(0, rows, step):  # in strips: a few copies of a strip at a time
                strip = slice(row, row + step)
                writer.write(row, 0, np.where(valid[strip], self.data[strip], np.nan))
        return writer.path

    # ------------------------------------------------------------------ notebooks
    def to_xarray(self) -> Any:
        """The raster as an :class:`xarray.DataArray` laid out as rioxarray's.

        Dims ``("y", "x")`` with cell-centre coordinates (``y`` decreasing, north up), the
        values as float64 with NaN where there is no data, ``name`` the band and attributes
        ``long_name``, ``units`` (if known) and ``_FillValue`` (the nodata value). The CRS
        and transform are on the ``spatial_ref`` coordinate (``crs_wkt``, ``spatial_ref``,
        ``GeoTransform``), so ``da.rio.crs`` works when rioxarray is installed. Needs the
        optional ``xarray`` extra (``pip install tin[xarray]``).
        """
        try:
            import xarray
        except ImportError:
            raise ImportError(
                "Raster.to_xarray() needs xarray: pip install 'tin[xarray]'"
            ) from None
        x, y = self.cell_centers()
        t = self.transform
        ref: dict[str, Any] = {"GeoTransform": f"{t.c!r} {t.a!r} {t.b!r} {t.f!r} {t.d!r} {t.e!r}"}
        if self.crs is not None:
            ref.update(crs_wkt=self.crs.to_wkt(), spatial_ref=self.crs.to_wkt())
        attrs: dict[str, Any] = {"long_name": self.band, "_FillValue": self.nodata}
        if self.units is not None:
            attrs["units"] = self.units
        return xarray.DataArray(
            np.where(self.valid, self.data, np.nan),
            dims=("y", "x"),
            coords={"y": y, "x": x, "spatial_ref": xarray.Variable((), 0, ref)},
            name=self.band,
            attrs=attrs,
        )

    def _repr_png_(self) -> bytes:
        """A small preview for notebooks (see :func:`tin.raster.plot.raster_png`)."""
        from tin.raster.plot import raster_png

        return raster_png(self)

    def __repr__(self) -> str:
        rows, cols = self.shape
        crs = self.crs.to_string() if self.crs is not None else None
        return (
            f"Raster(band={self.band!r}, shape=({rows}, {cols}), res={self.res}, "
            f"bounds={tuple(self.bounds)}, crs={crs!r}, nodata={self.nodata})"
        )

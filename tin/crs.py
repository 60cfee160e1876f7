"""The one place that turns user input into a coordinate reference system.

tin's public objects (:class:`tin.PointCloud`, :class:`tin.TIN`, :class:`tin.Raster`) carry
a :class:`pyproj.CRS` or ``None``. Only the GeoTIFF writer needs rasterio's own CRS type;
it converts with :func:`to_rasterio` at the moment it talks to GDAL.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pyproj
    import rasterio.crs

__all__ = ["as_crs", "to_rasterio"]


def as_crs(crs: Any) -> pyproj.CRS | None:
    """``crs`` as a :class:`pyproj.CRS`; ``None`` stays ``None``.

    Accepts what pyproj accepts (``"EPSG:2994"``, an EPSG integer, WKT, a PROJ string, a
    :class:`pyproj.CRS`) and a :class:`rasterio.crs.CRS`. Raises ``ValueError`` naming the
    input when it is not a CRS.
    """
    if crs is None:
        return None
    import pyproj

    if isinstance(crs, pyproj.CRS):
        return crs
    if hasattr(crs, "to_wkt") and type(crs).__module__.startswith("rasterio"):
        crs = crs.to_wkt()
    try:
        return pyproj.CRS.from_user_input(crs)
    except (pyproj.exceptions.CRSError, TypeError) as exc:
        raise ValueError(
            f"crs {crs!r} is not a coordinate reference system that pyproj understands "
            f'(try "EPSG:<code>"): {exc}'
        ) from None


def to_rasterio(crs: Any) -> rasterio.crs.CRS | None:
    """``crs`` (anything :func:`as_crs` accepts) as a :class:`rasterio.crs.CRS`, for GDAL."""
    pyproj_crs = as_crs(crs)
    if pyproj_crs is None:
        return None
    from rasterio.crs import CRS

    return CRS.from_wkt(pyproj_crs.to_wkt())

"""Rasters: the :class:`Raster` grid of values, its :class:`BoundingBox`, grids and
windows, GeoTIFF/COG output and pictures.

* :mod:`tin.raster.raster` — :class:`Raster` and :class:`BoundingBox`;
* :mod:`tin.raster.grid` — :class:`Grid` and :class:`Window`, and the size checks;
* :mod:`tin.raster.geotiff` — the block GeoTIFF/COG writer and the VRT mosaic;
* :mod:`tin.raster.blocks` — reading a GeoTIFF back block by block;
* :mod:`tin.raster.terrain` — gdaldem's slope, aspect and hillshade formulas and Horn's
  3x3 gradient (its kernel in ``_horn``);
* :mod:`tin.raster.plot` — the PNG previews of notebooks and the pipeline quicklook
  (matplotlib's object API, imported only when drawing).

Nothing here knows of triangles: the TIN (:mod:`tin.surface`) fills rasters, this
package stores and draws them. The names below load their module on first use, so that
``tin.raster.terrain`` and ``tin.raster.grid`` stay cheap to import.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tin.raster.geotiff import GEOTIFF_DTYPES, GEOTIFF_SUFFIXES
    from tin.raster.grid import Grid, Window
    from tin.raster.raster import BoundingBox, Raster

__all__ = [
    "GEOTIFF_DTYPES",
    "GEOTIFF_SUFFIXES",
    "BoundingBox",
    "Grid",
    "Raster",
    "Window",
]

_HOME = {
    "GEOTIFF_DTYPES": "tin.raster.geotiff",
    "GEOTIFF_SUFFIXES": "tin.raster.geotiff",
    "BoundingBox": "tin.raster.raster",
    "Raster": "tin.raster.raster",
    "Grid": "tin.raster.grid",
    "Window": "tin.raster.grid",
}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        return getattr(import_module(_HOME[name]), name)
    raise AttributeError(f"module 'tin.raster' has no attribute {name!r}")

"""Rasters: the :class:`Raster` grid of values, its :class:`BoundingBox`, GeoTIFF/COG
output and previews.

* :mod:`tin.raster.raster` — :class:`Raster` and :class:`BoundingBox`;
* :mod:`tin.raster.geotiff` — the block GeoTIFF/COG writer and the VRT mosaic;
* :mod:`tin.raster.blocks` — reading a GeoTIFF back block by block;
* :mod:`tin.raster.terrain` — gdaldem's slope, aspect and hillshade formulas and Horn's
  3x3 gradient (pure NumPy);
* :mod:`tin.raster.plot` — the PNG previews of notebooks and the pipeline quicklook
  (matplotlib's object API, imported only when drawing).

Nothing here knows of triangles: the TIN (:mod:`tin.surface`) fills rasters, this
package stores and draws them.
"""

from __future__ import annotations

from tin.raster.geotiff import GEOTIFF_DTYPES, GEOTIFF_SUFFIXES
from tin.raster.raster import BoundingBox, Bounds, Raster

__all__ = ["GEOTIFF_DTYPES", "GEOTIFF_SUFFIXES", "BoundingBox", "Bounds", "Raster"]

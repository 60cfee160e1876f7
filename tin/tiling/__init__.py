"""Tiled runs: certified-seamless rasters from many small TINs, in memory or from files.

* :mod:`tin.tiling.certify` — when a tile's triangle (and so a cell) is the global one;
* :mod:`tin.tiling.grid` — the tile grid, aligned to the output raster's cells;
* :mod:`tin.tiling.task` — one tile: read its points, build its TIN, certify, grow;
* :mod:`tin.tiling.memory` — :func:`rasterize_tiled` for points held in memory.
"""

from tin.tiling.memory import TileReport, rasterize_tiled

__all__ = ["TileReport", "rasterize_tiled"]

"""Certified-seamless tiled rasterization in memory; moved to :mod:`tin.tiling`.

Kept so that ``from tin.tiles import rasterize_tiled`` goes on working.
"""

from tin.tiling.certify import certified_triangles, convex_hull
from tin.tiling.memory import TileReport, rasterize_tiled

__all__ = ["TileReport", "certified_triangles", "convex_hull", "rasterize_tiled"]

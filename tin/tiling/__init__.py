"""Tiled runs: certified-seamless rasters from many inputs with bounded memory."""

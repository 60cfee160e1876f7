"""Tiled runs: certified-seamless tiles, run on a local process pool or on dask.distributed."""

"""Benchmark: peak memory of TIN.write_raster against rasterize().to_geotiff().

    python benchmarks/bench_write_raster.py                     # 16000 x 16000 cells
    python benchmarks/bench_write_raster.py --cells 8000 --modes whole stream cog

A TIN of 2,000 random points over 1000 x 1000 m (UTM-size coordinates) is rasterized on
an N x N grid. Each mode runs in a fresh process, after a warm-up on a 20 x 20 grid
(numba compiled, GDAL loaded); the figure is the growth of the peak RSS (``ru_maxrss``,
GDAL's block cache and numpy included) over the warmed-up process:

* ``whole``: ``surface.rasterize(res, ...).to_geotiff(path)`` (the whole grid in memory);
* ``stream``: ``surface.write_raster(path, res, ...)`` (blocks of rows);
* ``cog``: ``surface.write_raster(path, res, ..., cog=True)``.

``whole`` on a 16000 x 16000 grid needs about 4 GiB for the elevation band and 4x more
for the derived bands: mind the machine.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BOUNDS = (500_000.0, 4_100_000.0, 501_000.0, 4_101_000.0)


def _surface() -> Any:
    import numpy as np

    from tin.surface import TIN

    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 1000, (2000, 2))
    z = 100 + 10 * np.sin(xy[:, 0] / 50) + rng.normal(0, 0.5, 2000)
    return TIN.from_points(np.column_stack([xy + BOUNDS[:2], z]), crs="EPSG:32633")


def _write(surface: Any, mode: str, path: Path, res: float, band: str) -> None:
    if mode == "whole":
        surface.rasterize(res, bounds=BOUNDS, band=band).to_geotiff(path)
    else:
        surface.write_raster(path, res, bounds=BOUNDS, band=band, cog=mode == "cog")


def child(mode: str, cells: int, band: str) -> None:
    """Run one mode and print ``mode band cells peak_growth_bytes seconds file_bytes``."""
    surface = _surface()
    with tempfile.TemporaryDirectory() as folder:
        for warm in ("whole", "stream"):
            _write(surface, warm, Path(folder) / f"warm-{warm}.tif", 50.0, band)
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        path = Path(folder) / "out.tif"
        start = time.perf_counter()
        _write(surface, mode, path, 1000.0 / cells, band)
        seconds = time.perf_counter() - start
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        print(mode, band, cells, peak - base, f"{seconds:.1f}", path.stat().st_size)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cells", type=int, default=16000, help="grid side in cells")
    parser.add_argument("--band", default="elevation")
    parser.add_argument("--modes", nargs="+", default=["stream", "cog", "whole"])
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.cells, args.band)
        return
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    print(f"{args.cells} x {args.cells} cells, band {args.band}")
    print("| mode | peak RSS growth | time | file |\n|---|---:|---:|---:|")
    for mode in args.modes:
        out = subprocess.run(
            [sys.executable, __file__, "--child", mode, "--cells", str(args.cells)]
            + ["--band", args.band],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        growth, seconds, size = int(out[3]), out[4], int(out[5])
        print(f"| {mode} | {growth / 2**20:,.0f} MiB | {seconds} s | {size / 2**20:.1f} MiB |")


if __name__ == "__main__":
    main()

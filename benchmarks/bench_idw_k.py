"""IDW cost per cell as k grows: milliseconds per cell of ``InverseDistance`` for large k.

Usage::

    python benchmarks/bench_idw_k.py [--n 1e5] [--ks 500,1000,2000,4000,8000] [--cells 200]

``--n`` ``lidar`` points of ``_common.make_points`` (UTM offsets over 1000 m x 1000 m),
z from ``_common.terrain_z``; the queries are ``--cells`` centres of a 1 m grid row
through the middle of the data, in raster order (so that consecutive queries share
their neighbours, as in a DEM). One numba thread, so that the figure is per core; the
tree is built and every k runs once untimed first (numba compiles). The figure is the
best of ``--repeats`` runs, wall time per cell. A cost near O(k log k) per cell shows
as a ratio near 2.2 between successive rows when k doubles (2 x log(2k) / log(k)).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import LIDAR_X0, LIDAR_Y0, make_points, markdown_table, parse_count, terrain_z  # noqa: E402

from tin.interpolate.idw import InverseDistance  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--n", type=parse_count, default=100_000)
    parser.add_argument("--ks", default="500,1000,2000,4000,8000")
    parser.add_argument("--cells", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    numba.set_num_threads(1)
    xy = make_points("lidar", args.n)
    tree = InverseDistance(xy, terrain_z(xy))
    qx = LIDAR_X0 + 400.5 + np.arange(args.cells, dtype=np.float64)
    qy = np.full(args.cells, LIDAR_Y0 + 500.5)
    rows, previous = [], None
    for k in (int(v) for v in args.ks.split(",")):
        tree(qx[:2], qy[:2], k=k)  # compile once
        best = np.inf
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            tree(qx, qy, k=k)
            best = min(best, time.perf_counter() - t0)
        ms = 1000.0 * best / args.cells
        ratio = "" if previous is None else f"{ms / previous:.2f}"
        rows.append([f"{k:,}", f"{ms:.4f}", ratio])
        previous = ms
    print(f"n = {args.n:,} points, {args.cells} cells in raster order, 1 numba thread")
    print(markdown_table(["k", "ms per cell", "ratio to the previous k"], rows, "rrr"))


if __name__ == "__main__":
    main()

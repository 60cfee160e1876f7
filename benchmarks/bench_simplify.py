"""Simplification with a certified vertical error (issue 20): tin against pydelatin.

Usage::

    python benchmarks/bench_simplify.py [--side 2048] [--points 1e6] [--errors 1 0.25]

Heightmap: a ``side`` x ``side`` grid of 1 m cells of the synthetic terrain of
``make_lidar.py`` (regional slope, 9-octave fBm, hills, valleys; in metres), no nodata.
pydelatin (hmm's greedy insertion, C++) and ``tin.TIN.from_raster(raster, max_error)`` run
on the same array in the same process, each warmed up on a small grid first (numba
compiles once); the times are wall-clock and CPU time (``time.process_time``: on a
loaded machine the wall time counts the waits for a core, the CPU time does not) of one
call each. Ratios are tin / pydelatin. ``--points 0`` skips the scattered run.

Scattered: ``points`` uniform random ground points over a square at 4 points/m^2 at UTM
offsets, z = the same terrain + 3 cm of noise; ``TIN.from_points`` (timed apart) then
``simplify(0.1)``: time, vertices kept, and the certified error (``TIN.max_error``).
pydelatin takes heightmaps only, so it has no scattered row.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402
from make_lidar import surfaces  # noqa: E402

import tin  # noqa: E402


def heightmap(side: int, seed: int = 0) -> tin.Raster:
    from affine import Affine

    x0, y0 = 500000.0, 4100000.0
    xs = x0 + np.arange(side) + 0.5
    ys = y0 + side - np.arange(side) - 0.5
    gx, gy = np.meshgrid(xs, ys)
    z = surfaces(gx.ravel(), gy.ravel(), seed)[0].reshape(side, side)
    return tin.Raster(z, Affine(1.0, 0, x0, 0, -1.0, y0 + side), crs="EPSG:32610")


def run_grid(side: int, errors: list[float]) -> None:
    from pydelatin import Delatin

    small = heightmap(64, seed=1)
    Delatin(small.data, max_error=1.0)
    tin.TIN.from_raster(small, 1.0)
    raster = heightmap(side)
    print(f"heightmap {side} x {side}, z range {np.ptp(raster.data):.1f} m")
    print(
        "max_error | pydelatin tri | pydelatin s (CPU s) | tin tri | tin s (CPU s) | tri ratio"
        " | time ratio (CPU) | tin certified error | load"
    )
    for e in errors:
        t_p, c_p, d = common.timed_cpu(Delatin, raster.data, max_error=e)
        n_p = len(d.triangles)
        t_t, c_t, s = common.timed_cpu(tin.TIN.from_raster, raster, e)
        print(
            f"{e} | {n_p} | {t_p:.2f} ({c_p:.2f}) | {s.n_triangles} | {t_t:.2f} ({c_t:.2f}) | "
            f"{s.n_triangles / n_p:.3f} | {t_t / t_p:.2f} ({c_t / c_p:.2f}) | "
            f"{s.max_error:.4f} | {os.getloadavg()[0]:.1f}",
            flush=True,
        )


def run_scattered(n: int, max_error: float = 0.1) -> None:
    rng = np.random.default_rng(0)
    side = np.sqrt(n / 4.0)
    x = 500000.0 + np.round(rng.uniform(0, side, n), 2)
    y = 4100000.0 + np.round(rng.uniform(0, side, n), 2)
    z = surfaces(x, y, 0)[0] + rng.normal(0, 0.03, n)
    tin.TIN.from_points(np.column_stack([x[:2000], y[:2000], z[:2000]])).simplify(max_error)
    t0 = time.perf_counter()
    full = tin.TIN.from_points(np.column_stack([x, y, z]), crs="EPSG:32610")
    t_full = time.perf_counter() - t0
    t0 = time.perf_counter()
    s = full.simplify(max_error)
    t_s = time.perf_counter() - t0
    print(
        f"scattered {n} points ({full.n_vertices} vertices, {side:.0f} m square): "
        f"from_points {t_full:.2f} s, simplify({max_error}) {t_s:.2f} s, "
        f"{s.n_vertices} vertices, {s.n_triangles} triangles, certified error "
        f"{s.max_error:.4f} m ({s.simplification.stopped_by})",
        flush=True,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--side", type=int, default=2048)
    ap.add_argument("--points", type=float, default=1e6)
    ap.add_argument("--errors", type=float, nargs="+", default=[1.0, 0.25])
    args = ap.parse_args()
    print(time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), flush=True)
    run_grid(args.side, args.errors)
    if args.points > 0:
        run_scattered(int(args.points))


if __name__ == "__main__":
    main()

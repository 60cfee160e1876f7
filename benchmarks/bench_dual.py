"""Speed of the triangulation's dual and of TIN contours against scipy and matplotlib.

Usage::

    python benchmarks/bench_dual.py [--sizes 1e5,1e6] [--interval 2] [--out results.md]

For each n (``lidar`` points of ``_common.make_points``: UTM offsets, 1 cm quantisation,
2 % duplicates; z from ``_common.terrain_z``), in one process and one run:

* Voronoi: ``Triangulation.voronoi()`` (all cells, clipped to the default box) against
  ``scipy.spatial.Voronoi`` (Qhull) on the same distinct points shifted to the tile's
  origin (scipy's own cells, unbounded ones left open: it does less work than tin). The
  triangulation is built once and not timed: both start from points, but tin's dual starts
  from its mesh; the triangulation time is printed beside it.
* Contours: ``TIN.contours(interval)`` against matplotlib's contour engine
  (``matplotlib._tri.TriContourGenerator.create_contour``, what ``tricontour`` runs,
  without the artists) level by level on the same TIN triangles and z.

Each timing is the best of 3 (1 at n >= 1e6) after a warm-up call on a small set (numba
compile excluded). The machine has 2 shared cores: figures are noisy.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (  # noqa: E402
    format_count,
    machine_summary,
    make_points,
    markdown_table,
    parse_count,
    terrain_z,
)

import tin  # noqa: E402


def best(fn, repeats):
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def mpl_contours(surface, levels):
    from matplotlib import _tri
    from matplotlib.tri import Triangulation

    x = surface.vertices[:, 0] - surface.origin[0]
    y = surface.vertices[:, 1] - surface.origin[1]
    tri = Triangulation(x, y, surface.triangles)
    generator = _tri.TriContourGenerator(tri.get_cpp_triangulation(), surface.vertices[:, 2])
    lines = 0
    for level in levels:
        segs, _ = generator.create_contour(level)
        lines += len(segs)
    return lines


def run(n, interval):
    from scipy.spatial import Voronoi

    xy = make_points("lidar", n, seed=1)
    z = terrain_z(xy)
    repeats = 1 if n >= 1_000_000 else 3
    t_tri, tri = best(lambda: tin.triangulate(xy), 1)
    t_vor, diagram = best(lambda: tri.voronoi(), repeats)
    distinct = tri.points[diagram.sites] - np.floor(tri.points.min(axis=0))
    t_scipy, ref = best(lambda: Voronoi(distinct), repeats)
    surface = tin.TIN(tri, z)
    t_con, contours = best(lambda: surface.contours(interval), repeats)
    t_mpl, mpl_lines = best(lambda: mpl_contours(surface, contours.levels), repeats)
    return {
        "n": n,
        "cells": len(diagram),
        "triangles": surface.n_triangles,
        "t_tri": t_tri,
        "t_vor": t_vor,
        "t_scipy": t_scipy,
        "scipy_regions": len(ref.regions),
        "t_con": t_con,
        "t_mpl": t_mpl,
        "lines": len(contours),
        "mpl_lines": mpl_lines,
        "levels": len(contours.levels),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1e5,1e6")
    parser.add_argument("--interval", type=float, default=2.0, help="contour interval (m)")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    warm = tin.TIN.from_points(np.random.default_rng(0).random((500, 3)))
    warm.triangulation.voronoi()
    warm.contours(0.1)
    rows = []
    for n in (parse_count(s) for s in args.sizes.split(",")):
        r = run(n, args.interval)
        rows.append(
            [
                format_count(n),
                f"{r['cells']:,}",
                f"{r['t_tri']:.2f}",
                f"{r['t_vor']:.3f}",
                f"{r['t_scipy']:.3f}",
                f"{r['t_scipy'] / r['t_vor']:.1f}x",
                f"{r['triangles']:,}",
                f"{r['levels']}",
                f"{r['t_con']:.3f}",
                f"{r['triangles'] / r['t_con'] / 1e6:.1f}",
                f"{r['t_mpl']:.3f}",
                f"{r['t_mpl'] / r['t_con']:.1f}x",
                f"{r['lines']:,} / {r['mpl_lines']:,}",
            ]
        )
    table = markdown_table(
        [
            "n",
            "cells",
            "triangulate s",
            "tin voronoi s",
            "scipy Voronoi s",
            "scipy/tin",
            "triangles",
            "levels",
            "tin contours s",
            "M triangles/s",
            "mpl contours s",
            "mpl/tin",
            "lines tin / mpl",
        ],
        rows,
        "r" * 13,
    )
    report = f"{machine_summary()}\n\n{table}\n"
    print(report)
    if args.out:
        args.out.write_text(report)


if __name__ == "__main__":
    main()

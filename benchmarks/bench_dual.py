"""Speed of the triangulation's dual and of TIN contours against scipy and matplotlib.

Usage::

    python benchmarks/bench_dual.py [--sizes 1e5,1e6] [--interval 2] [--out results.md]

For each n (``lidar`` points of ``_common.make_points``: UTM offsets, 1 cm quantisation,
2 % duplicates; z from ``_common.terrain_z``), in one process and one run:

* Voronoi: ``Triangulation.voronoi()`` (all cells, clipped to the default box) against
  ``scipy.spatial.Voronoi`` (Qhull) on the same distinct points shifted to the tile's
  origin (scipy's own cells, unbounded ones left open: it does less work than tin). The
  triangulation is built once and not timed: both start from points, but tin's dual starts
  from its mesh; the triangulation time is printed beside it. tin's cells are timed as
  the first call at that size and as the best of 3.
* Voronoi GeoPackage: ``tin.analysis.vector.write_tin_voronoi`` (what ``write.voronoi``
  and ``tin voronoi`` run) minus its ``TIN.voronoi()``: the cells of the TIN (site z,
  input row, area) written with pyogrio to a ``.gpkg`` with its R-tree spatial index, in
  EPSG:32631, to a temporary folder.
* Contours: ``TIN.contours(interval)`` against matplotlib's contour engine
  (``matplotlib._tri.TriContourGenerator.create_contour``, what ``tricontour`` runs,
  without the artists) level by level on the same TIN triangles and z.

Each timing is the best of 3 (1 at n >= 1e6 for scipy, matplotlib and the GeoPackage)
after a warm-up call on a small set (numba compile excluded). The machine has 2 shared
cores: figures are noisy.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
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


def write_gpkg(surface, folder):
    """Seconds to write the TIN's Voronoi cells to a GeoPackage (the cells not timed)."""
    from tin.analysis import vector

    diagram = surface.voronoi()
    path = Path(folder) / "cells.gpkg"
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # GDAL: the temporary name does not end in .gpkg
        warnings.simplefilter("ignore", RuntimeWarning)
        vector.write_voronoi(
            diagram,
            path,
            z=surface.vertices[diagram.sites, 2],
            site_ids=surface.vertex_rows[diagram.sites],
            crs=surface.crs,
            overwrite=True,
        )
    return time.perf_counter() - t0, path.stat().st_size


def run(n, interval, folder):
    from scipy.spatial import Voronoi

    xy = make_points("lidar", n, seed=1)
    z = terrain_z(xy)
    repeats = 1 if n >= 1_000_000 else 3
    t_tri, tri = best(lambda: tin.triangulate(xy), 1)
    t_first, _ = best(lambda: tri.voronoi(), 1)
    t_vor, diagram = best(lambda: tri.voronoi(), 3)
    distinct = tri.points[diagram.sites] - np.floor(tri.points.min(axis=0))
    t_scipy, ref = best(lambda: Voronoi(distinct), repeats)
    surface = tin.TIN(tri, z, crs="EPSG:32631")
    t_gpkg, gpkg_bytes = min(write_gpkg(surface, folder) for _ in range(repeats))
    t_con, contours = best(lambda: surface.contours(interval), repeats)
    t_mpl, mpl_lines = best(lambda: mpl_contours(surface, contours.levels), repeats)
    return {
        "n": n,
        "cells": len(diagram),
        "triangles": surface.n_triangles,
        "t_tri": t_tri,
        "t_first": t_first,
        "t_vor": t_vor,
        "t_scipy": t_scipy,
        "t_gpkg": t_gpkg,
        "gpkg_mb": gpkg_bytes / 1e6,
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
    warm = tin.TIN.from_points(np.random.default_rng(0).random((500, 3)), crs="EPSG:32631")
    warm.triangulation.voronoi()
    warm.contours(0.1)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        write_gpkg(warm, folder)
        results = [run(parse_count(s), args.interval, folder) for s in args.sizes.split(",")]
    for r in results:
        rows.append(
            [
                format_count(r["n"]),
                f"{r['cells']:,}",
                f"{r['t_tri']:.2f}",
                f"{r['t_first']:.3f} / {r['t_vor']:.3f}",
                f"{r['t_scipy']:.3f}",
                f"{r['t_scipy'] / r['t_vor']:.1f}x",
                f"{r['t_gpkg']:.2f} ({r['gpkg_mb']:.0f} MB)",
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
            "tin voronoi s (first / best)",
            "scipy Voronoi s",
            "scipy/tin",
            "GeoPackage write s",
            "triangles",
            "levels",
            "tin contours s",
            "M triangles/s",
            "mpl contours s",
            "mpl/tin",
            "lines tin / mpl",
        ],
        rows,
        "r" * 14,
    )
    report = f"{machine_summary()}\n\n{table}\n"
    print(report)
    if args.out:
        args.out.write_text(report)


if __name__ == "__main__":
    main()

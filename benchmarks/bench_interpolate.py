"""Interpolation speed on a 1 m grid in raster order: tin against startinpy, scipy, gdal_grid.

Usage::

    python benchmarks/bench_interpolate.py [--sizes 1e5,1e6] [--rows 1000] [--peer-rows 100]
                                           [--out results.md]

For each n (``lidar`` points of ``_common.make_points``: UTM offsets over 1000 m x
1000 m, 1 cm quantisation, 2 % duplicates; z from ``_common.terrain_z``), in one process
and one run, every method fills the same grid of 1 m cells, row by row from the top
(raster order; ``--rows`` rows of 1000 cells, 10^6 cells by default):

* tin: ``TIN.rasterize(1.0, method=...)`` (the cells of the TIN's hull) for ``linear``,
  ``natural`` and ``laplace``, on numba's threads (2 here) and on one thread (the "per
  core" figure), and ``idw`` (k = 12 nearest vertices, power 2). The TIN, and the KD-tree
  of its vertices, are built once and not timed; each method runs once untimed first
  (numba compiles, and its tables are built).
* startinpy (0.12): ``DT.interpolate`` with ``TIN``, ``NNI``, ``NNI`` with
  ``precompute``, ``Laplace`` and ``IDW`` (power 2, the radius that holds 12 points on
  average) at the same cell centres, in the same order. ``NNI`` and ``Laplace`` run on
  ``--peer-rows`` rows from the middle of the grid, ``IDW`` and ``NNI`` with
  ``precompute`` (about 50 and 10 cells per second at 10^5 points here) on
  ``--slow-cells`` cells there; their rate in cells per second is what is compared.
* scipy: ``LinearNDInterpolator`` (Qhull triangulation included, as a user calls it) and
  an IDW from ``cKDTree.query(k=12, workers=-1)`` over the TIN's vertices (tree build
  included), whose values tin's are compared with.
* ``gdal_grid -a invdistnn`` (power 2, the same radius, at most 12 points) on the points
  as CSV, writing the same grid (file I/O included, one process).

A rate is cells per second of wall time. The machine has 2 shared cores: figures are
noisy; every figure of one table comes from the same run.
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (  # noqa: E402
    LIDAR_X0,
    LIDAR_Y0,
    format_count,
    machine_summary,
    make_points,
    markdown_table,
    parse_count,
    terrain_z,
    timed,
)

import tin  # noqa: E402

K = 12
POWER = 2.0


def centres(rows):
    """Cell centres of the first ``rows`` rows of the 1 m grid over the tile, in raster
    order, and the grid's bounds."""
    left, top = LIDAR_X0, LIDAR_Y0 + 1000.0
    cx = left + np.arange(1000) + 0.5
    cy = top - np.arange(rows) + -0.5
    gx, gy = np.meshgrid(cx, cy)
    return gx.ravel(), gy.ravel(), (left, top - rows, left + 1000.0, top)


def tin_rows(surface, rows, bounds):
    out = []
    for method in ("linear", "natural", "laplace"):
        surface.rasterize(1.0, bounds=bounds, method=method)  # compile, build its tables
        per_thread = {}
        for threads in (numba.config.NUMBA_NUM_THREADS, 1):
            numba.set_num_threads(threads)
            t, raster = timed(lambda m=method: surface.rasterize(1.0, bounds=bounds, method=m))
            per_thread[threads] = t
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        out.append((f"tin {method}", raster.data.size, per_thread))
    return out


def tin_idw(surface, qx, qy):
    """``TIN.rasterize(method="idw")`` over the grid (the KD-tree of the vertices is built
    in the first, untimed call), and its values at the centres for the comparison."""
    rows = qx.size // 1000
    bounds = (qx[0] - 0.5, qy[-1] - 0.5, qx[0] + 999.5, qy[0] + 0.5)
    surface.rasterize(1.0, bounds=bounds, method="idw", idw_k=K)  # compile, build the tree
    per_thread = {}
    for threads in (numba.config.NUMBA_NUM_THREADS, 1):
        numba.set_num_threads(threads)
        per_thread[threads], raster = timed(
            lambda: surface.rasterize(1.0, bounds=bounds, method="idw", idw_k=K)
        )
    values = surface.interpolate(qx, qy, "idw", idw_k=K)
    assert raster.data.shape == (rows, 1000)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return [("tin idw (k=12)", qx.size, per_thread)], values


def startin_rows(xyz, qx, qy, peer_cells, slow_cells, radius):
    """startinpy's methods at the cell centres; the slow ones on cells from the middle
    row of the grid on (raster order), away from the hull."""
    import startinpy

    dt = startinpy.DT()
    dt.insert(xyz)
    locs = np.column_stack([qx, qy])
    middle = locs[(locs.shape[0] // 2000) * 1000 :]
    out = []
    methods = [
        ("TIN", {"method": "TIN"}, locs),
        ("NNI", {"method": "NNI"}, middle[:peer_cells]),
        ("Laplace", {"method": "Laplace"}, middle[:peer_cells]),
        ("IDW", {"method": "IDW", "radius": radius, "power": POWER}, middle[:slow_cells]),
        ("NNI precompute", {"method": "NNI", "precompute": True}, middle[:slow_cells]),
    ]
    for name, spec, cells in methods:
        t, _ = timed(lambda spec=spec, cells=cells: dt.interpolate(spec, cells))
        out.append((f"startinpy {name}", cells.shape[0], {1: t}))
    return out


def scipy_rows(xyz, vertices, qx, qy):
    from scipy.interpolate import LinearNDInterpolator
    from scipy.spatial import cKDTree

    shift = np.array([LIDAR_X0, LIDAR_Y0])
    xy = xyz[:, :2] - shift
    q = np.column_stack([qx, qy]) - shift
    t_lin, _ = timed(lambda: LinearNDInterpolator(xy, xyz[:, 2])(q))
    vxy = vertices[:, :2] - shift  # the TIN's vertices, as tin's idw: duplicates merged

    tie = np.zeros(q.shape[0], dtype=bool)

    def kd_idw():
        d, i = cKDTree(vxy).query(q, k=K + 1, workers=-1)
        tie[:] = np.abs(d[:, K - 1] - d[:, K]) <= 1e-9  # the 12th and 13th equally far
        d, i = d[:, :K], i[:, :K]
        hit = d == 0.0  # a centre on a point takes the z of the points there
        with np.errstate(divide="ignore"):
            w = np.where(hit.any(axis=1, keepdims=True), hit * 1.0, 1.0 / d**POWER)
        return (w * vertices[i, 2]).sum(axis=1) / w.sum(axis=1)

    t_idw, values = timed(kd_idw)
    return (
        [
            ("scipy LinearNDInterpolator", q.shape[0], {2: t_lin}),
            ("scipy cKDTree IDW (k=12)", q.shape[0], {2: t_idw}),
        ],
        values,
        tie,
    )


def gdal_row(xyz, rows, bounds, radius):
    if shutil.which("gdal_grid") is None:
        return []
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "pts.csv"
        np.savetxt(csv, xyz, delimiter=",", header="x,y,z", comments="", fmt="%.3f")
        vrt = Path(tmp) / "pts.vrt"
        vrt.write_text(
            f'<OGRVRTDataSource><OGRVRTLayer name="pts"><SrcDataSource>{csv}</SrcDataSource>'
            '<GeometryType>wkbPoint</GeometryType><GeometryField encoding="PointFromColumns" '
            'x="x" y="y" z="z"/></OGRVRTLayer></OGRVRTDataSource>'
        )
        left, bottom, right, top = bounds
        cmd = [
            "gdal_grid", "-q", "-a", f"invdistnn:power={POWER}:radius={radius}:max_points={K}",
            "-txe", str(left), str(right), "-tye", str(top), str(bottom),
            "-outsize", "1000", str(rows), "-ot", "Float64", "-l", "pts", str(vrt),
            str(Path(tmp) / "g.tif"),
        ]  # fmt: skip
        t, _ = timed(lambda: subprocess.run(cmd, check=True))
    return [("gdal_grid invdistnn (12 pts)", 1000 * rows, {1: t})]


def run(n, rows, peer_rows, slow_cells):
    xy = make_points("lidar", n, seed=3)
    z = terrain_z(xy)
    xyz = np.column_stack([xy, z])
    surface = tin.TIN.from_points(xyz)
    qx, qy, bounds = centres(rows)
    density = n / 1e6  # points per square metre over the 1000 m tile
    radius = round(math.sqrt(K / (math.pi * density)), 2)
    result = tin_rows(surface, rows, bounds)
    idw_rows, ours = tin_idw(surface, qx, qy)
    result += idw_rows
    scipy_result, theirs, tie = scipy_rows(xyz, surface.vertices, qx, qy)
    differ = np.abs(ours - theirs) > 1e-9
    idw_diff = (int(differ.sum()), int((differ & tie).sum()))
    result += scipy_result
    result += startin_rows(xyz, qx, qy, 1000 * peer_rows, slow_cells, radius)
    result += gdal_row(xyz, rows, bounds, radius)
    return result, radius, idw_diff


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1e5,1e6")
    parser.add_argument("--rows", type=int, default=1000, help="grid rows of 1000 cells")
    parser.add_argument("--peer-rows", type=int, default=100, help="rows for slow peers")
    parser.add_argument("--slow-cells", type=int, default=100, help="cells for the slowest peers")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    threads = numba.config.NUMBA_NUM_THREADS
    report = [machine_summary(), ""]
    for n in (parse_count(s) for s in args.sizes.split(",")):
        result, radius, idw_diff = run(n, args.rows, args.peer_rows, args.slow_cells)
        rates = {name: cells / min(t.values()) for name, cells, t in result}
        table = []
        for name, cells, t in result:
            many = t.get(threads, t.get(2))
            one = t.get(1)
            table.append(
                [
                    name,
                    f"{cells:,}",
                    f"{many:.3f}" if many is not None else "",
                    f"{one:.3f}" if one is not None else "",
                    f"{rates[name] / 1e6:.3f}",
                    f"{cells / one / 1e6:.3f}" if one is not None else "",
                ]
            )
        ratios = [
            ("tin natural / startinpy NNI", "tin natural", "startinpy NNI"),
            ("tin natural / startinpy NNI precompute", "tin natural", "startinpy NNI precompute"),
            ("tin laplace / startinpy Laplace", "tin laplace", "startinpy Laplace"),
            ("tin linear / startinpy TIN", "tin linear", "startinpy TIN"),
            ("tin linear / scipy LinearND", "tin linear", "scipy LinearNDInterpolator"),
            ("tin idw / scipy cKDTree IDW", "tin idw (k=12)", "scipy cKDTree IDW (k=12)"),
            ("tin idw / gdal_grid invdistnn", "tin idw (k=12)", "gdal_grid invdistnn (12 pts)"),
        ]
        lines = [
            f"- {label}: {rates[a] / rates[b]:.1f}x"
            for label, a, b in ratios
            if a in rates and b in rates
        ]
        report += [
            f"### n = {format_count(n)} points, {args.rows} x 1000 cells of 1 m "
            f"(IDW radius {radius} m for the peers that take one)",
            "",
            markdown_table(
                [
                    "method",
                    "cells",
                    f"{threads} threads s",
                    "1 thread s",
                    "best M cells/s",
                    "M cells/s per core",
                ],
                table,
                "lrrrrr",
            ),  # fmt: skip
            "",
            *lines,
            f"- tin idw against the cKDTree formula: {idw_diff[0]} cells differ by more than "
            f"1e-9, {idw_diff[1]} of them where the 12th and 13th vertices are equally far "
            "(tin ranks ties by input order, cKDTree arbitrarily)",
            "",
        ]
    text = "\n".join(report)
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()

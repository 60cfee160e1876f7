"""Benchmark: LiDAR-like points to a DEM, tin vs scipy LinearNDInterpolator vs gdal_grid.

    python benchmarks/bench_rasterize.py                 # 10^6 points, 1 m DEM, 1000 x 1000 m
    python benchmarks/bench_rasterize.py --points 200000 --skip-gdal

The points are uniform over the tile at 1 point/m^2 by default, with UTM-size coordinates
(x ~ 500 000 m, y ~ 5 000 000 m) and x, y, z quantised to 1 cm as in LAS files; the terrain
is a few smooth hills plus 5 cm noise. XY duplicates created by the quantisation are removed
first, so all three tools get exactly the same points, in raw projected coordinates.

Each contender runs once, end to end (triangulate + interpolate the grid of cell centres):

* ``tin``: ``TIN.from_points(xyz).rasterize(res, bounds=...)`` (numba JIT warmed up first on
  a small tile, so compilation is not timed).
* ``scipy``: ``LinearNDInterpolator(xy, z)(cell centres)``; with ``--local-scipy`` also on
  coordinates shifted to the tile origin (Qhull is slower and wrong on raw coordinates).
* ``gdal_grid``: ``gdal_grid -a linear:radius=0:nodata=-9999`` on a shapefile of the points
  (converted beforehand with ``ogr2ogr``, not timed) with the same grid (``-txe/-tye/-outsize``),
  timed as a whole process (reading the points and writing a GeoTIFF included).

Then ``rasterize`` alone is timed on the TIN already built (cells per second), with the
default number of numba threads and with one thread. The outputs are compared cell by cell
over the cells all of them fill.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tin.surface import TIN  # noqa: E402

X0, Y0 = 500_000.0, 5_000_000.0  # UTM-size origin of the tile (m)

VRT = """<OGRVRTDataSource>
  <OGRVRTLayer name="points">
    <SrcDataSource>{csv}</SrcDataSource>
    <GeometryType>wkbPoint25D</GeometryType>
    <GeometryField encoding="PointFromColumns" x="x" y="y" z="z"/>
  </OGRVRTLayer>
</OGRVRTDataSource>
"""


def lidar_like(n, size, seed):
    """``n`` distinct points (x, y, z) in metres, 1 cm quantised, over a size x size tile."""
    rng = np.random.default_rng(seed)
    cm = np.round(rng.uniform(0.0, size, (n, 2)) * 100.0).astype(np.int64)
    _, first = np.unique(cm[:, 0] * (int(size * 100) + 1) + cm[:, 1], return_index=True)
    cm = cm[np.sort(first)]
    x, y = cm[:, 0] / 100.0, cm[:, 1] / 100.0
    z = (
        150.0
        + 25.0 * np.sin(x / 140.0) * np.cos(y / 90.0)
        + 0.015 * x
        + 8.0 * np.exp(-((x - 600.0) ** 2 + (y - 300.0) ** 2) / 5000.0)
        + rng.normal(0.0, 0.05, x.size)
    )
    return np.column_stack([X0 + x, Y0 + y, np.round(z * 100.0) / 100.0])


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def run_tin(xyz, bounds, res):
    tin, t_build = timed(lambda: TIN.from_points(xyz))
    dem, t_raster = timed(lambda: tin.rasterize(res, bounds=bounds))
    return tin, dem, t_build, t_raster


def run_scipy(xyz, centres, origin=(0.0, 0.0)):
    """LinearNDInterpolator on the points, with ``origin`` subtracted from x and y."""
    from scipy.interpolate import LinearNDInterpolator

    def go():
        interp = LinearNDInterpolator(xyz[:, :2] - origin, xyz[:, 2])
        return interp(centres[0] - origin[0], centres[1] - origin[1])

    return timed(go)


def run_gdal_grid(xyz, bounds, res, folder):
    csv = folder / "points.csv"
    with open(csv, "w") as f:
        f.write("x,y,z\n")
        np.savetxt(f, xyz, fmt="%.17g", delimiter=",")
    (folder / "points.vrt").write_text(VRT.format(csv=csv))
    shp = folder / "points.shp"
    subprocess.run(
        ["ogr2ogr", "-q", "-f", "ESRI Shapefile", str(shp), str(folder / "points.vrt")], check=True
    )
    left, bottom, right, top = bounds
    ncols, nrows = round((right - left) / res), round((top - bottom) / res)
    out = folder / "gdal.tif"
    cmd = [
        "gdal_grid",
        "-q",
        "-a",
        "linear:radius=0:nodata=-9999",
        "-zfield",
        "z",
        "-ot",
        "Float64",
        "-txe",
        repr(left),
        repr(right),
        "-tye",
        repr(bottom),
        repr(top),
        "-outsize",
        str(ncols),
        str(nrows),
        str(shp),
        str(out),
    ]
    _, seconds = timed(lambda: subprocess.run(cmd, check=True))
    import rasterio

    with rasterio.open(out) as ds:
        data = ds.read(1)
        data[data == ds.nodata] = np.nan
    return data, seconds, " ".join(cmd[:-2] + ["points.shp", "gdal.tif"])


def compare(name, ref, dem):
    both = ~np.isnan(ref) & ~np.isnan(dem)
    diff = np.abs(ref[both] - dem[both])
    only = int(np.count_nonzero(np.isnan(ref) != np.isnan(dem)))
    return f"| tin vs {name} | {diff.max():.3g} m | {int((diff > 1e-3).sum())} | {only} |"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--size", type=float, default=1000.0, help="tile side (m)")
    parser.add_argument("--res", type=float, default=1.0, help="DEM cell size (m)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--skip-scipy", action="store_true")
    parser.add_argument("--skip-gdal", action="store_true")
    parser.add_argument(
        "--local-scipy",
        action="store_true",
        help="also time scipy on coordinates shifted to the tile origin",
    )
    args = parser.parse_args(argv)

    import numba

    xyz = lidar_like(args.points, args.size, args.seed)
    bounds = (X0, Y0, X0 + args.size, Y0 + args.size)
    n_cells = round(args.size / args.res) ** 2
    print(
        f"{xyz.shape[0]:,} distinct points, {args.res:g} m DEM over {args.size:g} x "
        f"{args.size:g} m ({n_cells:,} cells); numba threads: {numba.get_num_threads()}; "
        f"cpus: {os.cpu_count()}"
    )

    warm = lidar_like(2000, 50.0, 0)  # compile / load the numba kernels, untimed
    TIN.from_points(warm).rasterize(1.0)

    tin, dem, t_build, t_raster = run_tin(xyz, bounds, args.res)
    t_tin = t_build + t_raster
    rows = [("tin", t_tin, f"build {t_build:.2f} s + rasterize {t_raster:.3f} s")]
    checks = []

    xs, ys = dem.cell_centers()
    centres = np.meshgrid(xs, ys)
    if not args.skip_scipy:
        ref, t_scipy = run_scipy(xyz, centres)
        rows.append(("scipy LinearNDInterpolator", t_scipy, "Qhull Delaunay + find_simplex"))
        checks.append(compare("scipy", ref, dem.data))
        if args.local_scipy:
            ref, t_local = run_scipy(xyz, centres, origin=(X0, Y0))
            rows.append(("scipy, x - x0 and y - y0", t_local, "the Qhull precision workaround"))
            checks.append(compare("scipy (local coordinates)", ref, dem.data))
    if not args.skip_gdal and shutil.which("gdal_grid") and shutil.which("ogr2ogr"):
        with tempfile.TemporaryDirectory() as tmp:
            ref, t_gdal, cmd = run_gdal_grid(xyz, bounds, args.res, Path(tmp))
        rows.append(("gdal_grid -a linear", t_gdal, f"`{cmd}`"))
        checks.append(compare("gdal_grid", ref, dem.data))

    timings = []
    for threads in sorted({numba.get_num_threads(), 1}, reverse=True):
        numba.set_num_threads(threads)
        best = min(timed(lambda: tin.rasterize(args.res, bounds=bounds))[1] for _ in range(3))
        timings.append((threads, best))
    numba.set_num_threads(max(t for t, _ in timings))

    print("\n| method | end to end (s) | tin speed-up | notes |")
    print("| --- | ---: | ---: | --- |")
    for name, seconds, note in rows:
        print(f"| {name} | {seconds:.2f} | {seconds / t_tin:.1f}x | {note} |")
    print("\n| rasterize only (TIN built) | seconds | cells/s |")
    print("| --- | ---: | ---: |")
    for threads, best in timings:
        print(f"| {threads} thread(s), best of 3 | {best:.3f} | {n_cells / best / 1e6:.1f} M |")
    if checks:
        print("\n| comparison (raw coordinates) | max abs diff | cells > 1 mm | nodata mismatch |")
        print("| --- | ---: | ---: | ---: |")
        print("\n".join(checks))


if __name__ == "__main__":
    main()

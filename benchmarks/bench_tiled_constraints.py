"""Tile growth of tiled runs with constraints (issue 18): counts and CPU time.

Usage::

    python benchmarks/bench_tiled_constraints.py [--cases autzen,boundary,field] [--out DIR]

Each case is one tiled run (serial executor, one process) of a float64 elevation band
with constraints, then the in-memory run of the same points and constraints; the two
DEMs must be the same bits (the script exits 1 otherwise). Reported per case: tiles,
tiles that grew, the tries of all tiles, the store reads (``read_region`` calls), the
store bins and points they returned (a bin counted each time it is read), and the CPU
seconds (``time.process_time``) and wall seconds of the tiled run. Counts do not depend
on the machine's load; CPU time depends on it less than wall time does.

Cases:

``autzen``
    ``data_samples/autzen_trim.laz`` with the bundled 3D contours and survey outline,
    10 ft cells, 250 ft tiles, ``max_edge`` 60 ft (what ``tin dem --tile-size 250``
    does in the tests).
``boundary``
    A synthetic 480 m x 480 m field (0.6 points/m^2, 1 cm steps) with a 4-corner
    boundary 20 m inside its edges: the data go on beyond every side. 1 m cells, 40 m
    tiles (144 tiles, 11 along each side).
``field``
    The same field with a long soft breakline across it, a hard one, and a lake (z
    given) with long straight shores; no boundary.

Run it twice in one sitting, once on each version of the code (``PYTHONPATH``), to
compare before and after.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
X0, Y0 = 500_000.0, 4_100_000.0
EPSG = 32610  # of the synthetic field's points and constraints


def _counting_reads(stats: dict[str, int]) -> Any:
    """Wrap the run's store reads to count calls, bins and points."""
    from tin.tiling import run as run_mod

    original = run_mod._StoreSource.read_region

    def read_region(self: Any, region: Any) -> np.ndarray:
        out = original(self, region)
        grid = region.grid
        cols, rows = grid.meeting(region.box)
        box_bins = np.zeros(grid.counts.shape, dtype=bool)
        box_bins[cols, rows] = True
        stats["reads"] += 1
        stats["bins"] += int(np.count_nonzero((box_bins | region.extra) & (grid.counts > 0)))
        stats["read"] += int(out.shape[0])
        return out

    run_mod._StoreSource.read_region = read_region
    return original


def _write_las(path: Path, xyz: np.ndarray) -> Path:
    import laspy
    import pyproj

    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = np.array([0.01, 0.01, 0.01])
    header.offsets = np.array([X0, Y0, 0.0])
    header.add_crs(pyproj.CRS.from_epsg(EPSG))
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.classification = np.full(len(xyz), 2, np.uint8)
    las.write(path)
    return path


def _field(folder: Path, side: float = 480.0, density: float = 0.6) -> tuple[Path, np.ndarray]:
    rng = np.random.default_rng(18)
    n = int(side * side * density)
    xy = np.round(np.column_stack([X0 + side * rng.random(n), Y0 + side * rng.random(n)]), 2)
    u, v = (xy[:, 0] - X0) / 37.0, (xy[:, 1] - Y0) / 23.0
    z = np.round(120.0 + 8.0 * np.sin(u) * np.cos(v) + 0.02 * (xy[:, 0] - X0), 2)
    path = _write_las(folder / "field.las", np.column_stack([xy, z]))
    import laspy

    las = laspy.read(path)
    return path, np.column_stack([las.x, las.y, las.z])  # as stored


def _case(name: str, folder: Path) -> tuple[list[Path], Any, dict[str, list[Path]], dict]:
    import shapely

    if name == "autzen":
        from tin import io

        laz = ROOT / "data_samples" / "autzen_trim.laz"
        constraints = {
            "breaklines": [ROOT / "data_samples" / "autzen_breaklines.gpkg"],
            "boundary": [ROOT / "data_samples" / "autzen_boundary.gpkg"],
        }
        opts = {"resolution": 10.0, "tile_size": 250.0, "max_edge": 60.0}
        return [laz], io.read(laz), constraints, opts
    import pyproj

    las, xyz = _field(folder)
    crs = pyproj.CRS.from_epsg(EPSG)
    opts = {"resolution": 1.0, "tile_size": 40.0}
    if name == "boundary":
        ring = shapely.Polygon([(X0 + 20.0, Y0 + 20.0), (X0 + 460.0, Y0 + 20.0),
                                (X0 + 460.0, Y0 + 460.0), (X0 + 20.0, Y0 + 460.0)])  # fmt: skip
        boundary = common.write_vector(folder / "b.gpkg", [ring], crs)
        return [las], xyz, {"boundary": [boundary]}, opts
    soft = shapely.LineString([(X0 + 5.3, Y0 + 30.1), (X0 + 470.7, Y0 + 440.4)])
    hard = shapely.LineString([(X0 + 10.2, Y0 + 400.9, 118.0), (X0 + 300.9, Y0 + 470.3, 126.0)])
    lake = shapely.Polygon([(X0 + 200.3, Y0 + 60.7), (X0 + 420.1, Y0 + 70.2),
                            (X0 + 410.4, Y0 + 200.9), (X0 + 210.6, Y0 + 190.3)])  # fmt: skip
    constraints = {
        "breaklines": [
            common.write_vector(folder / "soft.gpkg", [soft], crs),
            common.write_vector(folder / "hard.gpkg", [hard], crs),
        ],  # fmt: skip
        "lakes": [common.write_vector(folder / "lake.gpkg", [lake], crs, {"z": [119.25]})],
    }
    return [las], xyz, constraints, opts


def run_case(name: str, folder: Path) -> dict[str, Any]:
    import rasterio

    from tin.surface import TIN
    from tin.surface.bands import RasterSpec
    from tin.tiling.run import RasterTarget, TiledRun, run_tiled

    inputs, xyz, constraints, opts = _case(name, folder)
    target = RasterTarget(folder / f"{name}.tif", RasterSpec(band="elevation"), dtype="float64")
    given = {k: tuple((str(p), None) for p in v) for k, v in constraints.items()}
    stats = {"reads": 0, "bins": 0, "read": 0}
    from tin.tiling import run as run_mod

    original = _counting_reads(stats)
    try:
        run = TiledRun(inputs, opts["resolution"], tile_size=opts["tile_size"],
                       max_edge=opts.get("max_edge"), executor="serial", constraints=given,
                       work_dir=folder / f"work-{name}")  # fmt: skip
        wall, cpu, result = common.timed_cpu(run_tiled, run, [target])
        result.remove_work()
    finally:
        run_mod._StoreSource.read_region = original
    with rasterio.open(target.path) as src:
        dem = src.read(1)
    tin = TIN.from_points(xyz, crs=getattr(xyz, "crs", result.crs),
                          **{k: [str(p) for p in v] for k, v in constraints.items()})  # fmt: skip
    ref = tin.rasterize(opts["resolution"], max_edge=opts.get("max_edge")).data
    same = dem.shape == ref.shape and dem.tobytes() == ref.tobytes()
    return {
        "case": name, "points": len(tin.vertices), "tiles": result.tiles,
        "grew": result.tiles_grown, "reach": result.max_buffer, "cpu": cpu, "wall": wall,
        "same": same, **stats,
    }  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", default="autzen,boundary,field")
    parser.add_argument("--out", type=Path, default=None, help="work folder (default: temp)")
    args = parser.parse_args()
    import os

    rows = []
    with tempfile.TemporaryDirectory(dir=args.out) as tmp:
        for name in args.cases.split(","):
            folder = Path(tmp) / name
            folder.mkdir()
            rows.append(run_case(name, folder))
            r = rows[-1]
            print(
                f"{r['case']}: {r['points']} points, {r['tiles']} tiles, {r['grew']} grew "
                f"(reach {r['reach']:.1f}), {r['reads']} reads, {r['bins']} bins, "
                f"{r['read']} points read, "
                f"CPU {r['cpu']:.2f} s, wall {r['wall']:.2f} s, load {os.getloadavg()[0]:.1f}, "
                f"same bits: {r['same']}",
                flush=True,
            )
    return 0 if all(r["same"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())

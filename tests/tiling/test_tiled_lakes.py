"""Tiled constrained runs with a lake without ``z`` (its level found before the tiles,
tin.tiling.lakes) and ``max_edge = "auto"`` (tin.tiling.clipped): the same bits as one
in-memory constrained TIN, through the API and the CLI (refused on main before)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio
import shapely
from _lidar import CRS, X0, Y0, surface, write_las, write_vector

from tin import io
from tin.surface import TIN
from tin.surface.bands import RasterSpec
from tin.tiling.run import RasterTarget, TiledRun, run_tiled

REPO = Path(__file__).resolve().parents[2]


def tiled(paths, tmp_path, tile_size, constraints, max_edge=None):
    target = RasterTarget(tmp_path / f"dem_{tile_size:g}.tif", RasterSpec(), dtype="float64")
    given = {k: tuple((str(p), None) for p in v) for k, v in constraints.items()}
    run = TiledRun(paths, 1.0, tile_size=tile_size, executor="serial", constraints=given,
                   max_edge=max_edge)  # fmt: skip
    result = run_tiled(run, [target])
    result.remove_work()
    with rasterio.open(target.path) as src:
        return src.read(1)


def same_bits(a, b):
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def field(tmp_path_factory):
    """Two LAS files (a 120 x 80 m field split at x = 60); a lake without z across the
    split and every tile border, a hole, a soft breakline into the lake."""
    folder = tmp_path_factory.mktemp("lakes")
    rng = np.random.default_rng(11)
    xy = np.round(np.column_stack([X0 + 120 * rng.random(2500), Y0 + 80 * rng.random(2500)]), 2)
    xyz = np.column_stack([xy, np.round(surface(xy[:, 0], xy[:, 1]), 2)])
    left = xyz[:, 0] < X0 + 60
    paths = [write_las(folder / "a.las", xyz[left]), write_las(folder / "b.las", xyz[~left])]
    lake = shapely.Polygon([(X0 + 40.3, Y0 + 20.7), (X0 + 62.0, Y0 + 18.1), (X0 + 75.1, Y0 + 25.2),
                            (X0 + 70.4, Y0 + 50.9), (X0 + 45.6, Y0 + 45.3)])  # fmt: skip
    hole = shapely.Polygon([(X0 + 90.2, Y0 + 50.1), (X0 + 110.7, Y0 + 55.3),
                            (X0 + 100.5, Y0 + 72.8)])  # fmt: skip
    soft = shapely.LineString([(X0 + 20.5, Y0 + 70.3), (X0 + 60.2, Y0 + 35.1)])
    constraints = {
        "lakes": [write_vector(folder / "lake.gpkg", [lake])],
        "holes": [write_vector(folder / "hole.gpkg", [hole])],
        "breaklines": [write_vector(folder / "soft.gpkg", [soft])],
    }
    xyz = np.concatenate([io.read_las(p).xyz for p in paths])  # as stored (1 cm steps)
    return folder, paths, xyz, constraints, lake


def in_memory(xyz, constraints):
    return TIN.from_points(xyz, crs=CRS, **{k: [str(p) for p in v] for k, v in constraints.items()})


@pytest.mark.parametrize("tile_size", [20.0, 45.0])
def test_lake_without_z_across_tiles_and_files_equals_one_run(field, tmp_path, tile_size):
    """The level is the in-memory one (the same float), lower than every shoreline
    vertex's height (a crossing with the TIN's edges), and the DEMs are the same bits."""
    _, paths, xyz, constraints, lake = field
    tin = in_memory(xyz, constraints)
    level = float(tin.lake_levels[0])
    ring = np.asarray(lake.exterior.coords)[:-1]
    assert level < TIN.from_points(xyz).interpolate(ring[:, 0], ring[:, 1]).min()
    ref = tin.rasterize(1.0)
    dem = tiled(paths, tmp_path, tile_size, constraints)
    assert same_bits(dem, ref.data)
    rows, cols = np.indices(dem.shape)
    t = ref.transform
    x, y = t.c + (cols + 0.5) * t.a, t.f + (rows + 0.5) * t.e
    inside = shapely.contains(lake.buffer(-1.0), shapely.points(x, y))
    assert inside.sum() > 300
    assert (dem[inside] == level).all()


def test_auto_max_edge_counts_and_area_as_one_run(field, tmp_path):
    """The tiled run's vertex count of the clipped TIN is the in-memory one exactly, its
    area to rounding, so "auto" is the same length and the DEMs the same bits."""
    from tin.mesh.frame import local_frame
    from tin.tiling.clipped import clipped_size
    from tin.tiling.constrained import read_tile_constraints
    from tin.tiling.memory import hull_in_frame
    from tin.tiling.store import PointStore

    _, _, xyz, constraints, _ = field
    tin = in_memory(xyz, constraints)
    store = PointStore(tmp_path / "store", X0 - 1, Y0 - 1, 10.0)
    with store.writer(0) as w:
        w.append(xyz)
    store.finalize()
    frame = local_frame(xyz[:, :2], xyz[:, 2])
    given = {k: tuple((str(p), None) for p in v) for k, v in constraints.items()}
    level = float(tin.lake_levels[0])
    tc = read_tile_constraints(given, CRS, frame, hull_in_frame(xyz[:, :2], frame),
                               lake_level=lambda i, lake: level)  # fmt: skip
    count, area = clipped_size(tc, store, xyz[:, :2])
    assert count == tin.n_vertices
    assert area == pytest.approx(tin.area.planimetric, rel=1e-12)


def test_auto_max_edge_with_a_boundary_tiled_equals_one_run(field, tmp_path):
    """A boundary that cuts the field and the lake: the clipped count and area."""
    folder, paths, xyz, constraints, _ = field
    outline = shapely.Polygon([(X0 + 3.3, Y0 + 4.1), (X0 + 115.2, Y0 + 10.7),
                               (X0 + 108.9, Y0 + 77.6), (X0 + 50.1, Y0 + 30.2),
                               (X0 + 6.6, Y0 + 70.2)])  # fmt: skip
    both = {**constraints, "boundary": [write_vector(folder / "outline.gpkg", [outline])]}
    tin = in_memory(xyz, both)
    ref = tin.rasterize(1.0, max_edge="auto")
    assert not same_bits(ref.data, tin.rasterize(1.0).data)  # auto removes triangles
    dem = tiled(paths, tmp_path, 30.0, both, max_edge="auto")
    assert same_bits(dem, ref.data)


def test_cli_tiled_dem_with_a_lake_and_default_max_edge(field, tmp_path):
    """``tin dem folder/ out.tif -r 1 --tile-size 25 --breaklines F --lakes L`` with no
    --max-edge (so "auto") and a lake without z, both refused on main: the GeoTIFF read
    back equals the in-memory ``tin dem`` of the same files."""
    folder, paths, _, constraints, _ = field
    laz = tmp_path / "las"
    laz.mkdir()
    for p in paths:
        (laz / p.name).symlink_to(p)
    flags = ["-r", "1", "--dtype", "float64", "--breaklines", str(constraints["breaklines"][0]),
             "--lakes", str(constraints["lakes"][0])]  # fmt: skip
    outs = {}
    for name, inputs, extra in (("tiled", [str(laz)], ["--tile-size", "25"]),
                                ("memory", [str(p) for p in paths], [])):  # fmt: skip
        out = tmp_path / f"{name}.tif"
        cmd = [sys.executable, "-m", "tin", "dem", *inputs, str(out), *flags, *extra]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=600)
        assert proc.returncode == 0, proc.stderr
        with rasterio.open(out) as src:
            outs[name] = (src.read(1), src.transform, src.nodata)
    (a, ta, na), (b, tb, nb) = outs["tiled"], outs["memory"]
    assert ta == tb and (na == nb or (np.isnan(na) and np.isnan(nb)))
    assert same_bits(a, b)
    assert np.isnan(a).any() and np.isfinite(a).sum() > 5000

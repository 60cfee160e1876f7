"""Tiled runs with breaklines, a boundary, holes and lakes (tin.tiling.constrained): every
cell, bit for bit, equals one in-memory constrained TIN (``TIN.from_points`` with the same
constraints) rasterized on its own grid."""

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
LAZ = REPO / "data_samples" / "autzen_trim.laz"
BREAKLINES = REPO / "data_samples" / "autzen_breaklines.gpkg"
BOUNDARY = REPO / "data_samples" / "autzen_boundary.gpkg"


def tiled(inputs, tmp_path, resolution, tile_size, constraints, bands=("elevation",), **kw):
    targets = [
        RasterTarget(tmp_path / f"{b}_{tile_size:g}.tif", RasterSpec(band=b), dtype="float64")
        for b in bands
    ]
    given = {k: tuple((str(p), None) for p in v) for k, v in constraints.items()}
    run = TiledRun(inputs, resolution, tile_size=tile_size, executor="serial",
                   constraints=given, **kw)  # fmt: skip
    result = run_tiled(run, targets)
    result.remove_work()
    out = []
    for t in targets:
        with rasterio.open(t.path) as src:
            out.append(src.read(1))
    return result, out


def in_memory(xyz, constraints, crs=None):
    return TIN.from_points(xyz, crs=crs, **{k: [str(p) for p in v] for k, v in constraints.items()})


def same_bits(a, b):
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def autzen():
    """The ground points (as the tiled reader's classes="auto"), the bundled 3D contours
    and outline, and the in-memory DEM and slope (10 ft, max_edge 60 ft)."""
    cloud = io.read(LAZ)
    constraints = {"breaklines": [BREAKLINES], "boundary": [BOUNDARY]}
    tin = in_memory(cloud, constraints)
    dem, slope = (tin.rasterize(10.0, band=b, max_edge=60.0).data for b in ("elevation", "slope"))
    return cloud, constraints, dem, slope


def test_autzen_breaklines_and_boundary_tiled_equal_one_run(autzen, tmp_path):
    """The 3D contours and the survey outline (across every border tile): the same bits,
    and different from the TIN without constraints."""
    cloud, constraints, expected, expected_slope = autzen
    result, (dem, slope) = tiled(LAZ, tmp_path, 10.0, 400.0, constraints,
                                 bands=("elevation", "slope"), max_edge=60.0)  # fmt: skip
    assert result.tiles == 6
    assert same_bits(dem, expected)
    assert same_bits(slope, expected_slope)
    plain = TIN.from_points(cloud).rasterize(10.0, max_edge=60.0).data
    assert not same_bits(dem, plain)
    assert np.isnan(dem).sum() > np.isnan(plain).sum()  # the cut along the boundary


@pytest.fixture(scope="module")
def field(tmp_path_factory):
    """Two LAS files (a 120 x 80 m field split at x = 60), a lake with a z level across
    the split and the tile borders, a hole, two crossing soft breaklines (one into the
    lake) and a hard one."""
    folder = tmp_path_factory.mktemp("field")
    rng = np.random.default_rng(7)
    xy = np.round(np.column_stack([X0 + 120 * rng.random(3000), Y0 + 80 * rng.random(3000)]), 2)
    xyz = np.column_stack([xy, np.round(surface(xy[:, 0], xy[:, 1]), 2)])
    left = xyz[:, 0] < X0 + 60
    paths = [write_las(folder / "a.las", xyz[left]), write_las(folder / "b.las", xyz[~left])]
    lake = shapely.Polygon([(X0 + 40.3, Y0 + 20.7), (X0 + 75.1, Y0 + 25.2),
                            (X0 + 70.4, Y0 + 50.9), (X0 + 45.6, Y0 + 45.3)])  # fmt: skip
    hole = shapely.Polygon([(X0 + 90.2, Y0 + 50.1), (X0 + 110.7, Y0 + 55.3),
                            (X0 + 100.5, Y0 + 72.8)])  # fmt: skip
    soft = shapely.LineString([(X0 + 5.3, Y0 + 60.1), (X0 + 85.7, Y0 + 75.4)])
    # crosses the first (a crossing point off hard lines: the points' TIN's height) and
    # the shoreline, and ends in the lake (both at the lake's level)
    into = shapely.LineString([(X0 + 20.5, Y0 + 70.3), (X0 + 60.2, Y0 + 35.1)])
    hard = shapely.LineString([(X0 + 10.2, Y0 + 5.9, 118.0), (X0 + 110.9, Y0 + 30.3, 126.0)])
    constraints = {
        "lakes": [write_vector(folder / "lake.gpkg", [lake], fields={"z": [119.25]})],
        "holes": [write_vector(folder / "hole.gpkg", [hole])],
        "breaklines": [
            write_vector(folder / "soft.gpkg", [soft, into]),
            write_vector(folder / "hard.gpkg", [hard]),
        ],  # fmt: skip
    }
    xyz = np.concatenate([io.read_las(p).xyz for p in paths])  # as stored (1 cm steps)
    return paths, xyz, constraints, lake, hole


@pytest.fixture(scope="module")
def field_dem(field):
    _, xyz, constraints, _, _ = field
    return in_memory(xyz, constraints, CRS).rasterize(1.0)


@pytest.mark.parametrize("tile_size", [30.0, 45.0])
def test_lake_hole_and_breaklines_across_tiles_equal_one_run(field, field_dem, tmp_path, tile_size):
    """Tiles smaller than the breaklines, the lake and the hole, and larger ones."""
    paths, _, constraints, lake, hole = field
    _, (dem,) = tiled(paths, tmp_path, 1.0, tile_size, constraints)
    ref = field_dem
    assert same_bits(dem, ref.data)
    # the lake is flat at its level, the hole has no data (cell centres well inside)
    rows, cols = np.indices(dem.shape)
    x, y = ref.transform * (cols + 0.5, rows + 0.5)
    centres = shapely.points(x, y)
    in_lake = shapely.contains(lake.buffer(-1.0), centres)
    in_hole = shapely.contains(hole.buffer(-1.0), centres)
    assert in_lake.sum() > 300 and in_hole.sum() > 50
    assert (dem[in_lake] == 119.25).all()
    assert np.isnan(dem[in_hole]).all()


def test_cli_tiled_dem_with_breaklines_and_boundary(autzen, tmp_path):
    """``tin dem folder/ --tile-size --breaklines --boundary`` (refused before): the
    GeoTIFF read back equals the in-memory constrained DEM; 250 ft tiles are shorter
    than every contour (each over 300 ft long)."""
    _, _, expected, _ = autzen
    folder = tmp_path / "laz"
    folder.mkdir()
    (folder / "autzen.laz").symlink_to(LAZ)
    out = tmp_path / "dem.tif"
    cmd = [sys.executable, "-m", "tin", "dem", str(folder), str(out), "-r", "10",
           "--tile-size", "250", "--max-edge", "60", "--dtype", "float64",
           "--breaklines", str(BREAKLINES), "--boundary", str(BOUNDARY)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=600)
    assert proc.returncode == 0, proc.stderr
    with rasterio.open(out) as src:
        dem = src.read(1)
        assert src.crs is not None
    assert same_bits(dem, expected)


def test_the_api_refuses_what_tiles_cannot_match(field, tmp_path):
    paths, _, constraints, _, _ = field
    lakes = {"lakes": constraints["lakes"]}
    with pytest.raises(ValueError, match="points per cell"):
        tiled(paths, tmp_path, 1.0, 25.0, lakes, bands=("count",))

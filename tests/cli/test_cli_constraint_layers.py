"""Choosing one layer of a multi-layer vector file for ``--breaklines``, ``--boundary``,
``--holes`` and ``--lakes``: ``FILE|layername=NAME`` and ``FILE|layerid=N`` (the QGIS
data source form). A two-layer GeoPackage is written with pyogrio, ``tin dem`` runs in a
subprocess and the DEM is read back with rasterio."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tin.cli import main
from tin.cli.args import vector_source_arg

pyogrio = pytest.importorskip("pyogrio")
shapely = pytest.importorskip("shapely")
rasterio = pytest.importorskip("rasterio")

REPO = Path(__file__).resolve().parents[2]
CRS = "EPSG:32610"
RIDGE_Z = 100.0  # the plane is z = 0.1 x (0 to 10): the ridge stands far above it
RIDGE_Y = 50.5  # a row of cell centres (1 m cells from 0): the DEM is asked on the line


@pytest.fixture
def two_layers(tmp_path):
    """points.csv: a 2 m grid on the plane z = 0.1 x over [0, 100]^2; both.gpkg: layer
    "ridge" (a 3D line at RIDGE_Z) and layer "outline" (a square polygon)."""
    g = np.arange(0.0, 101.0, 2.0)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    np.savetxt(
        tmp_path / "points.csv",
        np.column_stack([x, y, 0.1 * x]),
        delimiter=",",
        header="x,y,z",
        comments="",
    )
    path = tmp_path / "both.gpkg"
    ridge = shapely.LineString([(30.0, RIDGE_Y, RIDGE_Z), (70.0, RIDGE_Y, RIDGE_Z)])
    outline = shapely.Polygon([(20, 20), (80, 20), (80, 80), (20, 80)])
    for i, (name, geometry) in enumerate((("ridge", ridge), ("outline", outline))):
        pyogrio.raw.write(
            str(path),
            shapely.to_wkb(np.array([geometry], dtype=object)),
            [],
            [],
            layer=name,
            driver="GPKG",
            geometry_type=geometry.geom_type + (" Z" if geometry.has_z else ""),
            crs=CRS,
            append=i > 0,
        )
    assert [n for n, _ in pyogrio.list_layers(path)] == ["ridge", "outline"]
    return tmp_path


def run_tin(*args):
    return subprocess.run(
        [sys.executable, "-m", "tin", *map(str, args), "--quiet"],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        timeout=900,
    )


def test_dem_with_a_layer_of_each_file_by_name_and_by_index(two_layers):
    """--breaklines by layer name, --boundary by layer index: the DEM is the ridge's
    height along the line, the plane elsewhere inside, nodata outside the square."""
    gpkg = two_layers / "both.gpkg"
    out = two_layers / "dem.tif"
    done = run_tin(
        "dem", two_layers / "points.csv", out, "-r", "1", "--crs", CRS,
        "--bounds", 0, 0, 100, 100, "--max-edge", "none",
        "--breaklines", f"{gpkg}|layername=ridge", "--boundary", f"{gpkg}|layerid=1",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with rasterio.open(out) as src:
        dem = src.read(1, masked=True).astype(np.float64).filled(np.nan)
        rows, cols = np.indices(dem.shape)
        cx, cy = (np.asarray(v).reshape(dem.shape) for v in src.xy(rows.ravel(), cols.ravel()))
    inside = (cx > 20.5) & (cx < 79.5) & (cy > 20.5) & (cy < 79.5)
    outside = (cx < 19.5) | (cx > 80.5) | (cy < 19.5) | (cy > 80.5)
    assert np.isnan(dem[outside]).all() and outside.sum() > 4000
    on_line = (cy == RIDGE_Y) & (cx > 30.0) & (cx < 70.0)
    assert on_line.sum() == 40
    np.testing.assert_allclose(dem[on_line], RIDGE_Z, rtol=0, atol=1e-9)
    # the triangles next to the ridge slope up to it; farther than one grid spacing
    # (2 m) plus a cell from the line (and from its ends) the plane is untouched
    away = inside & ~((np.abs(cy - RIDGE_Y) < 3.5) & (cx > 26.5) & (cx < 73.5))
    np.testing.assert_allclose(dem[away], 0.1 * cx[away], rtol=1e-6)  # float32 cells


def test_a_missing_layer_is_one_line_listing_the_layers(two_layers):
    gpkg = two_layers / "both.gpkg"
    out = two_layers / "dem.tif"
    done = run_tin(
        "dem", two_layers / "points.csv", out, "-r", "1", "--crs", CRS,
        "--breaklines", f"{gpkg}|layername=ridges",
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if not line.startswith("compiling")]
    assert lines[0] == (
        f"error: tin dem: --breaklines: {gpkg}: no layer 'ridges' (layers: ridge, outline); "
        'did you mean "ridge"?'
    ), lines
    assert lines[1:] == ["nothing was read or written"]
    assert "Traceback" not in done.stderr and not out.exists()


def _error(args, capsys):
    code = main(args)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("compiling")]
    return code, lines


@pytest.mark.parametrize(
    ("flag", "value", "wanted"),
    [
        ("--boundary", "both.gpkg|layerid=2", "both.gpkg: no layer 2 (it has 2: ridge, outline)"),
        (
            "--breaklines",
            "both.gpkg",  # no layer: both are read, and "outline" holds a polygon
            "both.gpkg: layer 'outline', feature 0 (FID 1): a Polygon, not a line",
        ),
        ("--holes", "both.gpkg|layername=ridge", "a LineString, not a polygon"),
    ],
)
def test_layer_problems_name_the_flag_the_file_and_the_layer(
    flag, value, wanted, two_layers, monkeypatch, capsys
):
    monkeypatch.chdir(two_layers)
    code, lines = _error(
        ["dem", "points.csv", "o.tif", "-r", "1", "--crs", CRS, flag, value], capsys
    )
    assert code == 2
    assert lines[0].startswith(f"error: tin dem: {flag}: ") and wanted in lines[0], lines
    assert lines[1:] == ["nothing was read or written"] and not Path("o.tif").exists()


def test_a_file_of_several_layers_read_whole_says_how_to_choose_one(
    two_layers, monkeypatch, capsys
):
    monkeypatch.chdir(two_layers)
    code, lines = _error(
        ["contours", "points.csv", "o.gpkg", "-i", "1", "--crs", CRS, "--lakes", "both.gpkg"],
        capsys,
    )
    assert code == 2
    assert lines[0].endswith(
        "; every layer of the file is read (ridge, outline): choose one with "
        'layer = "NAME" in a pipeline, FILE|layername=NAME on the command line'
    ), lines


@pytest.mark.parametrize(
    ("text", "wanted"),
    [
        ("a.gpkg", "a.gpkg"),
        (r"C:\data\roads.gpkg", r"C:\data\roads.gpkg"),
        (r"C:\d\r.gpkg|layername=main roads", {"path": r"C:\d\r.gpkg", "layer": "main roads"}),
        ("a.gpkg|layerid=0", {"path": "a.gpkg", "layer": 0}),
        ("a.gpkg|layername=x|y", {"path": "a.gpkg", "layer": "x|y"}),
    ],
)  # fmt: skip
def test_the_layer_suffix_is_parsed(text, wanted):
    assert vector_source_arg(text) == wanted


@pytest.mark.parametrize(
    ("text", "wanted"),
    [
        ("a.gpkg|layername=", "the layer name after layername= is empty"),
        ("a.gpkg|layerid=-1", "layerid must be a 0-based layer index, got '-1'"),
        ("a.gpkg|layer=roads", "unknown 'layer' after '|' (choose a layer with"),
    ],
)
def test_a_bad_layer_suffix_is_refused(text, wanted):
    with pytest.raises(argparse.ArgumentTypeError, match=r".*") as info:
        vector_source_arg(text)
    assert wanted in str(info.value)


def test_an_existing_file_with_a_bar_in_its_name_is_taken_whole(tmp_path):
    odd = tmp_path / "a|layername=b.gpkg"
    odd.write_bytes(b"")
    assert vector_source_arg(str(odd)) == str(odd)


def test_a_bad_suffix_through_the_cli_is_exit_2(two_layers, monkeypatch, capsys):
    monkeypatch.chdir(two_layers)
    code, lines = _error(
        ["dem", "points.csv", "o.tif", "-r", "1", "--breaklines", "both.gpkg|layer=ridge"],
        capsys,
    )
    assert code == 2, lines  # argparse: the usage, then the error in one line
    assert lines[-1].startswith("tin dem: error: argument --breaklines: ")
    assert "unknown 'layer' after '|'" in lines[-1]
    assert not Path("o.tif").exists()


def test_voronoi_cells_cut_to_a_boundary_layer(two_layers):
    """``tin voronoi --boundary FILE|layername=...``: the cells (read back with pyogrio)
    tile the square exactly and each holds its site; the grid's own cells inside the
    square are the 2 m squares around the points."""
    gpkg = two_layers / "both.gpkg"
    out = two_layers / "cells.gpkg"
    done = run_tin(
        "voronoi", two_layers / "points.csv", out, "--crs", CRS,
        "--boundary", f"{gpkg}|layername=outline",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    _, _, wkb, (site, z, area) = pyogrio.raw.read(out, columns=["site", "z", "area"])
    cells = shapely.from_wkb(wkb)
    square = shapely.Polygon([(20, 20), (80, 20), (80, 80), (20, 80)])
    assert abs(float(np.sum(shapely.area(cells))) - square.area) < 1e-9 * square.area
    assert abs(shapely.union_all(cells).area - square.area) < 1e-9 * square.area
    np.testing.assert_allclose(area, shapely.area(cells), rtol=1e-9)
    # sites: the 31 x 31 grid points in the closed square (rows of points.csv)
    g = np.arange(0.0, 101.0, 2.0)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    assert (
        sorted(site.tolist())
        == np.flatnonzero((x >= 20) & (x <= 80) & (y >= 20) & (y <= 80)).tolist()
    )
    assert shapely.intersects(cells, shapely.points(x[site], y[site])).all()
    np.testing.assert_allclose(z, 0.1 * x[site], rtol=1e-12)
    inner = (x[site] > 20) & (x[site] < 80) & (y[site] > 20) & (y[site] < 80)
    np.testing.assert_allclose(shapely.area(cells[inner]), 4.0, rtol=1e-9)

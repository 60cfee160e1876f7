"""``tin dem`` and ``tin contours`` with ``--breaklines``, ``--boundary``, ``--holes`` and
``--lakes``: bad files are refused in one line naming the flag and the file, exit 2,
before any point is read and with nothing written."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from tin.cli import main
from tin.pipeline import stages as stage_impl

pyogrio = pytest.importorskip("pyogrio")
shapely = pytest.importorskip("shapely")

REPO = Path(__file__).resolve().parents[2]
BREAKLINES = REPO / "data_samples" / "autzen_breaklines.gpkg"
BOUNDARY = REPO / "data_samples" / "autzen_boundary.gpkg"


def write_gpkg(path, geometries, crs="EPSG:2994"):
    with warnings.catch_warnings():  # pyogrio warns about a file without a CRS
        warnings.simplefilter("ignore", UserWarning)
        pyogrio.raw.write(
            str(path),
            shapely.to_wkb(np.array(geometries, dtype=object)),
            [],
            [],
            layer="features",
            driver="GPKG",
            geometry_type=geometries[0].geom_type,
            crs=crs,
        )
    return path


@pytest.fixture
def no_reading(monkeypatch):
    """Make reading points fail loudly: the checks must come first."""

    def refuse(*args, **kwargs):
        raise AssertionError("points were read")

    for name in ("read_las_stage", "read_text_stage", "read_raster_stage"):
        monkeypatch.setattr(stage_impl, name, refuse)


@pytest.fixture
def bad_files(tmp_path):
    write_gpkg(tmp_path / "points.gpkg", [shapely.Point(636500, 849200)])
    write_gpkg(
        tmp_path / "nocrs.gpkg", [shapely.LineString([(636500, 849200), (636600, 849300)])], None
    )
    (tmp_path / "notes.txt").write_text("roads")
    return tmp_path


CASES = [
    ("--breaklines", "missing.gpkg", "missing.gpkg: no such file"),
    ("--breaklines", "notes.txt", "notes.txt: not a vector file (suffix '.txt'"),
    ("--breaklines", "points.gpkg", "layer 'features', feature 0 (FID 1): a Point, not a line"),
    ("--breaklines", "nocrs.gpkg", "layer 'features' has no CRS, but the points are in"),
    ("--boundary", str(BREAKLINES), "feature 0 (FID 1): a LineString, not a polygon"),
    ("--holes", "points.gpkg", "feature 0 (FID 1): a Point, not a polygon"),
    ("--lakes", "missing.gpkg", "missing.gpkg: no such file"),
]


@pytest.mark.parametrize(("flag", "name", "wanted"), CASES)
@pytest.mark.parametrize("command", ["dem", "contours"])
def test_bad_constraint_files(
    command, flag, name, wanted, bad_files, sample_laz, no_reading, monkeypatch, capsys
):
    monkeypatch.chdir(bad_files)
    out = bad_files / ("out.tif" if command == "dem" else "out.gpkg")
    size = ["-r", "10"] if command == "dem" else ["-i", "5"]
    code = main(
        [command, str(sample_laz), str(out), *size, "--breaklines", str(BREAKLINES), flag, name]
    )
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [line for line in err.splitlines() if not line.startswith("compiling")]
    assert lines[0].startswith(f"error: tin {command}: {flag}: ")
    assert wanted in lines[0]
    assert lines[1:] == ["nothing was read or written"]
    assert not out.exists()


def test_every_problem_is_listed(bad_files, sample_laz, no_reading, monkeypatch, capsys):
    monkeypatch.chdir(bad_files)
    code = main(
        ["dem", str(sample_laz), "o.tif", "-r", "10", "--breaklines", "missing.gpkg"]
        + ["--breaklines", "points.gpkg", "--lakes", "notes.txt"]
    )
    err = capsys.readouterr().err
    assert code == 2 and "3 problems in the configuration" in err
    assert "--breaklines: " in err and "--lakes: " in err and not Path("o.tif").exists()


def test_tiled_dem_with_constraints_is_refused(tmp_path, sample_laz, no_reading, capsys):
    out = tmp_path / "dem.tif"
    code = main(
        ["dem", str(sample_laz), str(out), "-r", "10", "--tile-size", "500"]
        + ["--breaklines", str(BREAKLINES)]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert "error: tin dem: --breaklines: breaklines, boundaries, holes and lakes are not " in err
    assert "available in a tiled run yet" in err and not out.exists()


def test_through_a_subprocess(tmp_path, sample_laz):
    """The one-line error as a user sees it: exit 2, no traceback, nothing written."""
    out = tmp_path / "dem.tif"
    done = subprocess.run(
        [sys.executable, "-m", "tin", "dem", str(sample_laz), str(out), "-r", "10"]
        + ["--breaklines", str(BREAKLINES), "--boundary", str(tmp_path / "nope.gpkg")],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        timeout=300,
    )
    assert done.returncode == 2
    assert f"error: tin dem: --boundary: {tmp_path / 'nope.gpkg'}: no such file" in done.stderr
    assert "Traceback" not in done.stderr and not out.exists()


def test_the_flags_are_in_the_help(capsys):
    for command in ("dem", "contours"):
        assert main([command, "--help"]) == 0
        text = capsys.readouterr().out
        for flag in ("--breaklines FILE", "--boundary FILE", "--holes FILE", "--lakes FILE"):
            assert flag in text

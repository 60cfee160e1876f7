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


# ---------------------------------------------------------------------------- end to end
RAISE = 3.0  # ft: the bundled contour lines lifted into a levee the ground points lack


def run_tin(*args):
    done = subprocess.run(
        [sys.executable, "-m", "tin", *map(str, args), "--quiet"],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        timeout=900,
    )
    assert done.returncode == 0, done.stderr
    return done


def test_dem_follows_hard_breaklines_and_the_boundary(tmp_path, sample_laz):
    """The bundled contour lines lie on the TIN of the ground points, so the lines are
    raised by 3 ft into a levee first: the unconstrained DEM along them is the ground
    (their level), the constrained one the levee (level + 3). Cells are read back with
    rasterio, the lines and the boundary with pyogrio and shapely."""
    import rasterio

    meta, _, wkb, (levels,) = pyogrio.raw.read(BREAKLINES, columns=["elevation"])
    lines = shapely.from_wkb(wkb)
    raised = [
        shapely.LineString(
            np.column_stack(
                [shapely.get_coordinates(g), np.full(len(shapely.get_coordinates(g)), v + RAISE)]
            )
        )
        for g, v in zip(lines, levels, strict=True)
    ]
    pyogrio.raw.write(
        str(tmp_path / "levee.gpkg"),
        shapely.to_wkb(np.array(raised, dtype=object)),
        [levels + RAISE],
        ["elevation"],
        layer="levee",
        driver="GPKG",
        geometry_type="LineString Z",
        crs=meta["crs"],
    )
    x0, y0, x1, y1 = shapely.total_bounds(lines)
    bounds = [np.floor(x0), np.floor(y0), np.ceil(x1), np.ceil(y1)]
    common = [sample_laz, "-r", "1", "--bounds", *bounds, "--max-edge", "none"]
    run_tin("dem", common[0], tmp_path / "plain.tif", *common[1:])
    run_tin(
        "dem", common[0], tmp_path / "levee.tif", *common[1:],
        "--breaklines", tmp_path / "levee.gpkg", "--boundary", BOUNDARY,
    )  # fmt: skip
    with rasterio.open(tmp_path / "plain.tif") as src:
        plain = src.read(1).astype(np.float64)
        transform = src.transform
    with rasterio.open(tmp_path / "levee.tif") as src:
        levee = src.read(1).astype(np.float64)
        assert src.transform == transform and src.crs.to_epsg() == 2994
    rows, cols = np.indices(plain.shape)
    x, y = rasterio.transform.xy(transform, rows.ravel(), cols.ravel())
    centres = shapely.points(np.asarray(x), np.asarray(y))

    # outside the boundary: nodata; inside: data (the unconstrained DEM covers the hull)
    (outline,) = shapely.from_wkb(pyogrio.raw.read(BOUNDARY)[2])
    inside = shapely.contains_xy(outline, np.asarray(x), np.asarray(y)).reshape(plain.shape)
    far = shapely.distance(outline.exterior, centres).reshape(plain.shape) > 1e-6
    assert np.isnan(levee[~inside & far]).all() and (~inside & far).sum() > 1000
    assert not np.isnan(levee[inside & far]).any()

    # within 0.05 ft of a line (and inside the boundary): the levee, not the ground. A
    # cell centre next to a line is not on it: where a ground point lies a hair from the
    # line the facet between is steep, so the levee is asked of most cells, not all.
    def within(geometry, distance: float) -> np.ndarray:
        # cells whose centre is within `distance` of `geometry`: a prepared buffer (32
        # segments a quarter circle: 0.2 % short of the distance at the round ends) is
        # ~1000 x faster than shapely.distance on every cell
        zone = shapely.buffer(geometry, distance, quad_segs=32)
        shapely.prepare(zone)
        return shapely.contains_xy(zone, np.asarray(x), np.asarray(y)).reshape(plain.shape)

    for line, level in zip(lines, levels, strict=True):
        near = within(line, 0.05) & inside & far
        assert near.sum() >= 10, level
        off = np.abs(levee[near] - (level + RAISE))
        assert np.median(off) < 0.05 and np.quantile(off, 0.9) < 0.3, (level, off.max())
        assert np.abs(plain[near] - level).max() < 0.1  # the lines lie on the ground TIN
        assert np.median(levee[near] - plain[near]) > RAISE - 0.05
    # farther than 60 ft from every line and from the boundary's edges: untouched
    everything = shapely.union(shapely.MultiLineString(list(lines)), outline.exterior)
    away = ~within(everything, 60.5) & inside
    assert away.sum() > 10_000
    np.testing.assert_array_equal(levee[away], plain[away])


def test_tin_stages_documents_the_keys(capsys):
    assert main(["stages", "triangulate"]) == 0
    out = capsys.readouterr().out
    for key in ("breaklines", "boundary", "holes", "lakes"):
        line = next(line for line in out.splitlines() if line.split()[:1] == [key])
        assert "path | {path, layer} | [paths or tables]; optional." in line


def test_other_methods_are_refused_up_front(tmp_path, sample_laz, no_reading, capsys):
    out = tmp_path / "dem.tif"
    code = main(
        ["dem", str(sample_laz), str(out), "-r", "10", "--method", "natural"]
        + ["--breaklines", str(BREAKLINES)]
    )
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert "error: tin dem: --method: method = 'natural' is not available with breaklines" in err


def test_a_boundary_beyond_the_points_is_a_plain_error(tmp_path):
    """A boundary vertex outside the points' hull is a data problem, said in one line
    naming the feature, not an "internal error" (it was, through ``tin dem``)."""
    rng = np.random.default_rng(3)
    xyz = np.column_stack([rng.uniform(0, 100, 400), rng.uniform(0, 100, 400), rng.random(400)])
    points = tmp_path / "points.csv"
    np.savetxt(points, xyz, delimiter=",", header="x,y,z", comments="", fmt="%.3f")
    ring = shapely.Polygon([(10, 10), (150, 10), (90, 90), (10, 90)])  # (150, 10): beyond
    boundary = write_gpkg(tmp_path / "outline.gpkg", [ring], "EPSG:32633")
    out = tmp_path / "dem.tif"
    done = subprocess.run(
        [sys.executable, "-m", "tin", "dem", str(points), str(out), "-r", "5"]
        + ["--crs", "EPSG:32633", "--boundary", str(boundary), "--quiet"],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        timeout=900,
    )
    assert done.returncode == 1, done.stderr
    assert "internal error" not in done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and "boundary[0]" in lines[0] and "convex hull" in lines[0], lines
    assert not out.exists() and list(tmp_path.glob("dem*")) == []

"""Settings that used to pass validation and then fail, hang or run for hours (issue 16,
items 8-10), each through the command line: a glob over a loop of folder links, a
raster far larger than its data or the disk, and tiled-run settings that were only
checked after every point had been read."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyproj
import pytest
import rasterio
from _lidar import lidar_files, reference, write_las

_REPO = Path(__file__).resolve().parents[2]


def tin(*args: object, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m tin ARGS`` in ``cwd`` (this checkout's tin), output captured."""
    env = dict(os.environ, PYTHONPATH=str(_REPO), COLUMNS="250")
    return subprocess.run(
        [sys.executable, "-m", "tin", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=cwd,
    )


def error_lines(done: subprocess.CompletedProcess) -> list[str]:
    return [line for line in done.stderr.splitlines() if line.startswith("error:")]


# ---------------------------------------------------------------------------- item 8
def test_recursive_glob_over_a_loop_of_folder_links_ends(tmp_path):
    """``dir/a/back -> ..`` and ``dir/b/back -> ..``: glob's ``**`` used to walk
    a/back/b/back/a/... until the kernel's 40-link limit, 2**40 paths (a hang). Each real
    folder is now searched once; the alias ``dir/c -> a`` adds no file twice."""
    data = tmp_path / "dir"
    (data / "a").mkdir(parents=True)
    (data / "b").mkdir()
    files = lidar_files(tmp_path, np.random.default_rng(8), nx=2, ny=1, side=30.0, n=400)
    files = [f.rename(data / sub / f.name) for f, sub in zip(files, "ab", strict=True)]
    os.symlink("..", data / "a" / "back")
    os.symlink("..", data / "b" / "back")
    os.symlink("a", data / "c")
    plan = tin("dem", "dir/**/*.las", "out.tif", "-r", "1", "--dry-run", cwd=tmp_path, timeout=30)
    assert plan.returncode == 0, plan.stderr
    done = tin("dem", "dir/**/*.las", "out.tif", "-r", "1", cwd=tmp_path, timeout=150)
    assert done.returncode == 0, done.stderr
    assert "in 2 files" in done.stdout
    with rasterio.open(tmp_path / "out.tif") as src:
        dem = src.read(1).astype(np.float64)
    want = reference(files, 1.0, max_edge="auto").astype(np.float32)
    np.testing.assert_array_equal(dem, want)


def test_glob_follows_folder_links_once_and_keeps_glob_rules(tmp_path):
    """What is followed: a link to a folder is searched (once per real folder), links
    to files are files, hidden names need a pattern starting with a dot."""
    from tin.io.sources import expand_inputs

    files = lidar_files(tmp_path, np.random.default_rng(8), nx=3, ny=1, side=10.0, n=50)
    (tmp_path / "d" / "x" / "deep").mkdir(parents=True)
    (tmp_path / "outside").mkdir()
    (tmp_path / "d" / ".hidden").mkdir()
    one = files[0].rename(tmp_path / "d" / "x" / "deep" / "one.las")
    two = files[1].rename(tmp_path / "outside" / "two.las")
    three = files[2].rename(tmp_path / "d" / ".hidden" / "three.las")
    os.symlink(tmp_path / "outside", tmp_path / "d" / "x" / "to_outside")  # followed
    os.symlink("..", tmp_path / "d" / "x" / "deep" / "up")  # a loop: adds nothing
    os.symlink(one, tmp_path / "d" / "link.las")  # a link to a file is that file
    got = expand_inputs(str(tmp_path / "d" / "**" / "*.las"))
    assert [p.resolve() for p in got] == [one, two]
    assert got[0] == tmp_path / "d" / "link.las"  # sorted paths, each file once
    assert expand_inputs(str(tmp_path / "d" / ".*" / "*.las")) == [three]


# ---------------------------------------------------------------------------- helpers
@pytest.fixture
def project(tmp_path, monkeypatch):
    """A folder holding two small LAS files (400 points each, 30 m wide) as the cwd."""
    files = lidar_files(tmp_path, np.random.default_rng(9), nx=2, ny=1, side=30.0, n=400)
    monkeypatch.chdir(tmp_path)
    return tmp_path, files


def cli(capsys, *args: object) -> tuple[int, str, str]:
    """``tin ARGS`` in this process (the real parser and exit codes)."""
    from tin.cli import main

    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def only_error(err: str) -> str:
    """The one ``error:`` line of ``err`` (fails if there are more)."""
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, err
    return lines[0]


def left(folder: Path, before: set[str]) -> set[str]:
    """Names in ``folder`` that were not there ``before`` (hidden ones included)."""
    return set(os.listdir(folder)) - before


def no_points_read(monkeypatch):
    """Make reading any point of a LAS file fail the test."""
    import tin.io.las as las

    def fail(*_args, **_kwargs):
        raise AssertionError("points were read")

    monkeypatch.setattr(las, "iter_las_xyz", fail)
    monkeypatch.setattr(las, "read_las", fail)


# ---------------------------------------------------------------------------- item 10
# Each: rc 2 (or a warning) before any point is read, with --dry-run too, one line naming
# the flag, and no .x.tif.tin-work folder (or anything else) left behind.
@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--tile-size", "30", "--scheduler", "tcp://127.0.0.1:8786"],
         '--scheduler: needs the Dask executor (executor = "dask", --executor dask)'),
        (["--tile-size", "30", "--executor", "dask", "--scheduler", "notaurl"],
         "--scheduler: must be a Dask scheduler address"),
        (["--tile-size", "0.5"], "--tile-size: 0.5 is smaller than one cell of the rasters"),
        (["--tile-size", "2.5"],
         "--tile-size: 2.5 is not a whole number of cells of resolution 1 (2.5 cells); use 2 or 3"),
        (["--method", "idw", "--idw-power", "-2"], "--idw-power: must be at least 0, got -2"),
        # were rc 1 once every point was read and triangulated
        (["--band", "hillshade", "--altitude", "100"], "--altitude: must be at most 90, got 100"),
        (["--dtype", "int16", "--nodata", "40000"],
         "--nodata: 40000 is beyond the range of int16 (-32768 to 32767)"),
        (["--dtype", "uint8", "--nodata", "-1"],
         "--nodata: -1 is beyond the range of uint8 (0 to 255)"),
    ],
    ids=["scheduler-with-local", "scheduler-not-an-address", "tile-below-a-cell",
         "tile-not-whole-cells", "negative-idw-power", "altitude-above-90",
         "nodata-beyond-int16", "nodata-below-uint8"],
)  # fmt: skip
@pytest.mark.parametrize("dry_run", [False, True], ids=["run", "dry-run"])
def test_bad_setting_is_rc_2_before_reading(project, capsys, monkeypatch, extra, message, dry_run):
    folder, files = project
    before = set(os.listdir(folder))
    no_points_read(monkeypatch)
    args = ["dem", files[0], "x.tif", "-r", "1", *extra] + (["--dry-run"] if dry_run else [])
    code, _, err = cli(capsys, *args)
    assert code == 2, err
    assert f"error: tin dem: {message}" in only_error(err)
    assert left(folder, before) == set()


def test_idw_options_with_another_method_are_a_warning(project, capsys):
    folder, files = project
    code, out, err = cli(capsys, "dem", files[0], "x.tif", "-r", "1", "--idw-k", "5", "--dry-run")
    assert code == 0, err
    want = 'warning: tin dem: --idw-k: applies to method "idw" only; ignored with method "linear"'
    assert want in err.splitlines() and not (folder / "x.tif").exists()
    code, out, err = cli(capsys, "dem", files[0], "x.tif", "-r", "1", "--idw-power", "3")
    assert code == 0, err
    assert err.count("warning:") == 1 and "--idw-power: applies to" in err
    with rasterio.open(folder / "x.tif") as src:  # the linear DEM, as without the option
        dem = src.read(1)
    np.testing.assert_array_equal(dem, reference(files[:1], 1.0, max_edge="auto").astype("f4"))


@pytest.mark.parametrize(
    ("extra", "flag", "bands", "band"),
    [
        (["--units", "percent"], "--units", 'band "slope"', "elevation"),
        (["--band", "aspect", "--units", "percent"], "--units", 'band "slope"', "aspect"),
        (["--band", "slope", "--azimuth", "90"], "--azimuth", 'band "hillshade"', "slope"),
        (["--altitude", "30"], "--altitude", 'band "hillshade"', "elevation"),
        (["--slope-method", "horn"], "--slope-method",
         'bands "slope", "aspect" and "hillshade"', "elevation"),
    ],
    ids=["units-elevation", "units-aspect", "azimuth-slope", "altitude-elevation",
         "slope-method-elevation"],
)  # fmt: skip
def test_band_options_for_another_band_are_a_warning(project, capsys, extra, flag, bands, band):
    """``tin dem --band aspect --units percent`` wrote degrees without a word: an option
    that the band does not read is a warning naming the flag, and the raster is the one
    written without it."""
    folder, files = project
    code, out, err = cli(capsys, "dem", files[0], "x.tif", "-r", "1", *extra, "-q")
    assert code == 0, err
    want = f'warning: tin dem: {flag}: applies to {bands} only; ignored with band "{band}"'
    assert [line for line in err.splitlines() if line.startswith("warning:")] == [want]
    at = extra.index(flag)
    without = extra[:at] + extra[at + 2 :]
    assert cli(capsys, "dem", files[0], "y.tif", "-r", "1", *without, "-q")[0] == 0
    with rasterio.open(folder / "x.tif") as a, rasterio.open(folder / "y.tif") as b:
        np.testing.assert_array_equal(a.read(1), b.read(1))


def test_tiled_settings_in_a_run_that_is_not_tiled_are_warned(project, capsys):
    folder, files = project
    (folder / "p.toml").write_text(
        f"""
[pipeline]
executor = "dask"
work_dir = "work"
on_error = "skip"

[[stages]]
type = "read.las"
path = "{files[0].name}"

[[stages]]
type = "triangulate"

[[stages]]
type = "write.raster"
path = "x.tif"
resolution = 1.0
"""
    )
    before = set(os.listdir(folder))
    for dry_run in (["--dry-run"], []):
        code, out, err = cli(capsys, "run", "p.toml", *dry_run)
        assert code == 0, err
        warned = [line for line in err.splitlines() if line.startswith("warning:")]
        assert [w.split('key "')[1].split('"')[0] for w in warned] == [
            "executor", "on_error", "work_dir"
        ]  # fmt: skip
        assert all(
            "applies to tiled runs only (set tile_size, or read several files); ignored" in w
            for w in warned
        )
    assert left(folder, before) == {"x.tif"}  # no work folder


@pytest.mark.parametrize("where", ["under-a-file", "sys"])
@pytest.mark.parametrize("dry_run", [False, True], ids=["run", "dry-run"])
def test_work_dir_that_cannot_be_written_is_rc_2(project, capsys, monkeypatch, where, dry_run):
    folder, files = project
    (folder / "file.txt").write_text("x")
    work = folder / "file.txt" / "work" if where == "under-a-file" else Path("/sys/tin-work")
    if where == "sys" and not Path("/sys").is_dir():
        pytest.skip("no /sys")
    before = set(os.listdir(folder))
    no_points_read(monkeypatch)
    args = ["dem", *files, "x.tif", "-r", "1", "--work-dir", work]
    code, _, err = cli(capsys, *args, *(["--dry-run"] if dry_run else []))
    assert code == 2, err
    line = only_error(err)
    assert line.startswith(f"error: tin dem: --work-dir: {work}: cannot be created")
    reason = "is not a folder" if where == "under-a-file" else "(Operation not permitted)"
    assert reason in line and "Errno" not in line
    assert left(folder, before) == set()


def test_scheduler_where_nothing_answers_is_rc_2_at_once(project, capsys, monkeypatch):
    import socket
    import time

    folder, files = project
    with socket.socket() as probe:  # a port of this machine where nothing listens
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    before = set(os.listdir(folder))
    no_points_read(monkeypatch)
    for dry_run in ([], ["--dry-run"]):
        began = time.monotonic()
        code, _, err = cli(
            capsys, "dem", *files, "x.tif", "-r", "1", "--executor", "dask",
            "--scheduler", f"tcp://127.0.0.1:{port}", *dry_run,
        )  # fmt: skip
        assert time.monotonic() - began < 10
        assert code == 2, err
        assert only_error(err).startswith(
            f"error: tin dem: --scheduler: no Dask scheduler answers at tcp://127.0.0.1:{port} "
            "(Connection refused)"
        )
    assert left(folder, before) == set()


def test_open_ranges_are_worded_as_such():
    from tin._checks import real_number

    with pytest.raises(ValueError, match=r"^power must be at least 0.0, got -2$"):
        real_number("power", -2, low=0.0)
    with pytest.raises(ValueError, match=r"^p must be at most 1.0, got 2$"):
        real_number("p", 2, high=1.0)
    with pytest.raises(ValueError, match=r"^a must be between 0.0 and 90.0, got 91$"):
        real_number("a", 91, low=0.0, high=90.0)


def test_config_errors_of_flags_name_the_flag(project, capsys):
    _, files = project
    code, _, err = cli(
        capsys, "dem", files[0], "x.tif", "-r", "-1", "--tile-size", "-3", "--workers", "0",
        "--dry-run",
    )  # fmt: skip
    assert code == 2
    problems = [line.strip() for line in err.splitlines() if line.strip().startswith("- ")]
    assert problems == [
        '- tin dem: --tile-size: must be "auto" or a length > 0 in CRS units, got -3.0',
        "- tin dem: --workers: must be at least 1, got 0",
        "- tin dem: --resolution: must be greater than 0, got -1",
    ]


# ---------------------------------------------------------------------------- item 9
def test_raster_larger_than_any_disk_is_refused_before_reading(tmp_path, sample_laz):
    """-r 1e-4 on the sample: 6.6e13 cells, 240 TiB. It used to start writing (hours);
    now rc 2 at once with the cells, bytes, free space and the finest resolution."""
    before = set(os.listdir(tmp_path))
    for extra in ([], ["--dry-run"], ["--tile-size", "100"]):
        done = tin("dem", sample_laz, "huge.tif", "-r", "0.0001", *extra, cwd=tmp_path, timeout=60)
        assert done.returncode == 2, done.stderr
        (line,) = error_lines(done)
        assert line.startswith("error: tin dem: --resolution: 11,774,601 x 5,627,000 = 6.63e+13")
        assert "TiB uncompressed" in line and "is free on the file system of" in line
        assert "the finest resolution that fits is about" in line
        assert left(tmp_path, before) == set()


def test_pipeline_raster_too_large_for_the_disk(tmp_path, sample_laz):
    (tmp_path / "p.toml").write_text(
        f"""
[[stages]]
type = "read.las"
path = "{sample_laz}"

[[stages]]
type = "triangulate"

[[stages]]
type = "write.raster"
path = "huge.tif"
resolution = 0.0001
"""
    )
    before = set(os.listdir(tmp_path))
    done = tin("run", "p.toml", cwd=tmp_path, timeout=60)
    assert done.returncode == 2, done.stderr
    (line,) = error_lines(done)
    assert line.startswith('error: p.toml: stage 3 (write.raster): key "resolution": 11,774,601')
    assert left(tmp_path, before) == set()


def _free(monkeypatch, free: int) -> None:
    import shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10 * free, 9 * free, free))


@pytest.mark.parametrize("tiled", [False, True], ids=["in-memory", "tiled"])
def test_finest_resolution_that_fits_does_fit(project, capsys, monkeypatch, tiled):
    """With 200 kB free (shutil.disk_usage patched), -r 0.1 over 30 m is refused; the
    resolution the message offers fits, runs, and the file reads back."""
    folder, files = project
    before = set(os.listdir(folder))
    _free(monkeypatch, 200_000)
    inputs = files if tiled else files[:1]
    code, _, err = cli(capsys, "dem", *inputs, "x.tif", "-r", "0.1", "--max-edge", "none")
    assert code == 2
    line = only_error(err)
    assert "but 195.3 KiB is free on the file system of" in line
    assert left(folder, before) == set()
    finest = float(line.rsplit("the finest resolution that fits is about ", 1)[1])
    assert 0.1 < finest < 10
    if tiled:  # the work folder needs the tiles' float64 cells and the store too
        assert "the tiles' cells in .x.tif.tin-work" in line and "points in the store" in line
    coarser = [
        r for r in np.arange(0.1, 10, 0.05) if r >= finest and abs(30 / r - round(30 / r)) < 1e-9
    ]
    res = coarser[0]  # a tile size of 30 m must hold whole cells
    args = ["dem", *inputs, "x.tif", "-r", res, "--max-edge", "none"]
    code, out, err = cli(capsys, *args, *(["--tile-size", "30"] if tiled else []))
    assert code == 0, err
    with rasterio.open(folder / "x.tif") as src:
        dem = src.read(1).astype(np.float64)
    np.testing.assert_array_equal(dem, reference(inputs, res).astype(np.float32))


def test_far_more_cells_than_points_is_warned_and_dry_run_prints_the_estimate(project, capsys):
    """400 points, -r 0.01: 8.9e6 cells, over 10**4 a point, is warned (dry run and run);
    the dry run's estimate (from the header's box) is the grid the run writes with every
    class (the ground alone may cover less)."""
    folder, files = project
    for dry_run in (["--dry-run"], []):
        args = ("dem", files[0], "x.tif", "-r", "0.01", "--classes", "all")
        code, out, err = cli(capsys, *args, *dry_run)
        assert code == 0, err
        (warned,) = [line for line in err.splitlines() if line.startswith("warning:")]
        assert warned.startswith(
            "warning: tin dem: --resolution: 0.01 makes 8.9e+06 cells for 400 input points "
            "(2.22e+04 cells per point): far finer than the points (mean spacing about 1.49)"
        )
        if dry_run:
            assert (
                "estimate: stage 3 (write.raster) x.tif: 2,993 x 2,973 cells of float32, "
                "33.9 MiB uncompressed" in out
            )
            assert "free space: " in out and "(the run needs up to 33.9 MiB there)" in out
    with rasterio.open(folder / "x.tif") as src:
        assert (src.width, src.height) == (2993, 2973)
    code, out, err = cli(capsys, "dem", files[0], "x.tif", "-r", "0.02", "--dry-run")
    assert code == 0 and "warning" not in err  # 5,600 cells a point: no warning
    code, out, err = cli(capsys, "dem", *files, "x.tif", "-r", "1", "--dry-run")
    assert "estimate: the tiles' cells in .x.tif.tin-work: 60 x 30 cells of float64" in out
    assert "estimate: 18.8 KiB for 800 points in the store of" in out


def test_text_input_is_checked_once_its_grid_is_known(tmp_path, sample_ground_csv):
    """A text file gives no extent before reading: the grid is checked when known, rc 2
    and nothing written; the dry run says so."""
    before = set(os.listdir(tmp_path))
    args = ("dem", sample_ground_csv, "z.tif", "-r", "0.0001")
    plan = tin(*args, "--dry-run", cwd=tmp_path, timeout=60)
    assert plan.returncode == 0
    assert "estimate: stage 3 (write.raster): the grid is known once the points are read" in (
        plan.stdout
    )
    done = tin(*args, cwd=tmp_path, timeout=120)
    assert done.returncode == 2, done.stderr
    (line,) = error_lines(done)
    assert line.startswith("error: tin dem: --resolution: 11,770,001 x 5,603,101 = 6.59e+13")
    assert "warning: tin dem: --resolution: 0.0001 makes 6.59e+13 cells" in done.stderr
    assert done.stderr.rstrip().endswith("no outputs were written")
    assert left(tmp_path, before) == set()


# ---------------------------------------------------------------------------- auto max_edge
def test_auto_max_edge_does_not_count_duplicates(tmp_path, capsys, monkeypatch):
    """Every point given twice (one file holding each twice, or two copies of a file)
    used to make "auto" 1/sqrt(2) as long, emptying more triangles. Now the DEM is that
    of the points given once, in memory and tiled alike."""
    import shutil

    from _lidar import write_las

    from tin import io
    from tin.surface import TIN

    (once,) = lidar_files(tmp_path, np.random.default_rng(4), nx=1, ny=1, side=40.0, n=300)
    xyz = io.read_las(once).xyz
    assert TIN.from_points(np.vstack([xyz, xyz])).auto_max_edge() == (
        TIN.from_points(xyz).auto_max_edge()
    )
    twice = write_las(tmp_path / "twice.las", np.vstack([xyz, xyz]))
    shutil.copy(once, tmp_path / "copy.las")
    monkeypatch.chdir(tmp_path)
    from tin.surface.bands import auto_max_edge

    surface = TIN.from_points(xyz)
    want = surface.rasterize(0.5, max_edge="auto").data.astype(np.float32)
    counted_twice = auto_max_edge(2 * surface.n_vertices, surface.area.planimetric)
    assert counted_twice < surface.auto_max_edge()  # and it empties more cells:
    assert (
        np.isnan(want).sum() < np.isnan(surface.rasterize(0.5, max_edge=counted_twice).data).sum()
    )
    for inputs in ([twice], [once, tmp_path / "copy.las"]):
        code, out, err = cli(capsys, "dem", *inputs, "x.tif", "-r", "0.5")
        assert code == 0, err
        with rasterio.open(tmp_path / "x.tif") as src:
            np.testing.assert_array_equal(src.read(1), want)


# ---------------------------------------------------------------------------- wrong CRS
@pytest.mark.parametrize("tiled", [False, True], ids=["one-file", "tiled"])
def test_a_geographic_crs_on_projected_coordinates_is_rc_2_before_reading(
    project, capsys, monkeypatch, tiled
):
    """`--crs EPSG:4326` on UTM metres (a latitude of 4,100,000 degrees) wrote a GeoTIFF
    in EPSG:4326 with its corner at 500,000 degrees east, after one warning."""
    folder, files = project
    before = set(os.listdir(folder))
    no_points_read(monkeypatch)
    inputs = files if tiled else files[:1]
    code, _, err = cli(capsys, "dem", *inputs, "x.tif", "-r", "1", "--crs", "EPSG:4326")
    assert code == 2, err
    line = only_error(err)
    assert line.startswith(f"error: tin dem: --crs: {files[0]}: x 500,000.00 .. "), line
    assert "cannot be degrees of WGS 84" in line
    assert left(folder, before) == set()


def test_a_file_whose_own_crs_is_geographic_but_not_its_coordinates(tmp_path, capsys):
    """The same mistake in the file's header (a pipeline, no crs option): the message
    names the file and says to assign the right CRS; real degrees are accepted."""
    xyz = np.array(
        [[500_000.0, 4_100_000.0, 1.0], [500_010, 4_100_000, 2], [500_000, 4_100_010, 3]]
    )
    wrong = write_las(tmp_path / "wrong.las", xyz, crs=pyproj.CRS.from_epsg(4326))
    lonlat = xyz[:, :2] / [1e4, 1e5] - [173.0, 0.0]  # about 123 W, 41 N
    right = write_las(tmp_path / "lonlat.las", np.column_stack([lonlat, xyz[:, 2]]), scale=1e-7)
    code, _, err = cli(capsys, "contours", wrong, tmp_path / "c.geojson", "--interval", "1")
    assert code == 2
    assert f"INPUT: {wrong}: x 500,000.00 .. 500,010.00, y 4,100,000.00 .. " in only_error(err)
    assert "the file's CRS is wrong; assign the right one with crs (--crs)" in err
    code, out, err = cli(capsys, "contours", right, tmp_path / "c.geojson", "-i", "1", "--dry-run")
    assert code == 0, err


def test_bounds_that_miss_the_points_are_warned(project, capsys):
    """`--bounds` in the wrong units or of another survey: rc 0 and a GeoTIFF of nodata
    only, without a word; now one warning naming --bounds and the points' box."""
    folder, files = project
    code, _, err = cli(capsys, "dem", files[0], "far.tif", "-r", "1", "--bounds", 0, 0, 10, 10)
    assert code == 0, err
    warned = [line for line in err.splitlines() if line.startswith("warning:")]
    head = "warning: tin dem: --bounds: [0.00, 0.00, 10.00, 10.00] do not overlap the points"
    assert len(warned) == 1 and warned[0].startswith(f"{head} (x 500,000"), err
    assert warned[0].endswith("every cell will be nodata")
    with rasterio.open(folder / "far.tif") as src:
        assert np.isnan(src.read(1)).all()
    box = [500_010, 4_100_010, 500_020, 4_100_020]  # inside: no warning
    code, _, err = cli(capsys, "dem", files[0], "near.tif", "-r", "1", "--bounds", *box, "-q")
    assert code == 0 and "warning" not in err, err

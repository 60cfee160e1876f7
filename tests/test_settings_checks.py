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
import rasterio
from _lidar import lidar_files, reference

_REPO = Path(__file__).resolve().parents[1]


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

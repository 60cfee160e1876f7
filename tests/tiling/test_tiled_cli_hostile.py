"""Tiled ``tin dem`` runs under hostile conditions (issue 16), end to end in subprocesses:
a folder where one file has no ground, a main process killed by SIGKILL and re-run, two
runs onto one output, a read-only current folder, unreadable headers, a read-only
output overwritten, absurdly small tiles."""

from __future__ import annotations

import os
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import laspy
import numpy as np
import pytest
import rasterio
from _lidar import lidar_files, write_las

_ROOT = Path(__file__).resolve().parents[2]
SAMPLE = _ROOT / "data_samples" / "autzen_trim.laz"


def tin(*argv: object, cwd: Path | None = None) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(_ROOT), COLUMNS="250")
    return subprocess.Popen(
        [sys.executable, "-m", "tin", *map(str, argv)],
        env=env,
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def finish(proc: subprocess.Popen, timeout: float = 300) -> tuple[int, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, (out + err).decode()


def cells(path: Path) -> tuple[np.ndarray, rasterio.Affine]:
    with rasterio.open(path) as src:
        return src.read(1), src.transform


# ---------------------------------------------------------------------------- classes
@pytest.fixture(scope="module")
def quarters(tmp_path_factory) -> Path:
    """autzen_trim.laz in four quarters p0..p3; p3's ground (class 2) rewritten to 1."""
    folder = tmp_path_factory.mktemp("quarters")
    las = laspy.read(SAMPLE)
    x, y = np.asarray(las.x), np.asarray(las.y)
    xm, ym = np.median(x), np.median(y)
    masks = [(x < xm) & (y < ym), (x >= xm) & (y < ym), (x < xm) & (y >= ym), (x >= xm) & (y >= ym)]
    for k, mask in enumerate(masks):
        part = laspy.LasData(las.header)
        part.points = las.points[mask].copy()
        if k == 3:
            cls = np.asarray(part.classification)
            assert (cls == 2).any()
            part.classification = np.where(cls == 2, 1, cls).astype(np.uint8)
        part.write(folder / f"p{k}.laz")
    return folder


def test_auto_classes_classify_a_file_without_ground(quarters, tmp_path):
    """One file without ground does not fall back to every class (before: a surface model
    there, up to 19.8 m above ground) nor is its area left empty (the next behaviour): its
    ground is classified (tin.tiling.ground) and the summary says so."""
    out = tmp_path / "dem.tif"
    code, text = finish(tin("dem", quarters, out, "-r", "5", "--tile-size", "300"))
    assert code == 0, text
    flat = " ".join(text.split())
    found = re.search(r"no ground class in p3.laz: (?:[\d.]+ s )?classified ([\d,]+) of", flat)
    assert found, flat
    assert "its area has no data" not in text and "all classes are used" not in text
    dem, transform = cells(out)
    rows, cols = np.indices(dem.shape)
    xs = transform.c + (cols + 0.5) * transform.a
    ys = transform.f + (rows + 0.5) * transform.e
    p3 = laspy.read(quarters / "p3.laz").header
    inside = (xs > p3.mins[0] + 10) & (xs < p3.maxs[0] - 10)
    inside &= (ys > p3.mins[1] + 10) & (ys < p3.maxs[1] - 10)
    assert inside.sum() > 1000
    assert np.isfinite(dem[inside]).mean() > 0.5
    # the other three files keep the provider's ground (class 2), p3 adds its own
    ground = [laspy.read(quarters / f"p{k}.laz") for k in range(3)]
    kept = sum(int((np.asarray(g.classification) == 2).sum()) for g in ground)
    assert f"kept {kept + int(found.group(1).replace(',', '')):,}" in flat


def test_an_empty_file_does_not_warn_of_missing_ground(quarters, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    for k in range(3):
        os.link(quarters / f"p{k}.laz", folder / f"p{k}.laz")
    las = laspy.read(SAMPLE)
    empty = laspy.LasData(las.header)
    empty.points = las.points[:0].copy()
    empty.write(folder / "p9.las")
    assert laspy.read(folder / "p9.las").header.point_count == 0
    code, text = finish(tin("dem", folder, tmp_path / "dem.tif", "-r", "5", "--tile-size", "300"))
    assert code == 0, text
    assert "no ground" not in text and "all classes" not in text


# ---------------------------------------------------------------------------- kill, lock
@pytest.fixture(scope="module")
def files(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp("lidar")
    return lidar_files(folder, np.random.default_rng(5), nx=3, ny=2, side=60.0, n=3000)


def _wait_for(work: Path, proc: subprocess.Popen, tiles: int) -> None:
    """Until the run has recorded ``tiles`` finished tiles in its manifest."""
    deadline = time.monotonic() + 120
    manifest = work / "manifest.jsonl"
    while time.monotonic() < deadline and proc.poll() is None:
        if manifest.exists() and len(manifest.read_bytes().splitlines()) > tiles:
            return
        time.sleep(0.02)
    raise AssertionError("no tile finished in time" if proc.poll() is None else finish(proc))


def _dem(files: list[Path], out: Path, *extra: str, cwd: Path | None = None) -> subprocess.Popen:
    argv = ("dem", *files, out, "-r", "1", "--tile-size", "15", "--dtype", "float64", *extra)
    return tin(*argv, cwd=cwd)


@pytest.fixture(scope="module")
def clean_run(files, tmp_path_factory) -> bytes:
    out = tmp_path_factory.mktemp("clean") / "dem.tif"
    code, text = finish(_dem(files, out, "--workers", "1", "--quiet"))
    assert code == 0, text
    return out.read_bytes()


def test_a_sigkilled_run_resumes_on_the_first_rerun(files, clean_run, tmp_path):
    out = tmp_path / "dem.tif"
    work = tmp_path / ".dem.tif.tin-work"
    proc = _dem(files, out, "--workers", "1", "--quiet")
    _wait_for(work, proc, tiles=3)
    proc.kill()
    proc.wait()
    assert (work / "store").is_dir()  # left by the killed run
    code, text = finish(_dem(files, out, "--workers", "1"))
    assert code == 0, text
    assert "done by an earlier run" in text
    assert out.read_bytes() == clean_run
    assert not work.exists()


def test_a_second_run_onto_the_same_output_is_refused(files, clean_run, tmp_path):
    out = tmp_path / "dem.tif"
    work = tmp_path / ".dem.tif.tin-work"
    first = _dem(files, out, "--workers", "1", "--quiet")
    _wait_for(work, first, tiles=1)
    first.send_signal(signal.SIGSTOP)  # holds its lock, however fast its tiles go
    try:
        code, text = finish(_dem(files, out, "--workers", "1"))
    finally:
        first.send_signal(signal.SIGCONT)
    assert code == 2, text
    assert f"pid {first.pid}" in text and "another tin run" in text
    assert len(text.strip().splitlines()) == 2, text  # the error and "nothing was written"
    code, text = finish(first)
    assert code == 0, text
    assert out.read_bytes() == clean_run


# ---------------------------------------------------------------------------- friction
def test_nothing_is_written_in_the_current_folder(files, tmp_path):
    """``tin dem`` run from another folder, killed mid-run, leaves nothing there (before:
    an empty ``.tin-quicklook-*``); a pipeline with a quicklook leaves only its outputs
    (as root, a read-only folder would not show it: root writes anyway)."""
    here = tmp_path / "cwd"
    here.mkdir()
    outs = tmp_path / "out"
    outs.mkdir()
    dem = _dem(files, outs / "d.tif", "--workers", "1", "--quiet", cwd=here)
    _wait_for(outs / ".d.tif.tin-work", dem, tiles=1)
    dem.kill()
    dem.wait()
    assert list(here.iterdir()) == []
    pipe = tmp_path / "p.toml"
    names = ", ".join(f'"{p}"' for p in files)
    pipe.write_text(
        f'[pipeline]\ntile_size = 30.0\noutput_dir = "{outs}"\n'
        f'[[stages]]\ntype = "read.las"\npath = [{names}]\n'
        '[[stages]]\ntype = "triangulate"\n'
        '[[stages]]\ntype = "write.raster"\npath = "dem.tif"\nresolution = 2.0\n'
        '[[stages]]\ntype = "write.png"\npath = "q.png"\nresolution = 2.0\n'
    )
    code, text = finish(tin("run", pipe, "--quiet", cwd=here))
    assert code == 0, text
    assert list(here.iterdir()) == []
    assert sorted(p.name for p in outs.iterdir()) == [".d.tif.tin-work", "dem.tif", "q.png"]


def test_skip_covers_an_unreadable_header(files, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    for path in files:
        os.link(path, folder / path.name)
    (folder / "zz_broken.las").write_bytes(b"LASF" + b"\0" * 50)
    out = tmp_path / "dem.tif"
    code, text = finish(
        tin("dem", folder, out, "-r", "2", "--tile-size", "30", "--on-error", "skip")
    )
    assert code == 0, text
    assert "zz_broken.las skipped" in text
    assert out.exists()


def test_overwrite_keeps_a_read_only_mode(files, tmp_path):
    out = tmp_path / "dem.tif"
    code, text = finish(tin("dem", *files, out, "-r", "4", "--tile-size", "60", "--quiet"))
    assert code == 0, text
    out.chmod(0o444)
    code, text = finish(
        tin("dem", *files, out, "-r", "4", "--tile-size", "60", "--quiet", "--overwrite")
    )
    assert code == 0, text
    assert stat.S_IMODE(out.stat().st_mode) == 0o444


def test_tiny_tiles_are_warned_about_before_reading(tmp_path):
    rng = np.random.default_rng(3)
    xyz = np.column_stack([rng.uniform(0, 400, 2000), rng.uniform(0, 400, 2000), rng.random(2000)])
    las = write_las(tmp_path / "a.las", xyz + [500_000.0, 4_100_000.0, 0.0])
    proc = tin("dem", las, tmp_path / "dem.tif", "-r", "1", "--tile-size", "1")
    deadline = time.monotonic() + 60
    seen = b""
    assert proc.stderr is not None
    os.set_blocking(proc.stderr.fileno(), False)
    while time.monotonic() < deadline and b"tiles" not in seen:
        seen += proc.stderr.read() or b""
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    finish(proc)
    assert b"makes about 160,000 tiles" in seen, seen


def _forkserver_of(proc: subprocess.Popen) -> bool:
    import psutil

    try:
        kids = psutil.Process(proc.pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return False
    return any("forkserver" in " ".join(k.cmdline()) for k in kids)


@pytest.mark.parametrize("when", ["fork server starting", "tiles running"])
def test_ctrl_c_prints_one_line_that_says_a_rerun_resumes(files, tmp_path, when):
    """A terminal's Ctrl-C (SIGINT to the whole process group) with --workers 2: while
    the fork server imports tin (before: its KeyboardInterrupt traceback), and while tiles
    run (before: "resource_tracker: There appear to be N leaked semaphore objects")."""
    out = tmp_path / "dem.tif"
    argv = [*files, out, "-r", "1", "--tile-size", "15", "--workers", "2", "--quiet"]
    env = dict(os.environ, PYTHONPATH=str(_ROOT), COLUMNS="250")
    proc = subprocess.Popen(
        [sys.executable, "-m", "tin", "dem", *map(str, argv)], env=env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    if when == "tiles running":
        _wait_for(tmp_path / ".dem.tif.tin-work", proc, tiles=2)
    else:
        while not _forkserver_of(proc) and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.3)  # the server imports numba and tin's kernels: seconds
    os.killpg(proc.pid, signal.SIGINT)
    code, text = finish(proc)
    assert code == 130, text
    assert text.strip().splitlines() == [
        "error: interrupted; no outputs were written and earlier outputs are untouched; "
        "run the same command again to resume (finished tiles are kept)"
    ], text


@pytest.mark.parametrize("classes", [None, "auto"])
def test_a_truncated_laz_is_named_not_an_internal_error(tmp_path, capsys, sample_laz, classes):
    """A tiled run's look for ground classes (``has_class``) decoded the file without the
    reader's checks: a truncated LAZ ended in "internal error: LazrsError"."""
    from tin.cli import main

    data = sample_laz.read_bytes()
    bad = tmp_path / "bad.laz"
    bad.write_bytes(data[: len(data) // 3])
    out = tmp_path / "dem.tif"
    extra = [] if classes is None else ["--classes", classes]
    rc = main(["dem", str(bad), str(out), "-r", "10", "-q", "--tile-size", "500", *extra])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert f"{bad}: corrupt or truncated point data" in err
    assert "internal error" not in err
    assert not out.exists()

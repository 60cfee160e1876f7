"""``tin dem`` over several LAS files, end to end in a subprocess: the local pool, a real
Dask LocalCluster and a real ``dask scheduler`` with ``dask worker`` processes give the
rasters of one global run; a worker killed by SIGKILL is retried; Ctrl-C exits 130 and
the re-run resumes with only the unfinished tiles."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import rasterio
from _lidar import lidar_files, reference

RESOLUTION = 1.0


def tin_dem(inputs, out: Path, *extra: str, quiet: bool = True, **popen) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2]), COLUMNS="250")
    argv = [sys.executable, "-m", "tin", "dem", *map(str, inputs), str(out)]
    argv += ["-r", str(RESOLUTION), "--dtype", "float64", *extra]
    argv += ["--quiet"] if quiet else []
    return subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **popen)


def finish(proc: subprocess.Popen, timeout: float = 300) -> tuple[int, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, (out + err).decode()


def cells(path: Path) -> np.ndarray:
    with rasterio.open(path) as src:
        return src.read(1)


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp("lidar")
    return lidar_files(folder, np.random.default_rng(11), nx=3, ny=2, side=60.0, n=3000)


@pytest.fixture(scope="module")
def expected(files) -> np.ndarray:
    """The in-memory DEM with ``tin dem``'s default ``max_edge = "auto"``."""
    return reference(files, RESOLUTION, max_edge="auto")


@pytest.fixture(scope="module")
def expected_none(files) -> np.ndarray:
    """The in-memory DEM with no ``max_edge``: every triangle rasterized."""
    return reference(files, RESOLUTION)


def leftovers(folder: Path) -> list[str]:
    """Temporary files and stores a run could leave behind."""
    return sorted(
        str(p.relative_to(folder))
        for p in folder.rglob("*")
        if p.name.endswith(".part") or ".tmp" in p.name or p.name == "store" or ".tin-tmp" in p.name
    )


@pytest.fixture(scope="module")
def local_cluster_dem(files, tmp_path_factory) -> Path:
    """``tin dem --executor dask`` on its own LocalCluster, with the default max_edge."""
    out = tmp_path_factory.mktemp("local-cluster") / "dask.tif"
    code, text = finish(tin_dem(files, out, "--tile-size", "20", "--workers", "2",
                                "--executor", "dask"))  # fmt: skip
    assert code == 0, text
    assert leftovers(out.parent) == [] and not list(out.parent.glob(".*.tin-work"))
    return out


def test_local_pool_and_dask_equal_one_run(
    files, expected, expected_none, local_cluster_dem, tmp_path
):
    """Each equals the in-memory run with the same max_edge: "auto" (the default, taken
    from the whole run's points and hull; here on a LocalCluster) and "none" (here on
    the local pool, given the folder)."""
    assert expected_none.tobytes() != expected.tobytes()  # auto removes triangles here
    code, text = finish(tin_dem([files[0].parent], tmp_path / "pool.tif", "--tile-size", "20",
                                "--workers", "2", "--max-edge", "none"))  # fmt: skip
    assert code == 0, text
    pool, dask = cells(tmp_path / "pool.tif"), cells(local_cluster_dem)
    assert pool.tobytes() == expected_none.tobytes()
    assert dask.tobytes() == expected.tobytes()
    assert leftovers(tmp_path) == []
    assert not list(tmp_path.glob(".*.tin-work"))  # resume state removed after success


def _dask(*argv: str, env: dict[str, str]) -> subprocess.Popen:
    dask = str(Path(sys.executable).with_name("dask"))
    return subprocess.Popen([dask, *argv], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip


def _scheduler_address(info: Path, scheduler: subprocess.Popen) -> str:
    deadline = time.monotonic() + 120
    while True:
        try:
            return str(json.loads(info.read_text())["address"])
        except (OSError, ValueError, KeyError):  # not written yet, or half written
            assert scheduler.poll() is None and time.monotonic() < deadline, "no scheduler"
            time.sleep(0.05)


def test_dask_scheduler_and_worker_processes_equal_a_local_cluster(
    files, expected, local_cluster_dem, tmp_path
):
    """``--scheduler`` with a ``dask scheduler`` and a ``dask worker`` (and its nanny)
    started here with tin's rules: the DEM file is the LocalCluster run's, byte for byte."""
    pytest.importorskip("distributed")
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2]))
    env["DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES"] = "1"
    env["DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION"] = "1.0"
    info = tmp_path / "scheduler.json"
    scheduler = _dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                      "--scheduler-file", str(info), env=env)  # fmt: skip
    worker = None
    try:
        address = _scheduler_address(info, scheduler)
        worker = _dask("worker", "--scheduler-file", str(info), "--nworkers", "1",
                       "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1",
                       env=env)  # fmt: skip
        code, text = finish(tin_dem(files, tmp_path / "dask.tif", "--tile-size", "20",
                                    "--executor", "dask", "--scheduler", address),
                            timeout=600)  # fmt: skip
        assert code == 0, text
        assert "warning" not in text  # the scheduler has tin's rules
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                try:
                    proc.wait(30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
    assert (tmp_path / "dask.tif").read_bytes() == local_cluster_dem.read_bytes()
    assert cells(tmp_path / "dask.tif").tobytes() == expected.tobytes()


def _workers_of(proc: subprocess.Popen) -> list[psutil.Process]:
    """The local pool's worker processes: the children of tin's fork server."""
    try:
        kids = psutil.Process(proc.pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []
    servers = [k for k in kids if "forkserver" in " ".join(k.cmdline())]
    return [w for s in servers for w in s.children()]


def _wait_for_tiles(work: Path, proc: subprocess.Popen, count: int = 1) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(work.glob("tiles/*.npy"))) >= count:
            return
        time.sleep(0.02)
    raise AssertionError("no tile finished in time" if proc.poll() is None else finish(proc))


def test_a_killed_worker_is_retried(files, expected, tmp_path):
    out = tmp_path / "dem.tif"
    proc = tin_dem(files, out, "--tile-size", "20", "--workers", "2")
    _wait_for_tiles(tmp_path / ".dem.tif.tin-work", proc)
    victims = _workers_of(proc)
    assert victims, "no pool worker found"
    victims[0].send_signal(signal.SIGKILL)
    code, text = finish(proc)
    assert code == 0, text
    assert cells(out).tobytes() == expected.tobytes()
    assert leftovers(tmp_path) == []


def test_ctrl_c_then_resume(files, expected, tmp_path):
    out = tmp_path / "dem.tif"
    work = tmp_path / ".dem.tif.tin-work"
    proc = tin_dem(files, out, "--tile-size", "12", "--workers", "2")
    _wait_for_tiles(work, proc, count=3)
    proc.send_signal(signal.SIGINT)
    code, text = finish(proc)
    assert code == 130, text
    assert "interrupted" in text
    assert not out.exists() and leftovers(tmp_path) == []
    manifest = (work / "manifest.jsonl").read_text().splitlines()
    finished = len(manifest) - 1  # a header line, then one per tile the parent recorded
    assert finished >= 1
    proc = tin_dem(files, out, "--tile-size", "12", "--workers", "2", quiet=False)
    code, text = finish(proc)
    assert code == 0, text
    assert f"{finished} done by an earlier run" in text
    assert cells(out).tobytes() == expected.tobytes()


def test_pipeline_writes_tile_meshes_and_rasters(files, expected, tmp_path):
    from tin.pipeline import pipeline_from_dict, run_pipeline

    data = {
        "pipeline": {"tile_size": 20.0, "workers": 2, "output_dir": str(tmp_path)},
        "stages": [
            {"type": "read.las", "path": [str(p) for p in files]},
            {"type": "triangulate"},
            {"type": "write.raster", "path": "dem.tif", "resolution": RESOLUTION,
             "dtype": "float64"},
            {"type": "write.mesh", "path": "mesh/tin_{tile}.ply"},
        ],
    }  # fmt: skip
    result = run_pipeline(pipeline_from_dict(data, base_dir=tmp_path))
    assert cells(tmp_path / "dem.tif").tobytes() == expected.tobytes()
    meshes = sorted((tmp_path / "mesh").glob("tin_r*c*.ply"))
    assert len(meshes) >= 20 and len(result.outputs) == len(meshes) + 1
    assert leftovers(tmp_path) == [] and not list(tmp_path.glob(".*.tin-work"))


def test_the_example_tiled_pipeline_equals_one_run(tmp_path):
    from tin import io
    from tin.pipeline import load_pipeline, run_pipeline
    from tin.surface import TIN

    root = Path(__file__).parents[2]
    pipe = load_pipeline(
        root / "pipelines" / "tiles_to_dem.toml", overrides=[f'pipeline.output_dir="{tmp_path}"']
    )
    result = run_pipeline(pipe)
    assert result.units and "foot" in result.units
    cloud = io.read_las(root / "data_samples" / "autzen_trim.laz", classes=[2])
    tin = TIN.from_points(cloud)
    for band in ("elevation", "slope"):
        want = tin.rasterize(5.0, band=band, max_edge=60.0).data.astype(np.float32)
        name = "dem.tif" if band == "elevation" else "slope.tif"
        assert cells(tmp_path / name).tobytes() == want.tobytes(), band
    assert len(list((tmp_path / "mesh").glob("tin_*.ply"))) == 6
    assert (tmp_path / "quicklook.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "dem.tif", "mesh", "quicklook.png", "slope.tif"
    ]  # fmt: skip


def test_layout_tiles_writes_a_geotiff_per_tile_and_a_vrt(files, expected, tmp_path):
    from tin.pipeline import pipeline_from_dict, run_pipeline

    data = {
        "pipeline": {"tile_size": 20.0, "workers": 2, "output_dir": str(tmp_path)},
        "stages": [
            {"type": "read.las", "path": str(files[0].parent)},
            {"type": "triangulate"},
            {"type": "write.raster", "path": "dem.vrt", "layout": "tiles",
             "resolution": RESOLUTION, "dtype": "float64"},
        ],
    }  # fmt: skip
    run_pipeline(pipeline_from_dict(data, base_dir=tmp_path))
    tifs = sorted((tmp_path / "dem").glob("r*c*.tif"))
    assert len(tifs) >= 20
    assert cells(tmp_path / "dem.vrt").tobytes() == expected.tobytes()
    assert leftovers(tmp_path) == [] and not list(tmp_path.glob(".*.tin-work"))


def test_layout_tiles_needs_a_tiled_run_and_a_vrt(tmp_path):
    from tin.pipeline import ConfigError, pipeline_from_dict

    def stages(path, layout):
        return [
            {"type": "read.las", "path": str(Path(__file__).parents[2] / "data_samples"
                                             / "autzen_trim.laz")},
            {"type": "triangulate"},
            {"type": "write.raster", "path": path, "layout": layout, "resolution": 5.0},
        ]  # fmt: skip

    with pytest.raises(ConfigError, match="needs a tiled run"):
        pipeline_from_dict({"stages": stages("d.vrt", "tiles")}, base_dir=tmp_path)
    tiled = {"tile_size": 500.0}
    with pytest.raises(ConfigError, match="writes a .vrt"):
        pipeline_from_dict(
            {"pipeline": tiled, "stages": stages("d.tif", "tiles")}, base_dir=tmp_path
        )
    with pytest.raises(ConfigError, match="writes a .vrt"):
        pipeline_from_dict(
            {"pipeline": tiled, "stages": stages("d.vrt", "mosaic")}, base_dir=tmp_path
        )

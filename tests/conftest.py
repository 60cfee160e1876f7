"""Test-session set-up and the fixtures that several test files share.

numba's on-disk cache is keyed by each function's own source file, so a kernel compiled
against an older version of a function in *another* module (say tin/predicates/_filter.py) would
be reused after that module changed. The tests therefore compile into a cache folder named
after a hash of every tin source file: an edit anywhere in tin means a fresh cache.

Shared fixtures (all paths are :class:`pathlib.Path`):

* ``sample_laz``, ``sample_ground_csv``, ``sample_dem``: the files in ``data_samples/``
  (see its README; coordinates in international feet, EPSG:2994).
* ``example_pipelines``: the ``pipelines/`` folder.
* ``small_pipeline_toml`` and ``laz_project``: a small LAZ -> TIN -> DEM/mesh/PNG
  pipeline, and a temporary folder holding it with a copy of the sample.
* ``write_geotiff``: writes a small single-band GeoTIFF.
* ``no_open3d``: makes ``import open3d`` fail for one test, whether or not it is installed.

Tests that need the optional ``filters`` extra (open3d) are marked
``@pytest.mark.needs_open3d``; they are skipped when open3d is not installed.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import pytest

_REPO = Path(__file__).resolve().parents[1]
# Test files live in tests/<package>/ (mirroring tin/); the shared helpers (_lidar, _jobs,
# exact, import_graph) live here, so this folder is importable from every test.
sys.path.insert(0, str(Path(__file__).resolve().parent))
_PACKAGE = _REPO / "tin"
_DATA_SAMPLES = _REPO / "data_samples"


def _source_hash() -> str:
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


if "NUMBA_CACHE_DIR" not in os.environ and "numba" not in sys.modules:
    os.environ["NUMBA_CACHE_DIR"] = os.path.join(
        tempfile.gettempdir(), "tin-numba-cache", _source_hash()
    )


# ---------------------------------------------------------------------------- kernels
def pytest_configure(config: pytest.Config) -> None:
    """In a pytest-xdist worker, numba's parallel kernels run on one thread: each core
    already runs a worker, and a kernel's second thread would wait for a core (a parallel
    region on a few cells then costs a millisecond, not a tenth of one). Tests that check
    a kernel against other thread counts set them (up to ``NUMBA_NUM_THREADS``, which
    stays the machine's); command-line runs in subprocesses keep numba's default."""
    if hasattr(config, "workerinput"):
        import numba

        numba.set_num_threads(1)


def pytest_sessionstart(session: pytest.Session) -> None:
    """Before pytest-xdist starts its workers (its own hook runs last), compile the
    kernels once into an empty session cache: the main pipeline's warm-up and the other
    commands side by side (tests/_precompile.py). Not for a single process or a warm cache:
    a test or two then compiles only what it calls."""
    config = session.config
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    cache = Path(os.environ.get("NUMBA_CACHE_DIR", ""))
    if not cache.name or (cache.is_dir() and any(cache.iterdir())):
        return
    import subprocess
    import time

    from _precompile import WARMUP_SNAPSHOT_VAR

    began = time.monotonic()

    snapshot = cache.with_name(f"{cache.name}-warmup")
    halves = {h: cache.with_name(f"{cache.name}-{h}") for h in ("a", "b")}
    for folder in (snapshot, *halves.values()):
        shutil.rmtree(folder, ignore_errors=True)
    work = Path(tempfile.mkdtemp(prefix="tin-precompile-"))
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": _REPO}
    warm_up = [sys.executable, "-m", "tin._warmup"]
    if subprocess.call(warm_up, env={**os.environ, "NUMBA_CACHE_DIR": str(cache)}, **quiet):
        return  # the tests will say what is wrong
    warmed = time.monotonic()
    shutil.copytree(cache, snapshot)
    os.environ[WARMUP_SNAPSHOT_VAR] = str(snapshot)
    script = str(_REPO / "tests" / "_precompile.py")
    procs = []
    for half, folder in halves.items():
        shutil.copytree(cache, folder)
        (work / half).mkdir()
        env = {**os.environ, "NUMBA_CACHE_DIR": str(folder)}
        procs.append(subprocess.Popen([sys.executable, script, half, str(work / half)], env=env,
                                      **quiet))  # fmt: skip
    took = [0.0] * len(procs)  # seconds after the warm-up at which each half ended
    while not all(took):
        time.sleep(0.2)
        for k, proc in enumerate(procs):
            spent = time.monotonic() - warmed
            if not took[k] and (proc.poll() is not None or spent > 900):
                proc.kill()  # no-op once it has ended
                proc.wait()
                took[k] = spent
    for folder in halves.values():
        for path in sorted(folder.rglob("*")):
            target = cache / path.relative_to(folder)
            if path.is_file() and not target.exists():  # the warm-up's own files stay
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(path, target)
        shutil.rmtree(folder, ignore_errors=True)
    shutil.rmtree(work, ignore_errors=True)
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:  # pytest's own time below starts after this
        reporter.write_line(
            f"tin kernels precompiled in {time.monotonic() - began:.0f} s (warm-up "
            f"{warmed - began:.0f} s, then the halves side by side: {took[0]:.0f} s and "
            f"{took[1]:.0f} s)"
        )


# ---------------------------------------------------------------------------- open3d
# Looked up, not imported: importing open3d takes seconds, and tin's own pipeline
# validation decides the same way (importlib.util.find_spec).
HAVE_OPEN3D = importlib.util.find_spec("open3d") is not None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Skip the tests marked ``needs_open3d`` when open3d (the ``filters`` extra) is absent."""
    if HAVE_OPEN3D:
        return
    skip = pytest.mark.skip(reason="needs open3d (pip install 'tin[filters]')")
    for item in items:
        if item.get_closest_marker("needs_open3d") is not None:
            item.add_marker(skip)


@pytest.fixture
def no_open3d(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make open3d unavailable for one test: ``import open3d`` raises ImportError and
    ``importlib.util.find_spec("open3d")`` returns None, as when the extra is not installed.
    The real module (if any) is back in ``sys.modules`` after the test."""
    monkeypatch.setitem(sys.modules, "open3d", None)
    assert importlib.util.find_spec("open3d") is None


# ---------------------------------------------------------------------------- sample data
@pytest.fixture(scope="session")
def sample_laz() -> Path:
    """``data_samples/autzen_trim.laz``: 110,000 LiDAR points (26,107 ground, class 2),
    LAS 1.2 point format 3, EPSG:2994 with XY and Z in international feet."""
    return _DATA_SAMPLES / "autzen_trim.laz"


@pytest.fixture(scope="session")
def sample_ground_csv() -> Path:
    """``data_samples/autzen_ground.csv``: 9,395 ground points, ``x,y,z`` in feet with a
    header and no CRS."""
    return _DATA_SAMPLES / "autzen_ground.csv"


@pytest.fixture(scope="session")
def sample_dem() -> Path:
    """``data_samples/autzen_dem_10ft.tif``: 118 x 57 cells of 10 ft, float32, NaN nodata."""
    return _DATA_SAMPLES / "autzen_dem_10ft.tif"


@pytest.fixture(scope="session")
def example_pipelines() -> Path:
    """The ``pipelines/`` folder of example pipeline files (``*.toml``)."""
    return _REPO / "pipelines"


# ---------------------------------------------------------------------------- a small project
SMALL_PIPELINE_TOML = """
[pipeline]
output_dir = "out"
resolution = 10.0

[[stages]]
type = "read.las"
path = "sample.laz"
bbox = [636400, 849000, 636700, 849300]

[[stages]]
type = "triangulate"

[[stages]]
name = "dem"
type = "write.raster"
path = "dem.tif"

[[stages]]
name = "mesh"
type = "write.mesh"
path = "tin.obj"

[[stages]]
name = "look"
type = "write.png"
path = "look.png"
"""


@pytest.fixture(scope="session")
def small_pipeline_toml() -> str:
    """A pipeline over a 300 x 300 ft corner of the sample (stage numbers in brackets):
    [1] read.las ``sample.laz`` (ground points in the bbox), [2] triangulate,
    [3] ``dem`` write.raster ``dem.tif`` at 10 ft (the [pipeline] resolution),
    [4] ``mesh`` write.mesh ``tin.obj``, [5] ``look`` write.png ``look.png``;
    outputs go to ``out/``. Needs no open3d."""
    return SMALL_PIPELINE_TOML


@pytest.fixture
def laz_project(tmp_path: Path, sample_laz: Path, small_pipeline_toml: str) -> Path:
    """A fresh folder holding ``sample.laz`` (a copy of the sample LAZ) and ``p.toml``
    (the ``small_pipeline_toml`` pipeline); nothing in ``out/`` yet."""
    shutil.copy(sample_laz, tmp_path / "sample.laz")
    (tmp_path / "p.toml").write_text(small_pipeline_toml)
    return tmp_path


# ---------------------------------------------------------------------------- file writers
GeoTiffWriter = Callable[..., Path]


def _write_geotiff(
    path: Path,
    data,
    *,
    crs: str | None = "EPSG:32610",
    transform=None,
    nodata: float | None = -9999.0,
    units: str | None = None,
) -> Path:
    import rasterio
    from rasterio.transform import from_origin

    profile = dict(
        driver="GTiff",
        height=data.shape[0],
        width=data.shape[1],
        count=1,
        dtype="float32",
        transform=from_origin(1000.0, 2000.0, 2.0, 3.0) if transform is None else transform,
        nodata=nodata,
    )
    if crs is not None:
        profile["crs"] = crs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        with rasterio.open(path, "w", **profile) as dst:
            dst.write(data.astype("float32"), 1)
            if units:
                dst.units = (units,)
    return Path(path)


@pytest.fixture(scope="session")
def write_geotiff() -> GeoTiffWriter:
    """``write_geotiff(path, data, *, crs="EPSG:32610", transform=None, nodata=-9999.0,
    units=None) -> path``: write the 2-D array ``data`` as a float32 one-band GeoTIFF.
    The default transform puts the top-left corner at (1000, 2000) with cells 2 wide and
    3 high (CRS units); ``crs=None`` writes no CRS, ``units`` sets the band's unit."""
    return _write_geotiff

"""Start-up: what ``tin --version``, ``--help``, ``info`` and ``import tin`` load, and the
cold-cache notice and warm-up of :mod:`tin._warmup`.

Each import check runs in a fresh interpreter (``sys.modules`` of this test session
already holds everything).
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from _precompile import WARMUP_SNAPSHOT_VAR

from tin import _warmup

REPO = Path(__file__).resolve().parents[2]
HEAVY = ("numba", "llvmlite", "scipy", "rasterio", "matplotlib", "open3d")


def _python(code: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    full_env = dict(os.environ if env is None else env)
    full_env["PYTHONPATH"] = os.pathsep.join([str(REPO), full_env.get("PYTHONPATH", "")])
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        env=full_env,
        timeout=600,
        check=False,
    )


def _loaded_after(statement: str) -> set[str]:
    """Top-level packages of ``HEAVY`` (and numpy) loaded after running ``statement``."""
    done = _python(
        f"""
        import contextlib, io, json, sys
        with contextlib.redirect_stdout(io.StringIO()):
            try:
                {statement}
            except SystemExit:
                pass
        names = {{m.split(".")[0] for m in sys.modules}}
        print(json.dumps(sorted(names & {set((*HEAVY, "numpy"))!r})))
        """
    )
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.splitlines()[-1]))


def test_version_fast_path_imports_nothing_heavy() -> None:
    loaded = _loaded_after(
        "sys.argv = ['tin', '--version']; from tin.__main__ import run; print(run())"
    )
    assert loaded == set()


def test_version_fast_path_prints_what_argparse_prints() -> None:
    fast = subprocess.run(
        [sys.executable, "-m", "tin", "--version"],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=True,
    )
    parsed = _python(
        "from tin.cli import main\ntry:\n    main(['--version'])\nexcept SystemExit:\n    pass"
    )
    assert fast.stdout == parsed.stdout
    assert fast.stdout.startswith("tin ")


@pytest.mark.parametrize(
    "statement",
    [
        "from tin.cli import main; main(['--version'])",
        "from tin.cli import main; main(['--help'])",
        "from tin.cli import main; main(['stages'])",
        "import tin",
    ],
)
def test_light_commands_import_no_kernels(statement: str) -> None:
    assert _loaded_after(statement).isdisjoint(HEAVY)


def test_info_imports_no_kernels(sample_laz: Path) -> None:
    assert _loaded_after(
        f"from tin.cli import main; main(['info', {str(sample_laz)!r}])"
    ).isdisjoint(HEAVY)


def test_lazy_names_still_resolve() -> None:
    done = _python(
        """
        import sys, tin
        assert "tin.surface" not in sys.modules
        from tin import TIN, triangulate
        print(TIN.__module__, triangulate.__module__, tin.Raster.__name__)
        """
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["tin.surface.model", "tin.delaunay.triangulation", "Raster"]


# ---------------------------------------------------------------------------- the stamp
@pytest.fixture
def empty_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    return cache


def _fake_index(cache_dir: Path) -> Path:
    folder = _warmup.kernel_cache_dirs()[1]  # tin/delaunay's
    assert folder.parent == cache_dir
    folder.mkdir(parents=True)
    index = folder / "_insert.fake-1.py311.nbi"
    index.write_bytes(b"")
    return index


_COMPILED = 0


def _compile_something() -> None:
    """Compile a new numba kernel (a cache miss: numba fires ``numba:compile``)."""
    import numba

    global _COMPILED
    _COMPILED += 1
    kernel = numba.njit(eval(f"lambda x: x + {_COMPILED}"))  # a new function each time
    assert kernel(1) == 1 + _COMPILED


def _notice(command: str, dry_run: bool = False, compiles: bool = True) -> str:
    """What ``compile_notice`` prints around a command that compiles a kernel (or not)."""
    import argparse

    out = io.StringIO()
    with _warmup.compile_notice(argparse.Namespace(command=command, dry_run=dry_run), out):
        if compiles:
            _compile_something()
    return out.getvalue()


def test_empty_cache_is_cold_then_warm_after_a_run(empty_cache: Path) -> None:
    assert _warmup.cache_is_cold()
    _fake_index(empty_cache)
    notice = _notice("run")
    assert notice == _warmup.NOTICE.format(seconds=_warmup.COMPILE_SECONDS) + "\n"
    assert not _warmup.cache_is_cold()  # the command returned: the stamp is written
    assert _notice("run") == ""
    assert _notice("dem") == ""


def test_commands_beyond_the_main_pipeline_have_their_own_stamp(empty_cache: Path) -> None:
    """The warm-up compiles the main pipeline only: a first `tin voronoi` (or mesh,
    ground, contours) still compiles kernels of its own and says so, once."""
    _fake_index(empty_cache)
    _warmup.mark_warm()  # what the set-up's warm-up leaves
    assert _notice("dem") == ""
    for command in ("voronoi", "mesh", "ground", "contours"):
        notice = _notice(command)
        assert notice == _warmup.COMMAND_NOTICE.format(command=command) + "\n"
        assert _notice(command) == ""  # once: the command's stamp is written
    assert not _warmup.cache_is_cold()


def test_a_command_that_compiles_nothing_prints_no_notice(empty_cache: Path) -> None:
    """A cold cache and a command that stops before its first kernel (or finds them all
    cached): no "compiling" line, and the next run that does compile says so."""
    import argparse

    _fake_index(empty_cache)
    out = io.StringIO()
    args = argparse.Namespace(command="voronoi", dry_run=False)
    with pytest.raises(FileNotFoundError), _warmup.compile_notice(args, out):
        raise FileNotFoundError("missing.laz")  # failed before its first kernel
    assert out.getvalue() == ""
    assert _warmup.cache_is_cold("voronoi")  # no stamp after a failure
    assert _notice("voronoi") == _warmup.COMMAND_NOTICE.format(command="voronoi") + "\n"
    assert _notice("voronoi") == ""  # once
    assert _notice("mesh", compiles=False) == ""  # all cached: nothing to say


def test_a_failed_first_command_says_nothing_then_the_next_run_says_it_once(
    empty_cache: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """`tin voronoi missing.laz` on a cold cache failed at once (exit 2) yet said
    "compiling tin's kernels ..., first run only", and said it again on the next run:
    now a command that fails before compiling prints no notice."""
    from tin.cli import main

    out = str(tmp_path / "cells.gpkg")
    assert main(["voronoi", str(tmp_path / "missing.laz"), out]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err
    assert "compiling" not in err
    assert not Path(out).exists()


def test_no_notice_for_commands_without_kernels(empty_cache: Path) -> None:
    assert _notice("info") == ""
    assert _notice("stages") == ""
    assert _notice("run", dry_run=True) == ""


def test_stamp_goes_stale(empty_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    index = _fake_index(empty_cache)
    _warmup.mark_warm()
    assert not _warmup.cache_is_cold()
    monkeypatch.setattr(_warmup, "stamp_key", lambda: "another numba")
    assert _warmup.cache_is_cold()
    monkeypatch.undo()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(empty_cache))
    assert not _warmup.cache_is_cold()
    index.unlink()  # the cache was deleted
    assert _warmup.cache_is_cold()


def test_no_stamp_without_a_cache(empty_cache: Path) -> None:
    _warmup.mark_warm()  # nothing compiled: nothing to vouch for
    assert _warmup.cache_is_cold()


def test_cache_dirs_are_numbas() -> None:
    """The folders tin looks in are where numba writes (the session's cache folder)."""
    done = _python(
        """
        import numpy as np
        from tin.delaunay._symbolic import no_row_above
        no_row_above(np.zeros((1, 2)), 1.0, 1.0)
        from tin._warmup import kernel_cache_dirs
        print(kernel_cache_dirs()[1])
        """
    )
    assert done.returncode == 0, done.stderr
    folder = Path(done.stdout.split()[-1])
    assert any(p.name.startswith("_symbolic.no_row_above") for p in folder.glob("*.nbi"))


def test_cold_cache_notice_comes_before_the_compile(tmp_path: Path, sample_laz: Path) -> None:
    """``tin dem`` with an empty cache says so on stderr first (stopped right after)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [sys.executable, "-m", "tin", "dem", str(sample_laz), str(tmp_path / "d.tif")]
        + ["-r", "10", "-q"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert proc.stderr is not None
        first = proc.stderr.readline()
    finally:
        proc.kill()
        proc.wait()
    assert first.startswith("compiling tin's kernels, first run only, about ")


_COUNT_COMPILES = """
    import contextlib, io, json, sys
    from numba.core import event
    compiled = []
    class Listener(event.Listener):
        def on_start(self, ev):
            compiled.append(ev.data["dispatcher"].py_func.__qualname__)
        def on_end(self, ev):
            pass
    event.register("numba:compile", Listener())
    from tin.cli import main
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["run", {pipeline!r}, "-q", "--set", "pipeline.output_dir={out}"])
    print(json.dumps({{"code": code, "compiled": compiled, "stderr": err.getvalue()}}))
"""


@pytest.mark.slow
def test_warmup_compiles_everything_the_main_pipeline_uses(tmp_path: Path) -> None:
    """After ``python -m tin._warmup`` on an empty cache, the README's main command
    compiles nothing and prints no notice (about 30 s: one cold compile). In a parallel
    session that started cold, conftest.py has already run that warm-up into the empty
    session cache and kept a copy of the result: the check runs on a copy of that."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    env["PYTHONPATH"] = str(REPO)
    snapshot = os.environ.get(WARMUP_SNAPSHOT_VAR)
    if snapshot and Path(snapshot).is_dir():
        shutil.copytree(snapshot, tmp_path / "cache")
    else:
        setup = subprocess.run(
            [sys.executable, "-m", "tin._warmup"],
            capture_output=True, text=True, env=env, timeout=900,
        )  # fmt: skip
        assert setup.returncode == 0, setup.stderr
        assert "compiled and cached" in setup.stderr
    pipeline = str(REPO / "pipelines" / "lidar_to_dem.toml")
    done = _python(_COUNT_COMPILES.format(pipeline=pipeline, out=tmp_path / "out"), env)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.splitlines()[-1])
    assert result["code"] == 0
    assert result["compiled"] == []
    assert "compiling tin's kernels" not in result["stderr"]

"""tin.tiling.manifest: record, resume, torn lines, and a fresh start when anything changed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from _jobs import expected, jobs, square, started_pids

import tin.tiling.manifest as manifest_module
from tin.tiling.executors import run_jobs
from tin.tiling.manifest import Manifest, config_digest

_REPO = Path(__file__).resolve().parents[2]
_CONFIG = {"resolution": 1.0, "tile_size": 256, "bands": ["z", "slope"], "out": Path("a.tif")}


@pytest.fixture
def inputs(tmp_path: Path) -> list[tuple[str, int, int]]:
    """Two input files as (path, size, mtime_ns)."""
    found = []
    for name, text in (("a.laz", "aaaa"), ("b.laz", "bb")):
        path = tmp_path / name
        path.write_text(text)
        stat = path.stat()
        found.append((str(path), stat.st_size, stat.st_mtime_ns))
    return found


def _open(tmp_path: Path, inputs: list[tuple[str, int, int]], **config: object) -> Manifest:
    return Manifest.open(tmp_path / "run.manifest", inputs=inputs, config={**_CONFIG, **config})


def test_record_then_resume(tmp_path: Path, inputs: list[tuple[str, int, int]]) -> None:
    with _open(tmp_path, inputs) as manifest:
        assert manifest.done_keys == frozenset()
        manifest.record("r0c0", {"cells": 12, "buffer": 4.5})
        manifest.record("r0c1", {"cells": 0, "buffer": 9.0})
    with _open(tmp_path, inputs) as resumed:
        assert resumed.done_keys == {"r0c0", "r0c1"}
        assert resumed.is_done("r0c1") and not resumed.is_done("r1c0")
        assert resumed.meta("r0c0") == {"cells": 12, "buffer": 4.5}
        resumed.record("r1c0", {"cells": 3, "buffer": 4.5})
    lines = (tmp_path / "run.manifest").read_text().splitlines()
    header = json.loads(lines[0])
    assert header["inputs"] == [list(entry) for entry in inputs]
    assert header["config_sha256"] == config_digest(_CONFIG)
    assert [json.loads(line)["key"] for line in lines[1:]] == ["r0c0", "r0c1", "r1c0"]


def test_config_digest_ignores_key_order() -> None:
    assert config_digest({"a": 1, "b": {"x": 2, "y": 3}}) == config_digest(
        {"b": {"y": 3, "x": 2}, "a": 1}
    )
    assert config_digest({"a": 1}) != config_digest({"a": 1.5})
    with pytest.raises(TypeError, match="cannot go into the manifest"):
        config_digest({"a": object()})


def test_torn_last_line_is_ignored_and_cut(
    tmp_path: Path, inputs: list[tuple[str, int, int]]
) -> None:
    with _open(tmp_path, inputs) as manifest:
        manifest.record("r0c0", {"cells": 1})
    path = tmp_path / "run.manifest"
    with open(path, "ab") as stream:
        stream.write(b'{"key":"r0c1","me')  # a kill in the middle of a write
    with _open(tmp_path, inputs) as resumed:
        assert resumed.done_keys == {"r0c0"}
        resumed.record("r0c2", {"cells": 2})
    with _open(tmp_path, inputs) as again:
        assert again.done_keys == {"r0c0", "r0c2"}
    assert all(json.loads(line) for line in path.read_text().splitlines())


@pytest.mark.parametrize("change", ["mtime", "size", "added input", "config", "tin version"])
def test_a_change_starts_fresh(
    change: str,
    tmp_path: Path,
    inputs: list[tuple[str, int, int]],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    with _open(tmp_path, inputs) as manifest:
        manifest.record("r0c0", {"cells": 1})
    config: dict[str, object] = {}
    if change == "mtime":
        path = Path(inputs[1][0])
        os.utime(path, ns=(inputs[1][2] + 1_000_000, inputs[1][2] + 1_000_000))
        inputs[1] = (str(path), path.stat().st_size, path.stat().st_mtime_ns)
    elif change == "size":
        inputs[0] = (inputs[0][0], inputs[0][1] + 1, inputs[0][2])
    elif change == "added input":
        inputs.append((str(tmp_path / "c.laz"), 10, 5))
    elif change == "config":
        config = {"resolution": 0.5}
    else:
        monkeypatch.setattr(manifest_module, "__version__", "0.0.0-other")
    with _open(tmp_path, inputs, **config) as fresh:
        assert fresh.done_keys == frozenset()
    assert len((tmp_path / "run.manifest").read_text().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["a.laz", "b.laz", "run.manifest"])


def test_garbage_file_starts_fresh(tmp_path: Path, inputs: list[tuple[str, int, int]]) -> None:
    (tmp_path / "run.manifest").write_bytes(b"\x00\xffnot json\n")
    with _open(tmp_path, inputs) as manifest:
        assert manifest.done_keys == frozenset()
        manifest.record("r0c0", {"cells": 1})
    with _open(tmp_path, inputs) as resumed:
        assert resumed.done_keys == {"r0c0"}


def test_remove_deletes_the_file(tmp_path: Path, inputs: list[tuple[str, int, int]]) -> None:
    manifest = _open(tmp_path, inputs)
    manifest.record("r0c0", {})
    manifest.remove()
    assert not (tmp_path / "run.manifest").exists()
    with pytest.raises(ValueError, match="closed"):
        manifest.record("r0c1", {})


def _run_resumable(manifest: Manifest, job_list: list, executor: str = "serial") -> dict:
    todo = [job for job in job_list if not manifest.is_done(job.key)]
    return run_jobs(square, todo, executor=executor, on_result=manifest.record).results


def test_resume_after_interrupt_runs_only_unfinished_jobs(
    tmp_path: Path, inputs: list[tuple[str, int, int]]
) -> None:
    interrupted = jobs(8, j5={"mode": "interrupt"})
    with _open(tmp_path, inputs) as manifest, pytest.raises(KeyboardInterrupt):
        _run_resumable(manifest, interrupted)
    job_list = jobs(8)
    with _open(tmp_path, inputs) as manifest:
        assert manifest.done_keys == {f"j{i}" for i in range(5)}
        rerun = _run_resumable(manifest, job_list)
        assert sorted(rerun) == ["j5", "j6", "j7"]
        stored = {key: manifest.meta(key) for key in manifest.done_keys}
    assert stored == expected(job_list)


_CTRL_C_SCRIPT = """
import sys
from pathlib import Path
from _jobs import jobs, square
from tin.tiling.executors import run_jobs
from tin.tiling.manifest import Manifest

if __name__ == "__main__":
    slow = {{"seconds": 60, "started": {started!r}}}
    job_list = jobs(6, j4=slow, j5=slow)
    manifest = Manifest.open(Path({path!r}), inputs={inputs!r}, config={config!r})
    todo = [job for job in job_list if not manifest.is_done(job.key)]
    run_jobs(square, todo, executor="local", workers=2, on_result=manifest.record)
"""


def test_ctrl_c_then_resume(tmp_path: Path, inputs: list[tuple[str, int, int]]) -> None:
    """A local run interrupted by SIGINT, resumed here: only the two unfinished jobs run."""
    started = tmp_path / "started"
    started.mkdir()
    config = {"resolution": 1.0}
    script = tmp_path / "run.py"
    path = str(tmp_path / "run.manifest")
    source = _CTRL_C_SCRIPT.format(started=str(started), path=path, inputs=inputs, config=config)
    script.write_text(textwrap.dedent(source))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(_REPO), str(_REPO / "tests")]))
    child = subprocess.Popen([sys.executable, str(script)], env=env, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while len(started_pids(started)) < 2 and child.poll() is None:
            assert time.monotonic() < deadline, "the slow jobs did not start"
            time.sleep(0.05)
        child.send_signal(signal.SIGINT)
        _, stderr = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode != 0 and b"KeyboardInterrupt" in stderr
    with Manifest.open(Path(path), inputs=inputs, config=config) as manifest:
        assert manifest.done_keys == {"j0", "j1", "j2", "j3"}
        rerun = _run_resumable(manifest, jobs(6), executor="local")
        assert sorted(rerun) == ["j4", "j5"]
        assert {key: manifest.meta(key) for key in manifest.done_keys} == expected(jobs(6))

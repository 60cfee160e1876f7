"""tin.tiling.executors: serial, local pool and a real dask LocalCluster, with faults.

The dask tests run on real clusters on loopback: one started by a test's own
``run_jobs(executor="dask")`` call, and one module-scoped cluster (started with tin's rules:
one allowed failure per task, one task per worker) whose address is passed as
``scheduler=``. Toy jobs are in ``tests/_jobs.py`` so that they pickle.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import psutil
import pytest
from _jobs import (
    ToyJob,
    expected,
    jobs,
    process_id,
    sharing_jobs,
    square,
    started_pids,
    where_shared,
)

from tin.errors import PipelineError, TinWarning
from tin.tiling.executors import _Book, _pickle_sharing, run_jobs

dask = pytest.importorskip("dask")
distributed = pytest.importorskip("distributed")

_REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def dask_scheduler() -> Iterator[str]:
    """The address of a 2-worker LocalCluster on loopback, closed after this module."""
    rules = {
        "distributed.scheduler.allowed-failures": 1,
        "distributed.scheduler.worker-saturation": 1.0,
    }
    with dask.config.set(rules):
        cluster = distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            host="127.0.0.1",
        )
    with cluster:
        yield cluster.scheduler_address


def _kill_once_jobs(tmp_path: Path) -> list[ToyJob]:
    return jobs(6, j2={"mode": "kill once", "marker": str(tmp_path / "killed"), "seconds": 0.2})


def test_serial_and_local_give_the_same_results() -> None:
    job_list = jobs(12)
    finished: list[str] = []
    steps: list[tuple[int, int]] = []
    local = run_jobs(
        square,
        job_list,
        executor="local",
        workers=2,
        on_result=lambda key, _: finished.append(key),
        progress=lambda done, total: steps.append((done, total)),
    )
    serial = run_jobs(square, job_list, executor="serial")
    assert local.results == serial.results == expected(job_list)
    assert sorted(finished) == sorted(local.results) and list(local.results) == finished
    assert steps == [(i, 12) for i in range(13)]
    assert local.failures == local.retried == []


def _pool_workers() -> list[psutil.Process]:
    """This process's live local-pool workers: the children of its fork server."""
    found = []
    for process in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            parent = process.parent()
            if parent is not None and "forkserver" in " ".join(parent.cmdline()):
                if process.status() != psutil.STATUS_ZOMBIE:
                    found.append(process)
    return found


def test_no_local_worker_outlives_its_run(tmp_path: Path) -> None:
    run_jobs(square, jobs(4), executor="local", workers=2)
    assert _pool_workers() == []
    busy = jobs(3, j0={"mode": "raise", "seconds": 0}, j1={"seconds": 30})
    began = time.monotonic()
    with pytest.raises(PipelineError, match="toy job j0"):
        run_jobs(square, busy, executor="local", workers=2)
    assert time.monotonic() - began < 10  # j1 was stopped, not waited for
    assert _pool_workers() == []


def test_local_workers_are_reused() -> None:
    outcome = run_jobs(process_id, jobs(10), executor="local", workers=2)
    assert len(set(outcome.results.values())) <= 2
    assert os.getpid() not in outcome.results.values()


def test_dask_own_local_cluster_same_results_and_retry(tmp_path: Path) -> None:
    """run_jobs starts and closes its own LocalCluster; a killed worker's job is retried."""
    job_list = _kill_once_jobs(tmp_path)
    outcome = run_jobs(square, job_list, executor="dask", workers=2)
    assert outcome.results == expected(job_list)
    assert outcome.retried == ["j2"] and outcome.failures == []
    assert (tmp_path / "killed").exists()


def test_dask_external_scheduler_same_results(dask_scheduler: str) -> None:
    job_list = jobs(12)
    finished: list[str] = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the fixture's scheduler has tin's rules: no warning
        outcome = run_jobs(
            square,
            job_list,
            executor="dask",
            scheduler=dask_scheduler,
            on_result=lambda key, _: finished.append(key),
        )
    assert outcome.results == expected(job_list)
    assert list(outcome.results) == finished


def test_dask_shared_objects_cross_once_per_worker(dask_scheduler: str) -> None:
    """A field that is the same object in every job goes to each worker once: the jobs a
    worker runs get one copy of it (one identity), and each task carries only the rest."""
    job_list = sharing_jobs(10)
    outcome = run_jobs(where_shared, job_list, executor="dask", scheduler=dask_scheduler)
    results = outcome.results.values()
    assert [r["sum"] for r in results] == [sum(range(50_000)) + int(k[1:]) for k in outcome.results]
    copies: dict[int, set[int]] = {}
    for r in results:
        copies.setdefault(r["pid"], set()).add(r["shared id"])
    assert all(len(ids) == 1 for ids in copies.values()), copies
    # the fixture's nannies set dask's MALLOC_TRIM_THRESHOLD_; the run's plugin undid it
    assert all(r["malloc trim"] == "65536" and r["malloc restored"] for r in results)


def test_job_pickles_refer_to_the_shared_objects() -> None:
    job_list = sharing_jobs(3)
    shared, payloads = _pickle_sharing(job_list, _Book(job_list, "fail", None, None))
    assert sorted(payloads) == [0, 1, 2]
    assert len(shared) > 50_000  # the shared tuple, once
    assert all(len(payload) < 200 for payload in payloads.values())


def test_dask_own_cluster_runs_jobs_in_order_without_dask_malloc_trim() -> None:
    """Jobs start in the order given (tiled runs give the largest first; dask's own order
    of independent tasks is by key, from the last), and the LocalCluster's workers run
    without dask's MALLOC_TRIM_THRESHOLD_ (it costs a tile a third more CPU time)."""
    job_list = sharing_jobs(12, size=10)
    outcome = run_jobs(where_shared, job_list, executor="dask", workers=1)
    by_start = sorted(outcome.results, key=lambda key: outcome.results[key]["started"])
    assert by_start == [job.key for job in job_list]
    # None, unless this process's environment has it from an earlier LocalCluster's nanny
    # (the fixture's: nannies write it into os.environ); then the plugin undid it
    assert all(r["malloc trim"] is None or r["malloc restored"] for r in outcome.results.values())


_MALLOC_PROBE = """
import resource, sys
import numpy as np
from tin.tiling._dask_worker import restore_malloc
restored = restore_malloc() if sys.argv[1] == "restore" else False
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(100):
    a = np.ones(1 << 18)  # 2 MiB, allocated and freed again
    del a
print(restored, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_restore_malloc_undoes_dask_trim_threshold() -> None:
    """With MALLOC_TRIM_THRESHOLD_ set (as dask's nanny does) every 2 MiB array is a fresh
    mmap, page faults each time; restore_malloc brings the reuse of freed memory back."""

    def probe(mode: str, trim: str | None) -> tuple[str, int]:
        env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
        env["PYTHONPATH"] = str(_REPO)
        if trim is not None:
            env["MALLOC_TRIM_THRESHOLD_"] = trim
        argv = [sys.executable, "-c", _MALLOC_PROBE, mode]
        out = subprocess.run(argv, env=env, capture_output=True, text=True, check=True).stdout
        restored, faults = out.split()
        return restored, int(faults)

    assert probe("restore", None)[0] == "False"  # no variable: nothing to undo
    trimmed = probe("keep", "65536")
    restored = probe("restore", "65536")
    assert restored[0] == "True"
    assert trimmed[1] > 100 * 512 * 0.9  # every array's 512 pages faulted in again
    assert restored[1] < trimmed[1] / 10


def test_dask_scheduler_with_default_rules_warns() -> None:
    """dask's defaults (3 allowed failures, saturation 1.1) break tin's retry-once rule."""
    with distributed.LocalCluster(
        n_workers=1,
        processes=False,
        dashboard_address=None,
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        protocol="tcp",
        host="127.0.0.1",
    ) as cluster:
        with pytest.warns(TinWarning, match=r"allows 3 failures per task.*saturation of 1.1"):
            outcome = run_jobs(
                square, jobs(2), executor="dask", scheduler=cluster.scheduler_address
            )
    assert outcome.results == expected(jobs(2))


@pytest.mark.parametrize("executor", ["serial", "local", "dask"])
def test_skip_returns_failures_as_text(executor: str, dask_scheduler: str) -> None:
    job_list = jobs(5, j1={"mode": "raise"}, j3={"mode": "raise unpicklable"})
    scheduler = dask_scheduler if executor == "dask" else None
    outcome = run_jobs(
        square, job_list, executor=executor, workers=2, scheduler=scheduler, on_error="skip"
    )
    assert outcome.results == expected([job_list[0], job_list[2], job_list[4]])
    by_key = {failure.key: failure for failure in outcome.failures}
    assert sorted(by_key) == ["j1", "j3"]
    assert by_key["j1"].cause == "ValueError: cannot square 1"
    assert by_key["j1"].description == "toy job j1 (value 1)"
    assert "Traceback" in by_key["j1"].traceback
    assert by_key["j3"].cause == "UnpicklableError: holding a lock for 3"
    assert {failure.kind for failure in outcome.failures} == {"error"}


@pytest.mark.parametrize("executor", ["serial", "local", "dask"])
def test_fail_names_the_job(executor: str, dask_scheduler: str) -> None:
    job_list = jobs(4, j2={"mode": "raise"})
    scheduler = dask_scheduler if executor == "dask" else None
    with pytest.raises(PipelineError, match=r"toy job j2 \(value 2\).*ValueError: cannot square 2"):
        run_jobs(square, job_list, executor=executor, workers=2, scheduler=scheduler)
    with pytest.raises(PipelineError, match=r"\(2 of 4 jobs had finished\)"):
        run_jobs(square, job_list, executor="serial")


@pytest.mark.parametrize("executor", ["local", "dask"])
def test_unpicklable_result_is_an_error(executor: str, dask_scheduler: str) -> None:
    scheduler = dask_scheduler if executor == "dask" else None
    job_list = jobs(3, j1={"mode": "unpicklable result"})
    outcome = run_jobs(
        square, job_list, executor=executor, scheduler=scheduler, workers=2, on_error="skip"
    )
    assert [failure.key for failure in outcome.failures] == ["j1"]
    assert outcome.failures[0].cause.startswith("the result could not be sent to the parent")
    assert sorted(outcome.results) == ["j0", "j2"]


def test_local_worker_killed_once_is_retried(tmp_path: Path) -> None:
    job_list = _kill_once_jobs(tmp_path)
    outcome = run_jobs(square, job_list, executor="local", workers=2)
    assert outcome.results == expected(job_list)
    assert outcome.retried == ["j2"]  # only the killer: the job in flight beside it ran once
    assert outcome.failures == []


def _assert_died_after_retry(outcome: Any, job_list: list[ToyJob]) -> None:
    assert outcome.results == expected([job for job in job_list if job.key != "j1"])
    assert outcome.retried == ["j1"]
    [failure] = outcome.failures
    assert (failure.key, failure.kind) == ("j1", "worker died")


def test_local_worker_always_killed_is_reported_after_one_retry(tmp_path: Path) -> None:
    job_list = jobs(5, j1={"mode": "kill always", "started": str(tmp_path)})
    outcome = run_jobs(square, job_list, executor="local", workers=2, on_error="skip")
    _assert_died_after_retry(outcome, job_list)
    assert "killed by SIGKILL" in outcome.failures[0].cause
    with pytest.raises(PipelineError, match=r"toy job j1 \(value 1\) failed \(its worker died"):
        run_jobs(square, job_list, executor="local", workers=2)


def test_dask_worker_always_killed_is_reported_after_one_retry(dask_scheduler: str) -> None:
    job_list = jobs(5, j1={"mode": "kill always"})
    outcome = run_jobs(square, job_list, executor="dask", scheduler=dask_scheduler, on_error="skip")
    _assert_died_after_retry(outcome, job_list)
    assert outcome.failures[0].cause.startswith("the dask worker running it died 2 times")


def test_dask_worker_killed_once_is_retried(tmp_path: Path, dask_scheduler: str) -> None:
    job_list = _kill_once_jobs(tmp_path)
    outcome = run_jobs(square, job_list, executor="dask", scheduler=dask_scheduler)
    assert outcome.results == expected(job_list)
    assert outcome.retried == ["j2"] and outcome.failures == []


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="executor must be one of"):
        run_jobs(square, jobs(1), executor="threads")
    with pytest.raises(ValueError, match="on_error"):
        run_jobs(square, jobs(1), on_error="ignore")
    with pytest.raises(ValueError, match="scheduler= needs"):
        run_jobs(square, jobs(1), scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match="workers must be"):
        run_jobs(square, jobs(1), workers=0)
    with pytest.raises(ValueError, match="two jobs have the key 'j0'"):
        run_jobs(square, jobs(1) + jobs(1))
    assert run_jobs(square, []).results == {}


_INTERRUPTED_SCRIPT = """
import sys
from _jobs import jobs, square
from tin.tiling.executors import _Book, _pickle_sharing, run_jobs

if __name__ == "__main__":
    job_list = jobs(6, **{{f"j{{i}}": {{"seconds": 60, "started": {started!r}}} for i in range(6)}})
    try:
        run_jobs(square, job_list, executor={executor!r}, workers=2)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        sys.exit(130)
"""


@pytest.mark.parametrize("executor", ["local", "dask"])
@pytest.mark.parametrize("to", ["parent", "process group"])
def test_ctrl_c_stops_every_worker(executor: str, to: str, tmp_path: Path) -> None:
    """SIGINT to the parent alone, or to its whole process group (Ctrl-C in a terminal)."""
    started = tmp_path / "started"
    started.mkdir()
    script = tmp_path / "interrupted.py"
    script.write_text(
        textwrap.dedent(_INTERRUPTED_SCRIPT.format(started=str(started), executor=executor))
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(_REPO), str(_REPO / "tests")]))
    child = subprocess.Popen(
        [sys.executable, str(script)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while len(started_pids(started)) < 2 and child.poll() is None:
            assert time.monotonic() < deadline, "the jobs did not start"
            time.sleep(0.05)
        descendants = psutil.Process(child.pid).children(recursive=True)
        job_pids = set(started_pids(started).values())
        assert job_pids <= {process.pid for process in descendants}
        if to == "parent":
            child.send_signal(signal.SIGINT)
        else:
            os.killpg(child.pid, signal.SIGINT)
        stdout, stderr = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 130, stderr.decode()
    assert stdout.decode().strip() == "interrupted", stderr.decode()
    _gone, alive = psutil.wait_procs(descendants, timeout=10)
    assert alive == []

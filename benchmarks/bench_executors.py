"""Overhead of tin.tiling.executors: worker start-up and the cost per job of each executor.

    PYTHONPATH=$PWD python benchmarks/bench_executors.py [--jobs 200] [--workers 2]

Prints, for trivial jobs (a job that returns its number):

* worker start-up: one process per start method (fork, forkserver, spawn) that imports
  tin.surface and tin.raster, as a tile task would; and ``run_jobs`` with one job on the
  local pool, first call in the process (fork server start included) and later calls;
* wall time and time per job of ``--jobs`` jobs on ``serial``, ``local`` (``--workers``
  processes) and ``dask``: an existing LocalCluster (``scheduler=``) and one started by the
  call (start-up and shut-down included).
"""

from __future__ import annotations

import argparse
import multiprocessing
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass

from tin.tiling.executors import run_jobs


@dataclass(frozen=True)
class TrivialJob:
    key: str
    number: int

    def describe(self) -> str:
        return f"trivial job {self.number}"


def trivial(job: TrivialJob) -> int:
    return job.number


def _import_like_a_task(conn: multiprocessing.connection.Connection) -> None:
    import tin.raster
    import tin.surface  # noqa: F401

    conn.send(time.perf_counter())
    conn.close()


def start_up_seconds(method: str, repeats: int = 5) -> tuple[float, float]:
    """(first, median of the others) seconds from Process.start() to a worker ready to work."""
    context = multiprocessing.get_context(method)
    if method == "forkserver":
        context.set_forkserver_preload(["tin.surface", "tin.raster"])
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        parent, child = context.Pipe()
        process = context.Process(target=_import_like_a_task, args=(child,))  # type: ignore[attr-defined]
        process.start()
        ready = parent.recv()
        process.join()
        times.append(ready - began)
    return times[0], statistics.median(times[1:])


def _timed(label: str, jobs: list[TrivialJob], **options: object) -> None:
    outcome = run_jobs(trivial, jobs, **options)  # type: ignore[arg-type]
    assert outcome.results == {job.key: job.number for job in jobs} and not outcome.failures
    per_job = outcome.seconds / len(jobs) * 1e3
    print(f"  {label:<44} {outcome.seconds:7.2f} s   {per_job:6.2f} ms/job")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--jobs", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--start-up", help=argparse.SUPPRESS)  # one method, in a fresh process
    args = parser.parse_args()
    if args.start_up:
        import tin.raster
        import tin.surface  # noqa: F401  (the parent of a tiled run has them)

        first_start, other_starts = start_up_seconds(args.start_up)
        print(f"  {args.start_up:<11} first {first_start:6.3f} s, then {other_starts:6.3f} s each")
        return
    jobs = [TrivialJob(f"j{i}", i) for i in range(args.jobs)]

    import tin.raster
    import tin.surface  # noqa: F401  (the parent of a tiled run has them)

    one = jobs[:1]
    first = run_jobs(trivial, one, workers=1).seconds
    later = statistics.median(run_jobs(trivial, one, workers=1).seconds for _ in range(5))
    print("worker start-up (a process importing tin.surface and tin.raster):")
    for method in ("fork", "forkserver", "spawn"):  # each in a process with no fork server yet
        command = [sys.executable, __file__, "--start-up", method]
        print(subprocess.run(command, capture_output=True, text=True, check=True).stdout, end="")
    print(f"  run_jobs, 1 job, local: first call {first:.3f} s, later calls {later:.3f} s")

    print(f"{args.jobs} trivial jobs, {args.workers} workers:")
    _timed("serial", jobs, executor="serial")
    _timed("local", jobs, executor="local", workers=args.workers)
    _timed("local (again)", jobs, executor="local", workers=args.workers)

    import dask
    import distributed

    rules = {
        "distributed.scheduler.allowed-failures": 1,
        "distributed.scheduler.worker-saturation": 1.0,
    }
    with dask.config.set(rules):
        cluster = distributed.LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            host="127.0.0.1",
        )
    with cluster:
        for label in ("dask, existing LocalCluster", "dask, existing LocalCluster (again)"):
            _timed(label, jobs, executor="dask", scheduler=cluster.scheduler_address)
    _timed("dask, own LocalCluster (start + close)", jobs, executor="dask", workers=args.workers)


if __name__ == "__main__":
    main()

"""Overhead of tin.tiling.executors: worker start-up and the cost per job of each executor.

    PYTHONPATH=$PWD python benchmarks/bench_executors.py [--jobs 200] [--workers 2]
    PYTHONPATH=$PWD python benchmarks/bench_executors.py --data DIR [--workers 2] [--repeat 2]

Prints, for trivial jobs (a job that returns its number):

* worker start-up: one process per start method (fork, forkserver, spawn) that imports
  tin.surface and tin.raster, as a tile task would; and ``run_jobs`` with one job on the
  local pool, first call in the process (fork server start included) and later calls;
* wall time and time per job of ``--jobs`` jobs on ``serial``, ``local`` (``--workers``
  processes) and ``dask``: an existing LocalCluster (``scheduler=``) and one started by the
  call (start-up and shut-down included).

With ``--data DIR`` (a folder of LAZ tiles, e.g. from ``make_lidar.py``) it times tiled
``tin dem DIR OUT.tif -r 1 --cog --workers N --quiet`` runs instead, in subprocesses, on
three executors in the same run, rounds interleaved (local, LocalCluster, external) so
that a change of the machine's load hits all three:

* ``--executor local``: tin's process pool;
* ``--executor dask``: the LocalCluster tin starts (its start and close included);
* ``--executor dask --scheduler tcp://...``: a real ``dask scheduler`` and ``dask worker``
  processes started here on loopback before the rounds (``--nworkers N --nthreads 1``,
  tin's rules given to the scheduler through ``DASK_DISTRIBUTED__SCHEDULER__*``); its
  start is not timed, only its runs.

It prints each run's wall time, the best of ``--repeat`` per executor and the ratio to
the local pool (the issue's target is Dask <= 1.15x), and checks that the DEMs hold
the same cells. ``--baseline DIR`` (another checkout of tin, e.g. a ``git worktree`` of
an older commit, its numba cache warmed by one run) adds the same three runs of that
tree to every round.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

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


ROOT = Path(__file__).resolve().parents[1]
#: tin's fault rules on a scheduler it does not start (docs/tiling.md, "On a Dask cluster").
RULES_ENV = {
    "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1",
    "DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": "1.0",
}


def _dask_command(name: str) -> str:
    return str(Path(sys.executable).with_name(name))


class ExternalCluster:
    """``dask scheduler`` and ``dask worker`` processes on loopback (running ``root``'s
    tin), until closed."""

    def __init__(self, folder: Path, workers: int, root: Path) -> None:
        env = dict(os.environ, **RULES_ENV, PYTHONPATH=str(root))
        info = folder / "scheduler.json"
        began = time.perf_counter()
        self.scheduler = subprocess.Popen(
            [_dask_command("dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(info)],
            env=env, cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        while True:
            try:
                self.address = json.loads(info.read_text())["address"]
                break
            except (OSError, ValueError, KeyError):  # not (fully) written yet
                time.sleep(0.05)
        self.workers = subprocess.Popen(
            [_dask_command("dask"), "worker", "--scheduler-file", str(info), "--nworkers",
             str(workers), "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
            env=env, cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        import distributed

        with distributed.Client(self.address) as client:
            client.wait_for_workers(workers, timeout=300)
        self.start_seconds = time.perf_counter() - began

    def close(self) -> None:
        for proc in (self.workers, self.scheduler):
            proc.terminate()
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _tin_dem(data: Path, out: Path, workers: int, root: Path, *executor: str) -> float:
    """Wall seconds of one ``tin dem`` run (``root``'s tin)."""
    argv = [sys.executable, "-m", "tin", "dem", str(data), str(out), "-r", "1", "--cog",
            "--workers", str(workers), "--quiet", *executor]  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(root))
    began = time.perf_counter()
    # cwd: ``python -m`` puts the current folder before PYTHONPATH
    done = subprocess.run(argv, env=env, cwd=root, capture_output=True, text=True)
    seconds = time.perf_counter() - began
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed:\n{done.stderr}")
    return seconds


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def tiled(data: Path, workers: int, repeat: int, baseline: Path | None) -> None:
    import laspy
    import numpy as np
    import rasterio

    data = data.resolve()  # the runs start in the tree they time
    points = 0
    for path in sorted(data.glob("*.la[sz]")):
        with laspy.open(path) as reader:
            points += reader.header.point_count
    print(f"tiled tin dem of {data} ({points:,} points), {workers} workers, load {_load()}")
    roots = {"": ROOT} if baseline is None else {"": ROOT, f" [{baseline.name}]": baseline}
    with tempfile.TemporaryDirectory(prefix="tin-bench-exec-") as tmp:
        folder = Path(tmp)
        clusters = {}
        cases: dict[str, tuple[Path, tuple[str, ...]]] = {}
        try:
            for n, (tag, root) in enumerate(roots.items()):
                (folder / str(n)).mkdir()
                cluster = clusters[tag] = ExternalCluster(folder / str(n), workers, root)
                print(f"  external dask scheduler + {workers} workers{tag} at "
                      f"{cluster.address}: started in {cluster.start_seconds:.1f} s "
                      "(not timed below)")  # fmt: skip
                cases[f"local pool{tag}"] = (root, ())
                cases[f"dask, LocalCluster started by tin{tag}"] = (root, ("--executor", "dask"))
                cases[f"dask, external scheduler + workers{tag}"] = (
                    root, ("--executor", "dask", "--scheduler", cluster.address)
                )  # fmt: skip
            times: dict[str, list[float]] = {name: [] for name in cases}
            for round_ in range(repeat):
                for n, (name, (root, options)) in enumerate(cases.items()):
                    seconds = _tin_dem(data, folder / f"dem-{n}.tif", workers, root, *options)
                    times[name].append(seconds)
                    rate = points / seconds / 1e6
                    print(f"  round {round_ + 1}: {name:<46} {seconds:7.2f} s  "
                          f"{rate:5.2f} M points/s  (load {_load()})")  # fmt: skip
        finally:
            for cluster in clusters.values():
                cluster.close()
        grids = []
        for n in range(len(cases)):
            with rasterio.open(folder / f"dem-{n}.tif") as src:
                grids.append(src.read(1))
        same = all(np.array_equal(grids[0], g, equal_nan=True) for g in grids[1:])
        print(f"best of {repeat}, ratio to the local pool of the same tree:")
        for name, values in times.items():
            tag = next((t for t in roots if t and name.endswith(t)), "")
            wall, pool = min(values), min(times[f"local pool{tag}"])
            print(f"  {name:<46} {wall:7.2f} s {wall / pool:5.2f}x  "
                  f"{points / wall / 1e6:5.2f} M points/s")  # fmt: skip
        print(f"  the DEMs hold the same cells: {same}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--jobs", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--data", type=Path, help="time tiled tin dem runs of this folder")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--baseline", type=Path, help="with --data: also this tin checkout")
    parser.add_argument("--start-up", help=argparse.SUPPRESS)  # one method, in a fresh process
    args = parser.parse_args()
    if args.data is not None:
        tiled(args.data, args.workers, args.repeat, args.baseline)
        return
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

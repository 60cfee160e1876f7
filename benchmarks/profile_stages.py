"""Stage table of one tiled run with N workers (issue 19): wall and CPU seconds per stage,
and each worker's busy and idle time in the two parallel stages.

Usage::

    python benchmarks/profile_stages.py DATA_DIR [--workers 1,2] [--no-split]

``DATA_DIR`` holds LAZ tiles from ``make_lidar.py``. For each worker count the run is
what ``tin dem DATA_DIR out.tif -r 1 --cog --workers N`` does (one elevation band,
``max_edge="auto"``, tiles largest first), taken apart in this process:

* **survey**: the headers (``tin.tiling.run._plan``);
* **stream**: decode, filter and spill to the store (``stream_to_store`` on N worker
  processes; with ``--no-split`` one task per file, as before session 7), its
  **finalize** (the store's index and distinct-XY count, in this process) timed apart;
* **context**: the grid, frame, hull and ``max_edge="auto"`` (this process);
* **tiles**: every tile on the local pool of N workers;
* **mosaic + COG write** (this process).

CPU is this process's ``time.process_time`` plus the CPU seconds the workers spent in
their tasks (their own ``process_time``); a worker's start-up (interpreter, imports) is
not in it. Per worker and parallel stage: its tasks, busy seconds (wall, its tasks'
spans), CPU seconds, and idle seconds: the stage's wall time (from the call to the
last task's end) minus its busy time, i.e. start-up plus waiting while the others work.
The machine is shared: give ``uptime`` with the figures; CPU seconds drift less.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _timed_tile(job: Any) -> Any:
    """A pool job: the tile, with its worker's pid, wall span and CPU (module level, so
    it pickles by name)."""
    from tin.tiling.run import run_tile

    began, cpu = time.time(), time.process_time()
    run_tile(job)
    return os.getpid(), began, time.time(), time.process_time() - cpu


def _workers(spans: list[tuple[int, float, float, float]], t0: float, t1: float) -> list[str]:
    """One line per worker: tasks, busy, CPU and idle seconds within ``[t0, t1]``."""
    by_pid: dict[int, list[tuple[int, float, float, float]]] = defaultdict(list)
    for span in spans:
        by_pid[span[0]].append(span)
    lines = []
    for k, (_, rows) in enumerate(sorted(by_pid.items(), key=lambda kv: min(r[1] for r in kv[1]))):
        busy = sum(r[2] - r[1] for r in rows)
        cpu = sum(r[3] for r in rows)
        lines.append(
            f"    worker {k}: {len(rows)} tasks, busy {busy:6.2f} s, CPU {cpu:6.2f} s, "
            f"idle {t1 - t0 - busy:6.2f} s"
        )
    return lines


def profile(data: Path, workers: int, split: bool) -> str:
    from tin.surface.bands import RasterSpec
    from tin.tiling import run, stream
    from tin.tiling.executors import run_jobs
    from tin.tiling.memory import BINS_PER_TILE, first_buffer
    from tin.tiling.store import PointStore

    rows: list[tuple[str, float, float]] = []  # stage, wall, CPU
    detail: list[str] = []
    finalize: list[float] = [0.0, 0.0]
    real_finalize = PointStore.finalize

    def timed_finalize(self: PointStore) -> None:
        c, w = time.process_time(), time.perf_counter()
        real_finalize(self)
        finalize[0] += time.perf_counter() - w
        finalize[1] += time.process_time() - c

    PointStore.finalize = timed_finalize  # type: ignore[method-assign]
    with tempfile.TemporaryDirectory(dir="/tmp") as tmp:
        target = run.RasterTarget(Path(tmp) / "dem.tif", RasterSpec(), cog=True)
        tr = run.TiledRun(inputs=[data], resolution=1.0, max_edge="auto", workers=workers)
        w0 = time.perf_counter()

        c, w = time.process_time(), time.perf_counter()
        plan = run._plan(tr, [target])
        rows.append(("survey", time.perf_counter() - w, time.process_time() - c))

        store = PointStore(
            plan.work / "store", *run._store_anchor(plan.infos), plan.tile_size / BINS_PER_TILE
        )
        store.cleanup()
        c, w, t0 = time.process_time(), time.perf_counter(), time.time()
        summary = stream.stream_to_store(
            plan.infos, store, reader_options={}, workers=workers,
            range_points=None if split else 1 << 62,
        )  # fmt: skip
        wall, cpu = time.perf_counter() - w, time.process_time() - c
        tasks = summary.tasks
        t1 = max(t.ended for t in tasks)
        spans = [(t.pid, t.began, t.ended, t.cpu) for t in tasks]
        here = os.getpid() in {t.pid for t in tasks}  # one worker: the tasks ran here
        stream_cpu = (cpu - finalize[1]) if here else sum(t.cpu for t in tasks) + cpu - finalize[1]
        rows.append(("stream (decode, filter, spill)", wall - finalize[0], stream_cpu))
        rows.append(("  finalize (index, distinct XY)", finalize[0], finalize[1]))
        sizes = sorted((t.stop - t.start for t in tasks), reverse=True)
        detail.append(
            f"  stream: {len(tasks)} tasks of {sizes[0]:,}-{sizes[-1]:,} points, "
            f"{t1 - t0:.2f} s from the call to the last task's end"
        )
        detail += _workers(spans, t0, t1)

        c, w = time.process_time(), time.perf_counter()
        ctx = run._context(tr, summary, store, [target], plan.tile_size)
        first = first_buffer(tr.buffer, run.BoundingBox(*summary.data_box), summary.points)
        plan.tiles_dir.mkdir(parents=True, exist_ok=True)
        jobs = run._jobs(tr, ctx, store, first, plan)
        rows.append(("context (grid, hull, max_edge)", time.perf_counter() - w,
                     time.process_time() - c))  # fmt: skip

        c, w, t0 = time.process_time(), time.perf_counter(), time.time()
        outcome = run_jobs(_timed_tile, run.largest_first(jobs), executor="local",
                           workers=workers)  # fmt: skip  # tin dem's: a pool even of one
        wall, cpu = time.perf_counter() - w, time.process_time() - c
        spans = list(outcome.results.values())
        t1 = max(s[2] for s in spans)
        tile_cpu = cpu + sum(s[3] for s in spans)
        rows.append(("tiles", wall, tile_cpu))
        detail.append(f"  tiles: {len(jobs)} tiles, {t1 - t0:.2f} s from the call to the last end")
        detail += _workers(spans, t0, t1)

        c, w = time.process_time(), time.perf_counter()
        run._mosaic(ctx, [target], plan.tiles_dir, [(j.key, j.window) for j in jobs], plan.crs,
                    None)  # fmt: skip
        rows.append(("mosaic + COG write", time.perf_counter() - w, time.process_time() - c))
        total_wall = time.perf_counter() - w0
        store.cleanup()
    PointStore.finalize = real_finalize  # type: ignore[method-assign]
    total_cpu = sum(r[2] for r in rows if not r[0].startswith("  "))
    points = sum(i.point_count for i in plan.infos)
    out = [
        f"{workers} worker{'s' if workers > 1 else ''}, "
        f"{'ranges' if split else 'one task a file'}: {points:,} points, "
        f"{total_wall:.2f} s wall, {total_cpu:.2f} s CPU, "
        f"{points / total_wall / 1e6:.2f} M points/s; load {os.getloadavg()[0]:.2f} at the end",
        f"  {'stage':34} {'wall s':>8} {'CPU s':>8}",
    ]
    out += [f"  {name:34} {wall:8.2f} {cpu:8.2f}" for name, wall, cpu in rows]
    return "\n".join(out + detail)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("data", type=Path)
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--no-split", action="store_true", help="one stream task per file")
    args = parser.parse_args()
    for n in [int(v) for v in args.workers.split(",")]:
        print(profile(args.data, n, not args.no_split), flush=True)
        print()


if __name__ == "__main__":
    main()

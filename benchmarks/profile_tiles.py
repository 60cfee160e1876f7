"""Stage-by-stage profile of a tiled run (issue 19), in CPU seconds and wall seconds.

Usage::

    python benchmarks/profile_tiles.py DATA_DIR [--workers 2] [--tile-size auto]

``DATA_DIR`` holds LAZ tiles from ``make_lidar.py``. The run is what ``tin dem DATA_DIR
out.tif -r 1 --workers N`` does (one elevation band, ``max_edge="auto"``), taken apart:

1. **serial pass** (one process, every stage timed with ``time.process_time`` as well as
   the wall clock, so a loaded machine inflates the wall column, not the CPU column):
   survey, decode (laspy's chunks), store write, the ``max_edge="auto"`` count of
   distinct XY, then per tile: store read, triangulate (``TIN.from_points``), scan
   (``band_cells``), certify, tile write; then the mosaic. Shares are of the serial
   pass's CPU total.
2. **pool pass**: the tiles again on ``--workers`` processes of the local executor (largest
   first, as ``tin dem`` orders them; ``--grid-order`` for the grid's order), each
   tile's start and end recorded by its worker: per worker the busy time, and the idle
   time from the first tile's start to the last tile's end (the tail where one worker
   waits for the other), and the CPU seconds of its tiles (``time.process_time``).

Decoding alone (laspy, every file, one process) is timed first as the decode-only
reference of the same run.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CPU: dict[str, float] = defaultdict(float)
WALL: dict[str, float] = defaultdict(float)
CALLS: dict[str, int] = defaultdict(int)


def timed(stage: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` with its CPU and wall time added to ``stage`` (nested timers both count)."""

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        c, w = time.process_time(), time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            CPU[stage] += time.process_time() - c
            WALL[stage] += time.perf_counter() - w
            CALLS[stage] += 1

    return wrapper


def patch(owner: Any, name: str, stage: str) -> None:
    setattr(owner, name, timed(stage, getattr(owner, name)))


def decode_only(paths: list[Path]) -> tuple[float, float, int]:
    import laspy

    c, w, n = time.process_time(), time.perf_counter(), 0
    for path in paths:
        with laspy.open(path) as reader:
            for chunk in reader.chunk_iterator(500_000):
                n += len(chunk.x)
    return time.process_time() - c, time.perf_counter() - w, n


def _timed_tile(job: Any) -> Any:
    """A pool job: the tile, with its worker's pid and start/end clock (module level, so
    it pickles by name)."""
    from tin.tiling.run import run_tile

    began, cpu = time.time(), time.process_time()
    done = run_tile(job)
    return (os.getpid(), began, time.time(), done, time.process_time() - cpu)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("data", type=Path)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tile-size", default="auto")
    parser.add_argument("--skip-serial", action="store_true")
    parser.add_argument("--grid-order", action="store_true", help="pool: tiles in grid order")
    parser.add_argument("--dask", action="store_true", help="also the tiles on a LocalCluster")
    args = parser.parse_args()

    import numpy as np

    from tin.surface import model as surface_model
    from tin.surface.bands import RasterSpec
    from tin.tiling import run, stream, task
    from tin.tiling.executors import run_jobs
    from tin.tiling.memory import BINS_PER_TILE, first_buffer
    from tin.tiling.store import PointStore, StoreWriter

    paths = sorted(args.data.glob("*.laz"))
    dc, dw, n_points = decode_only(paths)
    print(f"decode-only (laspy, 1 process): {dc:.2f} s CPU, {dw:.2f} s wall, {n_points:,} points")

    tile_size: float | str = args.tile_size if args.tile_size == "auto" else float(args.tile_size)
    with tempfile.TemporaryDirectory(dir="/tmp") as tmp:
        out = Path(tmp) / "dem.tif"
        target = run.RasterTarget(out, RasterSpec())
        tr = run.TiledRun(
            inputs=[args.data], resolution=1.0, tile_size=tile_size, max_edge="auto", workers=1
        )
        # ---- the serial pass
        patch(stream, "iter_las_xyz", "decode")  # a generator: see below
        patch(StoreWriter, "append", "store write")
        patch(StoreWriter, "close", "store write")
        patch(PointStore, "finalize", "store write")
        patch(PointStore, "distinct_xy", "max_edge auto (distinct xy)")
        patch(PointStore, "read_region", "store read")
        patch(surface_model.TIN, "from_points", "triangulate")
        patch(task, "band_cells", "scan (band_cells)")
        patch(task, "certified_cells", "certify")
        patch(task, "natural_cells_certified", "certify")
        patch(task, "window_certified", "certify")
        patch(np, "save", "tile write")
        patch(run, "_mosaic", "mosaic")

        gen = stream.iter_las_xyz

        def decode_chunks(*a: Any, **k: Any) -> Any:  # time each chunk's decode
            it = iter(gen(*a, **k))
            while True:
                c, w = time.process_time(), time.perf_counter()
                try:
                    item = next(it)
                except StopIteration:
                    return
                finally:
                    CPU["decode"] += time.process_time() - c
                    WALL["decode"] += time.perf_counter() - w
                yield item

        stream.iter_las_xyz = decode_chunks

        c0, w0 = time.process_time(), time.perf_counter()
        plan = timed("survey", run._plan)(tr, [target])
        store = PointStore(
            plan.work / "store", *run._store_anchor(plan.infos), plan.tile_size / BINS_PER_TILE
        )
        store.cleanup()
        summary = timed("stream (decode + store write)", stream.stream_to_store)(
            plan.infos, store, reader_options={}, workers=1
        )
        ctx = timed("context", run._context)(tr, summary, store, [target], plan.tile_size)
        first = first_buffer(tr.buffer, run.BoundingBox(*summary.data_box), summary.points)
        plan.tiles_dir.mkdir(parents=True, exist_ok=True)
        jobs = run._jobs(tr, ctx, store, first, plan)
        print(f"{len(jobs)} tiles of {plan.tile_size:g} m, first buffer {first:g} m, "
              f"{summary.points:,} points kept")  # fmt: skip
        grown = []
        if not args.skip_serial:
            for job in jobs:
                done = timed("tiles (total)", run.run_tile)(job)
                grown.append((job.key, done.growth_steps, done.most_points, done.core_points))
            timed("mosaic", run._mosaic)(
                ctx, [target], plan.tiles_dir, [(j.key, j.window) for j in jobs], plan.crs, None
            )
        total_c, total_w = time.process_time() - c0, time.perf_counter() - w0

        # ---- the pool pass
        w1 = time.perf_counter()
        order = jobs if args.grid_order else run.largest_first(jobs)  # as tin dem does
        outcome = run_jobs(_timed_tile, order, executor="local", workers=args.workers)
        pool_wall = time.perf_counter() - w1
        import pickle

        sizes = [len(pickle.dumps(job)) for job in jobs]
        ctx_bytes = len(pickle.dumps(ctx))
        dask_rows = []
        if args.dask:
            import distributed

            w = time.perf_counter()
            with distributed.LocalCluster(
                n_workers=args.workers, threads_per_worker=1, processes=True,
                dashboard_address=None, host="127.0.0.1",
            ) as cluster:  # fmt: skip
                started = time.perf_counter() - w
                with distributed.Client(cluster) as client:
                    w = time.perf_counter()
                    client.run(lambda: None)
                    round_trip = time.perf_counter() - w
                    w = time.perf_counter()
                    d_out = run_jobs(
                        _timed_tile, jobs, executor="dask", workers=args.workers,
                        scheduler=cluster.scheduler_address,
                    )  # fmt: skip
                    d_wall = time.perf_counter() - w
            dask_rows = [("LocalCluster start", started), ("client.run round trip", round_trip),
                         ("tiles on the running cluster", d_wall)]  # fmt: skip
            w = time.perf_counter()
            run_jobs(_timed_tile, jobs, executor="dask", workers=args.workers)
            dask_rows.append(("tiles, cluster started by run_jobs", time.perf_counter() - w))
            d_recs = list(d_out.results.values())
        store.cleanup()

    print(f"\nserial pass: {total_c:.2f} s CPU, {total_w:.2f} s wall")
    print(f"{'stage':34} {'CPU s':>8} {'share':>6} {'wall s':>8} {'calls':>6}")
    for stage in CPU:
        share = 100 * CPU[stage] / total_c
        print(f"{stage:34} {CPU[stage]:8.2f} {share:5.1f}% {WALL[stage]:8.2f} {CALLS[stage]:6}")
    if grown:
        steps = sum(g[1] for g in grown)
        held = sum(g[2] for g in grown)
        core = sum(g[3] for g in grown)
        print(f"growth steps {steps} over {sum(g[1] > 0 for g in grown)} tiles; "
              f"points triangulated / core points = {held / max(core, 1):.2f}")  # fmt: skip
    recs = list(outcome.results.values())
    t0 = min(r[1] for r in recs)
    t1 = max(r[2] for r in recs)
    print(f"\npool pass, {args.workers} workers: {pool_wall:.2f} s wall "
          f"(first tile start to last end {t1 - t0:.2f} s)")  # fmt: skip
    by_pid: dict[int, list[Any]] = defaultdict(list)
    for r in recs:
        by_pid[r[0]].append(r)
    for pid, rs in sorted(by_pid.items()):
        busy = sum(r[2] - r[1] for r in rs)
        cpu = sum(r[4] for r in rs)
        print(f"  worker {pid}: {len(rs)} tiles, busy {busy:.2f} s wall ({cpu:.2f} s CPU), "
              f"idle {t1 - t0 - busy:.2f} s (ends {max(r[2] for r in rs) - t0:.2f} s)")  # fmt: skip

    print(f"\njob pickle: {min(sizes):,}-{max(sizes):,} bytes (TileContext alone {ctx_bytes:,})")
    if dask_rows:
        print(f"dask, {args.workers} workers (local pool: {pool_wall:.2f} s):")
        for name, value in dask_rows:
            print(f"  {name:40} {value:8.2f} s  ({value / pool_wall:.2f} x the local pool)")
        firsts: dict[int, Any] = {}
        for r in sorted(d_recs, key=lambda r: r[1]):
            firsts.setdefault(r[0], r)
        for pid, r in firsts.items():
            print(f"  worker {pid}: first tile {r[3].key} {r[2] - r[1]:.2f} s")


if __name__ == "__main__":
    main()

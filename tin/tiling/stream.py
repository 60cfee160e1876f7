"""The one streaming pass of a tiled run: decode, filter and spill every input point.

:func:`stream_to_store` reads each input file chunk by chunk with the reader's filters
(:func:`tin.io.las.iter_las_xyz`) and appends the points to a :class:`PointStore`; it is
the only time a point is decoded. Memory stays at about one chunk plus the store
writer's buffers per worker, whatever the input size.

With several workers a large file is cut into ranges of points that start at LAZ chunks
(:func:`tin.io.las.point_ranges`), so that the tasks are of about equal size whatever
the files' sizes; each range streams into its own part. Parts are numbered file by file,
each file's ranges in order, so the store reads back each bin's points in file order,
then point order: the order of one part per file, and the tiles' bytes do not depend on
the cut. The ranges' results are merged per file (counts, filters' statistics, the
``classes="auto"`` choice of ground, warnings) before anything else sees them.

Workers are processes of a ``forkserver`` (else ``spawn``) context, not ``fork``: the
parent may run threads (the LAZ decoder's pool, numba, a Dask client) and forking a
threaded process can deadlock; the workers also start without a copy of the parent's
memory, which may hold large arrays.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import shutil
import signal
import threading
import time
import warnings
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_EXCEPTION, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from tin.errors import ReadError
from tin.io.las import (
    DEFAULT_CHUNK,
    GROUND_CLASS,
    iter_las_xyz,
    open_las,
    point_filters,
    point_ranges,
    vertical_from_geokeys,
    warn_units,
)
from tin.io.points import ReadStats
from tin.io.sources import SourceInfo, common_crs
from tin.progress import ProgressCallback
from tin.tiling._hull import hull_corners
from tin.tiling.store import PointStore
from tin.units import Units, units_of

__all__ = ["READER_OPTIONS", "StreamSummary", "StreamTask", "stream_to_store"]

READER_OPTIONS = (
    "classes",
    "returns",
    "exclude_noise",
    "exclude_withheld",
    "bbox",
    "z_range",
    "z_factor",
    "chunk_size",
    "check_bounds",
)
_NO_GROUND = f"no ground (class {GROUND_CLASS}) points in the file"  # las.py's warning
_NOT_GROUND = f"not ground (class {GROUND_CLASS})"  # las.py's ReadStats.removed reason
_HULL_REDUCE = 1 << 16  # candidates kept before they are reduced to their own hull
_TASKS_PER_WORKER = 16  # with several workers: tasks of about total / (workers * this)
_MIN_RANGE = 1_000_000  # points: no file is cut into ranges smaller than this


@dataclass
class StreamSummary:
    """What the streaming pass kept.

    points : int
        Points spilled to the store.
    data_box : (xmin, ymin, xmax, ymax)
        XY bounds of the kept points (NaN when none was kept), CRS units.
    z_min, z_max : float
        Z range of the kept points (after ``z_factor``; NaN when none).
    hull_candidates : (m, 2) float64
        Points among which lie every corner of the kept points' convex hull: each
        chunk's strict hull corners, reduced per file to the corners of their hull.
    stats : list of ReadStats
        Per input file, in file order.
    crs, units
        The inputs' common CRS and the units of the first file.
    seconds : float
        Wall time of the pass.
    bytes_spilled : int
        Size of the store on disk.
    failed : list of (path, cause)
        Files left out under ``on_error="skip"``.
    no_ground : list of paths
        With ``classes="auto"``, the files that hold points but no ground (class 2) while
        other files do: ground is used everywhere, so none of their points is kept.
    tasks : list of StreamTask
        What each task (a file, or a range of one) did and when, in part order.
    """

    points: int
    data_box: tuple[float, float, float, float]
    z_min: float
    z_max: float
    hull_candidates: np.ndarray
    stats: list[ReadStats]
    crs: Any
    units: Units
    seconds: float
    bytes_spilled: int
    failed: list[tuple[Path, str]] = field(default_factory=list)
    no_ground: list[Path] = field(default_factory=list)
    tasks: list[StreamTask] = field(default_factory=list)


@dataclass(frozen=True)
class StreamTask:
    """One task of the streaming pass: points ``start <= i < stop`` of input ``file``
    (its index), spilled to store part ``part`` by process ``pid``, from ``began`` to
    ``ended`` (wall clock, seconds since the epoch) using ``cpu`` CPU seconds of it."""

    file: int
    part: int
    start: int
    stop: int
    pid: int = 0
    began: float = 0.0
    ended: float = 0.0
    cpu: float = 0.0


@dataclass
class _Extent:
    """Count, bounds and hull candidates of a set of points, chunk by chunk."""

    points: int = 0
    lo: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))
    hi: np.ndarray = field(default_factory=lambda: np.full(3, -np.inf))
    hull: list[np.ndarray] = field(default_factory=list)
    held: int = 0  # hull candidates in ``hull``

    def add(self, xyz: np.ndarray) -> None:
        if len(xyz) == 0:
            return
        self.points += len(xyz)
        self.lo = np.minimum(self.lo, xyz.min(axis=0))
        self.hi = np.maximum(self.hi, xyz.max(axis=0))
        self._add_hull(hull_corners(xyz[:, :2]))

    def _add_hull(self, corners: np.ndarray) -> None:
        self.hull.append(corners)
        self.held += len(corners)
        if self.held > _HULL_REDUCE:
            self.reduce()

    def reduce(self) -> None:
        """Replace the candidates by the corners of their own hull."""
        if len(self.hull) > 1:
            self.hull = [hull_corners(np.concatenate(self.hull))]
            self.held = len(self.hull[0])

    def merge(self, other: _Extent) -> None:
        self.points += other.points
        self.lo = np.minimum(self.lo, other.lo)
        self.hi = np.maximum(self.hi, other.hi)
        for corners in other.hull:
            self._add_hull(corners)


@dataclass
class _FileResult:
    """What streaming a file, or a range of one, gave. ``warnings`` are the reader's;
    ``late`` those of the units check that follows it (the first range's only)."""

    extent: _Extent
    stats: ReadStats
    units: Units
    warnings: list[tuple[str, type[Warning]]]
    failure: str | None = None  # on_error="skip": why the file was left out
    ground: bool = False  # classes="auto": the file has ground points
    late: list[tuple[str, type[Warning]]] = field(default_factory=list)
    task: StreamTask | None = None


def _check_options(reader_options: dict[str, Any]) -> None:
    unknown = sorted(set(reader_options) - set(READER_OPTIONS))
    if unknown:
        hint = " (the CRS is given to survey())" if "crs" in unknown else ""
        raise TypeError(f"unknown reader options {unknown}{hint}; known: {list(READER_OPTIONS)}")
    get = reader_options.get
    point_filters(
        get("classes", "auto"),
        get("returns", "all"),
        get("exclude_noise", True),
        get("exclude_withheld", True),
        get("bbox"),
        get("z_range"),
        get("chunk_size", 1),
    )


def _stream_file(
    info: SourceInfo,
    task: StreamTask,
    store: PointStore,
    reader_options: dict[str, Any],
    progress: ProgressCallback | None = None,
) -> _FileResult:
    """Spill the task's points of one file to its part; warnings are returned, not
    shown. The units check is the first range's (or the whole file's) only."""
    began, cpu = time.time(), time.process_time()
    whole = task.start == 0 and task.stop == info.point_count
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        stats = ReadStats(points_in_file=task.stop - task.start)
        kept, tentative = _Extent(), _Extent()
        pending = True
        with store.writer(task.part, distinct=True) as writer:  # max_edge="auto" counts
            points = None if whole else (task.start, task.stop)
            chunks = iter_las_xyz(
                info.path, stats=stats, progress=progress, points=points, **reader_options
            )
            for xyz, is_tentative in chunks:
                if is_tentative:
                    tentative.add(xyz)
                    writer.append(xyz, tentative=True)
                    continue
                if pending:  # ground has appeared: the tentative points are dropped
                    writer.discard_tentative()
                    tentative, pending = _Extent(), False
                kept.add(xyz)
                writer.append(xyz)
            kept.merge(tentative)  # empty unless the range had no ground
            writer.commit_tentative()
        kept.reduce()
        read = len(caught)
        units = units_of(info.crs)
        if task.start == 0:
            with open_las(info.path) as reader:
                vertical = vertical_from_geokeys(reader.header)
            z_factor = reader_options.get("z_factor", 1.0)
            units = units_of(info.crs, vertical=vertical, z_factor=z_factor)
            warn_units(units, info.path)
    shown = [(str(w.message), w.category) for w in caught]
    clock = replace(task, pid=os.getpid(), began=began, ended=time.time(),
                    cpu=time.process_time() - cpu)  # fmt: skip
    return _FileResult(
        kept, stats, units, shown[:read], ground=not pending, late=shown[read:], task=clock
    )


def _stream_or_skip(
    info: SourceInfo,
    task: StreamTask,
    store: PointStore,
    reader_options: dict[str, Any],
    progress: ProgressCallback | None = None,
    skip: bool = False,
) -> _FileResult:
    """:func:`_stream_file`; with ``skip``, a file that cannot be read (a
    :class:`ReadError`: corrupt, truncated) is left out: its part is removed and the
    result says why."""
    try:
        return _stream_file(info, task, store, reader_options, progress)
    except ReadError as exc:
        if not skip:
            raise
        shutil.rmtree(store.part_dir(task.part), ignore_errors=True)
        return _FileResult(_Extent(), ReadStats(points_in_file=info.point_count),
                           units_of(info.crs), [], str(exc), task=task)  # fmt: skip


def _plan(
    infos: Sequence[SourceInfo], workers: int, chunk_size: int, range_points: int | None
) -> list[list[StreamTask]]:
    """Per file, its tasks (parts numbered file by file, ranges in order): one task a
    file with one worker; with several, a file of more than ``range_points`` points
    (default: about total / (workers * 16), at least a million) is cut into ranges of
    about that many points, so that the workers' shares end close together."""
    total = sum(info.point_count for info in infos)
    if range_points is None:
        range_points = max(_MIN_RANGE, -(-total // (workers * _TASKS_PER_WORKER)))
    if range_points < 1:
        raise ValueError(f"range_points must be >= 1, got {range_points}")
    plan, part = [], 0
    for k, info in enumerate(infos):
        ranges = [(0, info.point_count)]
        if workers > 1 and info.point_count > range_points:
            wanted = -(-info.point_count // range_points)
            with contextlib.suppress(ReadError):  # a bad file fails in its task, as one
                ranges = point_ranges(info.path, wanted, align=chunk_size)
        plan.append([StreamTask(k, part + j, a, b) for j, (a, b) in enumerate(ranges)])
        part += len(ranges)
    return plan


def _merge_ranges(info: SourceInfo, results: list[_FileResult], store: PointStore) -> _FileResult:
    """One file's result from its ranges' (in order): as if the file were one range.

    A range that failed fails the file (every part of it is removed). With
    ``classes="auto"``, ground in any range means ground for the whole file: the
    ranges that had none are dropped (their parts removed, their points counted as not
    ground, their "no ground" warnings and notes dropped)."""
    if len(results) == 1:
        return results[0]
    failed = [r for r in results if r.failure is not None]
    if failed:
        for r in results:
            assert r.task is not None
            shutil.rmtree(store.part_dir(r.task.part), ignore_errors=True)
        return _FileResult(_Extent(), ReadStats(points_in_file=info.point_count),
                           units_of(info.crs), [], failed[0].failure)  # fmt: skip
    ground = any(r.ground for r in results)
    extent, removed = _Extent(), dict[str, int]()
    notes: list[str] = []
    shown: list[tuple[str, type[Warning]]] = []
    for r in results:
        dropped = ground and not r.ground
        for reason, count in r.stats.removed.items():
            removed[reason] = removed.get(reason, 0) + count
        if dropped:
            assert r.task is not None
            shutil.rmtree(store.part_dir(r.task.part), ignore_errors=True)
            if r.extent.points:
                removed[_NOT_GROUND] = removed.get(_NOT_GROUND, 0) + r.extent.points
        else:
            extent.merge(r.extent)
            notes += [n for n in r.stats.notes if n not in notes]
        shown += [w for w in r.warnings if w not in shown and not (dropped and _NO_GROUND in w[0])]
    if ground:
        shown = [w for w in shown if _NO_GROUND not in w[0]]
    extent.reduce()
    held = [r.stats.ground_class for r in results]
    stats = ReadStats(
        points_in_file=sum(r.stats.points_in_file for r in results),
        removed=removed,
        notes=notes,
        ground_class=True if True in held else (False if False in held else None),
    )
    first = results[0]
    return _FileResult(extent, stats, first.units, shown, ground=ground, late=first.late)


def stream_to_store(
    infos: Sequence[SourceInfo],
    store: PointStore,
    *,
    reader_options: dict[str, Any],
    workers: int = 1,
    progress: ProgressCallback | None = None,
    on_error: str = "fail",
    range_points: int | None = None,
) -> StreamSummary:
    """Decode, filter and spill every file of ``infos`` to ``store``, then finalize it.

    Each file becomes one part, or with ``workers > 1`` and more than ``range_points``
    points (default: about total / (workers * 16), at least 10^6) several: it is cut
    into ranges of about that many points at LAZ chunk starts
    (:func:`tin.io.las.point_ranges`), each decoded by its own task into its own part.
    Parts are numbered file by file, ranges in order, so the store reads back in file
    order. Tasks run on the worker processes largest first; results are merged per
    file and in file order, so neither the summary nor the store's contents depend on
    ``workers`` or the cut. ``reader_options`` are :func:`tin.io.las.iter_las_xyz`'s
    (``READER_OPTIONS``). Warnings from the files are re-issued here, in file order.

    ``progress(done, total)`` counts points read, of the headers' total: per chunk with
    one worker, per finished task with several.

    On any exception (a :class:`ReadError` from a file, Ctrl-C) the store is removed
    before the exception propagates: no half-written store is left. With
    ``on_error="skip"`` a file that raises :class:`ReadError` is left out instead, and
    ``StreamSummary.failed`` names it with the cause.
    """
    _check_options(reader_options)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if store.root.exists() and any(store.root.iterdir()):
        raise FileExistsError(f"{store.root}: the store folder is not empty")
    started = time.perf_counter()
    crs = common_crs(infos)
    plan = _plan(infos, workers, reader_options.get("chunk_size", DEFAULT_CHUNK), range_points)
    tasks = [task for file in plan for task in file]
    skip = on_error == "skip"
    try:
        if workers == 1 or len(tasks) <= 1:
            done = _run_here(infos, tasks, store, reader_options, progress, skip)
        else:
            done = _run_pool(infos, tasks, store, reader_options, workers, progress, skip)
        results = [
            _merge_ranges(info, [done[t.part] for t in file], store)
            for info, file in zip(infos, plan, strict=True)
        ]
        no_ground = _ground_everywhere(infos, results, plan, store, reader_options)
        store.finalize()
    except BaseException:
        store.cleanup()
        raise
    for result in results:
        for message, category in result.warnings + result.late:
            warnings.warn(message, category, stacklevel=2)
    summary = _summary(infos, results, crs, store, time.perf_counter() - started)
    summary.no_ground = no_ground
    summary.tasks = [r.task or t for t, r in zip(tasks, done, strict=True)]
    return summary


def _ground_everywhere(
    infos: Sequence[SourceInfo],
    results: list[_FileResult],
    plan: list[list[StreamTask]],
    store: PointStore,
    reader_options: dict[str, Any],
) -> list[Path]:
    """``classes="auto"`` for the whole input set: when any file has ground points, ground
    (class 2) is used in every file, so the files without ground keep no point (their
    parts are removed; their "all classes are used" warnings dropped). Returns those
    files. When no file has ground, every file keeps all its classes, as each warned."""
    if reader_options.get("classes", "auto") != "auto" or not any(r.ground for r in results):
        return []
    left_out = []
    for info, result, tasks in zip(infos, results, plan, strict=True):
        if result.ground or result.failure is not None:
            continue
        for task in tasks:
            shutil.rmtree(store.part_dir(task.part), ignore_errors=True)
        kept = result.extent.points
        result.extent = _Extent()
        result.warnings = [w for w in result.warnings if _NO_GROUND not in w[0]]
        result.stats.notes = [
            f"classes: ground (class {GROUND_CLASS}), as other inputs have ground; "
            "this file has none"
            if note.startswith("classes:") else note
            for note in result.stats.notes
        ]  # fmt: skip
        if kept:
            result.stats.removed[_NOT_GROUND] = result.stats.removed.get(_NOT_GROUND, 0) + kept
            left_out.append(info.path)
    return left_out


def _run_here(
    infos: Sequence[SourceInfo],
    tasks: Sequence[StreamTask],
    store: PointStore,
    reader_options: dict[str, Any],
    progress: ProgressCallback | None,
    skip: bool = False,
) -> list[_FileResult]:
    """The tasks in turn, in this process; the results in part order."""
    total = sum(info.point_count for info in infos)
    results = []
    before = 0
    for task in tasks:
        report = None
        if progress is not None:

            def report(done: int, _: int, before: int = before) -> None:
                progress(before + done, total)

        info = infos[task.file]
        results.append(_stream_or_skip(info, task, store, reader_options, report, skip))
        before += task.stop - task.start
    return results


def _run_pool(
    infos: Sequence[SourceInfo],
    tasks: Sequence[StreamTask],
    store: PointStore,
    reader_options: dict[str, Any],
    workers: int,
    progress: ProgressCallback | None,
    skip: bool = False,
) -> list[_FileResult]:
    """The tasks on ``workers`` processes, largest first; the results in part order."""
    context = _context()
    total = sum(info.point_count for info in infos)
    done = 0
    if progress:
        progress(0, total)
    results: dict[int, _FileResult] = {}
    biggest_first = sorted(tasks, key=lambda t: (t.start - t.stop, t.part))
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(tasks)), mp_context=context, initializer=_one_thread_each
    )
    try:
        with _sigint_held():  # each worker is in pool._processes before a Ctrl-C counts
            futures: dict[Future[_FileResult], StreamTask] = {
                pool.submit(_stream_or_skip, infos[t.file], t, store, reader_options, None, skip): t
                for t in biggest_first
            }
        waiting = set(futures)
        while waiting:
            finished, waiting = wait(waiting, return_when=FIRST_EXCEPTION)
            for future in finished:
                task = futures[future]
                results[task.part] = future.result()  # raises the worker's exception
                done += task.stop - task.start
                if progress:
                    progress(done, total)
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown(wait=True)
    return [results[t.part] for t in tasks]


@contextlib.contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold a Ctrl-C back while the block runs (main thread only), then hand it to the
    previous handler. The pool starts its workers in ``submit``, waiting for the fork
    server (seconds while it imports numba): a Ctrl-C in that wait left a worker that
    the pool did not know yet, which then failed on the queues removed behind it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught and callable(previous):
            previous(signal.SIGINT, None)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Kill the workers (a failed run should not wait for the files in progress, nor
    Ctrl-C for minutes), wait until they are gone, so that none writes into the store
    after the caller removes it, then cancel what has not started. The workers go before
    the pool's queues: a worker still starting when its queues' semaphores are removed
    printed a ``FileNotFoundError`` traceback."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # private: getattr
    for process in processes:  # first: a worker still starting must not outlive the queues
        process.terminate()
    for process in processes:
        process.join()
    pool.shutdown(wait=True, cancel_futures=True)


def _one_thread_each() -> None:
    """Worker set-up: one decoding thread per worker, as the workers fill the cores; no
    named semaphore (:func:`tin.tiling.executors.no_named_semaphores`)."""
    from tin.io.las import use_decoder_threads
    from tin.tiling.executors import no_named_semaphores

    use_decoder_threads(False)
    no_named_semaphores()


def _context() -> multiprocessing.context.BaseContext:
    """The forkserver context where there is one (its server imports this module and the
    hull kernel once, and each worker forks from it ready to go), else spawn."""
    from tin.tiling.executors import process_context

    return process_context([__name__, "tin.tiling.certify"])


def _summary(
    infos: Sequence[SourceInfo],
    results: list[_FileResult],
    crs: Any,
    store: PointStore,
    seconds: float,
) -> StreamSummary:
    extent = _Extent()
    for result in results:
        extent.merge(result.extent)
    hull = np.concatenate(extent.hull) if extent.hull else np.empty((0, 2), dtype=np.float64)
    if extent.points:
        lo, hi = extent.lo, extent.hi
    else:
        lo = hi = np.full(3, np.nan)
    return StreamSummary(
        points=extent.points,
        data_box=(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])),
        z_min=float(lo[2]),
        z_max=float(hi[2]),
        hull_candidates=hull,
        stats=[r.stats for r in results],
        crs=crs,
        units=results[0].units if results else units_of(crs),
        seconds=seconds,
        bytes_spilled=store.nbytes(),
        failed=[
            (info.path, r.failure) for info, r in zip(infos, results, strict=True) if r.failure
        ],
    )

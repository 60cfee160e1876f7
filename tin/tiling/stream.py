"""The one streaming pass of a tiled run: decode, filter and spill every input point.

:func:`stream_to_store` reads each input file chunk by chunk with the reader's filters
(:func:`tin.io.las.iter_las_xyz`) and appends the points to a :class:`PointStore`,
file ``k`` as part ``k``; it is the only time a point is decoded. Memory stays at about
one chunk plus the store writer's buffers per worker, whatever the input size.

Workers are processes of a ``forkserver`` (else ``spawn``) context, not ``fork``: the
parent may run threads (the LAZ decoder's pool, numba, a Dask client) and forking a
threaded process can deadlock; the workers also start without a copy of the parent's
memory, which may hold large arrays.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import shutil
import signal
import threading
import time
import warnings
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_EXCEPTION, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tin.errors import ReadError
from tin.io.las import (
    GROUND_CLASS,
    iter_las_xyz,
    open_las,
    point_filters,
    vertical_from_geokeys,
    warn_units,
)
from tin.io.points import ReadStats
from tin.io.sources import SourceInfo, common_crs
from tin.progress import ProgressCallback
from tin.tiling._hull import hull_corners
from tin.tiling.store import PointStore
from tin.units import Units, units_of

__all__ = ["READER_OPTIONS", "StreamSummary", "stream_to_store"]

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
    extent: _Extent
    stats: ReadStats
    units: Units
    warnings: list[tuple[str, type[Warning]]]
    failure: str | None = None  # on_error="skip": why the file was left out
    ground: bool = False  # classes="auto": the file has ground points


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
    part: int,
    store: PointStore,
    reader_options: dict[str, Any],
    progress: ProgressCallback | None = None,
) -> _FileResult:
    """Spill one file's kept points to part ``part``; warnings are returned, not shown."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        stats = ReadStats(points_in_file=info.point_count)
        kept, tentative = _Extent(), _Extent()
        pending = True
        with store.writer(part, distinct=True) as writer:  # max_edge="auto" counts them
            chunks = iter_las_xyz(info.path, stats=stats, progress=progress, **reader_options)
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
            kept.merge(tentative)  # empty unless the file had no ground
            writer.commit_tentative()
        kept.reduce()
        with open_las(info.path) as reader:
            vertical = vertical_from_geokeys(reader.header)
        units = units_of(info.crs, vertical=vertical, z_factor=reader_options.get("z_factor", 1.0))
        warn_units(units, info.path)
    shown = [(str(w.message), w.category) for w in caught]
    return _FileResult(kept, stats, units, shown, ground=not pending)


def _stream_or_skip(
    info: SourceInfo,
    part: int,
    store: PointStore,
    reader_options: dict[str, Any],
    progress: ProgressCallback | None = None,
    skip: bool = False,
) -> _FileResult:
    """:func:`_stream_file`; with ``skip``, a file that cannot be read (a
    :class:`ReadError`: corrupt, truncated) is left out: its part is removed and the
    result says why."""
    try:
        return _stream_file(info, part, store, reader_options, progress)
    except ReadError as exc:
        if not skip:
            raise
        shutil.rmtree(store.part_dir(part), ignore_errors=True)
        return _FileResult(_Extent(), ReadStats(points_in_file=info.point_count),
                           units_of(info.crs), [], str(exc))  # fmt: skip


def stream_to_store(
    infos: Sequence[SourceInfo],
    store: PointStore,
    *,
    reader_options: dict[str, Any],
    workers: int = 1,
    progress: ProgressCallback | None = None,
    on_error: str = "fail",
) -> StreamSummary:
    """Decode, filter and spill every file of ``infos`` to ``store``, then finalize it.

    File ``k`` becomes part ``k``, so the store reads back in file order. With
    ``workers > 1`` files are decoded in parallel, one file per worker process at a
    time (largest first); results are merged in file order, so the summary does not
    depend on ``workers``. ``reader_options`` are :func:`tin.io.las.iter_las_xyz`'s
    (``READER_OPTIONS``). Warnings from the files are re-issued here, in file order.

    ``progress(done, total)`` counts points read, of the headers' total: per chunk with
    one worker, per finished file with several.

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
    try:
        if workers == 1 or len(infos) <= 1:
            results = _run_here(infos, store, reader_options, progress, on_error == "skip")
        else:
            results = _run_pool(infos, store, reader_options, workers, progress, on_error == "skip")
        no_ground = _ground_everywhere(infos, results, store, reader_options)
        store.finalize()
    except BaseException:
        store.cleanup()
        raise
    for result in results:
        for message, category in result.warnings:
            warnings.warn(message, category, stacklevel=2)
    summary = _summary(infos, results, crs, store, time.perf_counter() - started)
    summary.no_ground = no_ground
    return summary


def _ground_everywhere(
    infos: Sequence[SourceInfo],
    results: list[_FileResult],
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
    for part, (info, result) in enumerate(zip(infos, results, strict=True)):
        if result.ground or result.failure is not None:
            continue
        shutil.rmtree(store.part_dir(part), ignore_errors=True)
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
    store: PointStore,
    reader_options: dict[str, Any],
    progress: ProgressCallback | None,
    skip: bool = False,
) -> list[_FileResult]:
    total = sum(info.point_count for info in infos)
    results = []
    before = 0
    for part, info in enumerate(infos):
        report = None
        if progress is not None:

            def report(done: int, _: int, before: int = before) -> None:
                progress(before + done, total)

        results.append(_stream_or_skip(info, part, store, reader_options, report, skip))
        before += info.point_count
    return results


def _run_pool(
    infos: Sequence[SourceInfo],
    store: PointStore,
    reader_options: dict[str, Any],
    workers: int,
    progress: ProgressCallback | None,
    skip: bool = False,
) -> list[_FileResult]:
    context = _context()
    total = sum(info.point_count for info in infos)
    done = 0
    if progress:
        progress(0, total)
    results: dict[int, _FileResult] = {}
    biggest_first = sorted(range(len(infos)), key=lambda k: -infos[k].point_count)
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(infos)), mp_context=context, initializer=_one_thread_each
    )
    try:
        with _sigint_held():  # each worker is in pool._processes before a Ctrl-C counts
            futures: dict[Future[_FileResult], int] = {
                pool.submit(_stream_or_skip, infos[k], k, store, reader_options, None, skip): k
                for k in biggest_first
            }
        waiting = set(futures)
        while waiting:
            finished, waiting = wait(waiting, return_when=FIRST_EXCEPTION)
            for future in finished:
                part = futures[future]
                results[part] = future.result()  # raises the worker's exception
                done += infos[part].point_count
                if progress:
                    progress(done, total)
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown(wait=True)
    return [results[k] for k in range(len(infos))]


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

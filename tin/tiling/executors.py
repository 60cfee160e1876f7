"""Run many picklable jobs: in this process, on a process pool of tin's own, or on dask.

:func:`run_jobs` calls ``fn(job)`` once per job and collects the small picklable results in
the parent, in completion order. A job writes its own output files; the parent only keeps
what ``fn`` returns (and hands it to ``on_result`` as it arrives, for the resume manifest).

Three executors:

``"serial"``
    In this process, one job after the other (tests, and one worker).
``"local"`` (the default)
    A pool of ``workers`` processes (default: every core), each running one job at a time
    and reused across jobs (numba kernels load once per process). It is a pool of tin's own,
    not :class:`concurrent.futures.ProcessPoolExecutor`: that one cannot tell which job
    killed a worker and fails every pending job, where this pool knows which job each
    worker holds, so a worker that dies (SIGKILL, the out-of-memory killer) costs only its
    own job. The parent waits on every worker's pipe and process sentinel at once
    (:func:`multiprocessing.connection.wait`).
``"dask"``
    dask.distributed, one task per job. With ``scheduler="tcp://host:port"`` it connects to
    that cluster; without it, it starts a :class:`distributed.LocalCluster` of ``workers``
    single-threaded worker processes on loopback and closes it at the end, on failure and on
    Ctrl-C too. Jobs start in the order given (a priority each). What every job shares
    (the same object as an attribute of each) goes to each worker once, in a worker
    plugin registered for the run (:class:`tin.tiling._dask_worker.RunPlugin`, which also
    imports ``fn``'s module there and undoes dask's ``MALLOC_TRIM_THRESHOLD_``); a task
    carries the rest of its job, pickled with references to the shared objects.

Faults:

* A job that raises is a :class:`TaskFailure` of kind ``"error"``, never retried (a corrupt
  file stays corrupt). Its exception reaches the parent as text (``"ValueError: ..."`` plus
  the worker's traceback), so an exception that does not pickle cannot break the run.
* A job whose worker dies is retried once, on a fresh worker, then reported with kind
  ``"worker died"``. On dask the scheduler does this: the LocalCluster tin starts allows
  one failure per task (``distributed.scheduler.allowed-failures = 1``) and sends each
  worker one task at a time (``worker-saturation = 1.0``, tasks marked as data producers so
  the scheduler queues them), so a dying worker is charged only the job it was running.
  An external scheduler applies its own settings: with dask's defaults
  (``allowed-failures = 3``, ``worker-saturation = 1.1``) a job that kills its worker is
  tried four times, and a worker with one thread holds up to two tasks, so the job queued
  behind a killer is charged too (and reported as "worker died" after four such deaths).
  :func:`run_jobs` warns (:class:`tin.errors.TinWarning`, shown by the CLI) when the
  scheduler's values differ; set those two on the scheduler for tin's rule. A worker with
  several threads runs several jobs in one process: its death is charged to all of them
  whatever the settings.
* A job may run more than once, even on success: after its worker died, and on dask when a
  worker dies just as the job finishes. A job must therefore write its outputs atomically
  (a temporary name, renamed into place) so that a second run replaces the first.
* ``on_error="fail"`` stops at the first failure: the other jobs are cancelled, the
  workers stopped, and :class:`tin.errors.PipelineError` names the job, its cause and how
  many jobs had finished. ``on_error="skip"`` runs every job and returns the failures.
* Ctrl-C (KeyboardInterrupt in the parent) stops every worker, or closes the dask client
  and the cluster tin started, then re-raises. Local workers ignore SIGINT themselves, so
  a Ctrl-C sent to the whole terminal process group does not kill them mid-reply: the
  parent stops them.

Start method of the local pool: ``forkserver`` (``spawn`` where there is none). ``fork``
copies the parent's threads' locks (rich's progress thread, dask's event loop, numba's
threading layer) in whatever state they are in, so it is unsafe in a parent with threads;
``spawn`` re-imports Python, numpy and tin in every worker: 0.1-0.3 s each on the 2-core
development machine (``benchmarks/bench_executors.py``, busy machine, so ranges). The
fork server starts once per parent (0.15-0.4 s, importing this module and ``fn``'s module
once) and then forks each worker from that clean, thread-free process in 7-60 ms. The fork
server lives until the parent exits (it is the parent's child; so are its workers).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import logging
import multiprocessing
import os
import pickle
import signal
import threading
import time
import traceback
import uuid
import warnings
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import Any, Literal, Protocol, TypeVar

from tin.errors import PipelineError, TinWarning

__all__ = ["EXECUTORS", "Job", "Outcome", "TaskFailure", "run_jobs"]

#: The names ``run_jobs(executor=...)`` accepts.
EXECUTORS = ("serial", "local", "dask")

R = TypeVar("R")

#: How often a job whose worker died is run again before it is reported.
_RETRIES_AFTER_DEATH = 1
#: The scheduler always serves HTTP (health, metrics), by default on port 8787 with a
#: warning when that is taken (by another cluster): a free port on loopback instead.
_HTTP_ON_ANY_FREE_PORT = {"dashboard_address": "127.0.0.1:0"}
#: Seconds a worker is given to exit after it is asked to (then SIGTERM, then SIGKILL).
_EXIT_GRACE_SECONDS = 5.0

# A job's reply, as it crosses a pipe or the dask scheduler: ("ok", result) or
# ("error", "Type: message", traceback text).
_Reply = tuple[Any, ...]


class Job(Protocol):
    """What :func:`run_jobs` needs of a job: a unique ``key`` and a description for errors."""

    @property
    def key(self) -> str:
        """Unique among the jobs of one run; the manifest records finished jobs by it."""
        ...

    def describe(self) -> str:
        """The job for a person, e.g. ``"tile r3 c5 (files a.laz, b.laz)"``."""
        ...


@dataclass(frozen=True)
class TaskFailure:
    """A job that did not finish: which job, why, and whether it raised or killed its worker.

    ``cause`` is ``"ExceptionType: message"`` for a job that raised, or what became of the
    worker process (``"the worker process was killed by signal SIGKILL ..."``); ``traceback``
    is the worker's traceback text for a job that raised, else empty.
    """

    key: str
    description: str
    cause: str
    kind: Literal["error", "worker died"]
    traceback: str = ""

    def __str__(self) -> str:
        return f"{self.description}: {self.cause}"


@dataclass
class Outcome:
    """What a run gives back: results by job key (in completion order), the failures (with
    ``on_error="skip"``), the keys of jobs run again after their worker died, wall seconds."""

    results: dict[str, Any] = field(default_factory=dict)
    failures: list[TaskFailure] = field(default_factory=list)
    retried: list[str] = field(default_factory=list)
    seconds: float = 0.0


def run_jobs(
    fn: Callable[[Any], R],
    jobs: Sequence[Job],
    *,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    on_error: str = "fail",
    on_result: Callable[[str, R], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Outcome:
    """Run ``fn(job)`` for every job on ``executor`` and collect the results.

    ``fn`` must be a module-level function and the jobs and results must pickle (they cross
    process boundaries, except on ``"serial"``). ``workers`` (default: ``os.cpu_count()``)
    is the size of the local pool or of the LocalCluster (not used with ``scheduler``, the
    address of an existing dask scheduler, whose workers must be able to import tin and
    ``fn``'s module). ``on_result(key, result)`` and
    ``progress(finished, total)`` are called in this process as each job finishes (failed
    ones count as finished for ``progress``); ``progress(0, total)`` comes first.

    Raises :class:`tin.errors.PipelineError` at the first failure when ``on_error="fail"``
    (nothing else is left running), :class:`ValueError` for a wrong argument or duplicate
    job keys. See the module docstring for the fault rules.
    """
    size = _check_arguments(jobs, executor, workers, scheduler, on_error)
    started = time.perf_counter()
    book = _Book(jobs, on_error, on_result, progress)
    if jobs:
        if executor == "serial":
            _run_serial(fn, jobs, book)
        elif executor == "local":
            _LocalPool(fn, jobs, min(size, len(jobs)), book).run()
        else:
            _run_dask(fn, jobs, size, scheduler, book)
    return book.outcome(time.perf_counter() - started)


def _check_arguments(
    jobs: Sequence[Job], executor: str, workers: int | None, scheduler: str | None, on_error: str
) -> int:
    """The number of workers, after checking every argument of :func:`run_jobs`."""
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, not {executor!r}")
    if on_error not in ("fail", "skip"):
        raise ValueError(f'on_error must be "fail" or "skip", not {on_error!r}')
    if scheduler is not None and executor != "dask":
        raise ValueError(f'scheduler= needs executor="dask" (executor is {executor!r})')
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, not {workers!r}")
    seen: set[str] = set()
    for job in jobs:
        if job.key in seen:
            raise ValueError(f"two jobs have the key {job.key!r}: keys must be unique")
        seen.add(job.key)
    return workers


def _error_text(exc: BaseException) -> str:
    """``"Type: message"`` for an exception, even one whose ``str()`` fails."""
    try:
        message = str(exc)
    except Exception:  # a broken __str__ must not hide the failure itself
        message = "(the message could not be formatted)"
    return f"{type(exc).__name__}: {message}" if message else type(exc).__name__


def _call(fn: Callable[[Any], Any], job: Any) -> _Reply:
    """Run one job where it is and turn an exception into text (see :data:`_Reply`)."""
    try:
        return ("ok", fn(job))
    except Exception as exc:
        return ("error", _error_text(exc), traceback.format_exc())


class _Book:
    """The parent's account of a run: results, failures, retries, the callbacks."""

    def __init__(
        self,
        jobs: Sequence[Job],
        on_error: str,
        on_result: Callable[[str, Any], None] | None,
        progress: Callable[[int, int], None] | None,
    ) -> None:
        self.jobs = jobs
        self.on_error = on_error
        self.on_result = on_result
        self.progress = progress
        self.finished = 0
        self._outcome = Outcome()
        if progress is not None and jobs:
            progress(0, len(jobs))

    def open(self) -> bool:
        """Whether some job has neither a result nor a failure yet."""
        return self.finished < len(self.jobs)

    def settle(self, index: int, reply: _Reply) -> None:
        """Record a job's reply from :func:`_call`."""
        if reply[0] == "ok":
            self.succeed(index, reply[1])
        else:
            self.fail(index, reply[1], "error", reply[2])

    def succeed(self, index: int, result: Any) -> None:
        key = self.jobs[index].key
        self._outcome.results[key] = result
        self._count()
        if self.on_result is not None:
            self.on_result(key, result)

    def fail(
        self,
        index: int,
        cause: str,
        kind: Literal["error", "worker died"],
        traceback_text: str = "",
    ) -> None:
        """Record a failure; with ``on_error="fail"`` raise the run's PipelineError."""
        job = self.jobs[index]
        failure = TaskFailure(job.key, job.describe(), cause, kind, traceback_text)
        self._outcome.failures.append(failure)
        self._count()
        if self.on_error == "fail":
            done = len(self._outcome.results)
            died = " (its worker died, after one retry)" if kind == "worker died" else ""
            raise PipelineError(
                "tiling",
                f"{failure.description} failed{died}: {cause} "
                f"({done} of {len(self.jobs)} jobs had finished)",
            )

    def retry(self, index: int) -> None:
        key = self.jobs[index].key
        if key not in self._outcome.retried:
            self._outcome.retried.append(key)

    def _count(self) -> None:
        self.finished += 1
        if self.progress is not None:
            self.progress(self.finished, len(self.jobs))

    def outcome(self, seconds: float) -> Outcome:
        self._outcome.seconds = seconds
        return self._outcome


def _run_serial(fn: Callable[[Any], Any], jobs: Sequence[Job], book: _Book) -> None:
    for index, job in enumerate(jobs):
        book.settle(index, _call(fn, job))


# ---------------------------------------------------------------------------------------
# The local pool


def _worker_main(conn: Connection, fn: Callable[[Any], Any]) -> None:
    """A pool worker: receive ``(index, pickled job)``, reply ``(index, reply)``; None ends."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when workers stop
    no_named_semaphores()
    while True:
        try:
            message = conn.recv()
        except EOFError:  # the parent is gone
            return
        if message is None:
            return
        index, payload = message
        try:
            job = pickle.loads(payload)
        except Exception as exc:
            reply: _Reply = ("error", f"the job could not be unpickled: {_error_text(exc)}", "")
        else:
            reply = _call(fn, job)
        try:
            conn.send((index, reply))  # pickles first: a failure here has sent nothing
        except OSError:  # the parent is gone
            return
        except Exception as exc:  # the result does not pickle
            cause = f"the result could not be sent to the parent: {_error_text(exc)}"
            conn.send((index, ("error", cause, "")))


def no_named_semaphores() -> None:
    """In a worker process: make ``spawn`` its default start method (it starts no
    process of its own). numba's threading layer creates a named multiprocessing lock
    when the start method's name holds "fork" (ours is "forkserver"); registered with the
    parent's resource tracker and never released by a worker that is terminated, each
    made the tracker print "There appear to be N leaked semaphore objects" at the end of
    a run after a Ctrl-C or a dead worker. Under "spawn" numba uses no such lock."""
    multiprocessing.set_start_method("spawn", force=True)


def _death_cause(exitcode: int | None) -> str:
    """What became of a worker process, from its exit code (negative: killed by a signal)."""
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        hint = " (out of memory, or killed)" if name == "SIGKILL" else ""
        return f"the worker process was killed by {name}{hint}"
    return f"the worker process exited unexpectedly (exit code {exitcode})"


def _pool_context(fn: Callable[[Any], Any]) -> multiprocessing.context.BaseContext:
    """The forkserver context (spawn where there is none); see the module docstring."""
    preload = [__name__]
    module = getattr(fn, "__module__", None)
    if module and module != "__main__":
        preload.append(module)
    return process_context(preload)


def process_context(preload: Sequence[str]) -> multiprocessing.context.BaseContext:
    """The forkserver context, its server started now with ``preload`` imported (only if
    it is not running yet: it starts once per process), else the spawn context.

    The fork server (and the resource tracker it starts first) is started with SIGINT
    ignored, which survives ``exec`` (Python then installs no handler of its own): a
    Ctrl-C sent to the terminal's process group while the server imports ``preload``
    (numba: seconds) no longer prints its ``KeyboardInterrupt`` traceback, and the
    workers forked from it ignore SIGINT too (the parent stops them). SIGINT is blocked
    meanwhile, so one that comes during the start is delivered to the parent after --
    unless another thread of the parent (the progress bar's) takes it: a Ctrl-C in the
    few milliseconds the start takes may then be lost (press it again).
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    from multiprocessing import forkserver

    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(list(preload))
    if threading.current_thread() is not threading.main_thread():
        forkserver.ensure_running()
        return context
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL if handler is None else handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    return context


@dataclass
class _Worker:
    process: BaseProcess
    conn: Connection
    index: int | None = None  # the job it is running


class _LocalPool:
    """Up to ``size`` worker processes, one job at a time each, replaced when one dies."""

    def __init__(self, fn: Callable[[Any], Any], jobs: Sequence[Job], size: int, book: _Book):
        self.fn = fn
        self.jobs = jobs
        self.size = size
        self.book = book
        self.context = _pool_context(fn)
        self.queue: deque[int] = deque(range(len(jobs)))
        self.attempts = [0] * len(jobs)
        self.workers: list[_Worker] = []

    def run(self) -> None:
        try:
            while self.book.open():
                self._dispatch()
                self._collect()
        except BaseException:  # a failure under on_error="fail", Ctrl-C, a callback's error
            self._stop(graceful=False)
            raise
        self._stop(graceful=True)

    def _start_worker(self) -> _Worker:
        parent_end, child_end = self.context.Pipe()
        process = self.context.Process(  # type: ignore[attr-defined]  # contexts have Process
            target=_worker_main, args=(child_end, self.fn), name="tin-worker", daemon=True
        )
        process.start()
        child_end.close()
        worker = _Worker(process, parent_end)
        self.workers.append(worker)
        return worker

    def _dispatch(self) -> None:
        """Give queued jobs to idle workers, starting workers up to the pool's size."""
        idle = [worker for worker in self.workers if worker.index is None]
        while self.queue:
            if not idle and len(self.workers) < self.size:
                idle.append(self._start_worker())
            if not idle:
                return
            index = self.queue.popleft()
            try:
                payload = pickle.dumps(self.jobs[index])
            except Exception as exc:
                self.book.fail(index, f"the job could not be pickled: {_error_text(exc)}", "error")
                continue
            worker = idle.pop()
            try:
                worker.conn.send((index, payload))
            except OSError:  # the worker died while idle: the job has not run
                self.queue.appendleft(index)
                self._discard(worker)
                continue
            worker.index = index
            self.attempts[index] += 1

    def _collect(self) -> None:
        """Wait until some busy worker replies or dies, and handle every one that did."""
        busy = [worker for worker in self.workers if worker.index is not None]
        if not busy:
            return
        ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
        for worker in busy:
            if worker.conn in ready or worker.process.sentinel in ready:
                self._take(worker)

    def _take(self, worker: _Worker) -> None:
        index = worker.index
        assert index is not None
        reply = None
        if worker.conn.poll():
            with contextlib.suppress(EOFError, OSError):
                reply = worker.conn.recv()
        if reply is None:
            self._lost(worker, index)
            return
        worker.index = None
        if worker.process.exitcode is not None:  # replied, then died: do not reuse it
            self._discard(worker)
        self.book.settle(*reply)

    def _lost(self, worker: _Worker, index: int) -> None:
        """A worker died while running job ``index``: retry the job once, then report it."""
        self._discard(worker)
        if self.attempts[index] <= _RETRIES_AFTER_DEATH:
            self.queue.appendleft(index)
            self.book.retry(index)
        else:
            self.book.fail(index, _death_cause(worker.process.exitcode), "worker died")

    def _discard(self, worker: _Worker) -> None:
        self.workers.remove(worker)
        worker.process.join(_EXIT_GRACE_SECONDS)
        if worker.process.exitcode is None:
            worker.process.kill()
            worker.process.join()
        worker.conn.close()

    def _stop(self, *, graceful: bool) -> None:
        """End every worker: ask idle ones to exit when ``graceful``, else terminate all."""
        for worker in self.workers:
            if graceful and worker.index is None:
                with contextlib.suppress(OSError):
                    worker.conn.send(None)
            else:
                worker.process.terminate()
        deadline = time.monotonic() + _EXIT_GRACE_SECONDS
        for worker in self.workers:
            worker.process.join(max(0.0, deadline - time.monotonic()))
            if worker.process.exitcode is None:
                worker.process.kill()
                worker.process.join()
            worker.conn.close()
        self.workers.clear()


# ---------------------------------------------------------------------------------------
# dask.distributed


def _run_dask(
    fn: Callable[[Any], Any],
    jobs: Sequence[Job],
    workers: int,
    scheduler: str | None,
    book: _Book,
) -> None:
    """One dask task per job, results taken as they complete (see the module docstring).

    What every job shares (the same object in each: a tiled run's context and store)
    goes to each worker once, in a worker plugin that also imports ``fn``'s module there;
    a task carries only its job's own fields, pickled with references to the shared ones.
    Tasks run in the order of ``jobs`` (a priority each: dask's own order for
    independent tasks is by key, from the last)."""
    import distributed
    from dask._task_spec import Task

    from tin.tiling._dask_worker import RunPlugin

    shared, payloads = _pickle_sharing(jobs, book)
    if not payloads:  # every job failed to pickle (under on_error="skip")
        return
    with _dask_client(workers, scheduler) as client:
        token = uuid.uuid4().hex[:12]
        plugin = f"tin-run-{token}"
        client.register_plugin(RunPlugin(plugin, _modules_of(fn), shared), name=plugin)
        keys = {index: f"tin-job-{token}-{index}" for index in payloads}
        # A data producer is "root-ish": the scheduler queues it and sends it to a worker
        # only when a thread is free, so a worker holds one job at a time.
        graph = {
            key: Task(key, _call_shared, fn, plugin, payloads[index], _data_producer=True)
            for index, key in keys.items()
        }
        priority = {key: len(jobs) - index for index, key in keys.items()}
        futures = client.get(graph, list(graph), sync=False, priority=priority.get)
        index_of = {key: index for index, key in keys.items()}
        # with_results: the client fetches results as tasks finish, not one round trip each.
        finished = distributed.as_completed(futures, with_results=True, raise_errors=False)
        try:
            for batch in finished.batches():
                _take_dask_batch(client, batch, index_of, book)
        except BaseException:
            with contextlib.suppress(Exception):
                client.cancel([future for future in futures if not future.done()])
            raise
        finally:
            with contextlib.suppress(Exception):
                client.unregister_worker_plugin(plugin)


def _modules_of(fn: Callable[[Any], Any]) -> list[str]:
    module = getattr(fn, "__module__", None)
    return [module] if module and module != "__main__" else []


_NUMBERS = (int, float, complex, bool, type(None))
#: Strings shorter than this are not worth a reference (and may be the same object by
#: interning only).
_SHORT = 256


def _small_value(value: Any) -> bool:
    if isinstance(value, (str, bytes)):
        return len(value) < _SHORT
    return isinstance(value, _NUMBERS)


def _shared_objects(jobs: Sequence[Job]) -> list[Any]:
    """The objects that are the same attribute value of every job (two jobs or more),
    numbers and short strings left out: those pickle small anyway."""
    if len(jobs) < 2:
        return []

    def values(job: Any) -> list[Any]:
        if dataclasses.is_dataclass(job):
            return [getattr(job, f.name) for f in dataclasses.fields(job)]
        return list(getattr(job, "__dict__", {}).values())

    candidates = {id(v): v for v in values(jobs[0]) if not _small_value(v)}
    for job in jobs[1:]:
        ids = {id(v) for v in values(job)}
        candidates = {i: v for i, v in candidates.items() if i in ids}
    return list(candidates.values())


class _SharingPickler(pickle.Pickler):
    """Pickles the objects of ``ids`` as their index (see :func:`_dask_worker.load_job`)."""

    def __init__(self, file: io.BytesIO, ids: dict[int, int]) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self.ids = ids

    def persistent_id(self, obj: Any) -> int | None:
        return self.ids.get(id(obj))


def _pickle_sharing(jobs: Sequence[Job], book: _Book) -> tuple[bytes, dict[int, bytes]]:
    """The pickle of the shared objects, and each job's pickle by index: a job that does
    not pickle is a failure (as on the local pool), the others run."""
    shared = _shared_objects(jobs)
    try:
        shared_pickle = pickle.dumps(shared, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # then each job's own pickle names the problem
        shared, shared_pickle = [], pickle.dumps([])
    ids = {id(obj): n for n, obj in enumerate(shared)}
    payloads = {}
    for index, job in enumerate(jobs):
        buffer = io.BytesIO()
        try:
            _SharingPickler(buffer, ids).dump(job)
        except Exception as exc:
            book.fail(index, f"the job could not be pickled: {_error_text(exc)}", "error")
            continue
        payloads[index] = buffer.getvalue()
    return shared_pickle, payloads


def _take_dask_batch(
    client: Any, batch: list[tuple[Any, Any]], index_of: dict[str, int], book: _Book
) -> None:
    """Record a batch of finished ``(future, reply)`` and release them on the cluster.

    Releasing a future as soon as its result is here means a worker that dies later does
    not make the scheduler recompute a job that is already done."""
    from distributed.scheduler import KilledWorker

    retried = _deaths_while_running(client, [future.key for future, _ in batch])
    for future, reply in batch:
        index = index_of[future.key]
        if retried.get(future.key, 0) > 0:
            book.retry(index)
        future.release()
        # Our replies are ("ok" | "error", ...). An erred task gives (type, exception,
        # traceback), a cancelled one the exception. (future.status is no guide: a result
        # already fetched is "lost" again when the worker holding it dies.)
        if isinstance(reply, tuple) and len(reply) in (2, 3) and isinstance(reply[0], str):
            book.settle(index, _unpickled(reply))
            continue
        error = reply[1] if isinstance(reply, tuple) else reply
        if isinstance(error, KilledWorker):
            book.fail(index, _killed_cause(error), "worker died")
        else:
            book.fail(index, _error_text(error), "error")


def _call_pickled(fn: Callable[[Any], Any], job: Any) -> _Reply:
    """:func:`_call` with the result pickled on the worker: a result that does not pickle,
    or does not unpickle in the parent, is then the job's error, not the client's."""
    reply = _call(fn, job)
    if reply[0] != "ok":
        return reply
    try:
        return ("ok", pickle.dumps(reply[1], protocol=pickle.HIGHEST_PROTOCOL))
    except Exception as exc:
        return ("error", f"the result could not be sent to the parent: {_error_text(exc)}", "")


def _call_shared(fn: Callable[[Any], Any], plugin: str, payload: bytes) -> _Reply:
    """On a dask worker: unpickle the job (its shared objects from the run's plugin) and
    run it as :func:`_call_pickled` does."""
    from tin.tiling._dask_worker import load_job

    try:
        job = load_job(plugin, payload)
    except Exception as exc:
        return ("error", f"the job could not be unpickled: {_error_text(exc)}", "")
    return _call_pickled(fn, job)


def _unpickled(reply: _Reply) -> _Reply:
    if reply[0] != "ok":
        return reply
    try:
        return ("ok", pickle.loads(reply[1]))
    except Exception as exc:
        return ("error", f"the result could not be read in the parent: {_error_text(exc)}", "")


def _killed_cause(exc: BaseException) -> str:
    failures = getattr(exc, "allowed_failures", None)
    tries = f" {failures + 1} times" if isinstance(failures, int) else ""
    return f"the dask worker running it died{tries} (out of memory, or killed)"


@contextlib.contextmanager
def _dask_client(workers: int, scheduler: str | None) -> Iterator[Any]:
    """A client of ``scheduler``, or of a LocalCluster started here and closed on exit."""
    import dask
    import distributed

    if scheduler is not None:
        with distributed.Client(scheduler) as client:
            _check_scheduler_rules(client, scheduler)
            yield client
        return
    rules = {
        "distributed.scheduler.allowed-failures": _RETRIES_AFTER_DEATH,
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.worker.preload": ["tin.tiling._dask_worker"],  # workers ignore Ctrl-C
        # glibc's own allocator thresholds, as in the local pool's workers (dask's 65536
        # costs a tile 1.35x its CPU time: see tin.tiling._dask_worker.restore_malloc).
        "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    }
    with dask.config.set(rules):
        cluster = distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs=dict(_HTTP_ON_ANY_FREE_PORT),
            host="127.0.0.1",
        )
    with cluster, distributed.Client(cluster) as client:
        try:
            yield client
        except BaseException:  # failure or Ctrl-C: do not wait for the running jobs
            # The nannies log a warning per worker they kill: the run's own message says it.
            logging.getLogger("distributed").setLevel(logging.ERROR)
            _stop_workers_now(cluster)
            raise


def _stop_workers_now(cluster: Any) -> None:
    """Close a LocalCluster's nannies with a short grace before the cluster closes.

    A dask worker cannot interrupt a job running in its thread, and a nanny closing with its
    default timeout waits 4 s for it before it kills the process. Best effort: on any
    problem here the cluster's own close still follows."""
    import asyncio

    async def close_nannies() -> None:
        nannies = list(cluster.workers.values())
        await asyncio.gather(
            *(nanny.close(timeout=0.5) for nanny in nannies), return_exceptions=True
        )

    with contextlib.suppress(Exception):
        cluster.sync(close_nannies)


def _scheduler_rules(dask_scheduler: Any) -> tuple[int, float]:
    """On the scheduler: its allowed failures per task and its worker saturation."""
    return dask_scheduler.allowed_failures, dask_scheduler.WORKER_SATURATION


def _check_scheduler_rules(client: Any, address: str) -> None:
    """Warn when an external scheduler's settings differ from tin's fault rules."""
    try:
        allowed_failures, saturation = client.run_on_scheduler(_scheduler_rules)
    except Exception:  # a scheduler that refuses run_on_scheduler: nothing to check
        return
    if allowed_failures == _RETRIES_AFTER_DEATH and saturation <= 1.0:
        return
    warnings.warn(
        f"the dask scheduler at {address} allows {allowed_failures} failures per task and "
        f"has a worker saturation of {saturation}: a job that kills its worker is tried "
        f"{allowed_failures + 1} times, and a job queued on the same worker is charged with "
        "those deaths too. tin's rule (one retry, only the job that ran is charged) needs "
        "distributed.scheduler.allowed-failures = 1 and "
        "distributed.scheduler.worker-saturation = 1.0 on the scheduler.",
        TinWarning,  # a TinWarning is shown by the CLI without --debug
        stacklevel=6,  # run_jobs, _run_dask, contextlib, _dask_client, here
    )


def _suspicious_counts(dask_scheduler: Any, keys: list[str]) -> dict[str, int]:
    """On the scheduler: how many workers died running each of ``keys``."""
    tasks = dask_scheduler.tasks
    return {key: tasks[key].suspicious for key in keys if key in tasks}


def _deaths_while_running(client: Any, keys: list[str]) -> dict[str, int]:
    """How many workers died running each of ``keys`` (one scheduler round trip), or {}
    when the scheduler refuses ``run_on_scheduler`` (retries then go unreported)."""
    try:
        counts: dict[str, int] = client.run_on_scheduler(_suspicious_counts, keys=keys)
    except Exception:
        return {}
    return counts

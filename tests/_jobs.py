"""Toy jobs for the executor tests: module-level, so they pickle into worker processes.

:class:`ToyJob` is a job as :func:`tin.tiling.executors.run_jobs` wants one (a ``key`` and
``describe()``); :func:`square` runs it. ``mode`` says how it misbehaves:

* ``"ok"``: returns ``{"key": key, "square": value**2}`` after ``seconds`` of sleep;
* ``"raise"``: raises ValueError; ``"raise unpicklable"``: raises an exception holding a
  lock, which cannot pickle;
* ``"kill once"``: SIGKILLs its own process the first time (it creates the file ``marker``
  first, and runs normally when the file exists), ``"kill always"``: every time;
* ``"unpicklable result"``: returns a lock;
* ``"interrupt"``: raises KeyboardInterrupt (as Ctrl-C would, in a serial run).

With ``started`` set to a folder, a job first writes its process id to ``started/<key>``
(so a test knows the job is running and in which process: :func:`started_pids`).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class ToyJob:
    key: str
    value: int
    mode: str = "ok"
    seconds: float = 0.0
    marker: str = ""
    started: str = ""

    def describe(self) -> str:
        return f"toy job {self.key} (value {self.value})"


class UnpicklableError(Exception):
    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.lock = threading.Lock()


def _kill_self() -> None:
    os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(60)  # never reached: SIGKILL cannot be caught


def square(job: ToyJob) -> Any:
    if job.started:  # atomically: a reader never sees an empty file
        partial = Path(job.started, f".{job.key}.tmp")
        partial.write_text(str(os.getpid()))
        os.replace(partial, Path(job.started, job.key))
    if job.mode == "raise":
        raise ValueError(f"cannot square {job.value}")
    if job.mode == "raise unpicklable":
        raise UnpicklableError(f"holding a lock for {job.value}")
    if job.mode == "kill always":
        _kill_self()
    if job.mode == "kill once" and not os.path.exists(job.marker):
        Path(job.marker).touch()
        _kill_self()
    if job.mode == "interrupt":
        raise KeyboardInterrupt
    if job.mode == "unpicklable result":
        return threading.Lock()
    time.sleep(job.seconds)
    return {"key": job.key, "square": job.value**2}


def started_pids(folder: Path) -> dict[str, int]:
    """The jobs that started writing to ``folder`` (``started=``), and their process ids."""
    return {
        path.name: int(path.read_text())
        for path in folder.iterdir()
        if not path.name.startswith(".")
    }


def process_id(job: ToyJob) -> int:
    return os.getpid()


def jobs(count: int, **special: dict[str, Any]) -> list[ToyJob]:
    """``count`` ok jobs ``j0``, ``j1``, ...; ``special={"j3": {"mode": "raise"}}`` changes some."""
    return [ToyJob(f"j{i}", i, **special.get(f"j{i}", {})) for i in range(count)]


def expected(job_list: list[ToyJob]) -> dict[str, Any]:
    return {job.key: {"key": job.key, "square": job.value**2} for job in job_list}


@dataclass(frozen=True)
class SharingJob:
    """A job whose ``shared`` field is the same object in every job of a run."""

    key: str
    value: int
    shared: tuple[int, ...]

    def describe(self) -> str:
        return f"sharing job {self.key}"


#: What :func:`where_shared` saw, kept alive so that no two objects it saw share an id.
_SEEN: list[Any] = []


def where_shared(job: SharingJob) -> dict[str, Any]:
    """The process, the identity of ``job.shared`` there, the start time, whether the
    process runs with dask's ``MALLOC_TRIM_THRESHOLD_`` and whether tin undid it."""
    from tin.tiling._dask_worker import malloc_restored

    _SEEN.append(job.shared)
    return {
        "pid": os.getpid(),
        "shared id": id(job.shared),
        "sum": sum(job.shared) + job.value,
        "started": time.monotonic(),
        "malloc trim": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
        "malloc restored": malloc_restored(),
    }


def sharing_jobs(count: int, size: int = 50_000) -> list[SharingJob]:
    shared = tuple(range(size))
    return [SharingJob(f"s{i}", i, shared) for i in range(count)]

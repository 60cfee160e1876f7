"""What tin installs on dask workers: a preload for its own LocalCluster and a per-run
worker plugin (:class:`RunPlugin`) for any cluster.

The preload (``distributed.worker.preload``, LocalCluster only) makes the worker process
ignore SIGINT, so a Ctrl-C sent to the terminal's process group reaches tin alone, which
closes the cluster; without it each worker printed its own ``KeyboardInterrupt``
traceback and asyncio errors.

The plugin is registered by :func:`tin.tiling.executors.run_jobs` for one run and
removed after it. When a worker starts it (every worker, and any that joins or is
restarted during the run), the plugin

* restores glibc's allocator to its own thresholds when the worker was started with
  ``MALLOC_TRIM_THRESHOLD_`` set (dask's nanny sets 65536 by default, see
  :func:`restore_malloc`);
* imports the modules the run's function needs (``fn``'s module: tin's kernels and
  their dependencies), as the local pool's fork server does once for its workers;
* unpickles the objects every job of the run shares (the tiled run's ``TileContext``
  and point store), sent once per worker instead of once per job; each job crosses the
  scheduler pickled with references to them (:func:`load_job`).
"""

from __future__ import annotations

import ctypes
import importlib
import io
import os
import pickle
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from distributed import WorkerPlugin, get_worker

#: glibc's ``mallopt`` parameters, and the values its dynamic thresholds grow to (the
#: largest dynamic mmap threshold on 64-bit, ``DEFAULT_MMAP_THRESHOLD_MAX``, and twice that
#: for the trim threshold, as glibc sets them together).
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_MMAP_THRESHOLD = 32 * 1024 * 1024
_TRIM_THRESHOLD = 2 * _MMAP_THRESHOLD


def dask_setup(worker: Any) -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def restore_malloc() -> bool:
    """In a process started with ``MALLOC_TRIM_THRESHOLD_`` set: raise glibc's mmap and
    trim thresholds to the values its dynamic thresholds reach; True if it did.

    Setting that variable (dask's nanny sets 65536 on every worker it spawns) turns off
    glibc's dynamic mmap threshold: every array above 128 KiB is then a fresh ``mmap``,
    zero-filled page by page and returned to the system when freed. A tile allocates and
    frees many such arrays: 3.1x the page faults and 1.35x the CPU time of the same tile
    in a process without the variable (docs/benchmarks.md, "Dask and the local pool").
    Not glibc (no ``mallopt``): nothing to do.
    """
    if not os.environ.get("MALLOC_TRIM_THRESHOLD_") or not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    done = bool(mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD)) and bool(
        mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD)
    )
    _MALLOC["restored"] = _MALLOC["restored"] or done
    return done


#: Whether :func:`restore_malloc` raised the thresholds in this process.
_MALLOC = {"restored": False}


def malloc_restored() -> bool:
    """Whether this process had ``MALLOC_TRIM_THRESHOLD_`` undone by :func:`restore_malloc`."""
    return _MALLOC["restored"]


class RunPlugin(WorkerPlugin):
    """A dask worker plugin for one run of ``run_jobs``: see the module docstring.

    ``shared`` is the pickle of the list of objects the jobs refer to by index
    (:func:`load_job`); ``modules`` are imported on the worker before its first job.
    """

    def __init__(self, name: str, modules: Sequence[str], shared: bytes) -> None:
        self.name = name
        self.modules = tuple(modules)
        self.shared_pickle = shared
        self.shared: list[Any] | None = None  # on a worker, once set up

    def setup(self, worker: Any) -> None:
        restore_malloc()
        for module in self.modules:
            importlib.import_module(module)
        self.shared = pickle.loads(self.shared_pickle)

    def teardown(self, worker: Any) -> None:
        self.shared = None


class _JobUnpickler(pickle.Unpickler):
    def __init__(self, payload: bytes, shared: list[Any]) -> None:
        super().__init__(io.BytesIO(payload))
        self.shared = shared

    def persistent_load(self, pid: Any) -> Any:
        return self.shared[pid]


def load_job(plugin_name: str, payload: bytes) -> Any:
    """On a dask worker: the job pickled in ``payload``, its shared objects taken from the
    worker's :class:`RunPlugin` called ``plugin_name``."""
    plugin = get_worker().plugins.get(plugin_name)
    shared = getattr(plugin, "shared", None)
    if shared is None:
        raise RuntimeError(f"the dask worker has no tin run plugin {plugin_name!r} set up")
    return _JobUnpickler(payload, shared).load()

"""A dask worker preload (``distributed.worker.preload``) for the LocalCluster tin starts:
the worker process ignores SIGINT, so a Ctrl-C sent to the terminal's process group
reaches tin alone, which closes the cluster; without it each worker printed its own
``KeyboardInterrupt`` traceback and asyncio errors."""

from __future__ import annotations

import signal
import threading
from typing import Any


def dask_setup(worker: Any) -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)

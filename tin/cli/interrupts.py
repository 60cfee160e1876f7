"""Ctrl-C (and SIGTERM) for the command line: one interruption, one exit code, no traceback.

:class:`Interrupts` is installed by :func:`tin.cli.main.main` before anything heavy is
imported. The first SIGINT or SIGTERM raises :class:`KeyboardInterrupt` where the program
is; every later one is only counted, so a second Ctrl-C 10 ms after the first cannot
break into the clean-up (deleting temporary files) or the printing of the message.
Because the first one is remembered, an interruption that a library turned into another
exception (pybind11 reports a ``KeyboardInterrupt`` during a module's initialisation as
``ImportError: initialization failed``) is still reported as an interruption.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType

__all__ = ["Interrupts", "caused_by_interrupt"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupts:
    """A context manager that installs the handler (main thread only) and restores the
    previous handlers on exit. ``count`` is the number of signals received."""

    def __init__(self) -> None:
        self.count = 0
        self._previous: dict[int, object] = {}

    def handler(self, signum: int, frame: FrameType | None) -> None:
        self.count += 1
        if self.count == 1:
            raise KeyboardInterrupt

    @property
    def seen(self) -> bool:
        return self.count > 0

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for signum in _SIGNALS:
                self._previous[signum] = signal.signal(signum, self.handler)
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)  # type: ignore[arg-type]  # what signal() returned
        self._previous.clear()


def caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is, or was raised from or while handling, a ``KeyboardInterrupt``."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return True
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return False

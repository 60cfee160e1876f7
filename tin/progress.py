"""Progress bars for long steps (rich), silent when quiet or when stderr is not a terminal.

    >>> with Progress() as progress:
    ...     cloud = read_las(path, progress=progress.callback("reading"))
    ...     tin = TIN.from_points(cloud, progress=progress.callback("triangulating"))
    ...     advance = progress.task("rasterizing", total=3)   # call advance() per raster

Readers take a plain :data:`ProgressCallback` ``callback(done, total)``; this module
defines it and adapts it to rich. It is the one progress type of the package.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TextIO

__all__ = ["Progress", "ProgressCallback", "progress_enabled"]

ProgressCallback = Callable[[int, int], None]
"""``callback(done, total)``: work units done so far of ``total`` (points, bytes, cells)."""


def progress_enabled(quiet: bool = False, stream: TextIO | None = None) -> bool:
    """Bars are shown unless ``quiet`` or the stream (stderr) is not a terminal."""
    stream = sys.stderr if stream is None else stream
    return not quiet and hasattr(stream, "isatty") and stream.isatty()


class Progress:
    """A set of progress bars on stderr; every method is a no-op when disabled."""

    def __init__(self, enabled: bool | None = None, *, console: Any = None) -> None:
        self.enabled = progress_enabled() if enabled is None else bool(enabled)
        self._console = console  # a rich Console; default: one on stderr
        self._rich: Any = None  # the rich.progress.Progress while entered

    def __enter__(self) -> Progress:
        if self.enabled:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                SpinnerColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )
            from rich.progress import Progress as RichProgress

            console = self._console or Console(stderr=True)
            self._rich = RichProgress(
                SpinnerColumn(),
                TextColumn("{task.description:<14}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TextColumn("{task.fields[rate]}"),
                TimeRemainingColumn(),
                console=console,
                transient=False,
            )
            self._rich.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._rich is not None:
            self._rich.__exit__(*exc)
            self._rich = None

    def callback(self, description: str) -> ProgressCallback | None:
        """A ``callback(done, total)`` that drives a new bar, or ``None`` when disabled."""
        if self._rich is None:
            return None
        rich = self._rich
        task = rich.add_task(description, total=None, rate="")

        def update(done: int, total: int) -> None:
            rich.update(task, completed=done, total=total)

        return update

    @contextmanager
    def spinner(self, description: str) -> Iterator[None]:
        """An indeterminate bar for a step that reports no progress of its own."""
        if self._rich is None:
            yield
            return
        task = self._rich.add_task(description, total=None, rate="")
        try:
            yield
        finally:
            self._rich.update(task, total=1, completed=1)

    def task(self, description: str, total: int) -> Callable[[], None]:
        """A bar of ``total`` steps; returns ``advance()`` (a no-op when disabled)."""
        if self._rich is None:
            return lambda: None
        rich = self._rich
        task = rich.add_task(description, total=total, rate="")
        return lambda: rich.advance(task)

    def counter(self, description: str, total: int, unit: str) -> Callable[[int], None]:
        """A bar of ``total`` steps that also shows how many ``unit`` per second the steps
        carry; returns ``advance(amount)``, one step of ``amount`` units (a no-op when
        disabled). The tiles of a tiled run use it: tiles done, points/s, time left."""
        if self._rich is None:
            return lambda amount: None
        rich = self._rich
        task = rich.add_task(description, total=total, rate="")
        began = time.perf_counter()
        carried = 0

        def advance(amount: int) -> None:
            nonlocal carried
            carried += amount
            speed = carried / max(time.perf_counter() - began, 1e-9)
            rich.update(task, advance=1, rate=f"{_si(speed)} {unit}/s")

        return advance

    def print(self, text: str) -> None:
        """Print a line above the bars (or straight to stderr when disabled)."""
        if self._rich is not None:
            self._rich.console.print(text, markup=False, highlight=False)
        else:
            print(text, file=sys.stderr)


def _si(value: float) -> str:
    """``1.2 M``, ``870 k``, ``12``: a rate in three significant digits."""
    for factor, prefix in ((1e9, " G"), (1e6, " M"), (1e3, " k")):
        if value >= factor:
            return f"{value / factor:.3g}{prefix}"
    return f"{value:.3g}"

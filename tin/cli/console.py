"""Output of the command line: rich consoles on stdout/stderr, errors, warnings, sizes."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console

__all__ = ["error", "escape", "human_size", "shown_path", "stderr", "stdout", "warning"]


def stderr() -> Console:
    """A console on stderr for errors, warnings and progress."""
    from rich.console import Console

    return Console(stderr=True, highlight=False, soft_wrap=True)


def stdout() -> Console:
    """A console on stdout for results (120 columns when stdout is not a terminal)."""
    from rich.console import Console

    # Not a terminal (a log, a pipe): rich would wrap at 80 columns; use a wider page.
    width = None if sys.stdout.isatty() else 120
    return Console(highlight=False, soft_wrap=True, width=width)


def escape(text: str) -> str:
    """``text`` with rich markup characters escaped, to print it literally."""
    from rich.markup import escape as rich_escape

    return rich_escape(text)


def error(text: str) -> None:
    """Print ``error: text`` on stderr."""
    stderr().print(f"[bold red]error:[/] {escape(text)}")


def warning(text: str) -> None:
    """Print ``warning: text`` on stderr."""
    stderr().print(f"[yellow]warning:[/] {escape(text)}")


def human_size(n: float) -> str:
    """A file size in decimal units: ``512 B``, ``1.5 kB``, ``12.3 MB``."""
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:,.0f} {unit}" if unit == "B" else f"{n:,.1f} {unit}"
        n /= 1000
    return f"{n} B"


def shown_path(path: Path) -> str:
    """``path`` relative to the working folder when it is inside it."""
    try:
        return str(Path(path).relative_to(Path.cwd()))
    except ValueError:
        return str(path)

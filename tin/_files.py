"""File-system helpers shared by every writer and reader: atomic outputs, input checks."""

from __future__ import annotations

import contextlib
import os
import stat
import uuid
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_output", "input_file_problem"]


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it to ``path``.

    The temporary file lives in the same folder (so ``os.replace`` is an atomic rename) and
    is removed if the body raises, so a failed write never leaves a partial ``path``.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(
            f"cannot write {str(path)!r}: folder {str(path.parent)!r} does not exist"
        )
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def input_file_problem(path: str | os.PathLike[str], *, may_be_empty: bool = True) -> str | None:
    """What stops ``path`` from being read as an input file, or ``None`` if nothing does.

    The phrase reads after the path: ``f"{path}: {problem}"``. A missing file names the
    closest file in its folder ("did you mean"). With ``may_be_empty=False`` an empty file
    is a problem too (readers of points; a validator leaves that to the reader).
    """
    path = Path(path)
    try:
        info = path.stat()
    except (FileNotFoundError, NotADirectoryError):
        return "no such file" + _closest_sibling(path)
    except OSError as exc:  # permission denied on a folder on the way, a broken mount...
        return f"cannot be read ({exc.strerror or type(exc).__name__})"
    if stat.S_ISDIR(info.st_mode):
        return "is a folder, not a file"
    if not stat.S_ISREG(info.st_mode):
        return "is not a regular file"
    if not os.access(path, os.R_OK):
        return "is not readable (permission denied)"
    if not may_be_empty and info.st_size == 0:
        return "file is empty (0 bytes)"
    return None


def _closest_sibling(path: Path) -> str:
    """``'; did you mean "<folder>/<name>"?'`` for a near miss in ``path``'s folder, or ``''``."""
    from tin.suggest import closest

    try:
        siblings = os.listdir(path.parent)
    except OSError:
        return ""
    near = closest(path.name, siblings)
    return f'; did you mean "{path.parent / near}"?' if near else ""

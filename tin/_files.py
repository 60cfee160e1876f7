"""File-system helpers shared by every writer and reader: atomic outputs, input checks."""

from __future__ import annotations

import contextlib
import os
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


def input_file_problem(path: str | os.PathLike[str]) -> str | None:
    """What stops ``path`` from being read as an input file, or ``None`` if nothing does.

    The phrase reads after the path: ``f"{path}: {problem}"``. A missing file names the
    closest file in its folder ("did you mean"), as the pipeline validator always did.
    """
    from tin.suggest import did_you_mean

    path = Path(path)
    if not path.exists():
        siblings = os.listdir(path.parent) if path.parent.is_dir() else []
        hint = did_you_mean(path.name, siblings)
        if hint:
            hint = f'; did you mean "{path.parent / hint.split(chr(34))[1]}"?'
        return f"no such file{hint}"
    if path.is_dir():
        return "is a folder, not a file"
    if not path.is_file():
        return "not a regular file"
    if not os.access(path, os.R_OK):
        return "not readable (permission denied)"
    return None

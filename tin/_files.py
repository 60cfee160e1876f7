"""File-system helpers shared by every writer and reader: atomic outputs, input checks."""

from __future__ import annotations

import contextlib
import os
import uuid
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_output", "input_file_problem", "output_target"]


def output_target(path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """The file that writing ``path`` replaces, after checking that it may be replaced.

    * A symbolic link is written *through*: the result is the file the link points to, so
      the link stays a link (as GDAL and most tools do when they open a link for writing).
    * An existing file that is read-only is refused unless ``overwrite`` (even for root,
      who could write it anyway): a read-only output is usually one a user protected.
    * The folder must exist and be a folder.

    Raises :class:`FileExistsError`, :class:`NotADirectoryError` or
    :class:`FileNotFoundError` with a message that names the path.
    """
    given = Path(path)
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    folder = target.parent
    if folder.exists() and not folder.is_dir():
        raise NotADirectoryError(
            f"cannot write {str(given)!r}: {str(folder)!r} is a file, not a folder"
        )
    if not folder.is_dir():
        raise FileNotFoundError(
            f"cannot write {str(given)!r}: folder {str(folder)!r} does not exist"
        )
    if target.is_dir():
        raise IsADirectoryError(f"cannot write {str(given)!r}: it is a folder")
    if target.exists() and not overwrite and not _user_writable(target):
        raise FileExistsError(
            f"{str(given)!r} exists and is read-only; pass overwrite=True "
            "(--overwrite on the command line) to replace it"
        )
    return target


def _user_writable(path: Path) -> bool:
    """Whether the file's permission bits let someone write it (root's bypass ignored)."""
    import stat

    return bool(path.stat().st_mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str], *, overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary path next to ``path``'s target; on success rename it into place.

    The temporary file lives in the target's folder (so ``os.replace`` is an atomic
    rename) and is removed if the body raises (Ctrl-C included), so a failed write never
    leaves a partial file or touches an earlier one. See :func:`output_target` for links
    and read-only files.
    """
    target = output_target(path, overwrite=overwrite)
    tmp = target.with_name(f".{target.name}.{uuid.uuid4().hex[:12]}.tmp")
    try:
        yield tmp
        os.replace(tmp, target)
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

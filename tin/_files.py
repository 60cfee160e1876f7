"""File-system helpers shared by every writer and reader: atomic outputs, input checks."""

from __future__ import annotations

import contextlib
import glob
import os
import stat
import uuid
from collections.abc import Iterator, Sequence
from pathlib import Path

__all__ = [
    "SHAPEFILE_PARTS",
    "atomic_output",
    "input_file_problem",
    "link_target",
    "make_folders",
    "output_parts",
    "output_target",
    "remove_empty_folders",
    "user_writable",
]

SHAPEFILE_PARTS = (".shp", ".shx", ".dbf", ".prj", ".cpg")
"""The files of one ESRI Shapefile, the ``.shp`` first: GDAL writes them side by side."""


def make_folders(folder: Path) -> list[Path]:
    """Create ``folder`` and the folders missing on the way to it (``mkdir -p``); return
    the ones this made, outermost first, for :func:`remove_empty_folders`."""
    missing = []
    while not folder.exists():
        missing.append(folder)
        folder = folder.parent
    made = missing[::-1]
    for path in made:
        path.mkdir()
    return made


def remove_empty_folders(made: Sequence[Path]) -> None:
    """Remove the folders :func:`make_folders` made (``made``, outermost first), innermost
    first; a folder something else was put in stays."""
    for folder in reversed(made):
        with contextlib.suppress(OSError):
            folder.rmdir()


def output_parts(path: Path) -> list[Path]:
    """The files a write of ``path`` makes: ``path`` itself, and for a Shapefile its
    sidecar files (in the case of its suffix: ``X.SHP`` has ``X.DBF``)."""
    suffix = path.suffix
    if suffix.lower() != ".shp":
        return [path]
    upper = suffix.isupper()
    return [path.with_suffix(part.upper() if upper else part) for part in SHAPEFILE_PARTS]


def link_target(path: Path) -> Path:
    """The file a write to ``path`` replaces: the target of a symbolic link (outputs are
    written through links), else ``path`` itself."""
    return Path(os.path.realpath(path)) if path.is_symlink() else path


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
    target = link_target(given)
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
    if target.exists() and not overwrite and not user_writable(target):
        raise FileExistsError(
            f"{str(given)!r} exists and is read-only; pass overwrite=True "
            "(--overwrite on the command line) to replace it"
        )
    return target


def user_writable(path: Path) -> bool:
    """Whether the file's permission bits let someone write it (root's bypass ignored)."""
    return bool(path.stat().st_mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str], *, overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary path next to ``path``'s target; on success rename it into place.

    The temporary file lives in the target's folder (so ``os.replace`` is an atomic
    rename) and is named ``.<name>.<hex>.tmp<suffix>``: it keeps the target's suffix, as
    GDAL's drivers want (GeoPackage warns about any other). It is removed if the body
    raises (Ctrl-C included), with whatever else the writer made beside it (names
    starting ``.<name>.<hex>.``: a journal, a Shapefile's sidecars), so a failed write
    never leaves a partial file or touches an earlier one. A Shapefile's files are
    renamed together, and sidecars of an earlier one that the new one lacks (a ``.prj``)
    removed. See :func:`output_target` for links and read-only files.
    """
    target = output_target(path, overwrite=overwrite)
    stem = f".{target.name}.{uuid.uuid4().hex[:12]}."
    tmp = target.with_name(f"{stem}tmp{target.suffix}")
    try:
        yield tmp
        for new, old in zip(output_parts(tmp), output_parts(target), strict=True):
            if new.exists() or new == tmp:
                os.replace(new, old)
            elif old.exists():
                old.unlink()
    except BaseException:
        for stray in target.parent.glob(f"{glob.escape(stem)}*"):
            with contextlib.suppress(FileNotFoundError):
                stray.unlink()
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

"""Many LAS/LAZ inputs: expand files, lists, globs and folders; survey their headers.

    >>> paths = expand_inputs("tiles/")                  # or "tiles/*.laz", "**/*.laz", [...]
    >>> infos = survey(paths)                            # headers only: fast
    >>> crs = common_crs(infos)                          # ReadError naming files that differ

A :class:`SourceInfo` holds only plain values (and a :class:`pyproj.CRS`), so it can be
sent to worker processes; its ``size`` and ``mtime_ns`` let a re-run tell whether a file
changed.
"""

from __future__ import annotations

import fnmatch
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tin._files import input_file_problem
from tin.errors import ReadError
from tin.io.las import LAS_SUFFIXES, _resolve_crs, _triple, open_las

if TYPE_CHECKING:
    import pyproj

__all__ = ["SourceInfo", "common_crs", "expand_inputs", "survey"]

_GLOB_MAGIC = frozenset("*?[")
_NAMED = 4  # files named per CRS group in a mixed-CRS error; the rest are counted


def expand_inputs(inputs: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]) -> list[Path]:
    """The LAS/LAZ files that ``inputs`` names, in order, each once.

    ``inputs`` is a path or a list of them; each is

    * a file (it must exist and end in ``.las``/``.laz``, any case);
    * a folder: its ``*.las``/``*.laz`` files (not those of sub-folders), sorted by name;
    * a glob (``*``, ``?``, ``[...]``; ``**`` matches sub-folders too): the LAS/LAZ files
      it matches, sorted (other files it matches are left out).

    What is followed: links to files are read through, as files. Links to folders are
    followed too, but each real folder (its resolved path) is searched at most once for
    each part of a pattern, so a link back up the tree (``a/back -> ..``, a loop) or a
    second link to a folder already searched adds nothing and cannot make the search
    endless. As in :mod:`glob`, names starting with ``.`` are matched only by a pattern
    part that starts with ``.``, and ``**`` does not enter hidden folders.

    A list keeps its order; a file named twice (the same file once resolved, links
    included) is kept where it first appears. ``~`` is expanded. Raises
    :class:`ReadError`, naming the path or pattern, when a file is missing or not
    LAS/LAZ, a folder holds no LAS/LAZ file, or a glob matches no LAS/LAZ file.
    """
    items = [inputs] if isinstance(inputs, str | os.PathLike) else list(inputs)
    if not items:
        raise ReadError("<inputs>", "no input files given")
    out: list[Path] = []
    seen: set[Path] = set()
    for item in items:
        for path in _expand_one(Path(os.path.expanduser(os.fspath(item)))):
            key = path.resolve()
            if key not in seen:
                seen.add(key)
                out.append(path)
    return out


def _is_las(path: Path) -> bool:
    return path.suffix.lower() in LAS_SUFFIXES


def _expand_one(path: Path) -> list[Path]:
    text = str(path)
    if path.is_dir():
        found = sorted(p for p in path.iterdir() if _is_las(p) and p.is_file())
        if not found:
            raise ReadError(path, "the folder holds no LAS/LAZ files (*.las, *.laz)")
        return found
    if not path.exists() and _GLOB_MAGIC & set(text):
        matches = sorted(_glob(text))
        found = [Path(m) for m in matches if _is_las(Path(m)) and os.path.isfile(m)]
        if found:
            return found
        if matches:
            raise ReadError(
                path, f"the pattern matches {len(matches)} paths but no LAS/LAZ file (.las, .laz)"
            )
        raise ReadError(path, "no file matches the pattern")
    problem = input_file_problem(path, may_be_empty=False)
    if problem is not None:
        raise ReadError(path, problem)
    if not _is_las(path):
        raise ReadError(path, f"not a LAS/LAZ file (suffix {path.suffix or 'none'!r})")
    return [path]


def _glob(pattern: str) -> list[str]:
    """The paths ``pattern`` matches (``**`` for any depth of folders), as
    ``glob.glob(pattern, recursive=True)`` gives them but searching each real folder at
    most once per part of the pattern (links to folders included): a loop of links ends.
    """
    parts = Path(pattern).parts
    fixed = 0
    while fixed < len(parts) and not _GLOB_MAGIC & set(parts[fixed]):
        fixed += 1
    root = os.path.join(*parts[:fixed]) if fixed else ""
    found: list[str] = []
    seen: set[tuple[str, int]] = set()  # (real folder, part of the pattern) searched

    def walk(folder: str, i: int) -> None:
        if i == len(parts):
            found.append(folder)
            return
        key = (os.path.realpath(folder or os.curdir), i)
        if key in seen:
            return
        seen.add(key)
        part = parts[i]
        last = i + 1 == len(parts)
        if part == "**":  # any depth of folders, none included; last: every path below
            if not last:
                walk(folder, i + 1)
            elif folder:
                found.append(folder)
            for name in _names(folder, dirs_only=not last):
                path = os.path.join(folder, name)
                if name.startswith("."):
                    continue
                if os.path.isdir(path):
                    walk(path, i)
                else:
                    found.append(path)
            return
        for name in _names(folder, dirs_only=not last):
            hidden_ok = part.startswith(".")
            if (hidden_ok or not name.startswith(".")) and fnmatch.fnmatch(name, part):
                walk(os.path.join(folder, name), i + 1)

    if fixed == len(parts):
        return [pattern] if os.path.lexists(pattern) else []
    if root and not os.path.isdir(root):
        return []
    walk(root, fixed)
    return found


def _names(folder: str, *, dirs_only: bool) -> list[str]:
    """The entries of ``folder`` (links followed to tell folders), sorted; [] if it cannot
    be listed."""
    try:
        with os.scandir(folder or os.curdir) as entries:
            return sorted(e.name for e in entries if not dirs_only or _is_dir(e))
    except OSError:
        return []


def _is_dir(entry: os.DirEntry[str]) -> bool:
    try:
        return entry.is_dir()
    except OSError:
        return False


@dataclass(frozen=True)
class SourceInfo:
    """One input file, from its header (no point is decoded).

    ``bounds`` is ``(xmin, ymin, zmin, xmax, ymax, zmax)`` as the header records them,
    in file units (before any ``z_factor``); ``crs`` is the header's CRS or the one the
    ``crs`` option assigned; ``size`` is in bytes and ``mtime_ns`` the modification
    time in nanoseconds (``os.stat``).
    """

    path: Path
    point_count: int
    bounds: tuple[float, float, float, float, float, float]
    crs: pyproj.CRS | None
    scales: tuple[float, float, float]
    offsets: tuple[float, float, float]
    size: int
    mtime_ns: int


def survey(paths: Sequence[Path], crs: Any = None) -> list[SourceInfo]:
    """The :class:`SourceInfo` of each file, in order, from its header only.

    Each header is checked first (:func:`tin.io._las_header.check_las_header`);
    ``crs`` assigns or replaces the CRS of every file, as ``read_las``'s ``crs`` does
    (with the same warnings). Raises :class:`ReadError` for an unreadable file.
    """
    infos = []
    for path in map(Path, paths):
        with open_las(path) as reader:
            header = reader.header
            mins = _triple(header.mins)
            maxs = _triple(header.maxs)
            info = os.stat(path)
            infos.append(
                SourceInfo(
                    path=path,
                    point_count=int(header.point_count),
                    bounds=mins + maxs,
                    crs=_resolve_crs(header, path, crs),
                    scales=_triple(header.scales),
                    offsets=_triple(header.offsets),
                    size=info.st_size,
                    mtime_ns=info.st_mtime_ns,
                )
            )
    return infos


def common_crs(infos: Sequence[SourceInfo]) -> pyproj.CRS | None:
    """The CRS every file shares (``None`` if none has one; axis order is ignored).

    Raises :class:`ReadError` naming the files of each CRS when they differ; files
    without a CRS next to files with one differ too.
    """
    groups: list[tuple[pyproj.CRS | None, list[Path]]] = []
    for info in infos:
        for crs, members in groups:
            if _same(crs, info.crs):
                members.append(info.path)
                break
        else:
            groups.append((info.crs, [info.path]))
    if len(groups) <= 1:
        return groups[0][0] if groups else None
    names = _short_names([info.path for info in infos])
    parts = [f"{_crs_label(crs)} ({_list_files(members, names)})" for crs, members in groups]
    raise ReadError(
        "<inputs>",
        f"inputs do not share one CRS: {parts[0]} but {', '.join(parts[1:])}; "
        "reproject them or set crs to override",
    )


def _same(a: pyproj.CRS | None, b: pyproj.CRS | None) -> bool:
    if a is None or b is None:
        return a is b
    return bool(a.equals(b, ignore_axis_order=True))


def _crs_label(crs: pyproj.CRS | None) -> str:
    if crs is None:
        return "no CRS"
    code = crs.to_authority(min_confidence=90)
    return f"{code[0]}:{code[1]}" if code else str(crs.name)


def _short_names(paths: list[Path]) -> dict[Path, str]:
    """File names, or full paths when two inputs share a name."""
    clash = len({p.name for p in paths}) < len(set(paths))
    return {p: str(p) if clash else p.name for p in paths}


def _list_files(members: list[Path], names: dict[Path, str]) -> str:
    shown = ", ".join(names[p] for p in members[:_NAMED])
    more = len(members) - _NAMED
    return f"{shown} and {more} more" if more > 0 else shown

"""Text points (XYZ, CSV, TXT): delimiter and header detection, column mapping.

:func:`read_text` reads the file in batches of lines. Every data row must have the same
number of fields and numeric values in the mapped columns; the first bad row stops the
read with a :class:`~tin.io.points.ReadError` that names the file, the line and the
problem.
"""

from __future__ import annotations

import itertools
import os
import warnings
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tin.crs import as_crs
from tin.errors import ReadError, TinWarning
from tin.io.points import (
    PointCloud,
    ReadStats,
    check_window,
    crop_and_scale,
    reproject_xy,
    require_input_file,
)
from tin.progress import ProgressCallback
from tin.units import units_of

__all__ = ["read_text", "detect_format", "TextFormat", "DELIMITERS", "TEXT_SUFFIXES"]

TEXT_SUFFIXES = (".xyz", ".csv", ".txt", ".pts", ".tsv")

# Tried in this order; None means "runs of whitespace".
DELIMITERS: tuple[str | None, ...] = (",", "\t", ";", "|", None)
_NAMES = {
    "x": ("x", "easting", "east", "e", "lon", "long", "longitude"),
    "y": ("y", "northing", "north", "n", "lat", "latitude"),
    "z": ("z", "elevation", "elev", "height", "h", "alt", "altitude"),
}
_SAMPLE_LINES = 50
# where a layout that cannot be detected is given (the tin dem/mesh/... flags have none)
_WHERE = "in a read.text stage of a pipeline file (tin run) or in read_text()"
_DELIMITER_NAMES = {None: "whitespace", "\t": "tab", ",": "comma", ";": "semicolon", "|": "pipe"}
_BATCH_LINES = 200_000


@dataclass(frozen=True)
class TextFormat:
    """How a text file is laid out (see :func:`detect_format`)."""

    delimiter: str | None  # None = whitespace
    header: list[str] | None  # column names, if the first data line is a header
    n_fields: int
    columns: tuple[int, int, int]  # 0-based field indices of x, y, z

    @property
    def delimiter_name(self) -> str:
        return _DELIMITER_NAMES.get(self.delimiter, repr(self.delimiter))


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return [f.strip() for f in line.split(delimiter)]


def _number(text: str) -> float:
    """``text`` as a float, parsed as strictly as ``numpy.loadtxt`` does: Python's
    ``float`` also takes ``1_000`` and non-ASCII digits, which numpy refuses, and the
    fast path and the row-by-row check must agree on what a number is."""
    if "_" in text or not text.isascii():
        raise ValueError(text)
    return float(text)


def _is_number(text: str) -> bool:
    try:
        _number(text)
    except ValueError:
        return False
    return True


def _clean_name(name: str) -> str:
    return name.strip().strip("\"'").lstrip("/").strip().lower()


def _data_lines(handle: Iterable[str], comment: str | None) -> Iterator[tuple[int, str]]:
    """Yield ``(line number, text)`` for non-blank, non-comment lines (1-based numbers)."""
    for number, line in enumerate(handle, start=1):
        text = line.strip()
        if not text or (comment and text.startswith(comment)):
            continue
        yield number, text


def detect_format(
    sample: list[str],
    *,
    delimiter: str | None = "auto",
    header: bool | str = "auto",
    columns: Mapping[str, int | str] | None = None,
    path: str | os.PathLike[str] = "<text>",
) -> TextFormat:
    """Work out delimiter, header and x/y/z columns from the first data lines.

    A delimiter is accepted when it splits most sample lines into the same number
    (>= 3) of fields that are all numbers; the one that does so for most lines wins. With
    ``header="auto"`` the first line is a header when one of its fields is not a number.
    ``columns`` maps ``x``, ``y``, ``z`` to 0-based field indices or header names; by
    default header names such as x/easting, y/northing, z/elevation are recognised, and
    files without a header use the first three fields.
    """
    if not sample:
        raise ReadError(path, "no data rows")
    candidates = DELIMITERS if delimiter == "auto" else (delimiter,)
    chosen, best_good = None, 0
    two_fields = ""  # the name of a delimiter giving rows of 2 numbers (x, y without z)
    for cand in candidates:
        rows = [_split(line, cand) for line in sample]
        counts = Counter(len(r) for r in rows)
        n_fields = counts.most_common(1)[0][0]
        if n_fields < 3:
            if n_fields == 2 and not two_fields and _mostly_numbers(rows, header):
                two_fields = _DELIMITER_NAMES[cand]
            continue
        has_header = _header_flag(rows[0], header)
        body = rows[1:] if has_header else rows
        # A bad row among the first lines must not hide the layout: take the delimiter
        # under which most lines parse, and let the reader report the bad row itself.
        good = sum(1 for r in body if len(r) == n_fields and all(_is_number(f) for f in r))
        if good > best_good and 2 * good > len(body):
            chosen, best_good = (cand, rows, has_header, n_fields), good
        elif not body and has_header and chosen is None:
            raise ReadError(path, "no data rows (only a header line)")
    if chosen is None:
        if two_fields:
            raise ReadError(
                path,
                f"the lines hold 2 numeric fields ({two_fields}-delimited), not 3: "
                "x, y and a z column are needed",
            )
        if delimiter == "auto":
            raise ReadError(
                path,
                "cannot detect the layout: no delimiter (comma, tab, semicolon, "
                "pipe, whitespace) splits most of the first lines into the same number "
                f"(>= 3) of numeric fields; set delimiter (and header) {_WHERE}",
            )
        raise ReadError(
            path,
            f"delimiter {delimiter!r} does not split most of the first lines "
            "into the same number (>= 3) of numeric fields",
        )
    cand, rows, has_header, n_fields = chosen
    names = rows[0] if has_header else None
    if names is not None and len(names) != n_fields:
        raise ReadError(path, f"the header has {len(names)} names but rows have {n_fields} fields")
    cols = _map_columns(names, n_fields, columns, path)
    return TextFormat(delimiter=cand, header=names, n_fields=n_fields, columns=cols)


def _mostly_numbers(rows: list[list[str]], header: bool | str) -> bool:
    """Whether most rows after a header line (if any) are all numbers."""
    body = rows[1:] if _header_flag(rows[0], header) else rows
    return 2 * sum(1 for r in body if all(_is_number(f) for f in r)) > len(body) > 0


def _header_flag(first: list[str], header: bool | str) -> bool:
    if header == "auto":
        return not all(_is_number(f) for f in first)
    return bool(header)


def _map_columns(
    names: list[str] | None,
    n_fields: int,
    columns: Mapping[str, int | str] | None,
    path: str | os.PathLike[str],
) -> tuple[int, int, int]:
    lookup = {_clean_name(n): i for i, n in enumerate(names)} if names else {}
    out = []
    for axis in ("x", "y", "z"):
        if columns and axis in columns:
            ref = columns[axis]
            if isinstance(ref, bool) or not isinstance(ref, (int, str)):
                raise ReadError(path, f"columns.{axis} must be a field index or a header name")
            if isinstance(ref, int):
                index = ref
            elif _clean_name(ref) in lookup:
                index = lookup[_clean_name(ref)]
            else:
                have = ", ".join(names) if names else "none (the file has no header)"
                raise ReadError(
                    path, f"columns.{axis} = {ref!r} is not a column; header names: {have}"
                )
            if not 0 <= index < n_fields:
                raise ReadError(
                    path,
                    f"columns.{axis} = {index} is out of range: rows have "
                    f"{n_fields} fields (indices 0-{n_fields - 1})",
                )
        elif names:
            found = [lookup[a] for a in _NAMES[axis] if a in lookup]
            if not found:
                raise ReadError(
                    path,
                    f"no {axis} column among the header names "
                    f"({', '.join(names)}); set columns = {{x = ..., y = ..., z = ...}} " + _WHERE,
                )
            index = found[0]
        else:
            index = "xyz".index(axis)
        out.append(index)
    if len(set(out)) != 3:
        raise ReadError(
            path, f"x, y and z map to fields {out}; they must be three different fields"
        )
    return out[0], out[1], out[2]


def read_text(
    path: str | os.PathLike[str],
    *,
    delimiter: str | None = "auto",
    header: bool | str = "auto",
    columns: Mapping[str, int | str] | None = None,
    comment: str | None = "#",
    crs: Any = None,
    z_factor: float = 1.0,
    bbox: tuple[float, float, float, float] | None = None,
    z_range: tuple[float, float] | None = None,
    progress: ProgressCallback | None = None,
    crs_out: Any = None,
) -> PointCloud:
    """Read points from a delimited text file.

    ``delimiter`` is ``"auto"`` or one of ``","``, ``"\\t"``, ``";"``, ``"|"``, ``" "``
    (any whitespace). ``header`` is ``"auto"``, ``True`` or ``False``. Blank lines and
    lines starting with ``comment`` are skipped. Every field of every row must be a number
    (extra columns such as intensity are allowed and ignored). ``bbox`` and ``z_range``
    filter in file units; ``z_factor`` multiplies z afterwards. The file must be UTF-8 (a
    BOM is fine). ``crs_out`` reprojects XY from ``crs`` to it (Z kept, see
    :func:`tin.io.points.reproject_xy`).
    """
    path = Path(path)
    if delimiter == " ":
        delimiter = None
    check_window(bbox, z_range)
    require_input_file(path)
    size = path.stat().st_size
    _refuse_binary(path)
    with open(path, encoding="utf-8-sig", newline=None) as handle:
        lines = _data_lines(handle, comment)
        try:
            sample = list(itertools.islice(lines, _SAMPLE_LINES))
            fmt = detect_format(
                [t for _, t in sample],
                delimiter=delimiter,
                header=header,
                columns=columns,
                path=path,
            )
            body = itertools.chain(sample[1:] if fmt.header else sample, lines)
            parts, done = [], 0
            while True:
                batch = list(itertools.islice(body, _BATCH_LINES))
                if not batch:
                    break
                parts.append(_parse_batch(batch, fmt, path))
                done += sum(len(t) + 1 for _, t in batch)
                if progress:
                    progress(min(done, size), size)
        except UnicodeDecodeError as exc:
            raise ReadError(
                path,
                f"not UTF-8 text ({exc.reason} at byte {exc.start} of a "
                "block); is it a binary file?",
            ) from None
    xyz = np.concatenate(parts) if parts else np.zeros((0, 3))
    if xyz.shape[0] == 0:
        raise ReadError(path, "no data rows (only a header, blank lines or comments)")
    stats = ReadStats(points_in_file=xyz.shape[0])
    stats.notes.append(
        f"layout: {fmt.delimiter_name}-delimited, "
        f"{'header ' + ', '.join(fmt.header) if fmt.header else 'no header'}, "
        f"x/y/z = fields {list(fmt.columns)}"
    )
    xyz = crop_and_scale(xyz, stats, bbox=bbox, z_range=z_range, z_factor=z_factor, path=path)
    xyz, crs, vertical = reproject_xy(xyz, as_crs(crs), crs_out, path, stats)
    units = units_of(crs, vertical=vertical, z_factor=z_factor)
    problem = units.mismatch() if crs_out is not None else None
    if problem:  # Z kept its unit through the reprojection
        warnings.warn(f"{path}: {problem}", TinWarning, stacklevel=2)
    return PointCloud(xyz=xyz, crs=crs, units=units, source=str(path), stats=stats)


def _refuse_binary(path: Path) -> None:
    with open(path, "rb") as handle:
        head = handle.read(4096)
    if b"\x00" in head:
        what = (
            " (it starts like a LAS file; use the LAS reader)" if head.startswith(b"LASF") else ""
        )
        raise ReadError(path, f"binary data, not a text point file{what}")


def _parse_batch(batch: list[tuple[int, str]], fmt: TextFormat, path: Path) -> np.ndarray:
    """Parse ``(line number, text)`` rows into an (n, 3) array, or raise naming the bad row."""
    texts = [t for _, t in batch]
    failure = "no reason given"
    try:
        values = np.loadtxt(
            texts, delimiter=fmt.delimiter, dtype=np.float64, ndmin=2, comments=None
        )
        if values.shape[1] != fmt.n_fields:
            raise ValueError("field count")
        xyz = values[:, list(fmt.columns)]
        if np.isfinite(xyz).all():
            return xyz
    except ValueError as exc:
        failure = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    # Slow path: find the first bad row and say exactly what is wrong with it.
    names = fmt.header or [f"field {i}" for i in range(fmt.n_fields)]
    for number, text in batch:
        fields = _split(text, fmt.delimiter)
        if len(fields) != fmt.n_fields:
            raise ReadError(
                path,
                f"line {number}: expected {fmt.n_fields} fields, found "
                f"{len(fields)}: {text[:80]!r}",
            )
        for axis, index in zip("xyz", fmt.columns, strict=False):
            try:
                value = _number(fields[index])
            except ValueError:
                raise ReadError(
                    path,
                    f"line {number}: {axis} ({names[index]}) is not a number: "
                    f"{fields[index][:40]!r}",
                ) from None
            if not np.isfinite(value):
                raise ReadError(
                    path, f"line {number}: {axis} ({names[index]}) is not finite: {fields[index]!r}"
                )
        for index, f in enumerate(fields):
            if not _is_number(f):
                raise ReadError(path, f"line {number}: {names[index]} is not a number: {f[:40]!r}")
    raise ReadError(path, f"cannot parse the rows ({failure})")

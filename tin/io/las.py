"""LAS/LAZ points through laspy (lazrs backend, parallel LAZ decoding).

:func:`read_las` reads the file chunk by chunk and filters each chunk before keeping
it, so that only the points you keep are ever held in memory. :func:`write_las` writes
a :class:`~tin.io.points.PointCloud` back, keeping every point attribute of LAS input.
:func:`las_info` summarises a file for ``tin info``.
"""

from __future__ import annotations

import copy
import os
import warnings
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tin.crs import as_crs
from tin.errors import ReadError, TinWarning
from tin.io._las_header import check_las_header
from tin.io.points import (
    PointCloud,
    ReadStats,
    check_scaled_z,
    check_window,
    reproject_xy,
    require_input_file,
)
from tin.progress import ProgressCallback
from tin.units import Units, linear_unit_from_epsg, units_of

if TYPE_CHECKING:
    import pyproj

__all__ = [
    "read_las",
    "iter_las_xyz",
    "point_ranges",
    "has_class",
    "write_las",
    "las_info",
    "LasInfo",
    "NOISE_CLASSES",
    "GROUND_CLASS",
    "RETURNS",
    "LAS_SUFFIXES",
    "CLASS_NAMES",
    "class_name",
]

LAS_SUFFIXES = (".las", ".laz")
GROUND_CLASS = 2
NOISE_CLASSES = (7, 18)  # low noise (7), high noise (18, LAS 1.4)
RETURNS = ("all", "first", "last")
CLASS_NAMES = {  # ASPRS standard point classes (LAS 1.4 R15, table 17)
    0: "never classified",
    1: "unclassified",
    2: "ground",
    3: "low vegetation",
    4: "medium vegetation",
    5: "high vegetation",
    6: "building",
    7: "low noise",
    8: "model key point",
    9: "water",
    10: "rail",
    11: "road surface",
    12: "overlap",
    13: "wire guard",
    14: "wire conductor",
    15: "transmission tower",
    16: "wire connector",
    17: "bridge deck",
    18: "high noise",
}
DEFAULT_CHUNK = 500_000
# Decode LAZ on every core (lazrs's thread pool); worker processes that already fill the
# cores turn it off (tin.tiling.stream).
_LAZ_THREADS = True
_NOT_GROUND = f"not ground (class {GROUND_CLASS})"


def class_name(code: int) -> str:
    """The ASPRS name of a classification code ("user defined" above 63)."""
    return CLASS_NAMES.get(code, "user defined" if code > 63 else "reserved")


def use_decoder_threads(on: bool) -> None:
    """Whether LAZ files are decoded by lazrs's thread pool (the default) or on the
    calling thread only: a worker process of a pool that already fills the cores turns
    it off."""
    global _LAZ_THREADS
    _LAZ_THREADS = on


def _xyz_fields() -> Any:
    """The LAZ 1.4 layers the point filters and the coordinates read: XY with the return
    numbers, Z, the classification and its flags (withheld). Intensity, scan angle, user
    data, point source, GPS time, colours and extra bytes stay compressed, which halves
    the decoding of a point format 6-10 file; older formats decode every field anyway."""
    from laspy import DecompressionSelection as Layer

    return Layer.XY_RETURNS_CHANNEL | Layer.Z | Layer.CLASSIFICATION | Layer.FLAGS


def open_las(path: Path, *, xyz_only: bool = False) -> Any:
    """A laspy reader of ``path`` (checked first, see :func:`check_las_header`); with
    ``xyz_only`` only the fields :func:`iter_las_xyz` reads are decompressed (the others
    hold no data: use it only where no other field is read)."""
    import laspy

    require_input_file(path)
    check_las_header(path)  # before laspy, which trusts the counts and offsets it reads
    backends = laspy.LazBackend.detect_available()
    parallel = laspy.LazBackend.LazrsParallel in backends and _LAZ_THREADS
    backend = laspy.LazBackend.LazrsParallel if parallel else None
    selection = _xyz_fields() if xyz_only else laspy.DecompressionSelection.all()
    try:
        return laspy.open(str(path), laz_backend=backend, decompression_selection=selection)
    except Exception as exc:  # laspy raises many types for a bad header
        raise ReadError(path, f"not a readable LAS/LAZ file ({_reason(exc)})") from None


def _corrupt(path: Path, done: int, total: int, exc: Exception) -> ReadError:
    """The error for a chunk that failed to decode after ``done`` of ``total`` points."""
    return ReadError(
        path, f"corrupt or truncated point data after {done:,} of {total:,} points ({_reason(exc)})"
    )


def _check_complete(path: Path, done: int, total: int) -> None:
    """Raise if fewer points were read than the header declares."""
    if done != total:
        raise ReadError(
            path, f"truncated: the header declares {total:,} points but only {done:,} could be read"
        )


def _reason(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]


def vertical_from_geokeys(header: Any) -> tuple[str, float | None, str] | None:
    """Vertical unit from GeoTIFF VerticalUnitsGeoKey (4099), if the file has one."""
    for vlr in header.vlrs:
        for key in getattr(vlr, "geo_keys", ()):
            if key.id == 4099 and key.tiff_tag_location == 0:
                unit = linear_unit_from_epsg(int(key.value_offset))
                if unit is None:
                    return f"EPSG unit {key.value_offset}", None, "GeoTIFF keys"
                return unit[0], unit[1], "GeoTIFF keys"
    return None


def header_crs(header: Any, path: Path) -> pyproj.CRS | None:
    """The CRS recorded in a LAS header (WKT VLR preferred, else GeoTIFF keys), or ``None``."""
    try:
        return header.parse_crs(prefer_wkt=True)
    except Exception as exc:  # a malformed CRS VLR should not make the points unreadable
        warnings.warn(
            f"{path}: the CRS in the header cannot be parsed ({_reason(exc)}); "
            "treating the file as having no CRS",
            TinWarning,
            stacklevel=3,
        )
        return None


def _resolve_crs(header: Any, path: Path, crs_option: Any) -> pyproj.CRS | None:
    file_crs = header_crs(header, path)
    if crs_option is not None:
        given = as_crs(crs_option)
        assert given is not None
        if file_crs is not None and not file_crs.equals(given, ignore_axis_order=True):
            warnings.warn(
                f"{path}: the crs option ({given.name}) replaces the file's CRS ({file_crs.name})",
                TinWarning,
                stacklevel=3,
            )
        return given
    if file_crs is None:
        warnings.warn(
            f"{path}: the header records no CRS; outputs will have none "
            "(set the crs option to assign one)",
            TinWarning,
            stacklevel=3,
        )
    return file_crs


def _class_list(classes: str | Iterable[int]) -> tuple[int, ...] | str:
    if isinstance(classes, str):
        if classes not in ("auto", "all"):
            raise ValueError(
                f"classes must be 'auto', 'all' or a list of class codes, got {classes!r}"
            )
        return classes
    out = tuple(int(c) for c in classes)
    if not out:
        raise ValueError("classes must not be an empty list")
    return out


@dataclass(frozen=True)
class _Filters:
    """The reader filters of :func:`read_las`, checked (see its docstring)."""

    wanted: tuple[int, ...] | str
    returns: str
    exclude_noise: bool
    exclude_withheld: bool
    bbox: tuple[float, float, float, float] | None
    z_range: tuple[float, float] | None


def point_filters(
    classes: str | Iterable[int],
    returns: str,
    exclude_noise: bool,
    exclude_withheld: bool,
    bbox: tuple[float, float, float, float] | None,
    z_range: tuple[float, float] | None,
    chunk_size: int,
) -> _Filters:
    """The filter options checked; raises :class:`ValueError` for a bad one."""
    wanted = _class_list(classes)
    if returns not in RETURNS:
        raise ValueError(f"returns must be one of {RETURNS}, got {returns!r}")
    if chunk_size < 1:
        raise ValueError("chunk_size must be positive")
    check_window(bbox, z_range)
    return _Filters(wanted, returns, exclude_noise, exclude_withheld, bbox, z_range)


def read_las(
    path: str | os.PathLike[str],
    *,
    classes: str | Iterable[int] = "auto",
    returns: str = "all",
    exclude_noise: bool = True,
    exclude_withheld: bool = True,
    bbox: tuple[float, float, float, float] | None = None,
    z_range: tuple[float, float] | None = None,
    z_factor: float = 1.0,
    crs: Any = None,
    chunk_size: int = DEFAULT_CHUNK,
    check_bounds: bool = True,
    progress: ProgressCallback | None = None,
    crs_out: Any = None,
) -> PointCloud:
    """Read a LAS/LAZ file (point formats 0-10, LAS 1.2-1.4) into a :class:`PointCloud`.

    Filters, applied to each chunk as it is read, in this order:

    * ``exclude_noise``: drop classes 7 (low noise) and 18 (high noise).
    * ``exclude_withheld``: drop points with the withheld flag.
    * ``returns``: ``"all"``, ``"first"`` (return number <= 1) or ``"last"`` (return
      number >= number of returns; files that write 0 for both count as single returns).
    * ``bbox``: keep ``xmin <= x <= xmax`` and ``ymin <= y <= ymax``, in file units.
    * ``z_range``: keep ``zmin <= z <= zmax``, in file units (before ``z_factor``).
    * ``classes``: a list of class codes to keep; ``"all"``; or ``"auto"`` (default):
      ground (class 2) when the file has class-2 points, otherwise all points, with a
      :class:`TinWarning` saying so.

    ``z`` is multiplied by ``z_factor`` after filtering (use it when Z is in another
    unit than XY). ``crs`` assigns or replaces the CRS from the header. ``crs_out``
    reprojects XY to it (Z kept in its unit, see :func:`tin.io.points.reproject_xy`); the
    kept header gets scales and offsets that fit the new coordinates.

    Raises :class:`ReadError` for a missing, empty, truncated or corrupt file. Points
    outside the header's bounds count as corrupt data (damaged LAZ decodes to garbage
    without an error); ``check_bounds=False`` accepts them, for files with stale bounds.
    """
    path = Path(path)
    filters = point_filters(
        classes, returns, exclude_noise, exclude_withheld, bbox, z_range, chunk_size
    )
    with open_las(path) as reader:
        header = reader.header
        file_crs = _resolve_crs(header, path, crs)
        stats = ReadStats(points_in_file=int(header.point_count))
        parts: list[np.ndarray] = []
        pending = True  # only tentative parts so far (classes="auto" before ground)
        chunks = _chunks(reader, path, chunk_size, check_bounds=check_bounds, progress=progress)
        for array, mask, tentative in _filtered_records(chunks, path, filters, stats):
            if pending and not tentative:
                parts.clear()  # ground has appeared: the records held back are dropped
                pending = False
            parts.append(array[mask])
        records = _concat(parts, header)
        if records.shape[0] == 0:
            _check_not_emptied(path, stats, filters, chunk_size)
        xyz = _scaled_xyz(records, header, z_factor)
        check_scaled_z(xyz, z_factor, path)
        return _las_cloud(xyz, records, header, file_crs, crs_out, z_factor, path, stats)


def _las_cloud(
    xyz: np.ndarray,
    records: np.ndarray,
    header: Any,
    file_crs: pyproj.CRS | None,
    crs_out: Any,
    z_factor: float,
    path: Path,
    stats: ReadStats,
) -> PointCloud:
    """The cloud of ``read_las``: XY reprojected to ``crs_out`` if given (the header copy
    then gets scales and offsets that fit the new coordinates), units checked."""
    xyz, out_crs, vertical = reproject_xy(
        xyz, file_crs, crs_out, path, stats, vertical_from_geokeys(header)
    )
    units = units_of(out_crs, vertical=vertical, z_factor=z_factor)
    warn_units(units, path)
    cloud = PointCloud(
        xyz=xyz,
        crs=out_crs,
        units=units,
        source=str(path),
        stats=stats,
        records=records,
        las_header=copy.deepcopy(header),
    )
    if out_crs is not file_crs:
        cloud.las_header.offsets, cloud.las_header.scales = _offsets_scales(cloud)
    return cloud


def _check_not_emptied(path: Path, stats: ReadStats, filters: _Filters, chunk_size: int) -> None:
    """Raise :class:`ReadError` when the class or return filter left no point of a file
    that has points, listing the classes (and point counts) the file holds (counted
    here, in a second pass: only this error needs them)."""
    emptied = {
        reason: count
        for reason, count in stats.removed.items()
        if count and (reason.startswith("class not in") or reason.endswith(" return"))
    }
    if not emptied:
        return
    counts = np.zeros(256, dtype=np.int64)
    with open_las(path) as reader:
        for chunk in reader.chunk_iterator(chunk_size):
            cls = np.asarray(chunk.classification).astype(np.int64)
            counts += np.bincount(cls, minlength=256)[:256]
    held = ", ".join(f"{c} ({n:,} points)" for c, n in enumerate(counts.tolist()) if n)
    wanted = filters.wanted
    asked = f"classes {list(wanted)}" if isinstance(wanted, tuple) else ""
    returns = "" if filters.returns == "all" else f"{filters.returns} returns"
    asked = " and ".join(a for a in (asked, returns) if a)
    removed = ", ".join(f"{r} {n:,}" for r, n in stats.removed.items() if n)
    raise ReadError(
        path,
        f"no points left after keeping {asked} (removed: {removed}); the file holds "
        f"classes {held}; choose classes among them",
    )


def iter_las_xyz(
    path: str | os.PathLike[str],
    *,
    classes: str | Iterable[int] = "auto",
    returns: str = "all",
    exclude_noise: bool = True,
    exclude_withheld: bool = True,
    bbox: tuple[float, float, float, float] | None = None,
    z_range: tuple[float, float] | None = None,
    z_factor: float = 1.0,
    chunk_size: int = DEFAULT_CHUNK,
    check_bounds: bool = True,
    stats: ReadStats | None = None,
    progress: ProgressCallback | None = None,
    points: tuple[int, int] | None = None,
) -> Iterator[tuple[np.ndarray, bool]]:
    """The points :func:`read_las` keeps, chunk by chunk: ``(xyz, tentative)`` pairs.

    ``xyz`` is an ``(n, 3)`` float64 array (``z`` times ``z_factor``; ``n`` may be 0);
    the filters and options are those of :func:`read_las` (its CRS aside: see
    :func:`tin.io.sources.survey`). Only one chunk is in memory at a time.

    ``tentative`` is True only with ``classes="auto"`` before the first ground point:
    such chunks hold every filtered point, since the file may have no ground. The first
    chunk with ``tentative`` False means ground has appeared: discard every tentative
    chunk before it. When the file ends with only tentative chunks, keep them all (the
    file has no ground; the same :class:`TinWarning` as :func:`read_las` is issued).
    Under that rule, the kept chunks concatenated equal ``read_las(path, ...).xyz``
    bit for bit.

    ``stats``, if given, is filled in when the file is done (points in the file, points
    removed per filter, notes), as ``read_las`` fills ``cloud.stats``. Options are
    checked at the call; file errors (:class:`ReadError`) come from the iteration.

    ``points=(start, stop)`` reads only the points ``start <= i < stop`` of the file (in
    file order; :func:`point_ranges` cuts a file into ranges that decode without waste).
    Everything above then holds for the range as if it were the file: ``classes="auto"``
    decides on ground within the range, ``stats.points_in_file`` is ``stop - start`` and
    ``progress(done, total)`` counts the range's points. Chunks stay on the file's grid
    of ``chunk_size`` points (the first one is cut at ``start``), and error messages
    count points from the file's start, as for the whole file.
    """
    filters = point_filters(
        classes, returns, exclude_noise, exclude_withheld, bbox, z_range, chunk_size
    )
    return _iter_xyz(
        Path(path), filters, z_factor, chunk_size, check_bounds, stats, progress, points
    )


def _iter_xyz(
    path: Path,
    filters: _Filters,
    z_factor: float,
    chunk_size: int,
    check_bounds: bool,
    stats: ReadStats | None,
    progress: ProgressCallback | None,
    points: tuple[int, int] | None = None,
) -> Iterator[tuple[np.ndarray, bool]]:
    with open_las(path, xyz_only=True) as reader:
        header = reader.header
        start, stop = _checked_range(points, int(header.point_count))
        stats = ReadStats(0) if stats is None else stats
        stats.points_in_file = stop - start
        chunks = _chunks(
            reader, path, chunk_size, check_bounds=check_bounds, progress=progress,
            start=start, stop=stop,
        )  # fmt: skip
        for array, mask, tentative in _filtered_records(chunks, path, filters, stats):
            xyz = _scaled_xyz(array, header, z_factor, mask)
            check_scaled_z(xyz, z_factor, path)
            yield xyz, tentative


def _filtered_records(
    chunks: Iterable[Any], path: Path, filters: _Filters, stats: ReadStats
) -> Iterator[tuple[np.ndarray, np.ndarray, bool]]:
    """``(records, mask, tentative)`` per chunk: its records, which of them pass
    ``filters``, and the tentative flag of :func:`iter_las_xyz`. Fills
    ``stats.removed`` and ``stats.notes`` at the end."""
    removed: Counter[str] = Counter()
    by_class = _ClassFilter(filters.wanted, removed)
    for chunk in chunks:
        mask = _chunk_mask(
            chunk,
            removed,
            filters.returns,
            filters.exclude_noise,
            filters.exclude_withheld,
            filters.bbox,
            filters.z_range,
        )
        yield (chunk.array, *by_class.select(chunk, mask))
    by_class.finish(path, stats)
    stats.removed = dict(removed)


def _chunks(
    reader: Any,
    path: Path,
    chunk_size: int,
    *,
    check_bounds: bool = True,
    progress: ProgressCallback | None = None,
    start: int = 0,
    stop: int | None = None,
) -> Iterator[Any]:
    """Every chunk of points of ``reader`` (of the points ``start <= i < stop`` only,
    the first chunk cut at ``start``: chunks stay on the file's grid of ``chunk_size``
    points), checked.

    Raises :class:`ReadError` for points outside the header bounds (``check_bounds``), a
    chunk that fails to decode, or fewer points than the header declares. Only decoding
    errors become "corrupt" errors: an exception the consumer throws in passes through.
    """
    total = int(reader.header.point_count)
    stop = total if stop is None else stop
    limits = _int_bounds(reader.header) if check_bounds else None
    if progress:
        progress(0, stop - start)
    done = asked = start  # points delivered; points asked of the reader
    if start:
        try:
            reader.seek(start)
        except Exception as exc:
            raise _corrupt(path, done, total, exc) from None
    while asked < stop:
        n = min(chunk_size - asked % chunk_size, stop - asked)
        try:
            chunk = reader.read_points(n)
        except Exception as exc:
            raise _corrupt(path, done, total, exc) from None
        asked += n
        if len(chunk) == 0:
            break
        if limits is not None:
            _check_bounds(chunk.array, limits, path, done)
        yield chunk
        done += len(chunk)
        if progress:
            progress(done - start, stop - start)
    if done != stop:
        _check_complete(path, done, total)


def has_class(
    path: str | os.PathLike[str], value: int = GROUND_CLASS, *, chunk_size: int = DEFAULT_CHUNK
) -> bool:
    """Whether any point of the LAS/LAZ file ``path`` has class ``value``: read chunk by
    chunk, stopping at the first such point. A file that fails to decode is a
    :class:`ReadError`, as for :func:`read_las`."""
    path = Path(path)
    with open_las(path) as reader:
        for chunk in _chunks(reader, path, chunk_size, check_bounds=False):
            if np.any(np.asarray(chunk.classification) == value):
                return True
    return False


def _checked_range(points: tuple[int, int] | None, total: int) -> tuple[int, int]:
    """``(start, stop)`` of ``points`` (the whole file for None), checked against the
    file's ``total`` points."""
    if points is None:
        return 0, total
    start, stop = (int(v) for v in points)
    if not 0 <= start <= stop <= total:
        raise ValueError(f"points must be a range within the file's {total:,} points, got {points}")
    return start, stop


def point_ranges(
    path: str | os.PathLike[str], parts: int, *, align: int = DEFAULT_CHUNK
) -> list[tuple[int, int]]:
    """Up to ``parts`` consecutive ``(start, stop)`` ranges of about equal point counts that
    cover the points of a LAS/LAZ file, for :func:`iter_las_xyz`'s ``points``.

    Each range starts where decoding can start without decoding points before it: at the
    first point of a LAZ chunk (fixed-size chunks, checked against the file's chunk
    table), at a multiple of ``align`` in a LAS file. Starts that are multiples of
    ``align`` (the reader's ``chunk_size``) are taken when the file has any, so that the
    ranges' chunks are the whole file's. ``[(0, n)]`` when the file cannot be cut: one
    LAZ chunk, fewer than two ``align`` steps in a LAS file, no chunk table to read (a
    damaged file is then read, and fails, as one range), or variable-size LAZ chunks
    (COPC files: lazrs 0.8 seeks to the wrong points in them).
    """
    if parts < 1:
        raise ValueError(f"parts must be >= 1, got {parts}")
    if align < 1:
        raise ValueError(f"align must be >= 1, got {align}")
    path = Path(path)
    try:
        total, starts = _decode_starts(path)
    except Exception:  # any fault in the header or the chunk table: do not cut
        return [(0, _point_count(path))]
    if starts is None:  # LAS: every point is a start
        starts = np.arange(align, total, align, dtype=np.int64)
    starts = starts[(starts > 0) & (starts < total)]
    aligned = starts[starts % align == 0]
    starts = aligned if len(aligned) else starts
    cuts: list[int] = []
    if len(starts):
        wanted = np.arange(1, parts) * (total / parts)
        at = np.clip(np.searchsorted(starts, wanted), 1, len(starts)) - 1
        nearer = np.minimum(at + 1, len(starts) - 1)
        pick = np.where(np.abs(starts[nearer] - wanted) < np.abs(starts[at] - wanted), nearer, at)
        cuts = sorted(set(starts[pick].tolist()))
    bounds = [0, *cuts, total]
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def _point_count(path: Path) -> int:
    with open_las(path) as reader:
        return int(reader.header.point_count)


def _decode_starts(path: Path) -> tuple[int, np.ndarray | None]:
    """The file's point count and the first point of each LAZ chunk (int64, from 0; none
    for variable-size chunks); ``None`` for the starts of an uncompressed file."""
    import laspy
    import lazrs

    check_las_header(path)
    with open(path, "rb") as handle:
        header = laspy.LasHeader.read_from(handle, read_evlrs=False)
        total = int(header.point_count)
        if not header.are_points_compressed:
            return total, None
        vlr = lazrs.LazVlr(header.vlrs[header.vlrs.index("LasZipVlr")].record_data)
        handle.seek(header.offset_to_point_data)
        table = lazrs.read_chunk_table(handle, vlr)
    if vlr.uses_variable_size_chunks():  # lazrs 0.8 seeks to wrong points in such files
        return total, np.empty(0, dtype=np.int64)
    starts = np.arange(0, total, vlr.chunk_size(), dtype=np.int64)
    if len(table) != len(starts):  # the table lists chunk_size for every chunk
        raise ValueError("the chunk table does not fit the header's point count")
    return total, starts


class _ClassFilter:
    """Selects, chunk by chunk, the records of the wanted classes.

    With ``"auto"`` the records are tentative until a ground point is seen: from then on
    only ground is kept (and the tentative records are counted as removed); a file
    without ground keeps everything.
    """

    def __init__(self, wanted: tuple[int, ...] | str, removed: Counter[str]) -> None:
        self.wanted = wanted
        self.removed = removed
        self.tentative = 0  # "auto" only: non-ground records passed on before ground
        self.seen_ground = False

    def select(self, chunk: Any, keep: np.ndarray) -> tuple[np.ndarray, bool]:
        """Which records of ``chunk`` to keep (where ``keep`` holds and the class is
        wanted), and whether they are tentative (see :func:`iter_las_xyz`)."""
        if self.wanted == "all":
            return keep, False
        cls = np.asarray(chunk.classification)
        if self.wanted != "auto":
            wanted = np.isin(cls, self.wanted)
            self._drop(f"class not in {list(self.wanted)}", keep & ~wanted)
            return keep & wanted, False
        ground = cls == GROUND_CLASS
        if not self.seen_ground and ground.any():
            self.seen_ground = True
            self.removed[_NOT_GROUND] += self.tentative
            self.tentative = 0
        if self.seen_ground:
            self._drop(_NOT_GROUND, keep & ~ground)
            return keep & ground, False
        self.tentative += int(np.count_nonzero(keep))
        return keep, True

    def _drop(self, reason: str, dropped: np.ndarray) -> None:
        self.removed[reason] += int(np.count_nonzero(dropped))

    def finish(self, path: Path, stats: ReadStats) -> None:
        """For ``"auto"``: the note on the classes used (and a warning without ground)."""
        if self.wanted != "auto":
            return
        stats.ground_class = self.seen_ground if self.seen_ground or self.tentative else None
        if self.seen_ground:
            stats.notes.append(
                f"classes: ground (class {GROUND_CLASS}), the default for a file with ground points"
            )
            return
        if self.tentative == 0:  # no point reached this filter: nothing to say of classes
            return
        stats.notes.append(f"classes: all (the file has no class-{GROUND_CLASS} ground points)")
        warnings.warn(
            f"{path}: no ground (class {GROUND_CLASS}) points in the file, so all classes are "
            "used; set classes to choose",
            TinWarning,
            stacklevel=4,
        )


def warn_units(units: Units, path: Path) -> None:
    problem = units.mismatch()
    if problem:
        warnings.warn(f"{path}: {problem}", TinWarning, stacklevel=3)


def _chunk_mask(
    chunk: Any,
    removed: Counter[str],
    returns: str,
    exclude_noise: bool,
    exclude_withheld: bool,
    bbox: tuple[float, float, float, float] | None,
    z_range: tuple[float, float] | None,
) -> np.ndarray:
    """Which points of ``chunk`` pass the reader filters; counts the others in ``removed``."""
    n = len(chunk)
    keep = np.ones(n, dtype=bool)

    def apply(name: str, mask: np.ndarray) -> None:
        nonlocal keep
        removed[name] += int(np.count_nonzero(keep & ~mask))
        keep &= mask

    if exclude_noise:
        cls = np.asarray(chunk.classification)
        apply(f"noise (class {', '.join(map(str, NOISE_CLASSES))})", ~np.isin(cls, NOISE_CLASSES))
    if exclude_withheld:
        apply("withheld", ~np.asarray(chunk.withheld, dtype=bool))
    if returns != "all":
        rn = np.asarray(chunk.return_number)
        if returns == "first":
            apply("not first return", rn <= 1)
        else:
            apply("not last return", rn >= np.asarray(chunk.number_of_returns))
    if bbox is not None:
        x = np.asarray(chunk.x)
        y = np.asarray(chunk.y)
        xmin, ymin, xmax, ymax = bbox
        apply("outside bbox", (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax))
    if z_range is not None:
        z = np.asarray(chunk.z)
        apply("outside z_range", (z >= z_range[0]) & (z <= z_range[1]))
    return keep


def _int_bounds(header: Any) -> tuple[np.ndarray, np.ndarray]:
    """Header bounds as raw integer coordinates, widened by one step for rounding."""
    lo = np.floor((np.asarray(header.mins) - header.offsets) / header.scales) - 1
    hi = np.ceil((np.asarray(header.maxs) - header.offsets) / header.scales) + 1
    return lo, hi


def _check_bounds(
    array: np.ndarray, bounds: tuple[np.ndarray, np.ndarray], path: Path, done: int
) -> None:
    """Raise if a point lies outside the header bounds: the sign of corrupt point data
    (a LAZ decoder fed damaged bytes returns garbage rather than failing)."""
    lo, hi = bounds
    for k, name in enumerate(("X", "Y", "Z")):
        values = array[name]
        bad = (values < lo[k]) | (values > hi[k])
        if bad.any():
            row = done + int(np.flatnonzero(bad)[0])
            raise ReadError(
                path,
                f"corrupt point data: point {row:,} lies outside the bounds "
                f"in the header ({name.lower()}); if the header bounds are just "
                "stale, read with check_bounds=False",
            )


def _concat(parts: list[np.ndarray], header: Any) -> np.ndarray:
    if parts:
        return np.concatenate(parts)
    return np.zeros(0, dtype=header.point_format.dtype())


def _scaled_xyz(
    records: np.ndarray, header: Any, z_factor: float = 1.0, mask: np.ndarray | None = None
) -> np.ndarray:
    """Coordinates of LAS records (those where ``mask`` holds; ``z`` times ``z_factor``),
    element by element: the same values whether the records come in one array or in
    chunks, masked or copied first."""
    n = records.shape[0] if mask is None else int(np.count_nonzero(mask))
    xyz = np.empty((n, 3), dtype=np.float64)
    for k, name in enumerate(("X", "Y", "Z")):
        raw = records[name] if mask is None else records[name][mask]
        xyz[:, k] = raw * header.scales[k] + header.offsets[k]
    xyz[:, 2] *= z_factor
    return xyz


# ---------------------------------------------------------------------------- writing
def write_las(cloud: PointCloud, path: str | os.PathLike[str]) -> Path:
    """Write ``cloud`` as LAS (``.las``) or LAZ (``.laz``, lazrs) at ``path``.

    Clouds read from LAS/LAZ keep their point format, version, scales, offsets, VLRs
    and every attribute; coordinates are taken from ``cloud.xyz`` (so ``z_factor`` and
    filters that move points are reflected). Other clouds are written as LAS 1.4 point
    format 6, unclassified, with the CRS as a WKT VLR.
    """
    import laspy

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in LAS_SUFFIXES:
        raise ValueError(f"{path}: a LAS/LAZ file name must end in .las or .laz")
    if cloud.records is not None and cloud.las_header is not None:
        header = copy.deepcopy(cloud.las_header)
        header.point_count = 0
        las = laspy.LasData(
            header, points=laspy.PackedPointRecord(cloud.records.copy(), header.point_format)
        )
    else:
        header = laspy.LasHeader(point_format=6, version="1.4")
        header.offsets, header.scales = _offsets_scales(cloud)
        las = laspy.LasData(header)
    if cloud.crs is not None and not _same_crs(header, cloud.crs):
        _set_crs(header, cloud.crs)
    if len(cloud):
        _check_fits(cloud.xyz, header, path)
    las.x = cloud.xyz[:, 0]
    las.y = cloud.xyz[:, 1]
    las.z = cloud.xyz[:, 2]
    las.update_header()
    las.write(str(path), do_compress=(suffix == ".laz"))
    return path


def _offsets_scales(cloud: PointCloud) -> tuple[np.ndarray, np.ndarray]:
    scale = 1e-7 if cloud.units.geographic else 1e-3
    if len(cloud) == 0:
        return np.zeros(3), np.full(3, scale)
    lo = cloud.xyz.min(axis=0)
    hi = cloud.xyz.max(axis=0)
    offsets = np.floor(lo)
    span = float(np.max(hi - offsets))
    while span / scale > 2**31 - 2:
        scale *= 10
    return offsets, np.full(3, scale)


def _check_fits(xyz: np.ndarray, header: Any, path: Path) -> None:
    ints = (xyz - header.offsets) / header.scales
    if np.abs(ints).max() > 2**31 - 1:
        raise ValueError(
            f"{path}: coordinates do not fit the LAS scale/offset of the input "
            f"(scales {header.scales.tolist()}, offsets {header.offsets.tolist()})"
        )


def _same_crs(header: Any, crs: pyproj.CRS) -> bool:
    try:
        current = header.parse_crs(prefer_wkt=True)
    except Exception:
        return False
    return current is not None and current.equals(crs, ignore_axis_order=True)


def _set_crs(header: Any, crs: pyproj.CRS) -> None:
    import laspy

    try:
        header.add_crs(crs)
    except Exception:
        # GeoTIFF keys cannot express every CRS (LAS < 1.4, formats < 6): fall back to WKT.
        header.vlrs.append(laspy.vlrs.known.WktCoordinateSystemVlr(crs.to_wkt()))


# ---------------------------------------------------------------------------- info
@dataclass
class LasInfo:
    """What ``tin info`` prints for a LAS/LAZ file."""

    path: str
    version: str
    point_format: int
    compressed: bool
    points: int
    bounds: tuple[float, float, float, float, float, float]
    scales: tuple[float, float, float]
    offsets: tuple[float, float, float]
    crs: object
    units: Units
    software: str
    classes: dict[int, int] = field(default_factory=dict)
    returns: dict[int, int] = field(default_factory=dict)
    withheld: int = 0
    file_size: int = 0
    details: dict[str, Any] = field(default_factory=dict)
    """What ``lasinfo`` also shows (:mod:`tin.io._las_details`): header fields, VLRs,
    dimensions, attribute ranges and oddities."""

    @property
    def area(self) -> float:
        xmin, ymin, _, xmax, ymax, _ = self.bounds
        return max(xmax - xmin, 0.0) * max(ymax - ymin, 0.0)

    def density(self, cls: int | None = None) -> float:
        """Points (of class ``cls``, or all) per square unit of the XY bounding box."""
        count = self.points if cls is None else self.classes.get(cls, 0)
        return count / self.area if self.area > 0 else float("nan")


def las_info(path: str | os.PathLike[str], *, progress: ProgressCallback | None = None) -> LasInfo:
    """Header facts plus class and return histograms, attribute ranges and oddities
    (reads every point, chunk by chunk). Points outside the header bounds are refused
    as by :func:`read_las` (:class:`ReadError`: corrupt data, or a stale header)."""
    from tin.io._las_details import AttributeRanges, header_details

    path = Path(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TinWarning)
        with open_las(path) as reader:
            header = reader.header
            crs = header_crs(header, path)
            total = int(header.point_count)
            classes: Counter[int] = Counter()
            returns: Counter[int] = Counter()
            withheld = 0
            ranges = AttributeRanges()

            def count(chunk: Any) -> None:
                nonlocal withheld
                ranges.add(chunk)
                c, k = np.unique(np.asarray(chunk.classification), return_counts=True)
                classes.update(dict(zip(c.tolist(), k.tolist(), strict=True)))
                r, k = np.unique(np.asarray(chunk.return_number), return_counts=True)
                returns.update(dict(zip(r.tolist(), k.tolist(), strict=True)))
                withheld += int(np.count_nonzero(np.asarray(chunk.withheld)))

            for chunk in _chunks(reader, path, DEFAULT_CHUNK, progress=progress):
                count(chunk)
    mins, maxs = header.mins, header.maxs
    return LasInfo(
        path=str(path),
        version=str(header.version),
        point_format=int(header.point_format.id),
        compressed=path.suffix.lower() == ".laz"
        or bool(getattr(header, "are_points_compressed", False)),
        points=total,
        bounds=(
            float(mins[0]),
            float(mins[1]),
            float(mins[2]),
            float(maxs[0]),
            float(maxs[1]),
            float(maxs[2]),
        ),
        scales=_triple(header.scales),
        offsets=_triple(header.offsets),
        crs=crs,
        units=units_of(crs, vertical=vertical_from_geokeys(header)),
        software=str(header.generating_software).strip("\x00 "),
        classes=dict(sorted(classes.items())),
        returns=dict(sorted(returns.items())),
        withheld=withheld,
        file_size=path.stat().st_size,
        details=header_details(header) | ranges.facts(),
    )


def _triple(values: Any) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return x, y, z

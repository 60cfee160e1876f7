"""A temporary store of points on disk, binned into square bins, for tiled runs.

The streaming pass appends each input file's points to the store as *part* ``k`` (the
file's index); tiles then read back only the bins their box meets. On disk::

    root/part_00000/points.f64     raw little-endian float64 x, y, z triples (24 bytes a
                                   point), written a buffer at a time: each flush sorted
                                   by bin, each bin's points in append order
    root/part_00000/bins.npy       int64 (m, 4): col, row, first point, points -- one row
                                   per bin and flush, in file order
    root/part_00000/boxes.npy      float64 (b, 6): col, row and the bounding box of the
                                   points appended to the bin (absent: boxes unknown)
    root/part_00000/tentative.f64  (+ tentative.npy) points appended as tentative
    root/part_00000/distinct.json  the part's count of distinct XY (optional)
    root/index.json, index.npz     per bin: its point count, the (part, first, points)
                                   runs holding it and the box of its points

A part is one data file whatever its area: a run of 10^8 points writes a few files per
input instead of one per bin and input (400,000 of them), and a tile reads its bins as
slices of a memory map. A :class:`PointStore` holds only its root path and the bin grid,
so it pickles to worker processes, which write their own parts (one writer per part) or
read bins.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

__all__ = ["POINT_BYTES", "PointStore", "StoreWriter"]

POINT_BYTES = 24  # three float64 a point
_DTYPE = np.dtype("<f8")
_DATA = "points.f64"
_TABLE = "bins.npy"
_TENTATIVE = "tentative.f64"
_TENTATIVE_TABLE = "tentative.npy"
_BOXES = "boxes.npy"
_DISTINCT = "distinct.json"  # the part's count of distinct XY, when its writer made one
_OPEN = ".writing"  # present while a writer has the part open
_INDEX = "index.json"
_ARRAYS = "index.npz"
_MiB = 1 << 20


class PointStore:
    """Points binned into square bins anchored at ``(x0, y0)``, spilled to raw float64
    files on disk.

    Bin ``(col, row)`` holds the points with ``floor((x - x0) / bin_size) == col`` and
    ``floor((y - y0) / bin_size) == row``: rows count *up* from ``y0`` (unlike raster
    rows). Coordinates and ``bin_size`` are in CRS units.

    Write with :meth:`writer` (one per part), then :meth:`finalize` once every writer
    is closed; :meth:`count`, :meth:`bins` and :meth:`read_box` read the finalized store.
    """

    def __init__(self, root: str | os.PathLike[str], x0: float, y0: float, bin_size: float):
        if not bin_size > 0 or not np.isfinite(bin_size):
            raise ValueError(f"bin_size must be a positive number, got {bin_size!r}")
        self.root = Path(root)
        self.x0 = float(x0)
        self.y0 = float(y0)
        self.bin_size = float(bin_size)
        self._index: _Index | None = None

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_index": None}  # re-read where needed

    def __repr__(self) -> str:
        return f"PointStore({str(self.root)!r}, x0={self.x0}, y0={self.y0}, bin={self.bin_size})"

    def bin_of(self, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(col, row)`` int64 arrays of the bins of the points ``(x, y)``.

        Monotone in ``x`` and ``y`` (float rounding included), so the bins of a box's
        corners bound the bins of every point inside it.
        """
        col = np.floor((np.asarray(x, dtype=np.float64) - self.x0) / self.bin_size)
        row = np.floor((np.asarray(y, dtype=np.float64) - self.y0) / self.bin_size)
        return _to_int(col), _to_int(row)

    def part_dir(self, part: int) -> Path:
        return self.root / f"part_{part:05d}"

    def writer(
        self, part: int, *, buffer_bytes: int = 32 * _MiB, distinct: bool = False
    ) -> StoreWriter:
        """A :class:`StoreWriter` appending to part ``part`` (a context manager); with
        ``distinct`` it counts the part's distinct XY when it closes (in its own process:
        :meth:`distinct_xy` then reads only the bins that parts share)."""
        return StoreWriter(self, part, buffer_bytes=buffer_bytes, distinct=distinct)

    # ------------------------------------------------------------ the index
    def finalize(self) -> None:
        """Write the index (``root/index.json`` and ``index.npz``) from the parts: per bin
        its count and runs, and the bounding box of its points when every part holding it
        recorded one.

        Raises :class:`RuntimeError` if a part was left by a writer that was not closed
        (still open, or holding tentative points) or its data file does not hold the
        points its table lists.
        """
        parts = sorted(self.root.glob("part_*")) if self.root.is_dir() else []
        tables, boxes, counted = [], {}, {}
        for folder in parts:
            part = int(folder.name.removeprefix("part_"))
            table, boxes[part] = _closed_part(folder)
            tables.append(np.column_stack([table, np.full(len(table), part, np.int64)]))
            counted[part] = _recorded_distinct(folder)
        index = _Index.build(tables, boxes)
        self.root.mkdir(parents=True, exist_ok=True)
        meta = {
            "x0": self.x0,
            "y0": self.y0,
            "bin_size": self.bin_size,
            "parts": len(parts),
            "bins": len(index.keys),
            "points": int(index.counts.sum()),
            "bytes": int(index.counts.sum()) * POINT_BYTES,
            "distinct": _distinct_of_parts(self.root, index, counted),
        }
        with open(self.root / f".{_ARRAYS}.tmp", "wb") as handle:
            np.savez(handle, allow_pickle=False, **index.arrays())
        os.replace(self.root / f".{_ARRAYS}.tmp", self.root / _ARRAYS)
        tmp = self.root / f".{_INDEX}.tmp"
        tmp.write_text(json.dumps(meta))
        os.replace(tmp, self.root / _INDEX)
        self._index = None

    def _bins(self) -> _Index:
        if self._index is None:
            try:
                with np.load(self.root / _ARRAYS) as arrays:
                    self._index = _Index(**{k: arrays[k] for k in arrays.files})
            except FileNotFoundError:
                raise RuntimeError(f"{self.root}: the store is not finalized") from None
        return self._index

    def count(self, col: int, row: int) -> int:
        """Points in bin ``(col, row)`` (0 for a bin never written)."""
        index = self._bins()
        at = index.find(int(col), int(row))
        return 0 if at < 0 else int(index.counts[at])

    def bins(self) -> Iterator[tuple[int, int, int]]:
        """``(col, row, count)`` of every non-empty bin, sorted by ``(col, row)``."""
        index = self._bins()
        yield from zip(index.keys[:, 0].tolist(), index.keys[:, 1].tolist(),
                       index.counts.tolist(), strict=True)  # fmt: skip

    def boxes(self) -> dict[tuple[int, int], tuple[float, float, float, float]]:
        """``(col, row) -> (xmin, ymin, xmax, ymax)``: a closed box holding every point of
        the bin (the bounding box of the points appended to it, tentative points that
        were discarded left out), for the non-empty bins that have one."""
        index = self._bins()
        known = ~np.isnan(index.boxes[:, 0])
        keys = index.keys[known].tolist()
        return {
            (c, r): tuple(b) for (c, r), b in zip(keys, index.boxes[known].tolist(), strict=True)
        }

    def read_box(self, left: float, bottom: float, right: float, top: float) -> np.ndarray:
        """Every stored point with ``left <= x <= right`` and ``bottom <= y <= top``, as an
        ``(n, 3)`` float64 array.

        Only the bins that meet the box are read. Within a bin, points come in part
        order and each part's in append order, so points with the same XY (always in one
        bin) keep their input order; the order across bins is fixed by the store (parts
        in turn, each in its file's order) and means nothing else.
        """
        index = self._bins()
        (c0, c1), (r0, r1) = (v.tolist() for v in self.bin_of([left, right], [bottom, top]))
        col, row = index.keys[:, 0], index.keys[:, 1]
        chosen = np.flatnonzero((col >= c0) & (col <= c1) & (row >= r0) & (row <= r1))
        xyz = self._gather(chosen)
        return xyz[_inside(xyz, left, bottom, right, top)]

    def read_region(
        self, box: tuple[float, float, float, float], extra: Iterable[tuple[int, int]] = ()
    ) -> np.ndarray:
        """Every stored point in the closed ``box`` (left, bottom, right, top) or in one of
        the bins ``extra`` (each point once), as an ``(n, 3)`` float64 array; the order
        rules of :meth:`read_box` hold."""
        index = self._bins()
        left, bottom, right, top = box
        chosen = []
        for col, row in sorted({(int(c), int(r)) for c, r in extra}):
            x0 = self.x0 + col * self.bin_size
            y0 = self.y0 + row * self.bin_size
            x1, y1 = x0 + self.bin_size, y0 + self.bin_size
            if left <= x0 and x1 <= right and bottom <= y0 and y1 <= top:
                continue  # read whole with the box
            at = index.find(col, row)
            if at >= 0:
                chosen.append(at)
        rest = self._gather(np.array(chosen, dtype=np.int64))
        rest = rest[~_inside(rest, left, bottom, right, top)]  # the box's ones come with it
        return np.concatenate([self.read_box(left, bottom, right, top), rest])

    def distinct_xy(self, keep: Callable[[np.ndarray], np.ndarray] | None = None) -> int:
        """How many distinct ``(x, y)`` the store holds: the vertices of one TIN of all
        its points (points with the same XY are always in the same bin); with ``keep``,
        only among the points ``xyz`` (n, 3) where ``keep(xyz)`` (n,) is True. Reads the
        bins a batch of about a million points at a time, unless every writer counted
        its part (``writer(..., distinct=True)``): then :meth:`finalize` has the count."""
        if keep is None:
            recorded = json.loads((self.root / _INDEX).read_text()).get("distinct")
            if recorded is not None:
                return int(recorded)
        total = 0
        for xyz in self._batches():
            total += _distinct(xyz if keep is None else xyz[keep(xyz)])
        return total

    def each_bin(self) -> Iterator[np.ndarray]:
        """The points (n, 3) of every non-empty bin, one bin at a time, in ``(col, row)``
        order of the bins (the order rules of :meth:`read_box` hold within a bin)."""
        for at in range(len(self._bins().keys)):
            yield self._gather(np.array([at], dtype=np.int64))

    def _batches(self, points: int = 1 << 20) -> Iterator[np.ndarray]:
        """The points of whole bins, about ``points`` at a time, every bin once."""
        for first, last in _bin_batches(self._bins().counts, points):
            yield self._gather(np.arange(first, last, dtype=np.int64))

    def _gather(self, bins: np.ndarray) -> np.ndarray:
        """The points of the index's bins ``bins`` as an (n, 3) float64 array (see
        :func:`_read_runs`: each bin's points in part, then append order)."""
        index = self._bins()
        runs = _ranges(index.first[bins], index.first[bins + 1] - index.first[bins])
        return _read_runs(self.root, index.run_part[runs], index.run_start[runs],
                          index.run_size[runs])  # fmt: skip

    # ------------------------------------------------------------ disk
    def nbytes(self) -> int:
        """Bytes the store takes on disk now (every file under ``root``)."""
        total = 0
        for folder, _, names in os.walk(self.root):
            for name in names:
                try:
                    total += os.stat(os.path.join(folder, name)).st_size
                except FileNotFoundError:  # removed while walking
                    pass
        return total

    def cleanup(self) -> None:
        """Remove ``root`` and everything in it; safe at any moment, and more than once."""
        self._index = None
        for _ in range(5):  # a writer in another process may add a file while we remove
            shutil.rmtree(self.root, ignore_errors=True)
            if not self.root.exists():
                return
        shutil.rmtree(self.root)  # raise what keeps it


def _read_runs(root: Path, part: np.ndarray, start: np.ndarray, size: np.ndarray) -> np.ndarray:
    """The points of the runs ``(part, start, size)`` of the store at ``root`` as an (n, 3)
    float64 array: part by part, each part in file order (its flushes in turn, each
    sorted by bin), so each bin's points come in part, then append order. Runs that
    follow each other in a part's file are read as one slice of its memory map."""
    order = np.lexsort((start, part))
    part, start, size = part[order], start[order], size[order]
    joined = np.r_[True, (part[1:] != part[:-1]) | (start[1:] != start[:-1] + size[:-1])]
    heads = np.flatnonzero(joined[: len(part)])
    sizes = np.add.reduceat(size, heads) if len(heads) else heads
    out = np.empty((int(size.sum()), 3), dtype=np.float64)
    at = 0
    data = None
    for k, head in enumerate(heads.tolist()):
        if k == 0 or part[head] != part[heads[k - 1]]:
            path = root / f"part_{int(part[head]):05d}" / _DATA
            data = np.memmap(path, dtype=_DTYPE, mode="r").reshape(-1, 3)
        first, n = int(start[head]), int(sizes[k])
        out[at : at + n] = data[first : first + n]  # type: ignore[index]
        at += n
    del data
    return out


def _distinct(xyz: np.ndarray) -> int:
    """How many distinct ``(x, y)`` the points (n, 3) have (-0.0 equals 0.0)."""
    if xyz.shape[0] == 0:
        return 0
    key = xyz[:, 0] + 1j * xyz[:, 1]  # sorts by x, then y
    key.sort()
    return 1 + int(np.count_nonzero(key[1:] != key[:-1]))


def _bin_batches(sizes: np.ndarray, points: int = 1 << 20) -> Iterator[tuple[int, int]]:
    """``(first, last)`` ranges of consecutive groups of ``sizes`` points, about
    ``points`` in all each (a group is never split)."""
    ends = np.cumsum(sizes)
    first = 0
    while first < len(sizes):
        last = int(np.searchsorted(ends, ends[first] - sizes[first] + points, "right"))
        last = max(last, first + 1)
        yield first, last
        first = last


def _part_distinct(root: Path, part: int, table: np.ndarray) -> int:
    """Distinct ``(x, y)`` of one part, whose table (m, 4) lists its runs."""
    table = table[np.lexsort((table[:, 2], table[:, 1], table[:, 0]))]
    heads = np.flatnonzero(np.r_[True, (np.diff(table[:, 0]) != 0) | (np.diff(table[:, 1]) != 0)])
    heads = heads[: len(table)]
    bounds = np.r_[heads, len(table)]
    total = 0
    for first, last in _bin_batches(np.add.reduceat(table[:, 3], heads) if len(heads) else heads):
        rows = table[bounds[first] : bounds[last]]
        total += _distinct(_read_runs(root, np.full(len(rows), part), rows[:, 2], rows[:, 3]))
    return total


def _distinct_of_parts(root: Path, index: _Index, counted: dict[int, int | None]) -> int | None:
    """Distinct ``(x, y)`` of the store from each part's count (None when a part has
    none): the sum, corrected in the bins several parts share (the same XY in two
    parts is one vertex), which are read again."""
    if any(n is None for n in counted.values()):
        return None
    total = sum(n for n in counted.values() if n is not None)
    new_part = np.r_[True, index.run_part[1:] != index.run_part[:-1]].astype(np.int64)
    new_part[index.first[:-1]] = 1
    parts_held = np.add.reduceat(new_part, index.first[:-1]) if len(index.keys) else new_part
    shared = np.flatnonzero(parts_held > 1)
    sizes = index.counts[shared]
    for first, last in _bin_batches(sizes):
        bins = shared[first:last]
        runs = _ranges(index.first[bins], index.first[bins + 1] - index.first[bins])
        part, start, size = index.run_part[runs], index.run_start[runs], index.run_size[runs]
        total += _distinct(_read_runs(root, part, start, size))
        for p in np.unique(part).tolist():
            mine = part == p
            total -= _distinct(_read_runs(root, part[mine], start[mine], size[mine]))
    return total


@dataclass
class _Index:
    """The finalized store: bins sorted by ``(col, row)`` (``keys`` (n, 2), ``counts``,
    ``boxes`` (n, 4) with NaN where unknown) and their runs, bin ``i``'s being
    ``first[i]:first[i + 1]`` of ``run_part``, ``run_start`` (first point in the part's
    data file) and ``run_size``, in part then append order."""

    keys: np.ndarray
    counts: np.ndarray
    boxes: np.ndarray
    first: np.ndarray
    run_part: np.ndarray
    run_start: np.ndarray
    run_size: np.ndarray

    @classmethod
    def build(cls, tables: list[np.ndarray], boxes: dict[int, np.ndarray | None]) -> _Index:
        """From each part's table (m, 5: col, row, start, size, part) and boxes by part
        (b, 6, or None when the part has no record)."""
        runs = np.concatenate(tables) if tables else np.empty((0, 5), np.int64)
        runs = runs[np.lexsort((runs[:, 2], runs[:, 4], runs[:, 1], runs[:, 0]))]
        runs = runs[runs[:, 3] > 0]
        new = np.r_[True, (np.diff(runs[:, 0]) != 0) | (np.diff(runs[:, 1]) != 0)]
        starts = np.flatnonzero(new[: len(runs)])
        keys = runs[starts, :2]
        counts = np.add.reduceat(runs[:, 3], starts) if len(runs) else np.empty(0, np.int64)
        return cls(
            keys=np.ascontiguousarray(keys),
            counts=counts,
            boxes=_bin_boxes(keys, runs, starts, boxes),
            first=np.r_[starts, len(runs)].astype(np.int64),
            run_part=runs[:, 4].copy(),
            run_start=runs[:, 2].copy(),
            run_size=runs[:, 3].copy(),
        )

    def arrays(self) -> dict[str, np.ndarray]:
        return dict(self.__dict__)

    def find(self, col: int, row: int) -> int:
        """The position of bin ``(col, row)`` in ``keys``, -1 when it is empty."""
        lo = int(np.searchsorted(self.keys[:, 0], col, "left"))
        hi = int(np.searchsorted(self.keys[:, 0], col, "right"))
        at = lo + int(np.searchsorted(self.keys[lo:hi, 1], row))
        return at if at < hi and self.keys[at, 1] == row else -1


def _bin_boxes(
    keys: np.ndarray, runs: np.ndarray, starts: np.ndarray, boxes: dict[int, np.ndarray | None]
) -> np.ndarray:
    """(n, 4) boxes of the bins ``keys``: the union of the boxes their parts recorded, NaN
    where a part holding the bin has no record."""
    out = np.full((len(keys), 4), np.nan)
    if not len(keys):
        return out
    lo = np.full((len(runs), 2), np.inf)
    hi = np.full((len(runs), 2), -np.inf)
    known = np.ones(len(runs), dtype=bool)
    for part, record in boxes.items():
        mine = np.flatnonzero(runs[:, 4] == part)
        if record is None:
            known[mine] = False
            continue
        at = _rows_of(record[:, :2].astype(np.int64), runs[mine, :2])
        found = at >= 0
        known[mine[~found]] = False
        lo[mine[found]] = record[at[found], 2:4]
        hi[mine[found]] = record[at[found], 4:6]
    every = np.logical_and.reduceat(known, starts)
    out[:, :2] = np.minimum.reduceat(lo, starts, axis=0)
    out[:, 2:] = np.maximum.reduceat(hi, starts, axis=0)
    out[~every] = np.nan
    return out


def _rows_of(table: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """For each ``(col, row)`` of ``keys``, its row in ``table`` (m, 2), else -1."""
    if not len(table):
        return np.full(len(keys), -1, dtype=np.int64)
    order = np.lexsort((table[:, 1], table[:, 0]))
    packed, wanted = _pack(table[order]), _pack(keys)
    at = np.minimum(np.searchsorted(packed, wanted), len(packed) - 1)
    return np.where(packed[at] == wanted, order[at], -1)


def _pack(keys: np.ndarray) -> np.ndarray:
    """``(col, row)`` int64 pairs as sortable complex numbers (exact below 2**53)."""
    return keys[:, 0].astype(np.float64) + 1j * keys[:, 1].astype(np.float64)


def _closed_part(folder: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """A part's table (m, 4) and boxes (b, 6, or None), checked: closed by its writer,
    the data file holding every point the table lists."""
    if (folder / _OPEN).exists() or (folder / _TENTATIVE).exists():
        raise RuntimeError(f"{folder}: left by a writer that was not closed")
    table = _load_table(folder / _TABLE)
    size = (folder / _DATA).stat().st_size if (folder / _DATA).exists() else 0
    if size % POINT_BYTES or size // POINT_BYTES != int(table[:, 3].sum()):
        raise RuntimeError(
            f"{folder / _DATA}: {size} bytes do not hold the {int(table[:, 3].sum())} points "
            "its table lists"
        )
    recorded = np.load(folder / _BOXES) if (folder / _BOXES).exists() else None
    return table, recorded


def _recorded_distinct(folder: Path) -> int | None:
    try:
        return int(json.loads((folder / _DISTINCT).read_text())["distinct"])
    except FileNotFoundError:
        return None


def _load_table(path: Path) -> np.ndarray:
    try:
        return np.load(path).astype(np.int64, copy=False).reshape(-1, 4)
    except FileNotFoundError:
        return np.empty((0, 4), dtype=np.int64)


def _ranges(starts: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """The concatenated ``arange(start, start + size)`` of every pair, int64."""
    sizes = np.asarray(sizes, dtype=np.int64)
    total = int(sizes.sum())
    if total == 0:
        return np.empty(0, dtype=np.int64)
    offsets = np.cumsum(sizes) - sizes
    return np.repeat(np.asarray(starts, dtype=np.int64) - offsets, sizes) + np.arange(total)


def _inside(xyz: np.ndarray, left: float, bottom: float, right: float, top: float) -> np.ndarray:
    x, y = xyz[:, 0], xyz[:, 1]
    return (x >= left) & (x <= right) & (y >= bottom) & (y <= top)


def _group(col: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A stable order that groups equal ``(col, row)`` pairs in ``(col, row)`` order, and
    where each new group starts in it. A chunk meets few bins: their key fits 16 bits,
    which numpy sorts by radix (linear time); else a lexicographic sort."""
    c0, r0 = col.min(), row.min()
    rows = int(row.max()) - int(r0) + 1
    if (int(col.max()) - int(c0) + 1) * rows <= 1 << 16:
        key = ((col - c0) * rows + (row - r0)).astype(np.uint16)
        order = np.argsort(key, kind="stable")
        key = key[order]
        return order, np.flatnonzero(key[1:] != key[:-1]) + 1
    order = np.lexsort((row, col))
    col, row = col[order], row[order]
    return order, np.flatnonzero((np.diff(col) != 0) | (np.diff(row) != 0)) + 1


def _to_int(values: np.ndarray) -> np.ndarray:
    """Floats to int64, infinite ones clipped to +-2**62 (a box may be unbounded)."""
    return np.clip(values, -(2.0**62), 2.0**62).astype(np.int64)


@dataclass
class _Buffered:
    """Appended points not yet written: sorted by bin, with one (col, row, size) row per
    bin in ``table``."""

    xyz: np.ndarray
    table: np.ndarray


class StoreWriter:
    """Appends points to one part of a :class:`PointStore`, buffering them.

    When the buffers exceed ``buffer_bytes``, and on :meth:`close`, they are sorted by
    bin (each bin's points in append order) and appended to the part's data file, with
    a row per bin in its table. Points appended with ``tentative=True`` go to a separate
    file until :meth:`discard_tentative` drops them or :meth:`commit_tentative` (or a
    normal close) adds them to the part, after the points already there. Leaving the
    ``with`` block by an exception writes nothing more (the caller removes the store).
    """

    def __init__(
        self, store: PointStore, part: int, *, buffer_bytes: int = 32 * _MiB,
        distinct: bool = False,
    ) -> None:  # fmt: skip
        if part < 0:
            raise ValueError(f"part must be >= 0, got {part}")
        self.store = store
        self.part = int(part)
        self.folder = store.part_dir(self.part)
        self.buffer_bytes = int(buffer_bytes)
        self.folder.mkdir(parents=True, exist_ok=True)
        (self.folder / _OPEN).touch()
        (self.folder / _DISTINCT).unlink(missing_ok=True)  # counted again at close
        self.distinct = distinct
        self._buffers: dict[bool, list[_Buffered]] = {False: [], True: []}
        self._tables = {
            False: [_load_table(self.folder / _TABLE)],
            True: [_load_table(self.folder / _TENTATIVE_TABLE)],
        }
        # Per append, the box of its points per bin (col, row, xmin, ymin, xmax, ymax),
        # with the part's earlier record; None when the part holds points of a writer
        # that left no record (boxes unknown). Tentative appends' boxes are held apart
        # until they are committed (or discarded with their points).
        self._held_boxes: list[np.ndarray] = []
        self._boxes: list[np.ndarray] | None = None
        if (self.folder / _BOXES).exists():
            self._boxes = [np.load(self.folder / _BOXES)]
        elif not self._tables[False][0].size:
            self._boxes = []
        self._buffered = 0
        self.points = 0  # points appended and not discarded
        self._tentative_points = 0

    def __enter__(self) -> StoreWriter:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if kind is None:
            self.close()
        else:  # the part's record of boxes no longer holds: none is better than wrong
            self._buffers = {False: [], True: []}
            (self.folder / _BOXES).unlink(missing_ok=True)
            (self.folder / _OPEN).unlink(missing_ok=True)

    def append(self, xyz: np.ndarray, *, tentative: bool = False) -> None:
        """Add the ``(n, 3)`` points ``xyz`` (float64), in their order."""
        xyz = np.ascontiguousarray(xyz, dtype=np.float64)
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise ValueError(f"xyz must be an (n, 3) array, got shape {xyz.shape}")
        n = xyz.shape[0]
        if n == 0:
            return
        col, row = self.store.bin_of(xyz[:, 0], xyz[:, 1])
        order, starts = _group(col, row)
        col, row, xyz = col[order], row[order], xyz[order]
        firsts = np.r_[0, starts]
        sizes = np.diff(np.r_[firsts, n])
        table = np.column_stack([col[firsts], row[firsts], sizes])
        self._buffers[tentative].append(_Buffered(xyz, table))
        if self._boxes is not None:
            lo = np.minimum.reduceat(xyz[:, :2], firsts, axis=0)
            hi = np.maximum.reduceat(xyz[:, :2], firsts, axis=0)
            boxes = self._held_boxes if tentative else self._boxes
            boxes.append(np.column_stack([table[:, :2].astype(np.float64), lo, hi]))
            if len(boxes) > 64:
                boxes[:] = [_merged_boxes(boxes)]
        self._buffered += xyz.nbytes
        self.points += n
        if tentative:
            self._tentative_points += n
        if self._buffered >= self.buffer_bytes:
            self.flush()

    def flush(self) -> None:
        """Write every buffered point to the part's files (sorted by bin)."""
        for tentative, buffers in self._buffers.items():
            if not buffers:
                continue
            data, table = _sorted_by_bin(buffers)
            path = self.folder / (_TENTATIVE if tentative else _DATA)
            first = path.stat().st_size // POINT_BYTES if path.exists() else 0
            with open(path, "ab") as handle:
                handle.write(data.astype(_DTYPE, copy=False).data)
            rows = np.column_stack([table[:, :2], first + np.cumsum(table[:, 2]) - table[:, 2],
                                    table[:, 2]])  # fmt: skip
            self._tables[tentative].append(rows)
            self._save_table(tentative)
            buffers.clear()
        self._buffered = 0

    def _save_table(self, tentative: bool) -> None:
        tables = self._tables[tentative]
        tables[:] = [np.concatenate(tables)]
        name = _TENTATIVE_TABLE if tentative else _TABLE
        with open(self.folder / f".{name}.tmp", "wb") as handle:
            np.save(handle, tables[0])
        os.replace(self.folder / f".{name}.tmp", self.folder / name)

    def discard_tentative(self) -> None:
        """Drop every tentative point (buffered or written)."""
        self._buffered -= sum(b.xyz.nbytes for b in self._buffers[True])
        self._buffers[True].clear()
        self._held_boxes = []
        self._tables[True] = [np.empty((0, 4), dtype=np.int64)]
        (self.folder / _TENTATIVE).unlink(missing_ok=True)
        (self.folder / _TENTATIVE_TABLE).unlink(missing_ok=True)
        self.points -= self._tentative_points
        self._tentative_points = 0

    def commit_tentative(self) -> None:
        """Make the tentative points ordinary ones, after those already in the part."""
        self.flush()
        held = self.folder / _TENTATIVE
        if held.exists():
            data = self.folder / _DATA
            first = data.stat().st_size // POINT_BYTES if data.exists() else 0
            with open(data, "ab") as handle, open(held, "rb") as source:
                shutil.copyfileobj(source, handle)
            rows = np.concatenate(self._tables[True])
            rows[:, 2] += first
            self._tables[False].append(rows)
            self._save_table(False)
            held.unlink()
        self._tables[True] = [np.empty((0, 4), dtype=np.int64)]
        (self.folder / _TENTATIVE_TABLE).unlink(missing_ok=True)
        self._tentative_points = 0
        if self._boxes is not None:
            self._boxes += self._held_boxes
        self._held_boxes = []

    def close(self) -> None:
        """Write what is buffered and the bins' boxes; tentative points still pending are
        kept."""
        self.commit_tentative()
        self._save_table(False)
        if self._boxes is not None:
            with open(self.folder / f".{_BOXES}.tmp", "wb") as handle:
                np.save(handle, _merged_boxes(self._boxes))
            os.replace(self.folder / f".{_BOXES}.tmp", self.folder / _BOXES)
        if self.distinct:
            table = np.concatenate(self._tables[False])
            count = _part_distinct(self.store.root, self.part, table)
            (self.folder / f".{_DISTINCT}.tmp").write_text(json.dumps({"distinct": count}))
            os.replace(self.folder / f".{_DISTINCT}.tmp", self.folder / _DISTINCT)
        (self.folder / _OPEN).unlink(missing_ok=True)


def _sorted_by_bin(buffers: list[_Buffered]) -> tuple[np.ndarray, np.ndarray]:
    """The buffered points sorted by bin, each bin's points in append order, and the
    table (col, row, size) of their bins in that order (one row per bin)."""
    table = np.concatenate([b.table for b in buffers])
    starts = np.concatenate([np.cumsum(b.table[:, 2]) - b.table[:, 2] for b in buffers])
    starts += np.repeat(np.cumsum([0] + [len(b.xyz) for b in buffers[:-1]]),
                        [len(b.table) for b in buffers])  # fmt: skip
    order = np.lexsort((table[:, 1], table[:, 0]))  # stable: appends stay in order
    table, starts = table[order], starts[order]
    xyz = np.concatenate([b.xyz for b in buffers])[_ranges(starts, table[:, 2])]
    new = np.r_[True, (np.diff(table[:, 0]) != 0) | (np.diff(table[:, 1]) != 0)]
    firsts = np.flatnonzero(new)
    merged = np.column_stack([table[firsts, :2], np.add.reduceat(table[:, 2], firsts)])
    return xyz, merged


def _merged_boxes(boxes: list[np.ndarray]) -> np.ndarray:
    """One row per bin (col, row, xmin, ymin, xmax, ymax) from rows of many appends."""
    rows = np.concatenate(boxes) if boxes else np.empty((0, 6))
    if not len(rows):
        return rows.reshape(0, 6)
    rows = rows[np.lexsort((rows[:, 1], rows[:, 0]))]
    firsts = np.flatnonzero(np.r_[True, (np.diff(rows[:, 0]) != 0) | (np.diff(rows[:, 1]) != 0)])
    out = np.empty((len(firsts), 6))
    out[:, :2] = rows[firsts, :2]
    out[:, 2:4] = np.minimum.reduceat(rows[:, 2:4], firsts, axis=0)
    out[:, 4:6] = np.maximum.reduceat(rows[:, 4:6], firsts, axis=0)
    return out

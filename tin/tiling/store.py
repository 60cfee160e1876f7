"""A temporary store of points on disk, binned into square bins, for tiled runs.

The streaming pass appends each input file's points to the store as *part* ``k`` (the
file's index); tiles then read back only the bins their box meets. On disk::

    root/part_00000/<col>_<row>.f64    raw little-endian float64 x, y, z triples
    root/part_00001/...                (24 bytes a point)
    root/part_00000/boxes.json         per bin: the bounding box of the points appended
    root/index.json                    per bin: its point count, the parts holding it and
                                       the bounding box of its points

A :class:`PointStore` holds only its root path and the bin grid, so it pickles to worker
processes, which write their own parts (one writer per part) or read bins.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

__all__ = ["POINT_BYTES", "PointStore", "StoreWriter"]

POINT_BYTES = 24  # three float64 a point
_DTYPE = np.dtype("<f8")
_FINAL = ".f64"
_TENTATIVE = ".tentative"
_INDEX = "index.json"
_BOXES = "boxes.json"  # a part's bounding boxes of its bins' points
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
        self._index: dict[tuple[int, int], tuple[int, list[tuple[int, int]]]] | None = None
        self._boxes: dict[tuple[int, int], tuple[float, float, float, float]] | None = None

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_index": None, "_boxes": None}  # re-read where needed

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

    def writer(self, part: int, *, buffer_bytes: int = 32 * _MiB) -> StoreWriter:
        """A :class:`StoreWriter` appending to part ``part`` (a context manager)."""
        return StoreWriter(self, part, buffer_bytes=buffer_bytes)

    # ------------------------------------------------------------ the index
    def finalize(self) -> None:
        """Write ``root/index.json`` from the part files: per bin its count and parts, and
        the bounding box of its points when every part holding it recorded one.

        Raises :class:`RuntimeError` if a part still holds tentative points (a writer
        that was not closed) or a file whose size is not a whole number of points.
        """
        bins: dict[tuple[int, int], list[tuple[int, int]]] = {}
        boxes: dict[tuple[int, int], list[list[float]]] = {}
        parts = sorted(self.root.glob("part_*")) if self.root.is_dir() else []
        for folder in parts:
            part = int(folder.name.removeprefix("part_"))
            recorded = _read_boxes(folder / _BOXES)
            for entry in os.scandir(folder):
                if entry.name == _BOXES:
                    continue
                if not entry.name.endswith(_FINAL):
                    raise RuntimeError(f"{entry.path}: left by a writer that was not closed")
                size = entry.stat().st_size
                if size % POINT_BYTES:
                    raise RuntimeError(f"{entry.path}: {size} bytes is not whole points")
                col, row = (int(v) for v in entry.name.removesuffix(_FINAL).split("_"))
                bins.setdefault((col, row), []).append((part, size // POINT_BYTES))
                boxes.setdefault((col, row), []).append(recorded.get((col, row), []))
        index = {
            "x0": self.x0,
            "y0": self.y0,
            "bin_size": self.bin_size,
            "parts": len(parts),
            "points": sum(n for held in bins.values() for _, n in held),
            "bytes": sum(n for held in bins.values() for _, n in held) * POINT_BYTES,
            "bins": [
                {
                    "col": c,
                    "row": r,
                    "count": sum(n for _, n in held),
                    "parts": sorted(held),
                    "box": _union(boxes[(c, r)]),
                }  # fmt: skip
                for (c, r), held in sorted(bins.items())
            ],
        }
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = self.root / f".{_INDEX}.tmp"
        tmp.write_text(json.dumps(index))
        os.replace(tmp, self.root / _INDEX)
        self._index = None
        self._boxes = None

    def _bins(self) -> dict[tuple[int, int], tuple[int, list[tuple[int, int]]]]:
        if self._index is None:
            try:
                index = json.loads((self.root / _INDEX).read_text())
            except FileNotFoundError:
                raise RuntimeError(f"{self.root}: the store is not finalized") from None
            self._index = {
                (b["col"], b["row"]): (b["count"], [(p, n) for p, n in b["parts"]])
                for b in index["bins"]
            }
            self._boxes = {
                (b["col"], b["row"]): tuple(b["box"]) for b in index["bins"] if b.get("box")
            }
        return self._index

    def count(self, col: int, row: int) -> int:
        """Points in bin ``(col, row)`` (0 for a bin never written)."""
        return self._bins().get((int(col), int(row)), (0, []))[0]

    def bins(self) -> Iterator[tuple[int, int, int]]:
        """``(col, row, count)`` of every non-empty bin, sorted by ``(col, row)``."""
        for (col, row), (count, _) in self._bins().items():
            yield col, row, count

    def boxes(self) -> dict[tuple[int, int], tuple[float, float, float, float]]:
        """``(col, row) -> (xmin, ymin, xmax, ymax)``: a closed box holding every point of
        the bin (the bounding box of the points appended to it, tentative ones included),
        for the non-empty bins that have one."""
        self._bins()
        assert self._boxes is not None
        return self._boxes

    def read_box(self, left: float, bottom: float, right: float, top: float) -> np.ndarray:
        """Every stored point with ``left <= x <= right`` and ``bottom <= y <= top``, as an
        ``(n, 3)`` float64 array.

        Only the bins that meet the box are read. Bins come in ``(col, row)`` order;
        within a bin, parts in increasing order and each part in append order, so points
        with the same XY (always in one bin) keep their input order.
        """
        bins = self._bins()
        (c0, c1), (r0, r1) = (v.tolist() for v in self.bin_of([left, right], [bottom, top]))
        if (c1 - c0 + 1) * (r1 - r0 + 1) <= len(bins):  # Python ints: no overflow
            keys = [(c, r) for c in range(c0, c1 + 1) for r in range(r0, r1 + 1) if (c, r) in bins]
        else:
            keys = sorted(k for k in bins if c0 <= k[0] <= c1 and r0 <= k[1] <= r1)
        out = []
        for col, row in keys:
            for part, _ in bins[(col, row)][1]:
                xyz = self._read_bin_part(col, row, part)
                x, y = xyz[:, 0], xyz[:, 1]
                inside = (x >= left) & (x <= right) & (y >= bottom) & (y <= top)
                out.append(xyz if inside.all() else xyz[inside])
        return np.concatenate(out) if out else np.empty((0, 3), dtype=np.float64)

    def read_region(
        self, box: tuple[float, float, float, float], extra: Iterable[tuple[int, int]] = ()
    ) -> np.ndarray:
        """Every stored point in the closed ``box`` (left, bottom, right, top) or in one of
        the bins ``extra`` (each point once), as an ``(n, 3)`` float64 array; the order
        rules of :meth:`read_box` hold."""
        bins = self._bins()
        whole = {(int(c), int(r)) for c, r in extra if (int(c), int(r)) in bins}
        left, bottom, right, top = box
        out = [self.read_box(left, bottom, right, top)]
        for col, row in sorted(whole):
            x0 = self.x0 + col * self.bin_size
            y0 = self.y0 + row * self.bin_size
            x1, y1 = x0 + self.bin_size, y0 + self.bin_size
            if left <= x0 and x1 <= right and bottom <= y0 and y1 <= top:
                continue  # read whole with the box
            for part, _ in bins[(col, row)][1]:
                xyz = self._read_bin_part(col, row, part)
                x, y = xyz[:, 0], xyz[:, 1]  # points in the box were read with it
                out.append(xyz[~((x >= left) & (x <= right) & (y >= bottom) & (y <= top))])
        return np.concatenate(out)

    def distinct_xy(self, keep: Callable[[np.ndarray], np.ndarray] | None = None) -> int:
        """How many distinct ``(x, y)`` the store holds: the vertices of one TIN of all
        its points (points with the same XY are always in the same bin); with ``keep``,
        only among the points ``xyz`` (n, 3) of a bin where ``keep(xyz)`` (n,) is True.
        Reads every bin once, one at a time."""
        total = 0
        for xyz in self.each_bin():
            if keep is not None:
                xyz = xyz[keep(xyz)]
            if xyz.shape[0] == 0:
                continue
            key = xyz[:, 0] + 1j * xyz[:, 1]  # sorts by x, then y; -0.0 equals 0.0
            key.sort()
            total += 1 + int(np.count_nonzero(key[1:] != key[:-1]))
        return total

    def each_bin(self) -> Iterator[np.ndarray]:
        """The points (n, 3) of every non-empty bin, one bin at a time (the order rules of
        :meth:`read_box` hold within a bin)."""
        for (col, row), (_, held) in self._bins().items():
            yield np.concatenate([self._read_bin_part(col, row, part) for part, _ in held])

    def _read_bin_part(self, col: int, row: int, part: int) -> np.ndarray:
        path = self.part_dir(part) / f"{col}_{row}{_FINAL}"
        return np.fromfile(path, dtype=_DTYPE).astype(np.float64, copy=False).reshape(-1, 3)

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


def _group(col: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A stable order that groups equal ``(col, row)`` pairs, and where each new group
    starts in it. A chunk meets few bins: their key fits 16 bits, which numpy sorts by
    radix (linear time); else a lexicographic sort."""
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


def _read_boxes(path: Path) -> dict[tuple[int, int], list[float]]:
    """A part's recorded boxes (none when the part has no record)."""
    try:
        rows = json.loads(path.read_text())
    except FileNotFoundError:
        return {}
    return {(int(r[0]), int(r[1])): [float(v) for v in r[2:]] for r in rows}


def _union(boxes: list[list[float]]) -> list[float] | None:
    """The box holding every box of the list; None when one is missing (no record)."""
    if not boxes or any(len(b) != 4 for b in boxes):
        return None
    return [min(b[0] for b in boxes), min(b[1] for b in boxes),
            max(b[2] for b in boxes), max(b[3] for b in boxes)]  # fmt: skip


def _to_int(values: np.ndarray) -> np.ndarray:
    """Floats to int64, infinite ones clipped to +-2**62 (a box may be unbounded)."""
    return np.clip(values, -(2.0**62), 2.0**62).astype(np.int64)


class StoreWriter:
    """Appends points to one part of a :class:`PointStore`, buffering per bin.

    Buffers are written to ``root/part_{part:05d}/{col}_{row}.f64`` (appending) when they
    exceed ``buffer_bytes`` in all, and on :meth:`close`. Points appended with
    ``tentative=True`` go to separate files until :meth:`discard_tentative` drops them
    or :meth:`commit_tentative` (or a normal close) adds them to the part, after the
    points already there. Leaving the ``with`` block by an exception writes nothing
    more (the caller removes the store).
    """

    def __init__(self, store: PointStore, part: int, *, buffer_bytes: int = 32 * _MiB):
        if part < 0:
            raise ValueError(f"part must be >= 0, got {part}")
        self.store = store
        self.part = int(part)
        self.folder = store.part_dir(self.part)
        self.buffer_bytes = int(buffer_bytes)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._buffers: dict[bool, dict[tuple[int, int], list[np.ndarray]]] = {False: {}, True: {}}
        # The box of every point appended per bin, with the part's earlier record; None
        # when the part holds points of a writer that left no record (boxes unknown).
        self._boxes: dict[tuple[int, int], list[float]] | None = None
        record = self.folder / _BOXES
        if record.exists():
            self._boxes = _read_boxes(record)
        elif not any(e.name.endswith(_FINAL) for e in os.scandir(self.folder)):
            self._boxes = {}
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
            self._buffers = {False: {}, True: {}}
            (self.folder / _BOXES).unlink(missing_ok=True)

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
        buffers = self._buffers[tentative]
        firsts = np.r_[0, starts]
        lo = np.minimum.reduceat(xyz[:, :2], firsts, axis=0).tolist()
        hi = np.maximum.reduceat(xyz[:, :2], firsts, axis=0).tolist()
        boxes = self._boxes
        for k, (a, b) in enumerate(zip(firsts, np.r_[starts, n], strict=True)):
            key = (int(col[a]), int(row[a]))
            buffers.setdefault(key, []).append(xyz[a:b])
            if boxes is None:
                continue
            box = boxes.get(key)
            if box is None:
                boxes[key] = [lo[k][0], lo[k][1], hi[k][0], hi[k][1]]
            else:
                box[:] = [min(box[0], lo[k][0]), min(box[1], lo[k][1]),
                          max(box[2], hi[k][0]), max(box[3], hi[k][1])]  # fmt: skip
        self._buffered += xyz.nbytes
        self.points += n
        if tentative:
            self._tentative_points += n
        if self._buffered >= self.buffer_bytes:
            self.flush()

    def flush(self) -> None:
        """Write every buffered point to its file."""
        for tentative, buffers in self._buffers.items():
            suffix = _TENTATIVE if tentative else _FINAL
            for (col, row), arrays in buffers.items():
                with open(self.folder / f"{col}_{row}{suffix}", "ab") as handle:
                    for array in arrays:
                        handle.write(array.astype(_DTYPE, copy=False).data)
            buffers.clear()
        self._buffered = 0

    def discard_tentative(self) -> None:
        """Drop every tentative point (buffered or written)."""
        self._buffered -= sum(a.nbytes for arrays in self._buffers[True].values() for a in arrays)
        self._buffers[True].clear()
        for path in self.folder.glob(f"*{_TENTATIVE}"):
            path.unlink()
        self.points -= self._tentative_points
        self._tentative_points = 0

    def commit_tentative(self) -> None:
        """Make the tentative points ordinary ones, after those already in the part."""
        self.flush()
        for path in sorted(self.folder.glob(f"*{_TENTATIVE}")):
            final = path.with_suffix(_FINAL)
            if final.exists():
                with open(final, "ab") as handle, open(path, "rb") as held:
                    shutil.copyfileobj(held, handle)
                path.unlink()
            else:
                os.replace(path, final)
        self._tentative_points = 0

    def close(self) -> None:
        """Write what is buffered and the bins' boxes; tentative points still pending are
        kept."""
        self.commit_tentative()
        if self._boxes is None:
            return
        rows = [[c, r, *box] for (c, r), box in sorted(self._boxes.items())]
        temp = self.folder / f".{_BOXES}.tmp"
        temp.write_text(json.dumps(rows))
        os.replace(temp, self.folder / _BOXES)

"""Ground classification of many LAS/LAZ files in tiles with a buffer (``tin ground``).

:func:`classify_tiled` is what ``tin ground FOLDER OUTPUT`` does, in the manner of
LAStools' ``lasground -buffered`` on tiles, with memory bounded by a tile:

1. **survey** the headers (one CRS, the global bounds);
2. **stream** every point once into two :class:`~tin.tiling.store.PointStore` of the same
   bins: ``(x, y, z)`` and ``(x, y, code)``, the code naming the point (file, row) and
   whether it keeps its class (noise 7/18 and water 9, unless ``reclassify``);
3. **parameters** once for the whole survey, not per tile (a tile with its own spacing
   or angle would classify its border differently from its neighbour): each tile's core
   gives its occupied cells and the lowest point of each seed cell; from these the mean
   spacing (the rule of :func:`tin.ground.ptd.estimate_spacing`) and the default
   ``max_angle`` (10 degrees plus the 90th percentile of the slopes of the TIN of the
   lowest points of the seed cells, at most 40, as in memory);
4. **classify** each tile (core plus buffer) with :func:`tin.ground.classify` and those
   parameters; a point's class is the one of the tile whose core holds it (cores are
   half-open squares, so every point has exactly one);
5. **write** each input again (chunk by chunk, every byte of every point record kept but
   the class), to a temporary name; all are renamed into place once all are written.

Grids line up with the global run's: the seed cell is rounded up to a whole number of
``8 spacing`` cells and each tile gets an excluded anchor point on the global lattice at
the lower left of its buffered box (at the global minimum for the tiles on the outer
edge), so that every grid of the method (seed cells, thinning, outlier tests) is the one
a single run over all points builds. Progressive TIN densification is not local in a
provable way (a seed reaches as far as its triangles do), so the buffer is a choice: by
default two seed cells, and the tests measure the agreement with one global run.

Steps 2, 4 and 5 are jobs on :func:`tin.tiling.executors.run_jobs` (serial, tin's
process pool or Dask). The work folder (``.tin-ground-work`` in the output folder, or
``work_dir``) holds the stores and the tiles' results and is removed at the end.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import os
import shutil
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tin._files import output_target
from tin.errors import DegenerateInputError, ReadError
from tin.io.las import open_las
from tin.io.sources import SourceInfo, common_crs, survey
from tin.tiling.executors import run_jobs
from tin.tiling.lock import WorkLock
from tin.tiling.store import PointStore
from tin.units import units_of

__all__ = [
    "BUFFER_CELLS",
    "KEPT_CLASSES",
    "GroundFile",
    "GroundTiled",
    "GroundTiledResult",
    "aligned_cell",
    "classify_tiled",
    "seed_angle",
    "survey_angle",
    "survey_spacing",
]

KEPT_CLASSES = (7, 9, 18)  # low noise, water, high noise: kept unless reclassify
GROUND, UNCLASSIFIED = 2, 1
BUFFER_CELLS = 2.0  # buffer="auto": this many seed cells around each tile
TILE_CELLS = 8  # tile_size="auto": at least this many seed cells along a side
POINTS_PER_TILE = 2**20  # tile_size="auto": about this many points in a tile's core
BINS_PER_TILE = 4  # store bins along a tile's side
CHUNK = 1_000_000  # points a LAS chunk
EDGE = 1e-9  # tile sides: the margin of every box read, beyond the rounding of owner()
_FILE_SHIFT, _ROW_BITS = 34, 33  # code = file << 34 | row << 1 | kept (exact in float64)
MAX_FILES = 1 << (53 - _FILE_SHIFT)


@dataclass(frozen=True)
class GroundTiled:
    """The settings of a tiled ground run; lengths in CRS units (``tile_size``,
    ``buffer``), ground parameters as :func:`tin.ground.classify` takes them (metres)."""

    inputs: tuple[Path, ...]
    outputs: tuple[Path, ...]
    params: dict[str, Any] = field(default_factory=dict)
    reclassify: bool = False
    tile_size: float | str = "auto"
    buffer: float | str = "auto"
    crs: Any = None
    workers: int | None = None
    executor: str = "local"
    scheduler: str | None = None
    work_dir: Path | None = None
    overwrite: bool = False


@dataclass
class GroundFile:
    """One written file: its points and what they became."""

    source: Path
    output: Path
    points: int
    ground: int
    unclassified: int
    kept: int


@dataclass
class GroundTiledResult:
    """What :func:`classify_tiled` did (lengths in CRS units, the angle in degrees)."""

    files: list[GroundFile]
    tiles: int
    tile_size: float
    buffer: float
    spacing: float
    cell: float
    max_angle: float
    seconds: float
    notes: list[str] = field(default_factory=list)

    @property
    def points(self) -> int:
        return sum(f.points for f in self.files)

    @property
    def ground(self) -> int:
        return sum(f.ground for f in self.files)

    @property
    def unclassified(self) -> int:
        return sum(f.unclassified for f in self.files)

    @property
    def kept(self) -> int:
        return sum(f.kept for f in self.files)


# ---------------------------------------------------------------- the layout
@dataclass(frozen=True)
class _Layout:
    """The tile grid: square tiles of side ``size`` from ``(x0, y0)``, ``cols x rows``."""

    x0: float
    y0: float
    size: float
    cols: int
    rows: int

    def owner(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The tile (``row * cols + col``) whose core holds each point."""
        col = np.clip(np.floor((x - self.x0) / self.size), 0, self.cols - 1).astype(np.int64)
        row = np.clip(np.floor((y - self.y0) / self.size), 0, self.rows - 1).astype(np.int64)
        return row * self.cols + col

    def box(self, tile: int, margin: float = 0.0) -> tuple[float, float, float, float]:
        """The tile's core, grown by ``margin`` tile sides (``EDGE``: a point that
        :meth:`owner` gives the tile lies in it, whatever the rounding)."""
        row, col = divmod(tile, self.cols)
        left, bottom = self.x0 + col * self.size, self.y0 + row * self.size
        m = margin * self.size
        return left - m, bottom - m, left + self.size + m, bottom + self.size + m


@dataclass(frozen=True)
class _Stores:
    xyz: PointStore
    code: PointStore

    def read(self, box: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        """The points in the closed box and their codes (int64), by code."""
        xyz = self.xyz.read_box(*box)
        coded = self.code.read_box(*box)
        if not np.array_equal(xyz[:, :2], coded[:, :2]):  # both stores bin the same rows
            raise RuntimeError("the point store and its codes disagree (a damaged work folder)")
        code = coded[:, 2].astype(np.int64)
        # in the order of the inputs (file, then row): the classifier breaks ties (equal
        # heights) by order, so a tile sees its points in the order one run over the
        # concatenated inputs would
        order = np.argsort(code, kind="stable")
        return xyz[order], code[order]


def _file_of(code: np.ndarray) -> np.ndarray:
    return code >> _FILE_SHIFT


def _row_of(code: np.ndarray) -> np.ndarray:
    return (code >> 1) & ((1 << _ROW_BITS) - 1)


# ---------------------------------------------------------------- 2. stream
@dataclass(frozen=True)
class _StreamJob:
    key: str
    part: int
    path: Path
    stores: _Stores
    reclassify: bool

    def describe(self) -> str:
        return f"reading {self.path}"


@dataclass(frozen=True)
class _Streamed:
    points: int
    kept: int


def _stream(job: _StreamJob) -> _Streamed:
    """Append one file's points to both stores (part = the file's index)."""
    start = kept_total = 0
    with (
        open_las(job.path) as reader,
        job.stores.xyz.writer(job.part, buffer_bytes=16 << 20) as wa,
        job.stores.code.writer(job.part, buffer_bytes=16 << 20) as wb,
    ):
        expected = int(reader.header.point_count)
        if expected >= 1 << _ROW_BITS:
            raise ReadError(job.path, f"{expected:,} points: more than one tile run takes")
        for chunk in reader.chunk_iterator(CHUNK):
            n = len(chunk)
            x, y = np.asarray(chunk.x, np.float64), np.asarray(chunk.y, np.float64)
            kept = _kept(np.asarray(chunk.classification), job.reclassify)
            rows = np.arange(start, start + n, dtype=np.int64)
            code = (job.part << _FILE_SHIFT) | (rows << 1) | kept.astype(np.int64)
            wa.append(np.column_stack([x, y, np.asarray(chunk.z, np.float64)]))
            wb.append(np.column_stack([x, y, code.astype(np.float64)]))
            start += n
            kept_total += int(np.count_nonzero(kept))
    if start != expected:
        raise ReadError(job.path, f"the header says {expected:,} points but {start:,} were read")
    return _Streamed(start, kept_total)


def _kept(classes: np.ndarray, reclassify: bool) -> np.ndarray:
    if reclassify:
        return np.zeros(classes.shape, np.bool_)
    return np.isin(classes, KEPT_CLASSES)


# ---------------------------------------------------------------- 3. parameters
@dataclass(frozen=True)
class _SurveyJob:
    """One tile's core: its occupied cells of side ``occupancy`` (for the spacing), or
    the lowest point of each cell of side ``seed_cell`` (for the angle)."""

    key: str
    tile: int
    layout: _Layout
    stores: _Stores
    x0: float
    y0: float
    occupancy: float | None = None
    seed_cell: float | None = None

    def describe(self) -> str:
        return f"tile {self.key}"


@dataclass(frozen=True)
class _Surveyed:
    usable: int
    occupied: int
    seeds: np.ndarray  # (k, 3): the lowest usable point of each seed cell of the core
    seed_keys: np.ndarray  # (k,) int64: those cells
    seed_codes: np.ndarray  # (k,) int64: those points' codes (the first on equal heights)


def _survey_tile(job: _SurveyJob) -> _Surveyed:
    xyz, code = job.stores.read(job.layout.box(job.tile, margin=EDGE))
    mine = job.layout.owner(xyz[:, 0], xyz[:, 1]) == job.tile
    xyz, code = xyz[mine & ((code & 1) == 0)], code[mine & ((code & 1) == 0)]
    occupied, keys, seeds, codes = 0, np.empty(0, np.int64), np.empty((0, 3)), code[:0]
    if xyz.shape[0] and job.occupancy is not None:
        occupied = np.unique(_cell_keys(xyz, job.x0, job.y0, job.occupancy)).size
    if xyz.shape[0] and job.seed_cell is not None:
        keys, pick = lowest_per_cell(xyz, job.x0, job.y0, job.seed_cell)
        seeds, codes = xyz[pick], code[pick]
    return _Surveyed(xyz.shape[0], occupied, seeds, keys, codes)


def _cell_keys(xyz: np.ndarray, x0: float, y0: float, cell: float) -> np.ndarray:
    col = np.floor((xyz[:, 0] - x0) / cell).astype(np.int64)
    row = np.floor((xyz[:, 1] - y0) / cell).astype(np.int64)
    return (row << 31) + col


def lowest_per_cell(
    xyz: np.ndarray, x0: float, y0: float, cell: float
) -> tuple[np.ndarray, np.ndarray]:
    """The cells (keys) that hold points and the row of the lowest point of each (the
    first row of the lowest)."""
    keys = _cell_keys(xyz, x0, y0, cell)
    order = np.lexsort((xyz[:, 2], keys))  # stable: rows in order on equal heights
    first = np.r_[True, keys[order][1:] != keys[order][:-1]]
    pick = order[first]
    return keys[pick], pick


def survey_spacing(surveyed: Sequence[_Surveyed], occupancy: float) -> float:
    """The mean spacing ``sqrt(occupied * c^2 / n)`` over the cells of side ``c =
    occupancy`` (``2 sqrt(area / n)``: ``estimate_spacing``'s rule, summed over the
    tiles, whose sides are whole numbers of cells, so no cell is counted twice)."""
    n = sum(s.usable for s in surveyed)
    if n < 3:
        raise DegenerateInputError(f"ground classification needs at least 3 points, got {n}")
    spacing = math.sqrt(sum(s.occupied for s in surveyed) * occupancy**2 / n)
    if not spacing > 0.0:
        raise DegenerateInputError("ground: the points have no extent in x or y")
    return spacing


def aligned_cell(seed_cell: float, spacing: float) -> float:
    """``max(seed_cell, 4 spacing)`` (the in-memory rule) rounded up to a whole number of
    ``8 spacing`` cells, so that the thinning (``2 s``), isolation (``4 s``) and
    low-outlier (``8 s``) grids of every tile line up with the global ones."""
    cell = max(seed_cell, 4.0 * spacing)
    return 8.0 * spacing * math.ceil(cell / (8.0 * spacing) - 1e-9)


def survey_angle(surveyed: Sequence[_Surveyed]) -> float:
    """:func:`seed_angle` of the lowest point of each seed cell over all tiles."""
    keys = np.concatenate([s.seed_keys for s in surveyed])
    seeds = np.concatenate([s.seeds for s in surveyed])
    codes = np.concatenate([s.seed_codes for s in surveyed])
    # a cell across tiles: its lowest point, the first in the inputs' order on equal
    # heights (the one a run over the concatenated inputs picks), whatever the tiles
    order = np.lexsort((codes, seeds[:, 2], keys))
    first = np.r_[True, keys[order][1:] != keys[order][:-1]] if keys.size else order
    return seed_angle(seeds[order[first]])


def seed_angle(seeds: np.ndarray) -> float:
    """10 degrees plus the area-weighted 90th percentile of the facet slopes of the
    Delaunay TIN of ``seeds`` (n, 3), at most 40 degrees."""
    from tin.delaunay import triangulate

    if seeds.shape[0] < 3 or np.ptp(seeds[:, 0]) == 0.0 or np.ptp(seeds[:, 1]) == 0.0:
        return 10.0
    try:
        tri = triangulate(seeds[:, :2])
    except DegenerateInputError:  # collinear seeds
        return 10.0
    t = np.asarray(tri.triangles)
    p0, p1, p2 = seeds[t[:, 0]], seeds[t[:, 1]], seeds[t[:, 2]]
    normal = np.cross(p1 - p0, p2 - p0)
    area = 0.5 * np.abs(normal[:, 2])
    ok = area > 0.0
    if not ok.any():
        return 10.0
    grad = np.hypot(normal[ok, 0], normal[ok, 1]) / np.abs(normal[ok, 2])
    order = np.argsort(grad)
    weights = np.cumsum(area[ok][order])
    p90 = grad[order][min(int(np.searchsorted(weights, 0.9 * weights[-1])), grad.size - 1)]
    return float(min(10.0 + math.degrees(math.atan(p90)), 40.0))


# ---------------------------------------------------------------- 4. classify
@dataclass(frozen=True)
class _TileJob:
    key: str
    tile: int
    layout: _Layout
    stores: _Stores
    buffer: float
    x0: float
    y0: float
    cell: float  # CRS units
    spacing: float  # CRS units
    max_angle: float
    metres_per_unit: float
    params: dict[str, Any]
    out: Path

    def describe(self) -> str:
        left, bottom, right, top = self.layout.box(self.tile)
        return f"tile {self.key} (x {left:.6g}-{right:.6g}, y {bottom:.6g}-{top:.6g})"


@dataclass(frozen=True)
class _TileDone:
    core: dict[int, int]  # file index -> core points of the tile in that file
    ground: int
    points: int  # core + buffer
    note: str | None


def anchor(left: float, bottom: float, x0: float, y0: float, cell: float) -> tuple[float, float]:
    """The lattice point (``x0 + i cell``, ``y0 + j cell``, ``i, j >= 0``) at or below
    ``(left, bottom)``: where the global run's grids start, seen from a tile."""
    i = max(math.floor((left - x0) / cell), 0)
    j = max(math.floor((bottom - y0) / cell), 0)
    return x0 + i * cell, y0 + j * cell


def _classify_tile(job: _TileJob) -> _TileDone:
    from tin.ground import classify

    left, bottom, right, top = job.layout.box(job.tile)
    b = job.buffer + EDGE * job.layout.size
    xyz, code = job.stores.read((left - b, bottom - b, right + b, top + b))
    mine = job.layout.owner(xyz[:, 0], xyz[:, 1]) == job.tile
    kept = (code & 1).astype(np.bool_)
    ax, ay = anchor(left - b, bottom - b, job.x0, job.y0, job.cell)
    ax, ay = min(ax, float(xyz[:, 0].min())), min(ay, float(xyz[:, 1].min()))
    points = np.vstack([xyz, [[ax, ay, float(xyz[:, 2].min())]]])
    exclude = np.append(kept, True)
    note = None
    try:
        ground = classify(
            points,
            exclude=exclude,
            metres_per_unit=job.metres_per_unit,
            **{
                **job.params,
                "spacing": job.spacing * job.metres_per_unit,
                "cell": job.cell * job.metres_per_unit,
                "max_angle": job.max_angle,
            },
        ).ground[:-1]
    except DegenerateInputError as exc:
        ground = np.zeros(xyz.shape[0], np.bool_)
        note = f"{job.describe()}: {exc}; its points are unclassified"
    picked = code[mine & ground]
    final = job.out / f"{job.key}.npy"
    temp = final.with_name(f".{final.name}.{os.getpid()}.part")
    with open(temp, "wb") as fh:
        np.save(fh, picked)
    os.replace(temp, final)
    files, counts = np.unique(_file_of(code[mine]), return_counts=True)
    core = {int(f): int(c) for f, c in zip(files, counts, strict=True)}
    return _TileDone(core, int(picked.size), int(xyz.shape[0]), note)


# ---------------------------------------------------------------- 5. write
@dataclass(frozen=True)
class _WriteJob:
    key: str
    part: int
    source: Path
    temp: Path
    compress: bool
    reclassify: bool
    tile_results: tuple[Path, ...]

    def describe(self) -> str:
        return f"writing {self.source}"


@dataclass(frozen=True)
class _Written:
    points: int
    ground: int
    unclassified: int
    kept: int


def _write_file(job: _WriteJob) -> _Written:
    """Copy ``source`` to ``temp`` chunk by chunk with the new classes."""
    import laspy
    from laspy.vlrs.vlrlist import VLRList

    with open_las(job.source) as reader:
        n = int(reader.header.point_count)
        ground = np.zeros(n, np.bool_)
        for path in job.tile_results:
            code = np.load(path)
            ground[_row_of(code[_file_of(code) == job.part])] = True
        header = copy.deepcopy(reader.header)
        evlrs = list(header.evlrs or [])
        counts = np.zeros(3, np.int64)  # ground, unclassified, kept
        start = 0
        try:
            with laspy.open(job.temp, mode="w", header=header, do_compress=job.compress) as out:
                for chunk in reader.chunk_iterator(CHUNK):
                    m = len(chunk)
                    old = np.asarray(chunk.classification)
                    new = np.where(ground[start : start + m], GROUND, UNCLASSIFIED)
                    keep = _kept(old, job.reclassify)
                    new = np.where(keep, old, new).astype(old.dtype)
                    chunk.classification = new
                    out.write_points(chunk)
                    counts += [
                        np.count_nonzero(new[~keep] == GROUND),
                        np.count_nonzero(new[~keep] == UNCLASSIFIED),
                        np.count_nonzero(keep),
                    ]
                    start += m
                if evlrs:
                    out.write_evlrs(VLRList(evlrs))
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                job.temp.unlink()
            raise
    return _Written(start, int(counts[0]), int(counts[1]), int(counts[2]))


# ---------------------------------------------------------------- the run
def _tile_size(value: float | str, infos: Sequence[SourceInfo], area: float, cell: float) -> float:
    if value == "auto":
        n = max(sum(i.point_count for i in infos), 1)
        side = math.sqrt(area * POINTS_PER_TILE / n)
        return max(side, TILE_CELLS * cell)
    size = float(value)
    if not (size > 0 and math.isfinite(size)):
        raise ValueError(f"tile_size must be a positive length or 'auto', got {value!r}")
    return size


def _tiles_with_points(store: PointStore, layout: _Layout) -> list[int]:
    """The tiles whose core holds a stored point (bins never straddle two tiles)."""
    held = np.array([(c, r) for c, r, _ in store.bins()], np.float64).reshape(-1, 2)
    centres = (held + 0.5) * store.bin_size
    owner = layout.owner(centres[:, 0] + store.x0, centres[:, 1] + store.y0)
    return sorted(int(t) for t in np.unique(owner))


def classify_tiled(
    run: GroundTiled,
    *,
    progress: Callable[[str], Callable[[int, int], None] | None] | None = None,
) -> GroundTiledResult:
    """Classify the ground of every input and write each to its output (see the module
    docstring). ``progress(description)`` gives a ``(done, total)`` callback per step.
    Raises ``ValueError`` for a wrong setting, :class:`~tin.errors.ReadError` for an
    unreadable input, :class:`~tin.errors.PipelineError` when a job fails; no output is
    touched unless all were written."""
    from tin.ground import check_parameters

    started = time.perf_counter()
    if len(run.inputs) != len(run.outputs) or not run.inputs:
        raise ValueError("classify_tiled needs one output per input")
    if len(run.inputs) > MAX_FILES:
        raise ValueError(f"at most {MAX_FILES:,} input files in one run")
    checked = check_parameters(dict(run.params))
    buffer_value = run.buffer
    if buffer_value != "auto" and not (
        isinstance(buffer_value, int | float) and buffer_value >= 0 and math.isfinite(buffer_value)
    ):
        raise ValueError(f"buffer must be a length >= 0 or 'auto', got {buffer_value!r}")
    for out in run.outputs:
        output_target(out, overwrite=run.overwrite)
    infos = survey(run.inputs, run.crs)
    crs = common_crs(infos)
    factor = units_of(crs).horizontal_factor
    u = float(factor) if factor else 1.0
    x0 = min(i.bounds[0] for i in infos)
    y0 = min(i.bounds[1] for i in infos)
    x1 = max(i.bounds[3] for i in infos)
    y1 = max(i.bounds[4] for i in infos)
    area = max((x1 - x0) * (y1 - y0), 1e-12)
    seed_cell = float(checked["cell"]) / u  # type: ignore[arg-type]
    occupancy = 2.0 * math.sqrt(area / max(sum(i.point_count for i in infos), 1))
    size = _tile_size(run.tile_size, infos, area, seed_cell)
    size = occupancy * math.ceil(size / occupancy - 1e-9)  # no occupancy cell in two tiles
    layout = _Layout(
        x0, y0, size, max(math.ceil((x1 - x0) / size), 1), max(math.ceil((y1 - y0) / size), 1)
    )
    work = Path(run.work_dir or run.outputs[0].parent) / ".tin-ground-work"
    lock = WorkLock.acquire(work)
    temps: list[Path] = []
    options: dict[str, Any] = {
        "executor": run.executor,
        "workers": run.workers,
        "scheduler": run.scheduler,
    }

    def bar(name: str) -> Callable[[int, int], None] | None:
        return progress(name) if progress is not None else None

    try:
        bin_size = size / BINS_PER_TILE
        stores = _Stores(
            PointStore(work / "xyz", x0, y0, bin_size), PointStore(work / "code", x0, y0, bin_size)
        )
        for store in (stores.xyz, stores.code):
            shutil.rmtree(store.root, ignore_errors=True)
        streams = [
            _StreamJob(f"file{k}", k, info.path, stores, run.reclassify)
            for k, info in enumerate(infos)
        ]
        run_jobs(_stream, streams, progress=bar("reading"), **options)
        stores.xyz.finalize()
        stores.code.finalize()
        tiles = _tiles_with_points(stores.xyz, layout)
        base = [_SurveyJob(f"t{t}", t, layout, stores, x0, y0) for t in tiles]
        if checked["spacing"] is None:
            jobs1 = [dataclasses.replace(j, occupancy=occupancy) for j in base]
            found = run_jobs(_survey_tile, jobs1, progress=bar("surveying"), **options).results
            spacing = survey_spacing(list(found.values()), occupancy)
        else:
            spacing = float(checked["spacing"]) / u
        cell = aligned_cell(seed_cell, spacing)
        max_angle = checked["max_angle"]
        if max_angle is None:
            jobs2 = [dataclasses.replace(j, seed_cell=cell) for j in base]
            found = run_jobs(_survey_tile, jobs2, progress=bar("seeding"), **options).results
            max_angle = survey_angle(list(found.values()))
        buffer = BUFFER_CELLS * cell if buffer_value == "auto" else float(buffer_value)
        given = {k: v for k, v in run.params.items() if v is not None}
        out_dir = work / "tiles"
        out_dir.mkdir(parents=True, exist_ok=True)
        jobs = [
            _TileJob(
                f"t{t}",
                t,
                layout,
                stores,
                buffer,
                x0,
                y0,
                cell,
                spacing,
                max_angle,
                u,
                given,
                out_dir,
            )  # fmt: skip
            for t in tiles
        ]
        done = run_jobs(_classify_tile, jobs, progress=bar("classifying"), **options).results
        notes = [d.note for d in done.values() if d.note]
        for k, info in enumerate(infos):
            held = sum(d.core.get(k, 0) for d in done.values())
            if held != info.point_count:
                raise RuntimeError(
                    f"{info.path}: {info.point_count:,} points but the tiles hold {held:,}"
                )
        writes = []
        for k, (info, dst) in enumerate(zip(infos, run.outputs, strict=True)):
            target = output_target(dst, overwrite=run.overwrite)
            temp = target.with_name(f".{target.name}.{uuid.uuid4().hex[:12]}.tmp{target.suffix}")
            temps.append(temp)
            results = tuple(out_dir / f"t{t}.npy" for t in tiles if done[f"t{t}"].core.get(k))
            writes.append(
                _WriteJob(
                    f"file{k}",
                    k,
                    info.path,
                    temp,
                    target.suffix.lower() == ".laz",
                    run.reclassify,
                    results,
                )  # fmt: skip
            )
        written = run_jobs(_write_file, writes, progress=bar("writing"), **options).results
        for temp, dst in zip(temps, run.outputs, strict=True):
            os.replace(temp, output_target(dst, overwrite=True))
        temps = []
    finally:
        for temp in temps:
            with contextlib.suppress(FileNotFoundError):
                temp.unlink()
        lock.release()
        shutil.rmtree(work, ignore_errors=True)
    files = [
        GroundFile(info.path, dst, w.points, w.ground, w.unclassified, w.kept)
        for info, dst, w in zip(
            infos, run.outputs, (written[f"file{k}"] for k in range(len(infos))), strict=True
        )
    ]
    return GroundTiledResult(
        files, len(tiles), size, buffer, spacing, cell, max_angle,
        time.perf_counter() - started, notes,
    )  # fmt: skip

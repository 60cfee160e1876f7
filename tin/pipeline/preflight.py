"""Checks of a validated pipeline against this machine, before any point is read.

:func:`preflight` reads no point. It reads LAS headers (:func:`tin.io.sources.survey`)
and raster metadata for the extent and the number of points, asks the file systems for
their free space (:func:`shutil.disk_usage`), creates and removes a probe folder where a
tiled run keeps its work, and opens a TCP connection to a Dask scheduler. It raises one
:class:`~tin.errors.ConfigError` holding every problem:

* a raster whose uncompressed cells, with what a tiled run keeps on the same file
  system (its store: 24 bytes a point; its tiles' cells: 8 bytes a cell and band), do
  not fit in the free space; the message gives the cells, the bytes, the free space
  and the finest resolution that fits;
* a work folder that cannot be created or written;
* a scheduler address where nothing answers within :data:`CONNECT_TIMEOUT` seconds;

and returns the estimates (what ``--dry-run`` prints) and warnings: a raster of more
than :data:`CELLS_PER_POINT` cells per input point. The size of a raster is the
uncompressed size of its cells (rows x columns x bytes of the sample type): deflate
usually makes the file smaller, by how much tin cannot know before writing it. A
reader that gives no extent before reading (read.text, or any reader with
``crs_out``) gets its estimate when the grid is known (:func:`check_raster_space`).
"""

from __future__ import annotations

import math
import os
import shutil
import socket
import tempfile
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tin._checks import format_bytes
from tin.errors import ConfigError, Problem, ReadError
from tin.pipeline.model import Pipeline, Stage

__all__ = [
    "CELLS_PER_POINT",
    "CONNECT_TIMEOUT",
    "Preflight",
    "RasterEstimate",
    "check_raster_space",
    "preflight",
    "work_folder",
]

CELLS_PER_POINT = 1e4
"""More cells than this per input point is warned about: the resolution is far finer
than the points (a DEM of 10**4 cells per point interpolates one facet over 100 x 100
cells)."""

CONNECT_TIMEOUT = 5.0
"""Seconds a Dask scheduler has to accept a TCP connection (dask's own default is 30)."""

_STORE_BYTES_PER_POINT = 24  # a tiled run's store: x, y, z as float64 (tin.tiling.store)
_TILE_BYTES_PER_CELL = 8  # a tile keeps each band's cells as float64 until the mosaic


@dataclass(frozen=True)
class _Extent:
    """What the headers say before reading: the XY box (CRS units) and the points."""

    left: float
    bottom: float
    right: float
    top: float
    points: int | None


@dataclass(frozen=True)
class RasterEstimate:
    """The grid a raster writer will write, estimated before reading: ``rows`` x
    ``cols`` cells of ``itemsize`` bytes, over ``points`` input points (None: not
    known before reading)."""

    stage: Stage
    rows: int
    cols: int
    itemsize: int
    points: int | None
    cells_at: Callable[[float], float]  # cells at another resolution (same extent)

    @property
    def cells(self) -> int:
        return self.rows * self.cols

    @property
    def nbytes(self) -> int:
        return self.cells * self.itemsize

    @property
    def resolution(self) -> float:
        return float(self.stage.options["resolution"])


@dataclass
class Preflight:
    """What :func:`preflight` found: ``lines`` for ``--dry-run``, ``warnings`` (one
    :class:`~tin.errors.Problem` each) and the numbers of the stages whose raster was
    estimated (the others are checked once their grid is known)."""

    lines: list[str] = field(default_factory=list)
    warnings: list[Problem] = field(default_factory=list)
    estimated: set[int] = field(default_factory=set)


@dataclass(frozen=True)
class _Grid:
    """Bytes that grow with a raster's cells: ``per_cell`` bytes for each cell of
    ``estimate``'s grid, for ``what`` (a file, the tiles' cells), cells of ``sample``."""

    estimate: RasterEstimate
    per_cell: int
    what: str
    sample: str

    def describe(self) -> str:
        e = self.estimate
        return (
            f"{self.what}: {e.cols:,} x {e.rows:,} cells of {self.sample}, "
            f"{format_bytes(self.nbytes())} uncompressed"
        )

    def nbytes(self, scale: float = 1.0) -> float:
        """The bytes with the resolution multiplied by ``scale``."""
        e = self.estimate
        cells = e.cells if scale == 1.0 else e.cells_at(e.resolution * scale)
        return self.per_cell * cells


@dataclass
class _Need:
    """What a run puts on one file system: ``fixed`` bytes (described by ``fixed_what``)
    and the bytes of ``grids``."""

    where: Path
    fixed: int = 0
    fixed_what: list[str] = field(default_factory=list)
    grids: list[_Grid] = field(default_factory=list)

    def total(self, scale: float = 1.0) -> float:
        """Bytes with every raster's resolution multiplied by ``scale``."""
        return self.fixed + sum(g.nbytes(scale) for g in self.grids)


class _Checks:
    def __init__(self, source: str) -> None:
        self.source = source
        self.problems: list[Problem] = []
        self.report = Preflight()

    def add(self, stage: str | None, key: str | None, message: str) -> None:
        self.problems.append(Problem(self.source, stage, key, message))

    def warn(self, stage: str | None, key: str | None, message: str) -> None:
        self.report.warnings.append(Problem(self.source, stage, key, message))


def preflight(pipeline: Pipeline) -> Preflight:
    """Check ``pipeline`` against this machine (see the module's docstring); raises
    :class:`~tin.errors.ConfigError` with every problem found. Reads no point."""
    checks = _Checks(pipeline.source)
    work_ok = True
    if pipeline.tiled:
        _check_scheduler(checks, pipeline)
        work_ok = _check_work_folder(checks, pipeline)
    _check_degrees(checks, pipeline)
    _check_space(checks, pipeline, work_ok=work_ok)
    if checks.problems:
        raise ConfigError(checks.problems)
    return checks.report


def _check_degrees(checks: _Checks, pipeline: Pipeline) -> None:
    """A geographic CRS (given with ``crs`` or in the file) on coordinates that cannot be
    degrees, such as a projected survey given ``crs = "EPSG:4326"``: a latitude beyond
    ±90 or a longitude beyond ±360. From the headers; the first such file is named."""
    reader = next((s for s in pipeline.stages if s.category == "read"), None)
    if reader is None or reader.type not in ("read.las", "read.raster"):
        return
    try:
        with warnings.catch_warnings():  # the run itself says what the headers lack
            warnings.simplefilter("ignore")
            boxes = _header_boxes(reader)
    except (ReadError, OSError, ValueError):
        return  # the run reports an unreadable input as it always has
    for path, crs, (left, bottom, right, top) in boxes:
        horizontal = crs
        if crs is not None and crs.is_compound:
            horizontal = next((c for c in crs.sub_crs_list if not c.is_vertical), crs)
        if horizontal is None or not horizontal.is_geographic:
            continue
        if -360.0 <= left <= right <= 360.0 and -90.0 <= bottom <= top <= 90.0:
            continue
        given = reader.options.get("crs") is not None
        checks.add(
            reader.label,
            "crs" if given else "path",
            f"{path}: x {left:,.2f} .. {right:,.2f}, y {bottom:,.2f} .. {top:,.2f} cannot be "
            f"degrees of {crs.name} (latitudes lie within ±90, longitudes within ±360): "
            + (
                "give the points' own CRS"
                if given
                else "the file's CRS is wrong; assign the right one with crs (--crs)"
            ),
        )
        return


def _header_boxes(reader: Stage) -> list[tuple[Path, Any, tuple[float, float, float, float]]]:
    """``(file, CRS, (left, bottom, right, top))`` of each input of ``reader`` with points,
    from the headers, with the CRS the ``crs`` option assigns."""
    from tin.crs import as_crs

    if reader.type == "read.las":
        from tin.io.sources import expand_inputs, survey

        infos = survey(expand_inputs(reader.options["path"]), crs=reader.options.get("crs"))
        return [
            (i.path, i.crs, (i.bounds[0], i.bounds[1], i.bounds[3], i.bounds[4]))
            for i in infos
            if i.point_count > 0
        ]
    import rasterio

    path = reader.options["path"]
    with rasterio.open(path) as src:
        given = reader.options.get("crs")
        crs = as_crs(given) if given is not None else as_crs(src.crs.to_wkt()) if src.crs else None
        b = src.bounds
        return [(Path(path), crs, (b.left, b.bottom, b.right, b.top))]


def check_raster_space(
    stage: Stage, source: str, rows: int, cols: int, points: int | None, *, warn: bool
) -> None:
    """Before a raster writer writes its ``rows`` x ``cols`` grid (known once the
    points are read): ConfigError when its cells do not fit in the free space of its
    folder's file system; with ``warn``, a :class:`~tin.errors.ConfigWarning` when there
    are more than :data:`CELLS_PER_POINT` cells per point."""
    from tin.errors import ConfigWarning

    checks = _Checks(source)
    estimate = _estimate(stage, rows, cols, points, lambda res: (rows * cols) * _ratio(stage, res))
    need = _Need(Path(stage.options["path"]).parent)
    need.grids.append(_output_grid(estimate))
    _refuse_if_full(checks, need, _free_space(need.where))
    if warn:
        _warn_sparse(checks, estimate)
    for problem in checks.report.warnings:
        warnings.warn(ConfigWarning(problem), stacklevel=2)
    if checks.problems:
        raise ConfigError(checks.problems)


def _ratio(stage: Stage, res: float) -> float:
    """Cells at ``res`` per cell at the stage's resolution (a fixed extent)."""
    return (float(stage.options["resolution"]) / res) ** 2


# ---------------------------------------------------------------------------- scheduler
def _check_scheduler(checks: _Checks, pipeline: Pipeline) -> None:
    """Something must answer at an external scheduler's address (tcp:// or tls://)."""
    settings = pipeline.settings
    address = settings.get("scheduler")
    if settings.get("executor") != "dask" or not isinstance(address, str):
        return
    scheme, _, rest = address.partition("://")
    if scheme not in ("tcp", "tls"):
        return  # inproc:// lives in this process; validation checked the form
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    try:
        with socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT):
            pass
    except TimeoutError:
        why = f"no answer within {CONNECT_TIMEOUT:g} s"
    except OSError as exc:
        why = exc.strerror or str(exc)
    else:
        return
    checks.add(
        "[pipeline]",
        "scheduler",
        f"no Dask scheduler answers at {address} ({why}); start it (dask scheduler) or "
        "leave the scheduler out for a local cluster",
    )


# ---------------------------------------------------------------------------- work folder
def work_folder(pipeline: Pipeline) -> tuple[Path | None, bool]:
    """Where a tiled run keeps its store, tiles and manifest, and whether ``work_dir``
    chose it: ``work_dir`` (relative to output_dir), else ``.<name>.tin-work`` beside the
    first write.raster's output (as :mod:`tin.tiling.run` names it)."""
    given = pipeline.settings.get("work_dir")
    if given is not None:
        return pipeline.output_dir / given, True
    rasters = [s for s in pipeline.stages if s.type == "write.raster"]
    meshes = [s for s in pipeline.stages if s.type == "write.mesh"]
    if rasters:
        first = Path(rasters[0].options["path"])
    elif meshes:
        pattern = Path(meshes[0].options["path"])
        first = pattern.parent / pattern.name.replace("{tile}", "tiles")
    else:
        return None, False
    return first.parent / f".{first.name}.tin-work", False


def _check_work_folder(checks: _Checks, pipeline: Pipeline) -> bool:
    """Whether the work folder can be made and written (a problem if not)."""
    folder, given = work_folder(pipeline)
    if folder is None:
        return True
    problem = _folder_problem(folder)
    if problem is None:
        return True
    if given:
        checks.add("[pipeline]", "work_dir", f"{folder}: {problem}")
    else:
        checks.add(
            "[pipeline]",
            "work_dir",
            f"the work folder of the tiled run, {folder}: {problem}; set work_dir "
            "(--work-dir) to a folder that can be written",
        )
    return False


def _folder_problem(folder: Path) -> str | None:
    """Why ``folder`` cannot be made or written, or None: a probe folder is created in
    it (or in its nearest existing parent) and removed, which also tells the truth for
    root, read-only mounts and /proc, where permission bits do not."""
    existing = folder
    while not os.path.lexists(existing) and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        return f"cannot be created: {existing} is not a folder"
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".tin-probe-", dir=existing))
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        if existing == folder:
            return f"cannot be written ({reason})"
        return f"cannot be created in {existing} ({reason})"
    return None


# ---------------------------------------------------------------------------- space
def _check_space(checks: _Checks, pipeline: Pipeline, *, work_ok: bool = True) -> None:
    rasters = [s for s in pipeline.stages if s.type in ("write.raster", "write.png")]
    if not rasters:
        return
    extent = _input_extent(pipeline)
    estimates: dict[int, RasterEstimate] = {}
    for stage in rasters:
        _warn_bounds_apart(checks, stage, extent)
        estimate = _estimate_from(stage, extent)
        if estimate is None:
            checks.report.lines.append(
                f"estimate: {stage.label}: the grid is known once the points are read"
            )
            continue
        estimates[stage.number] = estimate
        checks.report.estimated.add(stage.number)
        _warn_sparse(checks, estimate)
    needs = _needs(pipeline, estimates, extent, work=work_ok)
    for need in needs:
        _refuse_if_full(checks, need, _free_space(need.where), lines=checks.report.lines)


def _warn_bounds_apart(checks: _Checks, stage: Stage, extent: _Extent | None) -> None:
    """A warning when a raster's ``bounds`` miss the points' box: every cell would be
    nodata (``--bounds`` in the CRS units of another survey, or in the wrong order)."""
    bounds = stage.options.get("bounds")
    if bounds is None or extent is None:
        return
    left, bottom, right, top = (float(v) for v in bounds)
    apart_x = left > extent.right or right < extent.left
    if not (apart_x or bottom > extent.top or top < extent.bottom):
        return
    checks.warn(
        stage.label,
        "bounds",
        f"[{left:,.2f}, {bottom:,.2f}, {right:,.2f}, {top:,.2f}] do not overlap the points "
        f"(x {extent.left:,.2f} .. {extent.right:,.2f}, y {extent.bottom:,.2f} .. "
        f"{extent.top:,.2f}): every cell will be nodata",
    )


def _needs(
    pipeline: Pipeline,
    estimates: dict[int, RasterEstimate],
    extent: _Extent | None,
    *,
    work: bool = True,
) -> list[_Need]:
    """The bytes the run puts on each file system (by the folder each goes to); with
    ``work`` false, not those of a tiled run's work folder (which has a problem)."""
    by_device: dict[Any, _Need] = {}

    def need_at(folder: Path) -> _Need:
        key = _device(folder)
        return by_device.setdefault(key, _Need(folder))

    pngs = 0
    for stage in pipeline.stages:
        estimate = estimates.get(stage.number)
        if estimate is None:
            continue
        if stage.type == "write.raster":
            need_at(Path(stage.options["path"]).parent).grids.append(_output_grid(estimate))
        elif pipeline.tiled:  # write.png: drawn from two float32 mosaics in output_dir
            pngs += 1
            what = f"{stage.label}: the hillshade and slope mosaics it is drawn from"
            need_at(pipeline.output_dir).grids.append(_Grid(estimate, 2 * 4, what, "2 x float32"))
    folder, _ = work_folder(pipeline)
    if pipeline.tiled and work and folder is not None and estimates:
        first = next(iter(estimates.values()))
        need = need_at(folder)
        bands = sum(s.type == "write.raster" for s in pipeline.stages) + 2 * pngs
        sample = "float64" if bands == 1 else f"{bands} x float64"
        what = f"the tiles' cells in {folder.name}"
        need.grids.append(_Grid(first, _TILE_BYTES_PER_CELL * bands, what, sample))
        if extent is not None and extent.points is not None:
            need.fixed += _STORE_BYTES_PER_POINT * extent.points
            need.fixed_what.append(
                f"{format_bytes(_STORE_BYTES_PER_POINT * extent.points)} for "
                f"{extent.points:,} points in the store of {folder}"
            )
    return list(by_device.values())


def _output_grid(estimate: RasterEstimate) -> _Grid:
    stage = estimate.stage
    dtype = stage.options.get("dtype") or "float32"
    what = f"{stage.label} {Path(stage.options['path']).name}"
    return _Grid(estimate, estimate.itemsize, what, dtype)


def _device(folder: Path) -> Any:
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    try:
        return os.stat(existing).st_dev
    except OSError:
        return str(existing)


def _free_space(folder: Path) -> tuple[int, Path] | None:
    """Free bytes of the file system of ``folder`` (or of its nearest existing parent)."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    try:
        return shutil.disk_usage(existing).free, existing
    except OSError:
        return None


def _refuse_if_full(
    checks: _Checks,
    need: _Need,
    free: tuple[int, Path] | None,
    lines: list[str] | None = None,
) -> None:
    if not need.grids:
        return
    total = need.total()
    if lines is not None:
        lines.extend(f"estimate: {grid.describe()}" for grid in need.grids)
        lines.extend(f"estimate: {what}" for what in need.fixed_what)
        if free is not None:
            lines.append(
                f"free space: {format_bytes(free[0])} on the file system of {free[1]} "
                f"(the run needs up to {format_bytes(total)} there)"
            )
    if free is None or total <= free[0]:
        return
    first = need.grids[0].estimate
    parts = [f"{g.what}: {format_bytes(g.nbytes())}" for g in need.grids] + need.fixed_what
    numbers = (
        f"{first.cols:,} x {first.rows:,} = {first.cells:.3g} cells of "
        f"{need.grids[0].sample} need {format_bytes(total)} uncompressed"
        + (f" ({'; '.join(parts)})" if len(parts) > 1 else "")
        + f" but {format_bytes(free[0])} is free on the file system of {free[1]}"
    )
    scale = _fitting_scale(need, free[0])
    if scale is None:
        advice = "no resolution fits: free some space or write to another disk"
    else:
        finest = _round_up(first.resolution * scale)
        advice = f"the finest resolution that fits is about {finest:g}"
    checks.add(first.stage.label, "resolution", f"{numbers}; {advice}")


def _fitting_scale(need: _Need, free: int) -> float | None:
    """The smallest factor of the resolutions that makes ``need`` fit in ``free`` bytes
    (to 0.1 %), or None when the fixed bytes alone do not fit."""
    if need.fixed >= free:
        return None
    low, high = 1.0, 2.0
    while need.total(high) > free:
        low, high = high, high * 2.0
        if high > 1e12:
            return None
    while high / low > 1.001:
        mid = math.sqrt(low * high)
        low, high = (mid, high) if need.total(mid) > free else (low, mid)
    return high


def _round_up(value: float) -> float:
    """``value`` rounded up to 3 significant digits."""
    step = 10.0 ** (math.floor(math.log10(value)) - 2)
    return math.ceil(value / step - 1e-9) * step


def _warn_sparse(checks: _Checks, estimate: RasterEstimate) -> None:
    points = estimate.points
    if not points or estimate.cells <= CELLS_PER_POINT * points:
        return
    res = estimate.resolution
    area = estimate.cells * res * res
    checks.warn(
        estimate.stage.label,
        "resolution",
        f"{res:g} makes {estimate.cells:.3g} cells for {points:,} input points "
        f"({estimate.cells / points:.3g} cells per point): far finer than the points "
        f"(mean spacing about {math.sqrt(area / points):.3g}); is it the resolution "
        "you meant?",
    )


# ---------------------------------------------------------------------------- grids
def _estimate(
    stage: Stage, rows: int, cols: int, points: int | None, cells_at: Callable[[float], float]
) -> RasterEstimate:
    import numpy as np

    itemsize = np.dtype(stage.options.get("dtype") or "float32").itemsize
    return RasterEstimate(stage, rows, cols, itemsize, points, cells_at)


def _estimate_from(stage: Stage, extent: _Extent | None) -> RasterEstimate | None:
    """The grid of a raster writer, from its bounds or the inputs' extent."""
    res = stage.options.get("resolution")
    if not isinstance(res, float):
        return None
    points = extent.points if extent is not None else None
    bounds = stage.options.get("bounds")
    if bounds is not None:
        width, height = bounds[2] - bounds[0], bounds[3] - bounds[1]
        return _estimate(
            stage,
            max(1, round(height / res)),
            max(1, round(width / res)),
            points,
            lambda r: (width / r) * (height / r),
        )
    if extent is None:
        return None
    box = (extent.left, extent.bottom, extent.right, extent.top)

    def cells_at(r: float) -> float:
        rows, cols = _aligned(box, r)
        return float(rows) * float(cols)

    rows, cols = _aligned(box, res)
    return _estimate(stage, rows, cols, points, cells_at)


def _aligned(box: tuple[float, float, float, float], res: float) -> tuple[int, int]:
    """Rows and columns of the grid over ``box`` with edges on multiples of ``res`` (the
    default grid of :meth:`tin.TIN.rasterize`)."""
    left, bottom, right, top = box
    cols = math.ceil(right / res) - math.floor(left / res)
    rows = math.ceil(top / res) - math.floor(bottom / res)
    return max(1, rows), max(1, cols)


def _input_extent(pipeline: Pipeline) -> _Extent | None:
    """The XY box and point count of the read stage's inputs from their headers, or
    None when they give none before reading (text, reprojection, unreadable)."""
    reader = next((s for s in pipeline.stages if s.category == "read"), None)
    if reader is None or reader.options.get("crs_out") is not None:
        return None
    try:
        with warnings.catch_warnings():  # the run itself says what the headers lack
            warnings.simplefilter("ignore")
            if reader.type == "read.las":
                extent = _las_extent(reader.options["path"], reader.options.get("crs"))
            elif reader.type == "read.raster":
                extent = _raster_extent(reader.options["path"])
            else:
                return None
    except (ReadError, OSError, ValueError):
        return None  # the run reports an unreadable input as it always has
    bbox = reader.options.get("bbox")
    if bbox is not None:
        extent = _Extent(
            max(extent.left, bbox[0]),
            max(extent.bottom, bbox[1]),
            min(extent.right, bbox[2]),
            min(extent.top, bbox[3]),
            extent.points,
        )
        if not (extent.left < extent.right and extent.bottom < extent.top):
            return None
    return extent


def _las_extent(path: Any, crs: Any) -> _Extent:
    from tin.io.sources import expand_inputs, survey

    infos = survey(expand_inputs(path), crs=crs)
    # an empty file's header box says nothing of where points are (often 0, 0)
    infos = [i for i in infos if i.point_count > 0] or infos
    return _Extent(
        min(i.bounds[0] for i in infos),
        min(i.bounds[1] for i in infos),
        max(i.bounds[3] for i in infos),
        max(i.bounds[4] for i in infos),
        sum(i.point_count for i in infos),
    )


def _raster_extent(path: Sequence[Any] | Any) -> _Extent:
    import rasterio

    with rasterio.open(path) as src:
        b = src.bounds
        return _Extent(b.left, b.bottom, b.right, b.top, src.width * src.height)

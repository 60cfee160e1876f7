"""A tiled run from LAS/LAZ files to rasters: survey, one streaming pass, tiles, mosaics.

:func:`run_tiled` is what ``tin dem INPUT... --tile-size`` and a pipeline with
``tile_size`` do:

1. **survey** the inputs' headers (:mod:`tin.io.sources`): one CRS for all of them;
2. **stream** every point once through the reader's filters into a
   :class:`~tin.tiling.store.PointStore` on disk (bins of the plane), which bounds memory;
3. run one **tile job** per tile of the output grid (:func:`run_tile`, on a local process
   pool or a Dask cluster, :mod:`tin.tiling.executors`); each writes its certified cells
   (:mod:`tin.tiling.task`) to the work folder and is recorded in the
   :class:`~tin.tiling.manifest.Manifest`, so an interrupted run resumes;
4. **mosaic** the tiles into each output GeoTIFF (block by block, COG on request).

The work folder (``.<output name>.tin-work`` beside the first output, or ``work_dir``)
holds the store, the tiles' cells and the manifest. The store is removed at the end of
the run whatever happens; the tiles and the manifest stay after a failure or Ctrl-C so
that a re-run with the same inputs and settings recomputes only the unfinished tiles,
and are removed by :meth:`TiledResult.remove_work` once the outputs are in place.
"""

from __future__ import annotations

import math
import os
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tin.mesh.frame import local_frame
from tin.raster.grid import Grid, resolution_pair
from tin.raster.raster import BoundingBox
from tin.surface.bands import RasterSpec
from tin.tiling.certify import BinGrid, Region
from tin.tiling.grid import TileGrid, Window
from tin.tiling.memory import (
    BINS_PER_TILE,
    check_duplicate_policy,
    check_tileable,
    first_buffer,
    hull_in_frame,
)
from tin.tiling.task import TileContext, TileMesh, compute_tile
from tin.units import require_projected_points

__all__ = [
    "RasterTarget",
    "TileJob",
    "TiledResult",
    "TiledRun",
    "largest_first",
    "run_tile",
    "run_tiled",
]

_POINTS_PER_TILE = 2**20  # tile_size="auto": about this many points in a tile's core


@dataclass(frozen=True)
class RasterTarget:
    """One output raster of a tiled run: where to write it and what it holds."""

    path: Path
    spec: RasterSpec
    dtype: str = "float32"
    cog: bool = False
    final: Path | None = None  # where ``path`` goes at the end (default: ``path`` itself)
    layout: str = "mosaic"  # or "tiles": a GeoTIFF per tile (TiledResult.tile_rasters)
    # A scratch raster the caller reads back before TiledResult.remove_work: ``path`` is
    # then relative to the work folder (TiledResult.path_of gives where it went).
    in_work: bool = False


@dataclass(frozen=True)
class MeshTarget:
    """Per-tile PLY meshes of a tiled run: ``pattern`` holds ``{tile}`` (the tile's key);
    each global triangle is in the file of the tile that holds its lowest vertex.
    ``offset`` is ``"none"``, ``"origin"`` (the run's local origin) or ``(ox, oy, oz)``."""

    pattern: Path
    offset: Any = "none"
    # simplified within this vertical error (z units): each tile writes its square's
    # simplified mesh, joined watertight to its neighbours' (tin.tiling.seams)
    max_error: float | None = None


@dataclass(frozen=True)
class TiledRun:
    """The settings of a tiled run (lengths in CRS units; see :func:`run_tiled`)."""

    inputs: Any
    resolution: float | tuple[float, float]
    tile_size: float | str = "auto"
    buffer: float | str = "auto"
    bounds: tuple[float, float, float, float] | None = None
    max_edge: float | str | None = None  # a length, "auto" (resolved from the summary) or None
    duplicate_policy: str = "first"
    origin: tuple[float, float] | None = None
    reader_options: dict[str, Any] = field(default_factory=dict)
    crs: Any = None
    workers: int | None = None
    executor: str = "local"
    scheduler: str | None = None
    on_error: str = "fail"
    work_dir: Path | None = None
    mesh: MeshTarget | None = None
    # breaklines, boundary, holes, lakes: key -> ((path, layer), ...) of vector files,
    # read in the points' CRS (see tin.tiling.constrained)
    constraints: dict[str, tuple[tuple[str, str | int | None], ...]] | None = None


@dataclass(frozen=True)
class TileJob:
    """One tile: picklable, so a worker process or a Dask worker can run it."""

    key: str
    window: Window
    ctx: TileContext
    store: Any  # tin.tiling.store.PointStore
    first_buffer: float
    out_dir: Path
    files: tuple[str, ...]
    mesh_shift: tuple[float, float, float] | None = None  # the mesh's offset; None: no mesh
    crs_wkt: str | None = None

    def describe(self) -> str:
        """The tile, its cells and the input files under it, for messages."""
        r0, c0, rows, cols = self.window
        names = ", ".join(self.files[:4]) + (" ..." if len(self.files) > 4 else "")
        cells = f"rows {r0}-{r0 + rows - 1}, cols {c0}-{c0 + cols - 1}"
        return f"tile {self.key} ({cells}; files {names or 'none'})"


@dataclass(frozen=True)
class TileDone:
    """What a finished tile reports back (small: the cells are in its file)."""

    key: str
    growth_steps: int
    buffer: float
    most_points: int
    core_points: int
    seconds: float


class _StoreSource:
    """A :class:`~tin.tiling.task.PointSource` over the run's store."""

    def __init__(self, store: Any) -> None:
        self.store = store

    def read_region(self, region: Region) -> np.ndarray:
        box = region.box
        return self.store.read_region(
            (box.left, box.bottom, box.right, box.top), region.extra_bins()
        )


def tile_file(out_dir: Path, key: str) -> Path:
    """Where tile ``key`` keeps its cells: a (bands, rows, cols) float64 ``.npy``."""
    return out_dir / f"{key}.npy"


def mesh_file(out_dir: Path, key: str) -> Path:
    """Where tile ``key`` keeps its share of the mesh (a PLY; none for no triangle)."""
    return out_dir / f"{key}.ply"


def _save_mesh(job: TileJob, mesh: TileMesh) -> None:
    import pyproj

    from tin.surface.export import write_ply

    if mesh.triangles.shape[0] == 0:
        return
    crs = pyproj.CRS.from_wkt(job.crs_wkt) if job.crs_wkt else None
    final = mesh_file(job.out_dir, job.key)
    temp = final.with_name(f".{final.name}.{os.getpid()}.part")
    shift = np.asarray(job.mesh_shift, dtype=np.float64)
    notes: tuple[str, ...] = ()
    if mesh.max_error is not None:  # the tile's certified bound, read back by mesh_error
        notes = (f"{_ERROR_NOTE} {mesh.max_error!r} of {mesh.source_vertices}",)
    write_ply(
        temp, mesh.vertices, mesh.triangles, mesh.slope, mesh.aspect, crs, shift, comments=notes
    )
    os.replace(temp, final)


_ERROR_NOTE = "tin_max_error"


@dataclass(frozen=True)
class MeshNote:
    """What a simplified tile mesh's PLY header says: its certified ``max_error`` (z
    units), the global vertices of its square, and its vertex and triangle counts."""

    max_error: float
    source_vertices: int
    vertices: int
    triangles: int


def mesh_error(path: Path) -> MeshNote | None:
    """The :class:`MeshNote` of a simplified tile mesh, from its PLY header (None if it
    has no ``comment tin_max_error``)."""
    error, source, counts = None, 0, {"vertex": 0, "face": 0}
    with open(path, "rb") as fh:
        for raw in fh:
            words = raw.decode("ascii", "replace").split()
            if words == ["end_header"]:
                break
            if len(words) == 5 and words[:2] == ["comment", _ERROR_NOTE]:
                error, source = float(words[2]), int(words[4])
            if len(words) == 3 and words[0] == "element" and words[1] in counts:
                counts[words[1]] = int(words[2])
    if error is None:
        return None
    return MeshNote(error, source, counts["vertex"], counts["face"])


def run_tile(job: TileJob) -> TileDone:
    """Compute one tile and save its cells, and its mesh when asked (each written to a
    temporary name, then renamed, so a tile's files are always complete; the cells are
    renamed last: they mark the tile done)."""
    began = time.perf_counter()
    out = compute_tile(job.ctx, _StoreSource(job.store), job.window, job.first_buffer)
    if out.mesh is not None:
        _save_mesh(job, out.mesh)
    final = tile_file(job.out_dir, job.key)
    temp = final.with_name(f".{final.name}.{os.getpid()}.part")
    with open(temp, "wb") as fh:
        np.save(fh, np.stack(out.values) if out.values else np.zeros((0, *job.window[2:])))
    os.replace(temp, final)
    return TileDone(
        job.key, out.growth_steps, out.buffer, out.most_points, out.core_points,
        time.perf_counter() - began,
    )  # fmt: skip


@dataclass
class TiledResult:
    """What a tiled run did (the outputs are at the targets' paths)."""

    inputs: int
    points_in_files: int
    points: int
    tiles: int
    tiles_done_before: int
    tiles_grown: int
    max_buffer: float
    first_buffer: float
    tile_size: float
    failures: list[Any]
    spilled_bytes: int
    seconds: dict[str, float]
    work_dir: Path
    crs: Any = None
    units: Any = None  # tin.units.Units of the inputs
    meshes: dict[str, Path] = field(default_factory=dict)  # tile key -> its PLY in work_dir
    # layout "tiles": target index -> (tile key, its GeoTIFF in work_dir, its window)
    tile_rasters: dict[int, list[tuple[str, Path, Window]]] = field(default_factory=dict)
    grid: TileGrid | None = None
    no_ground: list[Path] = field(default_factory=list)  # classes="auto": left out
    skipped_inputs: list[tuple[Path, str]] = field(default_factory=list)  # on_error="skip"
    lock: Any = None  # the work folder's WorkLock, held until remove_work or release

    def path_of(self, target: RasterTarget) -> Path:
        """Where ``target`` was written (inside the work folder for ``in_work``)."""
        return self.work_dir / target.path if target.in_work else target.path

    def remove_work(self) -> None:
        """Remove the work folder (tiles and manifest): call once the outputs are final.
        Releases the work folder's lock."""
        shutil.rmtree(self.work_dir, ignore_errors=True)
        self.release()

    def release(self) -> None:
        """Release the work folder's lock without removing it (a failure after the run:
        a re-run resumes)."""
        if self.lock is not None:
            self.lock.release()


def _auto_tile_size(infos: Sequence[Any], xres: float, yres: float) -> float:
    """A tile side (CRS units, whole cells) holding about :data:`_POINTS_PER_TILE` points
    at the inputs' mean density (header counts over the header boxes)."""
    if xres != yres:
        raise ValueError("tile_size='auto' needs square cells; give tile_size in CRS units")
    area = sum(max((i.bounds[3] - i.bounds[0]) * (i.bounds[4] - i.bounds[1]), 0.0) for i in infos)
    count = sum(i.point_count for i in infos)
    if count == 0 or area <= 0.0:
        return 1024 * xres
    return max(1, round(math.sqrt(_POINTS_PER_TILE * area / count) / xres)) * xres


def _store_anchor(infos: Sequence[Any]) -> tuple[float, float]:
    return (
        math.floor(min(i.bounds[0] for i in infos)),
        math.floor(min(i.bounds[1] for i in infos)),
    )


def _context(
    run: TiledRun,
    summary: Any,
    store: Any,
    targets: Sequence[RasterTarget],
    tile_size: float,
    crs: Any = None,
) -> TileContext:
    """What every tile shares, from the streaming pass's summary and the store: the grid
    (as :meth:`TIN.rasterize` would make it for all the points), the run's frame, the
    store's bins and the global hull; with constraints, those read in ``crs`` and the
    frame and hull of the points and their vertices together."""

    check_duplicate_policy(run.duplicate_policy)
    xres, yres = resolution_pair(run.resolution)
    xmin, ymin, xmax, ymax = summary.data_box
    corners = np.array([[xmin, ymin], [xmax, ymax]], dtype=np.float64)
    z_range = np.array([summary.z_min, summary.z_max])
    candidates = np.asarray(summary.hull_candidates, dtype=np.float64)
    frame = local_frame(corners, z_range, run.origin)
    hull_x, hull_y = hull_in_frame(candidates, frame)
    bins = BinGrid.of(store.x0, store.y0, store.bin_size, store.bins(), store.boxes())
    constraints = None
    if run.constraints:  # the frame, grid and hull of the constrained TIN's vertices
        from tin.tiling.clipped import constrained_auto_max_edge
        from tin.tiling.constrained import kept_corners, read_tile_constraints
        from tin.tiling.lakes import LakeLevels

        points_frame = local_frame(corners, z_range)  # as TIN.from_points of the points
        points_hull = hull_in_frame(candidates, points_frame)
        levels = LakeLevels(_StoreSource(store), bins, points_frame, points_hull,
                            run.duplicate_policy, summary.points)  # fmt: skip
        constraints = read_tile_constraints(
            run.constraints, crs, points_frame, points_hull, lake_level=levels
        )
        corners = kept_corners(constraints, corners)
        frame = local_frame(corners, np.concatenate([z_range, constraints.z]), run.origin)
        hull_x, hull_y = hull_in_frame(np.vstack([candidates[:, :2], constraints.xy]), frame)
        max_edge = (
            constrained_auto_max_edge(constraints, store, candidates)
            if run.max_edge == "auto"
            else resolved_max_edge(run.max_edge, summary.points, hull_x, hull_y, frame.xy_scale)
        )
    else:
        max_edge = resolved_max_edge(
            run.max_edge, store.distinct_xy() if run.max_edge == "auto" else summary.points,
            hull_x, hull_y, frame.xy_scale,
        )  # fmt: skip
    grid = Grid.of(run.bounds, corners, xres, yres).bounds
    tiles = TileGrid.checked(grid, xres, yres, tile_size)
    return TileContext(
        tiles, frame, bins, hull_x, hull_y, tuple(t.spec for t in targets), max_edge,
        run.duplicate_policy, summary.points, mesh=run.mesh is not None,
        constraints=constraints, mesh_error=None if run.mesh is None else run.mesh.max_error,
    )  # fmt: skip


def resolved_max_edge(
    max_edge: float | str | None, points: int, hull_x: np.ndarray, hull_y: np.ndarray, scale: float
) -> float | None:
    """``max_edge`` as a length or None; ``"auto"`` from the whole run, as an in-memory run
    gets it (:func:`tin.surface.bands.auto_max_edge`): the distinct XY stored and the area
    of their hull (CCW corners ``hull_x, hull_y`` in a frame of XY scale ``scale``)."""
    if max_edge != "auto":
        return None if max_edge is None else float(max_edge)
    from tin.surface.bands import auto_max_edge

    twice = float(np.dot(hull_x, np.roll(hull_y, -1)) - np.dot(np.roll(hull_x, -1), hull_y))
    return auto_max_edge(points, 0.5 * twice / (scale * scale))


def _mesh_shift(run: TiledRun, ctx: TileContext) -> tuple[float, float, float] | None:
    """The offset subtracted from mesh coordinates (see :mod:`tin.surface.export`): for
    ``"origin"`` the run's local origin, the same in every tile."""
    if run.mesh is None:
        return None
    offset = run.mesh.offset
    if offset == "none" or offset is None:
        return (0.0, 0.0, 0.0)
    if offset == "origin":
        return (ctx.frame.origin_x, ctx.frame.origin_y, 0.0)
    ox, oy, oz = (float(v) for v in offset)
    return (ox, oy, oz)


def _files_under(box: BoundingBox, infos: Sequence[Any]) -> tuple[str, ...]:
    """Names of the input files whose header box meets ``box``."""
    return tuple(
        i.path.name
        for i in infos
        if i.bounds[0] <= box.right and i.bounds[3] >= box.left
        and i.bounds[1] <= box.top and i.bounds[4] >= box.bottom
    )  # fmt: skip


def _jobs(run: TiledRun, ctx: TileContext, store: Any, first: float, plan: _Plan) -> list[TileJob]:
    jobs = []
    shift = _mesh_shift(run, ctx)
    wkt = plan.crs.to_wkt() if plan.crs is not None else None
    for key, window in ctx.tiles.windows():
        b = ctx.tiles.bounds_of(window)
        held = BoundingBox(b.left - first, b.bottom - first, b.right + first, b.top + first)
        files = _files_under(held, plan.infos)
        jobs.append(TileJob(key, window, ctx, store, first, plan.tiles_dir, files, shift, wkt))
    return jobs


def largest_first(jobs: Sequence[TileJob]) -> list[TileJob]:
    """The jobs by the points of the bins their first region meets, most first (ties in
    grid order): the longest tiles start first, so that no worker is left with a big
    tile at the end while the others wait."""

    def points(job: TileJob) -> int:
        b = job.ctx.tiles.bounds_of(job.window)
        f = job.first_buffer
        cols, rows = job.ctx.bins.meeting(
            BoundingBox(b.left - f, b.bottom - f, b.right + f, b.top + f)
        )
        return int(job.ctx.bins.counts[cols, rows].sum())

    cost = {job.key: points(job) for job in jobs}
    return sorted(jobs, key=lambda job: -cost[job.key])


def settings_record(
    run: TiledRun, targets: Sequence[RasterTarget], tile_size: float
) -> dict[str, Any]:
    """Everything that decides the tiles' cells, as plain JSON values (the manifest
    hashes it: a re-run with other settings starts afresh)."""
    return {
        "resolution": run.resolution,
        "tile_size": tile_size,
        "buffer": run.buffer,
        "bounds": run.bounds,
        "max_edge": run.max_edge,
        "duplicate_policy": run.duplicate_policy,
        "origin": run.origin,
        "reader": {k: repr(v) for k, v in sorted(run.reader_options.items())},
        "crs": repr(run.crs),
        "bands": [repr(t.spec) for t in targets],
        "mesh": None if run.mesh is None else _mesh_record(run.mesh),
        "constraints": _constraint_files(run.constraints),
    }


def _mesh_record(mesh: MeshTarget) -> Any:
    """The mesh settings in the manifest (a simplified run's its max_error too)."""
    if mesh.max_error is None:
        return repr(mesh.offset)
    return [repr(mesh.offset), repr(mesh.max_error)]


def _constraint_files(constraints: dict[str, Any] | None) -> Any:
    """Each constraint file with its layer, size and time: a changed file starts afresh."""
    if not constraints:
        return None
    out = {}
    for key, sources in sorted(constraints.items()):
        rows = []
        for path, layer in sources:
            st = os.stat(path)
            rows.append([str(Path(path).resolve()), repr(layer), st.st_size, st.st_mtime_ns])
        out[key] = rows
    return out


def _mosaic(
    ctx: TileContext,
    targets: Sequence[RasterTarget],
    out_dir: Path,
    keys: Sequence[tuple[str, Window]],
    crs: Any,
    progress: Callable[[int, int], None] | None,
) -> dict[int, list[tuple[str, Path, Window]]]:
    """Write every target from the tiles' files, block by block (a missing tile file,
    from a tile that failed under ``on_error="skip"``, leaves its cells nodata). A target
    of layout "tiles" gets one GeoTIFF per tile in the work folder instead: returned by
    target index, as ``(key, path, window)``."""
    from affine import Affine

    t = ctx.tiles
    transform = Affine(t.xres, 0.0, t.grid.left, 0.0, -t.yres, t.grid.top)
    per_tile: dict[int, list[tuple[str, Path, Window]]] = {}
    for n, target in enumerate(targets):
        if target.layout == "tiles":
            per_tile[n] = _tile_rasters(n, target, out_dir, keys, transform, crs)
        else:
            _one_mosaic(n, target, out_dir, keys, (t.ncols, t.nrows), transform, crs)
        if progress:
            progress(n + 1, len(targets))
    return per_tile


def _writer(
    target: RasterTarget, path: Path, shape: tuple[int, int], transform: Any, crs: Any
) -> Any:
    from tin.raster.geotiff import GeoTiffWriter

    return GeoTiffWriter(
        path, width=shape[0], height=shape[1], transform=transform, crs=crs,
        dtype=target.dtype, nodata=target.spec.nodata, band=target.spec.band,
        units=target.spec.unit, cog=target.cog, overwrite=True,
    )  # fmt: skip


def _one_mosaic(
    n: int,
    target: RasterTarget,
    out_dir: Path,
    keys: Sequence[tuple[str, Window]],
    shape: tuple[int, int],
    transform: Any,
    crs: Any,
) -> None:
    with _writer(target, target.path, shape, transform, crs) as writer:
        for key, window in keys:
            path = tile_file(out_dir, key)
            if path.exists():
                writer.write(window[0], window[1], np.load(path, mmap_mode="r")[n])


def _tile_rasters(
    n: int,
    target: RasterTarget,
    out_dir: Path,
    keys: Sequence[tuple[str, Window]],
    transform: Any,
    crs: Any,
) -> list[tuple[str, Path, Window]]:
    folder = out_dir / f"raster{n}"
    folder.mkdir(exist_ok=True)
    written = []
    for key, window in keys:
        path = tile_file(out_dir, key)
        if not path.exists():
            continue
        r0, c0, rows, cols = window
        here = transform * transform.translation(c0, r0)
        tif = folder / f"{key}.tif"
        with _writer(target, tif, (cols, rows), here, crs) as writer:
            writer.write(0, 0, np.load(path, mmap_mode="r")[n])
        written.append((key, tif, window))
    return written


def _work_dir(run: TiledRun, targets: Sequence[RasterTarget]) -> Path:
    if run.work_dir is not None:
        return Path(run.work_dir)
    outputs = [t for t in targets if not t.in_work]
    if not outputs and run.mesh is not None:
        first = run.mesh.pattern.parent / run.mesh.pattern.name.replace("{tile}", "tiles")
        return first.parent / f".{first.name}.tin-work"
    named = (outputs or list(targets))[0]
    first = Path(named.final or named.path)
    return first.parent / f".{first.name}.tin-work"


def _bar(progress: Any, description: str) -> Callable[[int, int], None] | None:
    return progress.callback(description) if progress is not None else None


def _remove_partial_tiles(tiles_dir: Path) -> None:
    """Remove the temporary files of tiles that were being written when the run stopped
    (a worker terminated between writing a tile's ``.part`` file and renaming it)."""
    for path in tiles_dir.glob(".*.part"):
        path.unlink(missing_ok=True)


def _fresh_tiles(tiles_dir: Path, manifest: Any) -> None:
    """Start the tile folder afresh unless the manifest holds finished tiles to reuse."""
    if not manifest.done_keys:
        shutil.rmtree(tiles_dir, ignore_errors=True)
    tiles_dir.mkdir(parents=True, exist_ok=True)


@dataclass
class _Plan:
    """A run's inputs and layout, decided before any point is read."""

    infos: list[Any]
    crs: Any
    tile_size: float
    work: Path
    unreadable: list[tuple[Path, str]] = field(default_factory=list)  # on_error="skip"

    @property
    def tiles_dir(self) -> Path:
        return self.work / "tiles"


def _survey(run: TiledRun) -> tuple[list[Any], list[tuple[Path, str]]]:
    """The inputs' headers; under ``on_error="skip"`` a file whose header cannot be read
    is left out (and returned with the cause) instead of failing the run."""
    from tin.errors import ReadError
    from tin.io.sources import expand_inputs, survey

    paths = expand_inputs(run.inputs)
    if run.on_error != "skip":
        return survey(paths, crs=run.crs), []
    infos, unreadable = [], []
    for path in paths:
        try:
            infos += survey([path], crs=run.crs)
        except ReadError as exc:
            unreadable.append((path, exc.problem))
    if not infos:
        raise ReadError(paths[0] if len(paths) == 1 else "<inputs>",
                        "no input file could be read: " + "; ".join(
                            f"{p.name}: {cause}" for p, cause in unreadable))  # fmt: skip
    return infos, unreadable


def _plan(run: TiledRun, targets: Sequence[RasterTarget], progress: Any = None) -> _Plan:
    from tin.io.sources import common_crs

    for target in targets:  # what tiles cannot certify is refused before anything is read
        check_tileable(target.spec)
    infos, unreadable = _survey(run)
    crs = common_crs(infos)
    corners = np.array(
        [[i.bounds[0], i.bounds[1]] for i in infos] + [[i.bounds[3], i.bounds[4]] for i in infos]
    )
    for target in targets:  # no slope of degrees: refused before any point is read
        require_projected_points(crs, target.spec.band, corners)
    xres, yres = resolution_pair(run.resolution)
    if run.tile_size == "auto":
        tile_size = _auto_tile_size(infos, xres, yres)
    else:
        tile_size = float(run.tile_size)
        _warn_small_tiles(infos, tile_size, run.bounds, progress)
    return _Plan(infos, crs, tile_size, _work_dir(run, targets), unreadable)


_MANY_TILES = 1_000  # warn above this many tiles ...
_FEW_POINTS = 1_000  # ... of fewer points each (a tile costs milliseconds at least)


def _warn_small_tiles(
    infos: Sequence[Any],
    tile_size: float,
    bounds: tuple[float, float, float, float] | None,
    progress: Any = None,
) -> None:
    """A warning before any point is read when ``tile_size`` makes very many tiles of very
    few points (from the headers' boxes and point counts): printed at once through
    ``progress`` when there is one (a pipeline shows warnings at its end), else a
    :class:`~tin.errors.TinWarning`."""
    import warnings

    from tin.errors import TinWarning

    if bounds is not None:
        left, bottom, right, top = bounds
    else:
        left, bottom = min(i.bounds[0] for i in infos), min(i.bounds[1] for i in infos)
        right, top = max(i.bounds[3] for i in infos), max(i.bounds[4] for i in infos)
    cols = max(1, math.ceil((right - left) / tile_size))
    rows = max(1, math.ceil((top - bottom) / tile_size))
    tiles = cols * rows
    per_tile = sum(i.point_count for i in infos) / tiles
    if tiles <= _MANY_TILES or per_tile >= _FEW_POINTS:
        return
    text = (
        f"tile_size {tile_size:g} makes about {tiles:,} tiles ({cols:,} x {rows:,}) of "
        f"{per_tile:,.1f} points each (from the headers); each tile has a fixed cost, so "
        "this run will be slow: give a larger tile_size, or leave it to 'auto'"
    )
    if progress is not None:
        progress.print(f"warning: {text}")
    else:
        warnings.warn(text, TinWarning, stacklevel=3)


def _without_failed_inputs(
    jobs: list[TileJob], failed: Sequence[tuple[Path, str]]
) -> tuple[list[TileJob], list[Any]]:
    """Under ``on_error="skip"``: the jobs to run, and a failure for each tile over a file
    that could not be read (left nodata rather than computed without its points)."""
    from tin.tiling.executors import TaskFailure

    broken = {path.name: cause for path, cause in failed}
    runnable, lost = [], []
    for job in jobs:
        bad = [name for name in job.files if name in broken]
        if not bad:
            runnable.append(job)
            continue
        cause = "; ".join(f"input {name} could not be read: {broken[name]}" for name in bad)
        lost.append(TaskFailure(job.key, job.describe(), cause, "error"))
    return runnable, lost


def _run_tiles(
    run: TiledRun, jobs: list[TileJob], manifest: Any, progress: Any
) -> tuple[Any, list[TileDone]]:
    """Run the jobs the manifest does not hold yet; returns the executor's outcome and
    what every finished tile reported (this run's and earlier runs')."""
    from tin.tiling.executors import run_jobs

    earlier = [j for j in jobs if manifest.is_done(j.key) and tile_file(j.out_dir, j.key).exists()]
    before = {j.key for j in earlier}
    todo = largest_first([j for j in jobs if j.key not in before])
    advance = progress.counter("tiles", len(todo), "points") if progress else None

    def finished(key: str, done: TileDone) -> None:
        manifest.record(key, asdict(done))
        if advance is not None:
            advance(done.core_points)

    outcome = run_jobs(
        run_tile, todo, executor=run.executor, workers=run.workers, scheduler=run.scheduler,
        on_error=run.on_error, on_result=finished,
    )  # fmt: skip
    done = [TileDone(**manifest.meta(j.key)) for j in earlier]
    return outcome, done + list(outcome.results.values())


def run_tiled(
    run: TiledRun, targets: Sequence[RasterTarget], *, progress: Any = None
) -> TiledResult:
    """Rasterize the TIN of every point of ``run.inputs`` (after the reader filters) into
    each of ``targets``, tile by tile, byte-identical to one global run (see
    :mod:`tin.tiling.certify`), with memory bounded by a tile and not by the input.

    ``progress`` is a :class:`tin.progress.Progress` (bars for reading, tiles and
    mosaics). Raises :class:`~tin.errors.ReadError` for unreadable inputs or inputs in
    different CRSs, :class:`~tin.errors.PipelineError` for a failed tile under
    ``on_error="fail"``, :class:`~tin.tiling.lock.WorkFolderBusy` when another run holds
    the work folder.

    The work folder is locked (:mod:`tin.tiling.lock`) for the whole run; on success the
    returned result holds the lock until :meth:`TiledResult.remove_work` (or
    :meth:`TiledResult.release`), so that no other run takes the folder before the
    outputs are final.
    """
    from tin.tiling.lock import WorkLock

    plan = _plan(run, targets, progress)
    lock = WorkLock.acquire(plan.work)
    try:
        result = _locked_run(run, targets, plan, progress)
    except BaseException:
        lock.release()
        raise
    result.lock = lock
    return result


def _in_place(targets: Sequence[RasterTarget], work: Path) -> list[RasterTarget]:
    """The targets with every ``in_work`` path made absolute (its folder created)."""
    from dataclasses import replace

    out = []
    for target in targets:
        if target.in_work:
            target = replace(target, path=work / target.path, in_work=False)
            target.path.parent.mkdir(parents=True, exist_ok=True)
        out.append(target)
    return out


def _locked_run(
    run: TiledRun, targets: Sequence[RasterTarget], plan: _Plan, progress: Any
) -> TiledResult:
    from tin.tiling.manifest import Manifest
    from tin.tiling.store import PointStore
    from tin.tiling.stream import stream_to_store

    seconds: dict[str, float] = {}
    clock = time.perf_counter()
    inputs = [(str(i.path), i.size, i.mtime_ns) for i in plan.infos]
    record = settings_record(run, targets, plan.tile_size)
    store = PointStore(
        plan.work / "store", *_store_anchor(plan.infos), plan.tile_size / BINS_PER_TILE
    )
    store.cleanup()  # a store left by a killed run (we hold the lock: no live run owns it)
    with Manifest.open(plan.work / "manifest.jsonl", inputs=inputs, config=record) as manifest:
        _fresh_tiles(plan.tiles_dir, manifest)
        try:
            summary = stream_to_store(
                plan.infos, store, reader_options=dict(run.reader_options),
                workers=run.workers or os.cpu_count() or 1, progress=_bar(progress, "reading"),
                on_error=run.on_error,
            )  # fmt: skip
            seconds["read"] = time.perf_counter() - clock
            ctx = _context(run, summary, store, targets, plan.tile_size, plan.crs)
            first = first_buffer(run.buffer, BoundingBox(*summary.data_box), summary.points)
            jobs = _jobs(run, ctx, store, first, plan)
            runnable, lost = _without_failed_inputs(jobs, summary.failed)
            clock = time.perf_counter()
            try:
                outcome, done = _run_tiles(run, runnable, manifest, progress)
            except BaseException:  # Ctrl-C, a failed tile: the workers are gone by now
                _remove_partial_tiles(plan.tiles_dir)
                raise
            outcome.failures[:0] = lost
            seconds["tiles"] = time.perf_counter() - clock
        finally:
            store.cleanup()
    clock = time.perf_counter()
    windows = [(j.key, j.window) for j in jobs]
    placed = _in_place(targets, plan.work)
    per_tile = _mosaic(ctx, placed, plan.tiles_dir, windows, plan.crs, _bar(progress, "mosaic"))
    seconds["mosaic"] = time.perf_counter() - clock
    return TiledResult(
        inputs=len(plan.infos),
        points_in_files=sum(i.point_count for i in plan.infos),
        points=summary.points,
        tiles=len(jobs),
        tiles_done_before=len(jobs) - len(outcome.results) - len(outcome.failures),
        tiles_grown=sum(d.growth_steps > 0 for d in done),
        max_buffer=max([first, *(d.buffer for d in done)]),
        first_buffer=first,
        tile_size=plan.tile_size,
        failures=list(outcome.failures),
        spilled_bytes=summary.bytes_spilled,
        seconds=seconds,
        work_dir=plan.work,
        crs=plan.crs,
        units=summary.units,
        tile_rasters=per_tile,
        grid=ctx.tiles,
        meshes={
            j.key: mesh_file(plan.tiles_dir, j.key)
            for j in jobs
            if run.mesh is not None and mesh_file(plan.tiles_dir, j.key).exists()
        },
        no_ground=list(summary.no_ground),
        skipped_inputs=plan.unreadable + list(summary.failed),
    )

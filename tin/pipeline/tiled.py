"""A pipeline run as a tiled run (:mod:`tin.tiling`): read.las -> triangulate ->
write.raster over many files or one file larger than memory.

Validation (:func:`tin.pipeline.validate._check_tiled`) has made sure the pipeline has only
those stages and that its rasters share one grid. The run is the same as the in-memory
one, cell for cell; each stage gets its summary line and time as usual.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tin.pipeline.errors import ConfigError, PipelineError
from tin.pipeline.model import Pipeline, Stage

if TYPE_CHECKING:
    from tin.pipeline.results import RunResult
    from tin.pipeline.stages import RunState
    from tin.raster import Raster
    from tin.tiling.run import TiledResult

__all__ = ["run_tiled_pipeline"]

_READER_KEYS = (
    "classes", "returns", "exclude_noise", "exclude_withheld", "bbox", "z_range", "z_factor",
    "chunk_size", "check_bounds",
)  # fmt: skip


def _stage(pipeline: Pipeline, kind: str) -> Stage | None:
    return next((s for s in pipeline.stages if s.type == kind), None)


def _targets(pipeline: Pipeline, state: RunState) -> tuple[list[Stage], list[Any]]:
    from tin.surface.bands import RasterSpec
    from tin.tiling.run import RasterTarget

    stages = [s for s in pipeline.stages if s.type == "write.raster"]
    targets = []
    for stage in stages:
        o = stage.options
        try:  # the spec the in-memory stage builds; the run's max_edge is resolved once
            spec = RasterSpec.from_mapping({**o, "max_edge": None})
        except ValueError as exc:
            raise PipelineError(stage.label, str(exc)) from None
        path = state.staging.temp_path(o["path"])
        targets.append(
            RasterTarget(path, spec, o["dtype"], o["cog"], final=o["path"], layout=o["layout"])
        )
    return stages, targets


def _quicklook_targets(pipeline: Pipeline) -> list[Any]:
    """For each write.png stage, a hillshade and a slope (degrees) COG in the run's work
    folder (beside the outputs, removed with it): the quicklook is drawn from their
    overviews once the tiles are done."""
    from tin.surface.bands import RasterSpec
    from tin.tiling.run import RasterTarget

    targets = []
    pngs = [s for s in pipeline.stages if s.type == "write.png"]
    for n, stage in enumerate(pngs):
        for band in ("hillshade", "slope"):
            path = Path("quicklook") / f"{n}_{band}.tif"
            targets.append(
                RasterTarget(
                    path,
                    RasterSpec(band=band),
                    "float32",
                    cog=True,
                    final=stage.options["path"],
                    in_work=True,
                )
            )
    return targets


_QUICKLOOK_CELLS = 1500  # the longest side of a quicklook's grid, read from the overviews


def _overview(path: Path, band: str) -> Raster:
    """The COG at ``path`` read at the overview level whose longest side is about
    :data:`_QUICKLOOK_CELLS` (GDAL picks the overview), as a :class:`Raster`."""
    import rasterio
    from rasterio.enums import Resampling

    from tin.raster import Raster

    with rasterio.open(path) as src:
        step = max(1, math.ceil(max(src.width, src.height) / _QUICKLOOK_CELLS))
        shape = (max(1, src.height // step), max(1, src.width // step))
        data = src.read(1, out_shape=shape, resampling=Resampling.average, masked=True)
        transform = src.transform * src.transform.scale(src.width / shape[1], src.height / shape[0])
    return Raster(np.ma.filled(data.astype(np.float64), np.nan), transform, band=band)


def _stage_quicklooks(
    pipeline: Pipeline, state: RunState, done: TiledResult, targets: list[Any]
) -> dict[int, str]:
    """Render each write.png stage from its two mosaics; returns summaries by stage number."""
    from tin.raster.plot import render_quicklook

    lines = {}
    crs = done.crs
    unit = done.units.horizontal if done.units is not None else None
    stages = [s for s in pipeline.stages if s.type == "write.png"]
    for n, stage in enumerate(stages):
        o = stage.options
        shade = _overview(done.path_of(targets[2 * n]), "hillshade")
        slope = _overview(done.path_of(targets[2 * n + 1]), "slope")
        render_quicklook(
            shade, slope, state.staging.temp_path(o["path"]),
            title=o["title"] if o["title"] is not None else pipeline.settings.get("name"),
            slope_max=o["slope_max"], cmap=o["cmap"], dpi=o["dpi"], unit=unit,
            crs_name=crs.name if crs is not None else None,
        )  # fmt: skip
        state.outputs.append((stage, o["path"]))
        rows, cols = shade.shape
        lines[stage.number] = f"from the mosaics' overviews ({cols} x {rows}) -> {o['path'].name}"
    return lines


def _run_settings(pipeline: Pipeline, read: Stage, first_raster: Stage | None) -> Any:
    from tin.tiling.run import TiledRun

    s, o = pipeline.settings, read.options
    w: dict[str, Any] = first_raster.options if first_raster else {"resolution": 1.0}
    mesh = _stage(pipeline, "write.mesh")
    tri = _stage(pipeline, "triangulate")
    reader = {k: o[k] for k in _READER_KEYS if o.get(k) is not None}
    if not isinstance(reader.get("classes", "auto"), str):
        reader["classes"] = list(reader["classes"])
    work_dir = s.get("work_dir")
    return TiledRun(
        inputs=o["path"],
        resolution=w["resolution"],
        tile_size=s.get("tile_size") or "auto",
        buffer=s.get("buffer", "auto"),
        bounds=w.get("bounds"),
        max_edge=w.get("max_edge"),
        duplicate_policy=tri.options["duplicate_policy"] if tri is not None else "first",
        reader_options=reader,
        crs=o.get("crs"),
        workers=s.get("workers"),
        executor=s.get("executor", "local"),
        scheduler=s.get("scheduler"),
        on_error=s.get("on_error", "fail"),
        work_dir=None if work_dir is None else pipeline.output_dir / work_dir,
        mesh=None if mesh is None else _mesh_target(pipeline, mesh),
        constraints=_constraints(tri),
    )


def _mesh_target(pipeline: Pipeline, mesh: Stage) -> Any:
    """The tile meshes of write.mesh: simplified per tile with the simplify stage's
    max_error (validation: a tiled simplify has max_error and no count limit)."""
    from tin.tiling.run import MeshTarget

    simplify = _stage(pipeline, "simplify")
    error = None if simplify is None else simplify.options["max_error"]
    return MeshTarget(mesh.options["path"], mesh.options["offset"], error)


def _simplify_summary(done: TiledResult, state: RunState) -> str:
    """The simplify stage's line: the tile meshes' sizes and the certified bound, the
    largest of the tiles' (each in its PLY header, ``comment tin_max_error``)."""
    from tin.tiling.run import mesh_error

    worst, worst_key, vertices, triangles, source = 0.0, None, 0, 0, 0
    for key, path in sorted(done.meshes.items()):
        note = mesh_error(path)
        if note is None:
            continue
        source += note.source_vertices
        vertices, triangles = vertices + note.vertices, triangles + note.triangles
        if worst_key is None or note.max_error > worst:
            worst, worst_key = note.max_error, key
    state.max_error = worst
    state.counts.update(mesh_vertices=vertices, mesh_triangles=triangles)
    where = f" (tile {worst_key})" if worst_key is not None else ""
    return (
        f"{len(done.meshes)} tile meshes: {vertices:,} of {source:,} vertices (the seams' "
        f"in both tiles), {triangles:,} triangles, max error {worst:.6g}{where}"
    )


def _constraints(tri: Stage | None) -> dict[str, Any] | None:
    """The triangulate stage's breaklines, boundary, holes and lakes as ``(path, layer)``
    pairs (a tiled run reads them once the points' CRS is known)."""
    from tin.pipeline.constraints import CONSTRAINT_KEYS

    if tri is None:
        return None
    out = {
        key: tuple((str(s.path), s.layer) for s in tri.options[key])
        for key in CONSTRAINT_KEYS
        if tri.options.get(key)
    }
    return out or None


def _summaries(pipeline: Pipeline, done: TiledResult, run: Any) -> dict[str, str]:
    grew = f", {done.tiles_grown} grew their buffer (up to {done.max_buffer:g})"
    resumed = f", {done.tiles_done_before} done by an earlier run" if done.tiles_done_before else ""
    failed = f", {len(done.failures)} FAILED and left nodata" if done.failures else ""
    executor = run.executor + (f" at {run.scheduler}" if run.scheduler else "")
    left_out = "".join(f"; {_no_ground(p)}" for p in done.no_ground)
    skipped = "".join(f"; {p.name} skipped: {cause}" for p, cause in done.skipped_inputs)
    return {
        "read.las": (
            f"{done.points_in_files:,} in {done.inputs} file{'s' if done.inputs != 1 else ''}, "
            f"kept {done.points:,} (spilled {done.spilled_bytes / 2**20:,.0f} MiB to the store)"
            f"{left_out}{skipped}"
        ),
        "triangulate": (
            f"{done.tiles} tiles of {done.tile_size:g}{grew if done.tiles_grown else ''}"
            f"{resumed}{failed}; buffer {done.first_buffer:.3g}; {executor}"
        ),
    }


def _stage_tile_rasters(
    stage: Stage, state: RunState, done: TiledResult, target: Any, n: int
) -> str:
    """``layout = "tiles"``: stage each tile's GeoTIFF as ``<vrt stem>/<key>.tif`` beside
    the VRT, and write the VRT of them (paths relative to its folder)."""
    from affine import Affine

    from tin.raster.geotiff import write_vrt

    vrt: Path = stage.options["path"]
    tiles = []
    for key, source, (r0, c0, rows, cols) in done.tile_rasters.get(n, []):
        final = vrt.parent / vrt.stem / f"{key}.tif"
        _link_or_copy(source, state.staging.temp_path(final))
        state.outputs.append((stage, final))
        tiles.append((final, r0, c0, rows, cols))
    grid = done.grid
    assert grid is not None
    transform = Affine(grid.xres, 0.0, grid.grid.left, 0.0, -grid.yres, grid.grid.top)
    write_vrt(
        target.path, tiles, width=grid.ncols, height=grid.nrows, transform=transform,
        crs=done.crs, dtype=target.dtype, nodata=target.spec.nodata, band=target.spec.band,
        units=target.spec.unit, overwrite=True,
    )  # fmt: skip
    state.outputs.append((stage, vrt))
    return f"{stage.options['band']} -> {len(tiles)} tile GeoTIFFs and {vrt.name}"


def _link_or_copy(source: Path, temp: Path) -> None:
    import os
    import shutil

    try:
        os.link(source, temp)
    except OSError:
        shutil.copyfile(source, temp)


def _stage_meshes(stage: Stage, state: RunState, done: TiledResult) -> str:
    """Stage each tile's PLY under the pattern's name (hard links where possible: the
    files stay in the work folder until the outputs are final)."""
    pattern: Path = stage.options["path"]
    for key, source in sorted(done.meshes.items()):
        final = pattern.with_name(pattern.name.replace("{tile}", key))
        _link_or_copy(source, state.staging.temp_path(final))
        state.outputs.append((stage, final))
    return f"{len(done.meshes)} tile meshes -> {pattern.name}"


def run_tiled_pipeline(pipeline: Pipeline, state: RunState, result: RunResult) -> None:
    """Run ``pipeline`` tiled; fill ``result.stages`` and ``state`` as the in-memory
    runner would (the outputs are staged; the caller commits them)."""
    from tin.tiling.run import run_tiled

    read = _stage(pipeline, "read.las")
    assert read is not None  # validation: a tiled run reads LAS/LAZ
    rasters, targets = _targets(pipeline, state)
    run = _run_settings(pipeline, read, rasters[0] if rasters else None)
    quick = _quicklook_targets(pipeline)
    scratch = pipeline.output_dir / f".tin-ground-{uuid.uuid4().hex[:12]}"
    try:
        run, notes = _classify_unclassified(run, scratch, state, read)
        try:
            done = run_tiled(run, targets + quick, progress=state.progress)
        except ConfigError:
            raise  # the work folder is busy: exit 2, as bad settings
        except ValueError as exc:
            raise PipelineError((rasters or [read])[0].label, str(exc)) from None
        try:
            _finish(pipeline, state, result, done, run, (rasters, targets, quick))
        except BaseException:
            done.release()  # the outputs are not final: the work folder stays for a re-run
            raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    result.stages[:] = [
        dataclasses.replace(r, summary="; ".join([r.summary, *notes]))
        if notes and r.stage.type == "read.las" else r
        for r in result.stages
    ]  # fmt: skip
    state.after_commit.append(done.remove_work)


def _classify_unclassified(
    run: Any, scratch: Path, state: RunState, read: Stage
) -> tuple[Any, list[str]]:
    """``classes = "auto"``: the inputs without ground (class 2) are classified first, all
    together in tiles with a buffer (:func:`tin.tiling.ground.classify_tiled`, the rules
    of ``tin ground``), into LAS copies in ``scratch`` that the run reads instead; the
    files with ground keep theirs. Returns the run and one note per classified file."""
    from tin.errors import ReadError
    from tin.io.las import has_class
    from tin.io.sources import expand_inputs, survey
    from tin.tiling.ground import GroundTiled, classify_tiled

    if run.reader_options.get("classes", "auto") != "auto":
        return run, []
    paths = expand_inputs(run.inputs)
    counts: dict[Path, int] = {}
    for path in paths:
        try:
            counts[path] = survey([path], run.crs)[0].point_count
            if counts[path] and has_class(path):
                counts[path] = 0  # it has ground: read as it is
        except ReadError:
            if run.on_error != "skip":
                raise
            counts[path] = 0  # left to the run, which skips it and says so
    missing = [p for p in paths if counts[p]]  # empty files: nothing to classify
    if not missing:
        return run, []
    copies = [scratch / str(k) / f"{p.stem}.las" for k, p in enumerate(missing)]
    for copy in copies:
        copy.parent.mkdir(parents=True, exist_ok=True)
    ground = GroundTiled(
        inputs=tuple(missing), outputs=tuple(copies), crs=run.crs, workers=run.workers,
        executor=run.executor, scheduler=run.scheduler, work_dir=scratch,
    )  # fmt: skip
    try:
        done = classify_tiled(ground, progress=state.progress.callback)
    except ValueError as exc:
        raise PipelineError(read.label, f"classifying the ground: {exc}") from None
    notes = [
        f"no ground class in {f.source.name}: classified {f.ground:,} of {f.points:,} points "
        f"as ground (in {done.tiles} tile(s) with a buffer of {done.buffer:.4g})"
        for f in done.files
    ]
    swap = dict(zip(missing, copies, strict=True))
    return dataclasses.replace(run, inputs=[swap.get(p, p) for p in paths]), notes


def _report_inputs(state: RunState, done: TiledResult) -> None:
    """Warnings for the inputs left out (no ground; unreadable under on_error="skip")
    and for the failed tiles."""
    for path, cause in done.skipped_inputs:
        state.progress.print(f'warning: {path.name} skipped (on_error = "skip"): {cause}')
    for path in done.no_ground:
        state.progress.print(f"warning: {_no_ground(path)}")
    for failure in done.failures:
        state.progress.print(f"warning: {failure.description} failed: {failure.cause}")


def _no_ground(path: Path) -> str:
    return f"{path.name}: no ground points (class 2); its area has no data"


def _finish(
    pipeline: Pipeline,
    state: RunState,
    result: RunResult,
    done: TiledResult,
    run: Any,
    outputs: tuple[list[Stage], list[Any], list[Any]],
) -> None:
    """Stage the outputs of a finished tiled run and fill ``result.stages``."""
    from tin.pipeline.results import StageResult

    rasters, targets, quick = outputs
    pngs = _stage_quicklooks(pipeline, state, done, quick)
    _report_inputs(state, done)
    lines = _summaries(pipeline, done, run)
    seconds = {
        "read.las": done.seconds.get("read", 0.0),
        "triangulate": done.seconds.get("tiles", 0.0),
        "write.raster": done.seconds.get("mosaic", 0.0) / max(len(rasters), 1),
        "write.mesh": 0.0,
        "write.png": 0.0,
        "simplify": 0.0,  # in the tiles' time
    }
    for stage in pipeline.stages:
        summary = lines.get(stage.type, "")
        if stage.type == "write.raster" and stage.options["layout"] == "tiles":
            n = rasters.index(stage)
            summary = _stage_tile_rasters(stage, state, done, targets[n], n)
        elif stage.type == "write.raster":
            summary = f"{stage.options['band']} -> {Path(stage.options['path']).name}"
            state.outputs.append((stage, stage.options["path"]))
        if stage.type == "write.mesh":
            summary = _stage_meshes(stage, state, done)
        if stage.type == "simplify":
            summary = _simplify_summary(done, state)
        if stage.type == "write.png":
            summary = pngs[stage.number]
        result.stages.append(StageResult(stage, seconds[stage.type], summary))
    state.counts.update(points_in=done.points_in_files, points_read=done.points)
    state.counts["points_kept"] = done.points
    result.crs_name = done.crs.name if done.crs is not None else None
    result.units = done.units.describe() if done.units is not None else None

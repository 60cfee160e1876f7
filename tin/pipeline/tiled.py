"""A pipeline run as a tiled run (:mod:`tin.tiling`): read.las -> triangulate ->
write.raster over many files or one file larger than memory.

Validation (:func:`tin.pipeline.validate._check_tiled`) has made sure the pipeline has only
those stages and that its rasters share one grid. The run is the same as the in-memory
one, cell for cell; each stage gets its summary line and time as usual.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from tin.pipeline.errors import PipelineError
from tin.pipeline.model import Pipeline, Stage

if TYPE_CHECKING:
    from tin.pipeline.runner import RunResult
    from tin.pipeline.stages import RunState
    from tin.tiling.run import TiledResult

__all__ = ["run_tiled_pipeline"]

_READER_KEYS = (
    "classes", "returns", "exclude_noise", "exclude_withheld", "bbox", "z_range", "z_factor",
    "chunk_size", "check_bounds",
)  # fmt: skip


def _stage(pipeline: Pipeline, kind: str) -> Stage | None:
    return next((s for s in pipeline.stages if s.type == kind), None)


def _targets(pipeline: Pipeline, state: RunState) -> tuple[list[Stage], list[Any]]:
    from tin.surface.model import BandOptions
    from tin.tiling.run import RasterTarget

    stages = [s for s in pipeline.stages if s.type == "write.raster"]
    targets = []
    for stage in stages:
        o = stage.options
        try:
            options = BandOptions.checked(
                o["band"], o["slope_method"], o["units"], o["azimuth"], o["altitude"], 1.0
            )
        except ValueError as exc:
            raise PipelineError(stage.label, str(exc)) from None
        path = state.staging.temp_path(o["path"])
        targets.append(
            RasterTarget(path, options, o["dtype"], o["nodata"], o["cog"], final=o["path"])
        )
    return stages, targets


def _run_settings(pipeline: Pipeline, read: Stage, first_raster: Stage | None) -> Any:
    from tin.tiling.run import MeshTarget, TiledRun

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
        mesh=None if mesh is None else MeshTarget(mesh.options["path"], mesh.options["offset"]),
    )


def _summaries(pipeline: Pipeline, done: TiledResult, run: Any) -> dict[str, str]:
    grew = f", {done.tiles_grown} grew their buffer (up to {done.max_buffer:g})"
    resumed = f", {done.tiles_done_before} done by an earlier run" if done.tiles_done_before else ""
    failed = f", {len(done.failures)} FAILED and left nodata" if done.failures else ""
    executor = run.executor + (f" at {run.scheduler}" if run.scheduler else "")
    return {
        "read.las": (
            f"{done.points_in_files:,} in {done.inputs} file{'s' if done.inputs != 1 else ''}, "
            f"kept {done.points:,} (spilled {done.spilled_bytes / 2**20:,.0f} MiB to the store)"
        ),
        "triangulate": (
            f"{done.tiles} tiles of {done.tile_size:g}{grew if done.tiles_grown else ''}"
            f"{resumed}{failed}; buffer {done.first_buffer:.3g}; {executor}"
        ),
    }


def _stage_meshes(stage: Stage, state: RunState, done: TiledResult) -> str:
    """Stage each tile's PLY under the pattern's name (hard links where possible: the
    files stay in the work folder until the outputs are final)."""
    import os
    import shutil

    pattern: Path = stage.options["path"]
    for key, source in sorted(done.meshes.items()):
        final = pattern.with_name(pattern.name.replace("{tile}", key))
        temp = state.staging.temp_path(final)
        try:
            os.link(source, temp)
        except OSError:
            shutil.copyfile(source, temp)
        state.outputs.append((stage, final))
    return f"{len(done.meshes)} tile meshes -> {pattern.name}"


def run_tiled_pipeline(pipeline: Pipeline, state: RunState, result: RunResult) -> None:
    """Run ``pipeline`` tiled; fill ``result.stages`` and ``state`` as the in-memory
    runner would (the outputs are staged; the caller commits them)."""
    from tin.pipeline.runner import StageResult
    from tin.tiling.run import run_tiled

    read = _stage(pipeline, "read.las")
    assert read is not None  # validation: a tiled run reads LAS/LAZ
    rasters, targets = _targets(pipeline, state)
    run = _run_settings(pipeline, read, rasters[0] if rasters else None)
    try:
        done = run_tiled(run, targets, progress=state.progress)
    except ValueError as exc:
        raise PipelineError((rasters or [read])[0].label, str(exc)) from None
    for failure in done.failures:
        state.progress.print(f"warning: {failure.description} failed: {failure.cause}")
    lines = _summaries(pipeline, done, run)
    seconds = {
        "read.las": done.seconds.get("read", 0.0),
        "triangulate": done.seconds.get("tiles", 0.0),
        "write.raster": done.seconds.get("mosaic", 0.0) / max(len(rasters), 1),
        "write.mesh": 0.0,
    }
    for stage in pipeline.stages:
        summary = lines.get(stage.type, "")
        if stage.type == "write.raster":
            summary = f"{stage.options['band']} -> {Path(stage.options['path']).name}"
            state.outputs.append((stage, stage.options["path"]))
        if stage.type == "write.mesh":
            summary = _stage_meshes(stage, state, done)
        result.stages.append(StageResult(stage, seconds[stage.type], summary))
    state.counts.update(points_in=done.points_in_files, points_read=done.points)
    state.counts["points_kept"] = done.points
    result.crs_name = done.crs.name if done.crs is not None else None
    result.units = done.units.describe() if done.units is not None else None
    state.after_commit.append(done.remove_work)

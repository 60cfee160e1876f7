"""Running a validated pipeline: stages in order, timings, warnings, all-or-nothing outputs."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from tin.errors import ConfigWarning
from tin.io import TinWarning
from tin.pipeline.errors import PipelineError
from tin.pipeline.model import Pipeline
from tin.pipeline.outputs import OutputStaging
from tin.pipeline.preflight import Preflight, preflight
from tin.pipeline.results import OutputFile, RunResult, StageResult
from tin.pipeline.stages import RunState
from tin.progress import Progress

__all__ = ["StageResult", "OutputFile", "RunResult", "run_pipeline"]


def run_pipeline(
    pipeline: Pipeline,
    *,
    progress: Progress | None = None,
    on_warning: Callable[[str], None] | None = None,
    checked: Preflight | None = None,
) -> RunResult:
    """Run every stage; rename the outputs into place only if all of them succeed.

    First :func:`~tin.pipeline.preflight.preflight` checks the pipeline against the
    machine (free space, work folder, scheduler) and raises
    :class:`~tin.errors.ConfigError` before any point is read; ``checked`` is its
    result when the caller already ran it (its warnings are then the caller's to show).
    On any exception (including ``KeyboardInterrupt``) the temporary files are deleted
    and the exception propagates; no final output is created or changed. ``on_warning``
    receives each :class:`~tin.io.TinWarning` message as it happens.
    """
    progress = progress or Progress(enabled=False)
    result = RunResult(pipeline=pipeline)
    if checked is None:
        checked = preflight(pipeline)
        with _warnings_to(result, on_warning):
            for problem in checked.warnings:
                warnings.warn(ConfigWarning(problem), stacklevel=2)
    staging = OutputStaging()
    state = RunState(
        staging=staging,
        progress=progress,
        rasters_total=2 * sum(s.type == "write.png" for s in pipeline.stages),
        source=pipeline.source,
        estimated=set(checked.estimated),
    )
    state.needs_gradient = next(
        (
            (s.label, "slope" if s.type == "write.png" else s.options["band"])
            for s in pipeline.stages
            if s.type == "write.png"
            or (s.type == "write.raster" and s.options["band"] != "elevation")
        ),
        None,
    )
    start = time.perf_counter()
    try:
        with progress:
            if pipeline.tiled:
                from tin.pipeline.tiled import run_tiled_pipeline

                with _warnings_to(result, on_warning), _named_errors(pipeline):
                    run_tiled_pipeline(pipeline, state, result)
            else:
                for stage in pipeline.stages:
                    began = time.perf_counter()
                    with _warnings_to(result, on_warning), _named_errors(pipeline):
                        summary = stage.spec.run(stage, state)
                    result.stages.append(StageResult(stage, time.perf_counter() - began, summary))
        began = time.perf_counter()
        staging.commit()
        result.commit_seconds = time.perf_counter() - began
    except BaseException:
        staging.discard()
        raise
    for finish in state.after_commit:
        finish()
    result.seconds = time.perf_counter() - start
    result.counts = dict(state.counts)
    result.max_error = state.max_error
    if state.cloud is not None:
        result.counts["points_kept"] = len(state.cloud)
    result.outputs = [OutputFile(stage, path, path.stat().st_size) for stage, path in state.outputs]
    if state.cloud is not None:
        result.crs_name = state.cloud.crs.name if state.cloud.crs is not None else None
        result.units = state.cloud.units.describe()
    return result


@contextmanager
def _named_errors(pipeline: Pipeline) -> Iterator[None]:
    """A stage's :class:`PipelineError` names the pipeline file too."""
    try:
        yield
    except PipelineError as exc:
        raise PipelineError(f"{pipeline.source}: {exc.stage}", exc.message) from None


@contextmanager
def _warnings_to(result: RunResult, on_warning: Callable[[str], None] | None) -> Iterator[None]:
    """Record warnings: TinWarnings go to ``result.warnings`` and ``on_warning`` as they
    happen; other libraries' warnings to ``result.other_warnings``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            for w in caught:
                if issubclass(w.category, TinWarning):
                    text = str(w.message)
                    if text not in result.warnings:
                        result.warnings.append(text)
                        if on_warning is not None:
                            on_warning(text)
                else:
                    text = f"{w.category.__name__}: {w.message}"
                    if text not in result.other_warnings:
                        result.other_warnings.append(text)

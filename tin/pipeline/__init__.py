"""Config-driven pipelines: an ordered list of stages, read -> filters -> triangulate -> writers.

The idea is PDAL's: a pipeline is a list of stages, each a ``type`` with its options.
Files are TOML (JSON accepted). Everything is validated before any work starts, and
outputs appear only when the whole run succeeded::

    >>> from tin.pipeline import load_pipeline, run_pipeline
    >>> pipe = load_pipeline("pipelines/lidar_to_dem.toml",
    ...                      overrides=["pipeline.output_dir=/tmp/out", "dem.resolution=2"])
    >>> result = run_pipeline(pipe)
    >>> [(o.path.name, o.size) for o in result.outputs]

Stage types and their options are listed in :data:`tin.pipeline.spec.STAGES`
(``tin stages`` prints them).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from tin.pipeline.config import (
    Document,
    Override,
    document_from_dict,
    load_document,
    parse_override,
)
from tin.pipeline.errors import ConfigError, PipelineError, Problem
from tin.pipeline.model import Pipeline, Stage
from tin.pipeline.runner import RunResult, run_pipeline
from tin.pipeline.spec import STAGES
from tin.pipeline.validate import build_pipeline

__all__ = [
    "ConfigError",
    "Pipeline",
    "PipelineError",
    "Problem",
    "RunResult",
    "STAGES",
    "Stage",
    "load_pipeline",
    "pipeline_from_dict",
    "run_pipeline",
]


def _overrides(texts: Iterable[str], source: str) -> tuple[list[Override], list[Problem]]:
    parsed: list[Override] = []
    problems: list[Problem] = []
    for text in texts:
        try:
            parsed.append(parse_override(text))
        except ValueError as exc:
            problems.append(Problem(source, None, None, str(exc)))
    return parsed, problems


def _build(doc: Document, overrides: Iterable[str]) -> Pipeline:
    parsed, problems = _overrides(overrides, doc.source)
    try:
        pipeline = build_pipeline(doc, parsed)
    except ConfigError as exc:
        raise ConfigError(problems + exc.problems) from None
    if problems:
        raise ConfigError(problems)
    return pipeline


def load_pipeline(path: str | os.PathLike[str], overrides: Iterable[str] = ()) -> Pipeline:
    """Read and validate a pipeline file; ``overrides`` are ``"STAGE.KEY=VALUE"`` strings.

    Raises :class:`ConfigError` listing every problem found.
    """
    return _build(load_document(path), overrides)


def pipeline_from_dict(
    data: Any,
    *,
    base_dir: str | os.PathLike[str] = ".",
    source: str = "<pipeline>",
    overrides: Iterable[str] = (),
) -> Pipeline:
    """Validate a pipeline given as Python data (the parsed TOML/JSON shape)."""
    doc = document_from_dict(data, source=source, base_dir=Path(base_dir).resolve())
    return _build(doc, overrides)

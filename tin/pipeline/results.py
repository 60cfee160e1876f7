"""What a pipeline run reports: its stages' timings and summaries, the files it wrote and
its counts (the same for an in-memory and a tiled run)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from tin.pipeline.model import Pipeline, Stage

__all__ = ["OutputFile", "RunResult", "StageResult"]


@dataclass(frozen=True)
class StageResult:
    stage: Stage
    seconds: float
    summary: str


@dataclass(frozen=True)
class OutputFile:
    stage: Stage
    path: Path
    size: int


@dataclass
class RunResult:
    """What a run did; ``counts`` has points_in, points_read, points_kept, duplicates,
    vertices, triangles, and mesh_vertices, mesh_triangles of a simplify stage (those that
    apply)."""

    pipeline: Pipeline
    stages: list[StageResult] = field(default_factory=list)
    outputs: list[OutputFile] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)  # TinWarning messages
    other_warnings: list[str] = field(default_factory=list)  # from libraries (numba, rasterio...)
    crs_name: str | None = None
    units: str | None = None
    seconds: float = 0.0
    max_error: float | None = None  # the bound certified by a simplify stage
    commit_seconds: float = 0.0

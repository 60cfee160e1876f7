"""A validated pipeline: :class:`Pipeline` of :class:`Stage` objects with checked options.

Every option of a stage is present in ``Stage.options`` (defaults filled in) with its
value normalised: numbers as floats, lists as tuples, file paths as absolute
:class:`~pathlib.Path` objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tin.pipeline.spec import StageSpec

__all__ = ["Stage", "Pipeline"]


@dataclass
class Stage:
    number: int  # 1-based position in the pipeline
    type: str
    spec: StageSpec
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str | None:
        return self.options.get("name")

    @property
    def ref(self) -> str:
        """What ``--set`` and the summary call the stage: its name, else its type."""
        return self.name or self.type

    @property
    def label(self) -> str:
        if self.name:
            return f'stage {self.number} "{self.name}" ({self.type})'
        return f"stage {self.number} ({self.type})"

    @property
    def category(self) -> str:
        return self.spec.category


@dataclass
class Pipeline:
    source: str
    base_dir: Path
    settings: dict[str, Any]
    stages: list[Stage]

    @property
    def output_dir(self) -> Path:
        return self.settings["output_dir"]

    @property
    def tiled(self) -> bool:
        """A tiled run (:mod:`tin.tiling`): ``tile_size`` is set, or the LAS reader reads
        several files (validation decides it)."""
        return bool(self.settings.get("tiled"))

    def outputs(self) -> list[tuple[Stage, Path]]:
        """``(stage, final path)`` of every writer, in pipeline order."""
        return [(s, s.options["path"]) for s in self.stages if s.category == "write"]

    def inputs(self) -> list[tuple[Stage, Path]]:
        return [(s, s.options["path"]) for s in self.stages if s.category == "read"]

    def describe(self) -> str:
        """The plan, one stage a line, as ``tin run --dry-run`` prints it."""
        lines = [f"pipeline {self.settings.get('name') or self.source}"]
        if self.settings.get("description"):
            lines.append(f"  {self.settings['description']}")
        lines.append(f"  output_dir: {self.output_dir}")
        if self.tiled:
            keys = ("tile_size", "buffer", "workers", "executor", "scheduler", "on_error")
            shown = {k: self.settings.get(k) for k in keys if self.settings.get(k) is not None}
            lines.append("  tiled run: " + ", ".join(f"{k}={_show(v)}" for k, v in shown.items()))
        for stage in self.stages:
            shown = {k: v for k, v in stage.options.items() if k != "name" and v is not None}
            text = ", ".join(f"{k}={_show(v)}" for k, v in shown.items())
            lines.append(
                f"  {stage.number}. {stage.ref}"
                + (f" ({stage.type})" if stage.name else "")
                + (f": {text}" if text else "")
            )
        return "\n".join(lines)


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return repr(value) if isinstance(value, str) else str(value)

"""Errors of pipelines: :class:`ConfigError` (bad configuration, exit 2) and
:class:`PipelineError` (a stage failed while running, exit 1)."""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Problem", "ConfigError", "PipelineError"]


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a configuration: where (file, stage, key) and what."""

    source: str
    stage: str | None
    key: str | None
    message: str

    def __str__(self) -> str:
        where = [self.source]
        if self.stage:
            where.append(self.stage)
        if self.key:
            where.append(f'key "{self.key}"')
        return f"{': '.join(where)}: {self.message}"


class ConfigError(Exception):
    """The configuration (file, ``--set`` or arguments) is wrong. Holds every problem found."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__(self._text())

    def _text(self) -> str:
        if len(self.problems) == 1:
            return str(self.problems[0])
        lines = [f"{len(self.problems)} problems in the configuration:"]
        lines += [f"  - {p}" for p in self.problems]
        return "\n".join(lines)


class PipelineError(Exception):
    """A stage could not do its work (for example: no points left after the filters)."""

    def __init__(self, stage: str, message: str):
        self.stage = stage
        self.message = message
        super().__init__(f"{stage}: {message}")

"""Every exception and warning tin raises, under one root: :class:`TinError`.

Catch ``tin.TinError`` to handle anything tin refuses. The subclasses also derive from the
built-in type that fits them, so ``except ValueError`` (bad values) and ``except OSError``
(unreadable files) keep working:

=========================  ==========================  =====================================
exception                  also a                      raised when
=========================  ==========================  =====================================
:class:`DegenerateInputError`  ``ValueError``          fewer than 3 distinct points, or all
                                                       collinear
:class:`ReadError`         ``OSError``                 a file cannot be read as points
:class:`ConfigError`       ``ValueError``              a pipeline file, ``--set`` or CLI
                                                       argument is wrong (every problem)
:class:`PipelineError`     ``RuntimeError``            a stage could not do its work
:class:`UnitsError`        ``ValueError``              slope, aspect or hillshade asked of
                                                       points in degrees (geographic CRS)
=========================  ==========================  =====================================

:class:`TinWarning` is the category of every warning about the data (no CRS, default
classes, XY/Z unit mismatch); :class:`ConfigWarning`, one of them, of a setting that is
valid but has no effect or looks wrong (it holds the :class:`Problem`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = [
    "ConfigError",
    "ConfigWarning",
    "DegenerateInputError",
    "PipelineError",
    "Problem",
    "ReadError",
    "TinError",
    "TinWarning",
    "UnitsError",
]


class TinError(Exception):
    """The root of every exception tin raises on purpose."""


class TinWarning(UserWarning):
    """Something the user should know about the data (no CRS, default classes, units)."""


class DegenerateInputError(TinError, ValueError):
    """The input cannot be triangulated: fewer than 3 distinct points, or all collinear."""


class ReadError(TinError, OSError):
    """A file cannot be read as points. The message names the file and the problem."""

    def __init__(self, path: object, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    def __str__(self) -> str:  # OSError would format (errno, strerror) otherwise
        return f"{self.path}: {self.problem}"

    def __reduce__(
        self,
    ) -> tuple[Any, tuple[Any, ...]]:  # pickle (process pools) with the two arguments
        return (type(self), (self.path, self.problem))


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


class ConfigError(TinError, ValueError):
    """The configuration (file, ``--set`` or arguments) is wrong. Holds every problem found."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = list(problems)
        super().__init__(self._text())

    def _text(self) -> str:
        if len(self.problems) == 1:
            return str(self.problems[0])
        lines = [f"{len(self.problems)} problems in the configuration:"]
        lines += [f"  - {p}" for p in self.problems]
        return "\n".join(lines)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (type(self), (self.problems,))


class ConfigWarning(TinWarning):
    """A setting that is valid but ignored or suspicious (``idw_k`` with another method,
    a raster of far more cells than points); ``problem`` says where, as for errors."""

    def __init__(self, problem: Problem) -> None:
        super().__init__(str(problem))
        self.problem = problem

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (type(self), (self.problem,))


class PipelineError(TinError, RuntimeError):
    """A stage could not do its work (for example: no points left after the filters)."""

    def __init__(self, stage: str, message: str) -> None:
        self.stage = stage
        self.message = message
        super().__init__(f"{stage}: {message}")

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (type(self), (self.stage, self.message))


class UnitsError(TinError, ValueError):
    """A computation needs other units than the data has: slope, aspect or hillshade of
    points whose XY are degrees (a geographic CRS). The message says how to reproject."""

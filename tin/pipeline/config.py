"""Reading pipeline files (TOML, or JSON for people coming from PDAL) and ``--set`` overrides.

A pipeline document is a ``[pipeline]`` table of settings and an ordered array of
``[[stages]]`` tables, each with a ``type`` and that type's options::

    [pipeline]
    output_dir = "out"

    [[stages]]
    type = "read.las"
    path = "../data_samples/autzen_trim.laz"

    [[stages]]
    type = "triangulate"

    [[stages]]
    type = "write.raster"
    path = "dem.tif"
    resolution = 5.0

JSON takes the same shape (``{"pipeline": {...}, "stages": [...]}``), and also PDAL's
``{"pipeline": [stage, ...]}`` or a bare list of stages.
"""

from __future__ import annotations

import json
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tin._files import input_file_problem
from tin.pipeline.errors import ConfigError, Problem

__all__ = [
    "Document",
    "Override",
    "load_document",
    "document_from_dict",
    "parse_override",
    "parse_value",
]


@dataclass
class Override:
    """One ``--set REF.KEY=VALUE``.

    ``ref`` is a stage name, type or 1-based number, or ``pipeline``.
    """

    ref: str
    key: str
    value: Any
    text: str


@dataclass
class Document:
    """A parsed but not yet validated pipeline file."""

    source: str  # file name for messages ("command line" for tin dem)
    base_dir: Path  # relative paths in the file resolve against this
    settings: Any = field(default_factory=dict)
    stages: Any = field(default_factory=list)
    extra_keys: list[str] = field(default_factory=list)  # unknown top-level keys
    # (stage index or None for [pipeline], key) set on the command line: their relative
    # paths resolve against the working directory, not the config folder.
    from_cli: set[tuple[int | None, str]] = field(default_factory=set)


def load_document(path: str | os.PathLike[str]) -> Document:
    """Parse a ``.toml`` or ``.json`` pipeline file (raises :class:`ConfigError`)."""
    path = Path(path)
    source = str(path)
    problem = input_file_problem(path)
    if problem is not None:
        raise ConfigError([Problem(source, None, None, problem)])
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError([Problem(source, None, None, f"cannot read the file ({exc})")]) from None
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigError(
                [
                    Problem(
                        source,
                        None,
                        None,
                        f"not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})",
                    )
                ]
            ) from None
    else:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError([Problem(source, None, None, f"not valid TOML: {exc}")]) from None
    return document_from_dict(data, source=source, base_dir=path.parent.resolve())


def document_from_dict(data: Any, *, source: str, base_dir: Path) -> Document:
    """Normalise the accepted shapes into a :class:`Document` (structure checked later)."""
    doc = Document(source=source, base_dir=Path(base_dir))
    if isinstance(data, list):  # PDAL: a bare list of stages
        doc.stages = data
        return doc
    if not isinstance(data, dict):
        raise ConfigError(
            [Problem(source, None, None, "must be a table with [pipeline] and [[stages]]")]
        )
    settings = data.get("pipeline", {})
    if isinstance(settings, list):  # PDAL: {"pipeline": [stages]}
        doc.stages = settings
        settings = {}
    else:
        doc.stages = data.get("stages", [])
    doc.settings = settings
    doc.extra_keys = [k for k in data if k not in ("pipeline", "stages")]
    return doc


def parse_value(text: str) -> Any:
    """A ``--set`` value: TOML syntax (``2``, ``2.5``, ``true``, ``[2, 9]``, ``nan``), else a
    string."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def parse_override(text: str) -> Override:
    """Parse ``REF.KEY=VALUE``; raises ``ValueError`` with a readable reason."""
    if "=" not in text:
        raise ValueError(f"--set {text!r}: expected STAGE.KEY=VALUE")
    target, value = text.split("=", 1)
    target = target.strip()
    if "." not in target:
        raise ValueError(
            f"--set {text!r}: expected STAGE.KEY=VALUE (STAGE is a stage name, "
            'type or number, or "pipeline")'
        )
    ref, key = target.rsplit(".", 1)
    if not ref or not key:
        raise ValueError(f"--set {text!r}: expected STAGE.KEY=VALUE")
    return Override(ref=ref, key=key, value=parse_value(value.strip()), text=text)

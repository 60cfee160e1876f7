"""Argument types shared by the subcommands (argparse ``type=`` functions)."""

from __future__ import annotations

import argparse

__all__ = ["add_constraint_options", "classes_arg", "max_edge_arg", "triangulate_stage"]

CONSTRAINT_FLAGS = {
    "breaklines": "line file whose edges become TIN edges (3D lines keep their z); repeatable",
    "boundary": "polygon file the TIN is clipped to (nodata outside)",
    "holes": "polygon file whose inside is left out; repeatable",
    "lakes": "polygon file: flat at its z attribute, else the lowest shore height; repeatable",
}
"""The constraint flags of ``tin dem``, ``tin contours`` and ``tin mesh``: the keys of the
``triangulate`` stage of the same name (:mod:`tin.pipeline.constraints`)."""


def add_constraint_options(parser: argparse.ArgumentParser) -> None:
    """``--breaklines``, ``--boundary``, ``--holes`` and ``--lakes`` (vector files)."""
    group = parser.add_argument_group(
        "constraints (vector files: .gpkg, .shp, .geojson, .fgb; reprojected to the points' "
        "CRS; checked before any point is read)"
    )
    for key, text in CONSTRAINT_FLAGS.items():
        group.add_argument(f"--{key}", action="append", metavar="FILE", help=text)


def triangulate_stage(args: argparse.Namespace) -> dict[str, object]:
    """The ``triangulate`` stage of a one-line command, with the constraint flags given."""
    stage: dict[str, object] = {"type": "triangulate"}
    for key in CONSTRAINT_FLAGS:
        files = getattr(args, key, None)
        if files:
            stage[key] = list(files)
    return stage


def max_edge_arg(text: str) -> float | str:
    """``--max-edge``: a length (CRS units), ``auto`` or ``none``."""
    if text.strip().lower() in ("auto", "none"):
        return text.strip().lower()
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a length, auto or none (e.g. --max-edge 20)"
        ) from None


def classes_arg(text: str) -> str | list[int]:
    """``--classes``: ``auto``, ``all`` or comma-separated LAS class codes."""
    if text in ("auto", "all"):
        return text
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected auto, all or comma-separated class codes like 2,9"
        ) from None

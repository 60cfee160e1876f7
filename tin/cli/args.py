"""Argument types shared by the subcommands (argparse ``type=`` functions)."""

from __future__ import annotations

import argparse
import os
import re
from collections.abc import Callable

__all__ = [
    "add_constraint_options",
    "add_tiling_options",
    "classes_arg",
    "max_edge_arg",
    "triangulate_stage",
    "vector_source_arg",
]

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
        "CRS; checked before any point is read; every layer of a file is read, one with "
        "'FILE|layername=NAME' or 'FILE|layerid=N', quoted)"
    )
    for key, text in CONSTRAINT_FLAGS.items():
        group.add_argument(
            f"--{key}", action="append", metavar="FILE", type=vector_source_arg, help=text
        )


def add_tiling_options(
    parser: argparse.ArgumentParser,
    title: str,
    *,
    length: Callable[[str], float | str],
    buffer_help: str,
    work_dir_help: str,
    on_error: bool,
) -> None:
    """The group of tiled-run flags of ``tin dem`` and ``tin ground``: ``--tile-size``,
    ``--buffer`` (``length``: their argparse type, CRS units or ``auto``), ``--workers``,
    ``--executor``, ``--scheduler``, ``--on-error`` (only if ``on_error``) and
    ``--work-dir``; their dests are the tiled settings of the same names."""
    tiled = parser.add_argument_group(title)
    tiled.add_argument(
        "--tile-size", dest="tile_size", type=length, help="tile side in CRS units, or auto"
    )
    tiled.add_argument("--buffer", type=length, help=buffer_help)
    tiled.add_argument("--workers", type=int, help="worker processes (default: every core)")
    tiled.add_argument("--executor", choices=("local", "dask"), help="local pool (default) or Dask")
    tiled.add_argument("--scheduler", help="Dask scheduler address tcp://host:port")
    if on_error:
        tiled.add_argument(
            "--on-error",
            dest="on_error",
            choices=("fail", "skip"),
            help="a failed tile: stop or skip",
        )
    tiled.add_argument("--work-dir", dest="work_dir", help=work_dir_help)


_LAYER_SUFFIX = re.compile(r"^(?P<path>.+?)\|(?P<key>[A-Za-z_]+)=(?P<value>.*)$", re.DOTALL)


def vector_source_arg(text: str) -> str | dict[str, object]:
    """A constraint flag's value: a vector file, or a file and one of its layers in the
    form QGIS writes data sources, ``FILE|layername=NAME`` or ``FILE|layerid=N`` (0-based
    index). ``|`` cannot be part of a Windows path, and a drive letter's ``:`` stays
    unambiguous. An existing file whose name holds ``|`` is taken as it is.

    Returns the path, or ``{"path": ..., "layer": ...}`` (the ``triangulate`` stage's
    table form, :class:`tin.pipeline.spec.VectorSource`)."""
    match = _LAYER_SUFFIX.match(text)
    if match is None or os.path.lexists(text):
        return text
    path, key, value = match["path"], match["key"], match["value"]
    if key == "layername":
        if not value:
            raise argparse.ArgumentTypeError(f"{text!r}: the layer name after layername= is empty")
        return {"path": path, "layer": value}
    if key == "layerid":
        if not value.isdigit():
            raise argparse.ArgumentTypeError(
                f"{text!r}: layerid must be a 0-based layer index, got {value!r}"
            )
        return {"path": path, "layer": int(value)}
    raise argparse.ArgumentTypeError(
        f"{text!r}: unknown {key!r} after '|' (choose a layer with FILE|layername=NAME or "
        "FILE|layerid=N)"
    )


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

"""``tin contours`` and ``tin voronoi``: points to a vector file in one line.

Each builds the pipeline read -> triangulate -> ``write.contours`` / ``write.voronoi``
(see :mod:`tin.analysis.vector` for the layers) and runs it like ``tin dem``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tin.cli.exits import EXIT_CONFIG, Failure

if TYPE_CHECKING:
    from tin.cli.main import _Subparsers

__all__ = ["add_vector_commands", "cmd_contours", "cmd_voronoi"]

_INPUTS = ".las/.laz, .xyz/.csv/.txt or .tif"


def add_vector_commands(sub: _Subparsers, parents: list[argparse.ArgumentParser]) -> None:
    """Register ``contours`` and ``voronoi`` on the ``tin`` parser."""
    from tin.cli.args import max_edge_arg

    contours = sub.add_parser(
        "contours",
        parents=parents,
        help="points to contour lines (GeoPackage/GeoJSON/Shapefile/FlatGeobuf)",
        description="Triangulate INPUT and write its contour lines to OUTPUT.",
    )
    _common(contours)
    contours.add_argument(
        "--interval", "-i", type=float, required=True, help="vertical spacing, z units"
    )
    contours.add_argument("--base", type=float, help="a level every interval from this (0)")
    contours.add_argument(
        "--max-edge",
        dest="max_edge",
        type=max_edge_arg,
        help="leave triangles with a longer edge out: a length, auto (default) or none",
    )
    from tin.cli.args import add_constraint_options

    add_constraint_options(contours)
    contours.set_defaults(func=cmd_contours)
    voronoi = sub.add_parser(
        "voronoi",
        parents=parents,
        help="points to Voronoi cells (GeoPackage/GeoJSON/Shapefile/FlatGeobuf)",
        description="Triangulate INPUT and write the Voronoi cell of every point to OUTPUT.",
    )
    _common(voronoi)
    voronoi.add_argument(
        "--bounds",
        type=float,
        nargs=4,
        metavar=("LEFT", "BOTTOM", "RIGHT", "TOP"),
        help="clip box; default: the points' box grown by 10 %%",
    )
    add_constraint_options(voronoi)  # a boundary and holes clip the cells too
    voronoi.set_defaults(func=cmd_voronoi)


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", help=_INPUTS)
    parser.add_argument(
        "output", help="output .gpkg, .shp or .fgb (these need pyogrio) or .geojson"
    )
    parser.add_argument("--classes", help="LAS classes: auto (default), all, or 2,9")
    parser.add_argument("--crs", help="assign a CRS (e.g. EPSG:2994)")
    parser.add_argument("--z-factor", dest="z_factor", type=float, help="multiply z (unit fix)")


def _read_stage(args: argparse.Namespace) -> dict[str, Any]:
    from tin._files import input_file_problem
    from tin.cli.args import classes_arg
    from tin.io import format_of

    problem = input_file_problem(args.input) if os.path.lexists(args.input) else None
    kind = format_of(args.input)
    if problem is not None or kind is None:
        why = problem or f"unknown input type {Path(args.input).suffix!r} (use {_INPUTS})"
        raise Failure(EXIT_CONFIG, f"input file {args.input}: {why}")
    read: dict[str, Any] = {"type": f"read.{kind}", "path": args.input}
    if args.classes is not None:
        try:
            read["classes"] = classes_arg(args.classes)
        except argparse.ArgumentTypeError as exc:
            raise Failure(EXIT_CONFIG, str(exc)) from None
    return read


def _run(args: argparse.Namespace, write: dict[str, Any], keys: tuple[str, ...]) -> int:
    from tin.cli.args import triangulate_stage
    from tin.cli.run import _copy_given, _dem_flags, _run_and_report, _validated
    from tin.pipeline import pipeline_from_dict

    read = _read_stage(args)
    _copy_given(args, ("crs", "z_factor"), read)
    _copy_given(args, keys, write)
    write["path"] = args.output
    settings = {"name": f"tin {args.command} {Path(args.input).name}", "overwrite": args.overwrite}
    tri = triangulate_stage(args)
    data = {"pipeline": settings, "stages": [read, tri, write]}
    source = f"tin {args.command}"
    flags = _dem_flags(settings, read, write, tri)
    pipeline = _validated(
        lambda: pipeline_from_dict(data, base_dir=Path.cwd(), source=source), flags
    )
    return _run_and_report(pipeline, args, flags)


def cmd_contours(args: argparse.Namespace) -> int:
    """``tin contours INPUT OUT.gpkg --interval I``."""
    return _run(args, {"type": "write.contours"}, ("interval", "base", "max_edge"))


def cmd_voronoi(args: argparse.Namespace) -> int:
    """``tin voronoi INPUT OUT.gpkg``."""
    return _run(args, {"type": "write.voronoi"}, ("bounds",))

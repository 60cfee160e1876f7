"""``tin mesh INPUT... OUT.{ply,obj,glb}``: points or a DEM to a mesh in one line.

The pipeline read -> triangulate -> ``simplify`` (with ``--max-error``,
``--max-triangles`` or ``--max-vertices``) -> ``write.mesh``, run like ``tin dem``: the
same readers and reader options (LAS/LAZ keep the ground class by default), validation,
progress, temporary file renamed into place and exit codes, and the same constraint
flags (``--breaklines``, ``--boundary``, ``--holes``, ``--lakes``: a constrained TIN,
whose constrained vertices and edges the simplification keeps). A GeoTIFF with a limit
and no constraints is simplified on its grid (:meth:`tin.TIN.from_raster`). The summary
ends with the mesh's triangles, vertices, the certified max error and the file written.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tin.cli.main import _Subparsers
    from tin.pipeline import RunResult

__all__ = ["add_mesh_command", "cmd_mesh"]

_LIMITS = ("max_error", "max_triangles", "max_vertices")


def add_mesh_command(sub: _Subparsers, parents: list[argparse.ArgumentParser]) -> None:
    """Register ``tin mesh`` on the ``tin`` parser."""
    from tin.cli.args import add_constraint_options, classes_arg
    from tin.io.las import RETURNS

    mesh = sub.add_parser(
        "mesh",
        parents=parents,
        help="points or a DEM to a PLY/OBJ/GLB mesh, simplified within a certified error",
        description="Triangulate INPUT and write the TIN to OUTPUT (.ply, .obj or .glb). "
        "With --max-error (or a count limit) the mesh is simplified by greedy insertion: "
        "every input point (every valid DEM cell) is within the reported max error of it.",
    )
    mesh.add_argument("input", nargs="+", help=".las/.laz, .xyz/.csv/.txt or .tif")
    mesh.add_argument("output", help="output .ply, .obj or .glb")
    mesh.add_argument(
        "--max-error",
        dest="max_error",
        type=float,
        metavar="E",
        help="largest vertical distance (z units) from any input point to the mesh",
    )
    mesh.add_argument(
        "--max-triangles",
        dest="max_triangles",
        type=int,
        metavar="N",
        help="stop at N triangles (the reported max error may then exceed --max-error)",
    )
    mesh.add_argument(
        "--max-vertices", dest="max_vertices", type=int, metavar="N", help="stop at N vertices"
    )
    mesh.add_argument(
        "--classes", type=classes_arg, help="LAS classes: auto (default: ground), all, or 2,9"
    )
    mesh.add_argument("--returns", choices=RETURNS)
    mesh.add_argument("--crs", help="assign a CRS (e.g. EPSG:2994)")
    mesh.add_argument("--z-factor", dest="z_factor", type=float, help="multiply z (unit fix)")
    add_constraint_options(mesh)
    mesh.set_defaults(func=cmd_mesh)


def cmd_mesh(args: argparse.Namespace) -> int:
    """``tin mesh INPUT... OUTPUT [--max-error E] [--max-triangles N] [--max-vertices N]
    [--breaklines FILE] [--boundary FILE] [--holes FILE] [--lakes FILE]``."""
    from tin.cli.args import triangulate_stage
    from tin.cli.run import (
        _copy_given,
        _names_several,
        _one_reader,
        _run_and_report,
        _tiled_reader,
        _validated,
    )
    from tin.pipeline import pipeline_from_dict

    tiled = len(args.input) > 1 or _names_several(args.input[0])
    read = _tiled_reader(args.input) if tiled else _one_reader(args.input[0])
    if args.classes is not None:
        read["classes"] = args.classes
    _copy_given(args, ("returns", "crs", "z_factor"), read)
    stages: list[dict[str, Any]] = [read, triangulate_stage(args)]
    if any(getattr(args, k) is not None for k in _LIMITS):
        simplify: dict[str, Any] = {"type": "simplify"}
        _copy_given(args, _LIMITS, simplify)
        stages.append(simplify)
    stages.append({"type": "write.mesh", "path": args.output})
    name = Path(args.input[0]).name + (
        f" and {len(args.input) - 1} more" if len(args.input) > 1 else ""
    )
    settings: dict[str, Any] = {"name": f"tin mesh {name}", "overwrite": args.overwrite}
    if tiled:
        settings["tile_size"] = "auto"  # as tin dem
    data = {"pipeline": settings, "stages": stages}
    flags = _flags(settings, stages)
    pipeline = _validated(
        lambda: pipeline_from_dict(data, base_dir=Path.cwd(), source="tin mesh"), flags
    )
    return _run_and_report(pipeline, args, flags, after=_mesh_facts)


def _flags(settings: dict[str, Any], stages: list[dict[str, Any]]) -> dict[tuple[str, str], str]:
    """Which flag set each key (problems name the flag, not the key)."""
    flags = {("[pipeline]", key): "--" + key.replace("_", "-") for key in settings}
    for number, stage in enumerate(stages, start=1):
        label = f"stage {number} ({stage['type']})"
        for key in stage:
            if key not in ("type", "name"):
                flags[(label, key)] = "--" + key.replace("_", "-")
    flags[(f"stage 1 ({stages[0]['type']})", "path")] = "INPUT"
    flags[(f"stage {len(stages)} (write.mesh)", "path")] = "OUTPUT"
    for key in _LIMITS:  # also for problems found while running (a count below the hull's)
        flags[("stage 3 (simplify)", key)] = "--" + key.replace("_", "-")
    return flags


def _mesh_facts(result: RunResult) -> list[str]:
    """The closing line: the mesh written, with its certified max error."""
    from tin.cli import console

    c = result.counts
    triangles = c.get("mesh_triangles", c.get("triangles"))
    vertices = c.get("mesh_vertices", c.get("vertices"))
    if result.max_error is None:
        error = "max error 0 (every point kept)"
    else:
        error = f"certified max error {result.max_error:.6g} (z units)"
    where = ", ".join(console.shown_path(o.path) for o in result.outputs)
    if triangles is None or vertices is None:
        return [f"mesh -> {where}"]
    return [f"mesh: {triangles:,} triangles, {vertices:,} vertices, {error} -> {where}"]

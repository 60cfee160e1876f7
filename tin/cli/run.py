"""``tin run`` (a pipeline file) and ``tin dem`` (points to one GeoTIFF), and the summary."""

from __future__ import annotations

import argparse
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tin.cli import console
from tin.cli.args import triangulate_stage
from tin.cli.exits import EXIT_CONFIG, EXIT_OK, Failure

if TYPE_CHECKING:
    from tin.errors import ConfigError, Problem
    from tin.pipeline import Pipeline, RunResult

__all__ = ["cmd_dem", "cmd_run"]

# (stage label or "[pipeline]", key) -> the command-line flag that set it (tin dem)
Flags = dict[tuple[str, str], str]


def cmd_run(args: argparse.Namespace) -> int:
    """``tin run CONFIG [--set ...] [--overwrite]``: validate the pipeline file, then run it."""
    from tin.pipeline import load_pipeline

    overrides = list(args.set or ())
    if args.overwrite:
        overrides.append("pipeline.overwrite=true")
    pipeline = _validated(lambda: load_pipeline(args.config, overrides=overrides))
    return _run_and_report(pipeline, args)


_TILING_KEYS = ("tile_size", "buffer", "workers", "executor", "scheduler", "on_error", "work_dir")


def cmd_dem(args: argparse.Namespace) -> int:
    """``tin dem INPUT... OUTPUT -r RES``: a read -> triangulate -> write.raster pipeline,
    tiled for several LAS/LAZ inputs or with ``--tile-size``."""
    from tin.pipeline import pipeline_from_dict

    tiled = len(args.input) > 1 or any(getattr(args, k) is not None for k in _TILING_KEYS)
    tiled = tiled or _names_several(args.input[0])
    read = _tiled_reader(args.input) if tiled else _one_reader(args.input[0])
    if args.classes is not None:
        read["classes"] = args.classes
    write: dict[str, Any] = {
        "type": "write.raster",
        "path": args.output,
        "band": args.band,
        "resolution": args.resolution,
    }
    _copy_given(args, ("returns", "crs", "z_factor"), read)
    _copy_given(args, ("max_edge", "nodata", "dtype", "slope_method", "method"), write)
    _copy_given(args, ("idw_power", "idw_radius", "idw_k"), write)
    _copy_given(args, ("crs_out",), read)
    _copy_given(args, ("bounds", "units", "azimuth", "altitude", "cog"), write)
    name = Path(args.input[0]).name + (
        f" and {len(args.input) - 1} more" if len(args.input) > 1 else ""
    )
    settings: dict[str, Any] = {"name": f"tin dem {name}", "overwrite": args.overwrite}
    _copy_given(args, _TILING_KEYS, settings)
    if tiled:
        settings.setdefault("tile_size", "auto")
    tri = triangulate_stage(args)
    data = {"pipeline": settings, "stages": [read, tri, write]}
    flags = _dem_flags(settings, read, write, tri)
    pipeline = _validated(
        lambda: pipeline_from_dict(data, base_dir=Path.cwd(), source="tin dem"), flags
    )
    return _run_and_report(pipeline, args, flags)


def _dem_flags(
    settings: dict[str, Any],
    read: dict[str, Any],
    write: dict[str, Any],
    tri: dict[str, Any] | None = None,
) -> Flags:
    """Which flag of ``tin dem`` (or ``tin contours``) set each key: problems name the
    flag, not the key."""
    flags: Flags = {}
    for where, options in (
        ("[pipeline]", settings),
        (f"stage 1 ({read['type']})", read),
        ("stage 2 (triangulate)", tri or {}),
        (f"stage 3 ({write['type']})", write),
    ):
        for key in options:
            if key not in ("type", "name"):
                flags[(where, key)] = "--" + key.replace("_", "-")
    flags[(f"stage 1 ({read['type']})", "path")] = "INPUT"
    flags[(f"stage 3 ({write['type']})", "path")] = "OUTPUT"
    return flags


def _flagged(problem: Problem, flags: Flags) -> Problem:
    """``problem`` naming the flag that set its key, if a flag did."""
    from tin.errors import Problem

    flag = flags.get((problem.stage or "", problem.key or ""))
    if flag is None:
        return problem
    return Problem(problem.source, flag, None, problem.message)


def _flagged_error(exc: ConfigError, flags: Flags) -> ConfigError:
    from tin.errors import ConfigError

    return ConfigError([_flagged(p, flags) for p in exc.problems])


def _flagged_text(text: str, flags: Flags) -> str:
    """A warning's text (``source: stage: key "k": message``) naming the flag instead."""
    for (stage, key), flag in flags.items():
        text = text.replace(f'{stage}: key "{key}": ', f"{flag}: ", 1)
    return text


def _names_several(text: str) -> bool:
    """A glob, or a folder: the inputs of a tiled run."""
    return any(c in text for c in "*?[") or os.path.isdir(text)


def _tiled_reader(inputs: list[str]) -> dict[str, Any]:
    return {"type": "read.las", "path": inputs if len(inputs) > 1 else inputs[0]}


def _one_reader(text: str) -> dict[str, Any]:
    """The read stage of a one-file run; its type from the file's suffix."""
    from tin._files import input_file_problem
    from tin.io import format_of

    # An existing input that cannot be read (a fifo...) says so whatever its suffix.
    problem = input_file_problem(text) if os.path.lexists(text) else None
    if problem is not None:
        raise Failure(EXIT_CONFIG, f"input file {text}: {problem}")
    kind = format_of(text)
    if kind is None:
        raise Failure(
            EXIT_CONFIG,
            f"{text}: unknown input type {Path(text).suffix!r}"
            " (use .las/.laz, .xyz/.csv/.txt or .tif)",
        )
    return {"type": f"read.{kind}", "path": text}


def _copy_given(args: argparse.Namespace, keys: tuple[str, ...], stage: dict[str, Any]) -> None:
    """Copy the arguments given on the command line (not ``None``) into ``stage``."""
    for key in keys:
        value = getattr(args, key)
        if value is not None:
            stage[key] = value


def _validated(build: Callable[[], Pipeline], flags: Flags | None = None) -> Pipeline:
    """``build()``, printing its deprecation warnings (old option keys) and its
    warnings about settings without effect (:class:`~tin.errors.ConfigWarning`); problems
    and warnings about keys a flag set name the flag."""
    from tin.errors import ConfigError, ConfigWarning

    flags = flags or {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            pipeline = build()
        except ConfigError as exc:
            raise _flagged_error(exc, flags) from None
    for w in caught:
        if issubclass(w.category, DeprecationWarning):
            console.warning(str(w.message))
        elif isinstance(w.message, ConfigWarning):
            console.warning(str(_flagged(w.message.problem, flags)))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return pipeline


def _run_and_report(
    pipeline: Pipeline,
    args: argparse.Namespace,
    flags: Flags | None = None,
    after: Callable[[RunResult], list[str]] | None = None,
) -> int:
    """Check the pipeline against the machine (:func:`tin.pipeline.preflight.preflight`:
    rc 2 before any point is read), then print the plan (``--dry-run``) or run it;
    ``after`` gives lines that close the summary (``tin mesh``: the mesh written)."""
    from tin.errors import ConfigError
    from tin.pipeline import run_pipeline
    from tin.pipeline.preflight import preflight
    from tin.progress import Progress, progress_enabled

    flags = flags or {}
    try:
        checked = preflight(pipeline)
    except ConfigError as exc:
        raise _flagged_error(exc, flags) from None
    for problem in checked.warnings:
        console.warning(str(_flagged(problem, flags)))
    if args.dry_run:
        out = console.stdout()
        out.print(console.escape(pipeline.describe()))
        for line in checked.lines:
            out.print(console.escape(line))
        out.print("dry run: configuration is valid; nothing was read or written")
        return EXIT_OK
    progress = Progress(enabled=progress_enabled(args.quiet))
    args.resumable = pipeline.tiled  # a Ctrl-C message says a re-run resumes

    def warn(text: str) -> None:
        text = _flagged_text(text, flags)
        progress.print(f"warning: {text}") if progress.enabled else console.warning(text)

    try:
        result = run_pipeline(pipeline, progress=progress, on_warning=warn, checked=checked)
    except ConfigError as exc:  # found once the points were read (a grid's free space)
        raise Failure(
            EXIT_CONFIG, f"{_flagged_error(exc, flags)}\nno outputs were written"
        ) from None
    if args.debug:
        for text in result.other_warnings:
            console.warning(text)
    if not args.quiet:
        _print_summary(result)
        for line in after(result) if after is not None else ():
            console.stdout().print(console.escape(line))
    return EXIT_OK


def _print_summary(result: RunResult) -> None:
    from rich.table import Table

    out = console.stdout()
    name = result.pipeline.settings.get("name") or Path(result.pipeline.source).name
    table = Table(
        title=f"tin run: {name}",
        title_justify="left",
        show_edge=False,
        pad_edge=False,
        box=None,
        header_style="bold",
    )
    table.add_column("#", justify="right")
    table.add_column("stage")
    table.add_column("result", overflow="fold")
    table.add_column("time", justify="right")
    for item in result.stages:
        table.add_row(str(item.stage.number), item.stage.ref, item.summary, f"{item.seconds:.2f} s")
    out.print(table)
    facts = _count_facts(result.counts)
    if facts:
        out.print(", ".join(facts))
    if result.crs_name or result.units:
        out.print(f"CRS: {result.crs_name or 'none'}; {result.units}")
    if result.outputs:
        out.print("outputs:")
        for output in result.outputs:
            shown = console.escape(console.shown_path(output.path))
            out.print(f"  {shown}  ({console.human_size(output.size)})")
    out.print(
        f"done in {result.seconds:.2f} s (outputs renamed into place in "
        f"{result.commit_seconds:.2f} s)"
    )


def _count_facts(c: dict[str, int]) -> list[str]:
    """``points in 1,000``, ``kept 900``, ... for the counts a run recorded."""
    facts = []
    if "points_in" in c:
        facts.append(f"points in {c['points_in']:,}")
    if "points_kept" in c:
        kept = f"kept {c['points_kept']:,}"
        if c.get("points_read", c["points_kept"]) != c["points_kept"]:
            kept += f" ({c['points_read']:,} after the read filters)"
        facts.append(kept)
    if "duplicates" in c:
        facts.append(f"duplicates merged {c['duplicates']:,}")
    if "triangles" in c:
        facts.append(f"triangles {c['triangles']:,}")
    return facts

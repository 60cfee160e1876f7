"""The ``tin`` command line: the parser, ``main`` and how errors become exit codes.

The commands live beside this module: :mod:`tin.cli.run` (``tin run``, ``tin dem``),
:mod:`tin.cli.info` (``tin info``) and :mod:`tin.cli.stages` (``tin stages``); output
helpers are in :mod:`tin.cli.console`.

Exit codes (:mod:`tin.cli.exits`): 0 success; 2 bad configuration or arguments; 1 failure
while running; 130 interrupted (Ctrl-C). Expected errors print one clear message;
``--debug`` adds the traceback. Nothing heavy is imported until a command runs, so
``tin --help`` and ``tin --version`` start fast.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NoReturn, cast

from tin.cli import console
from tin.cli.args import add_constraint_options, add_tiling_options, classes_arg, max_edge_arg
from tin.cli.exits import EXIT_BROKEN_PIPE, EXIT_CONFIG, EXIT_FAILED, EXIT_INTERRUPTED, Failure
from tin.cli.ground import add_ground_command
from tin.cli.info import cmd_info
from tin.cli.interrupts import Interrupts, caused_by_interrupt
from tin.cli.mesh import add_mesh_command
from tin.cli.run import cmd_dem, cmd_run
from tin.cli.stages import cmd_stages
from tin.cli.vector import add_vector_commands
from tin.suggest import did_you_mean

if TYPE_CHECKING:
    from typing import TypeAlias

    from tin.errors import ConfigError

    _Subparsers: TypeAlias = argparse._SubParsersAction[argparse.ArgumentParser]

__all__ = ["build_parser", "main"]

Command = Callable[[argparse.Namespace], int]


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``tin`` and ``python -m tin``; returns the exit code.

    Ctrl-C handling is installed first, before the parser (whose choices import numpy)
    is built: an interruption at any point exits 130 with one line and no traceback.
    """
    with Interrupts() as interrupts:
        try:
            parser = build_parser()
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:  # argparse: 2 for bad arguments, 0 for --help
                return int(exc.code or 0)
        except KeyboardInterrupt:
            return _interrupted(debug=False)
        return _guarded(args.func, args, interrupts)


# ---------------------------------------------------------------------------- errors
def _expected_errors() -> tuple[type[BaseException], ...]:
    from tin.errors import DegenerateInputError, PipelineError, ReadError

    return (ReadError, PipelineError, DegenerateInputError, OSError)


def _reader_left() -> int:
    """stdout's reader closed the pipe: stop quietly, as a command killed by SIGPIPE does
    (exit 141), with stdout pointed at /dev/null so the final flush cannot fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
    return EXIT_BROKEN_PIPE


def _interrupted(debug: bool, resumable: bool = False) -> int:
    if debug:
        traceback.print_exc()
    resume = "; run the same command again to resume (finished tiles are kept)"
    console.error(
        "interrupted; no outputs were written and earlier outputs are untouched"
        + (resume if resumable else "")
    )
    return EXIT_INTERRUPTED


def _guarded(func: Command, args: argparse.Namespace, interrupts: Interrupts) -> int:
    """Run a command; turn each kind of error into its message and exit code.

    Any error after a Ctrl-C counts as the interruption (a library may have turned the
    ``KeyboardInterrupt`` into an error of its own)."""
    from tin._warmup import compile_notice
    from tin.errors import ConfigError

    try:
        with compile_notice(args):  # a cold numba cache: say so before the stall
            code = func(args)
        sys.stdout.flush()  # a pipe is block-buffered: a closed reader shows here, not at exit
        return code
    except BaseException as exc:
        if isinstance(exc, (SystemExit, GeneratorExit)):
            raise
        if isinstance(exc, BrokenPipeError):  # `tin info --json | head`: the reader left
            return _reader_left()
        if interrupts.seen or caused_by_interrupt(exc):
            return _interrupted(args.debug, getattr(args, "resumable", False))
        if isinstance(exc, ConfigError):
            _traceback_if(args)
            _print_config_error(exc)
            return EXIT_CONFIG
        if isinstance(exc, Failure):
            console.error(str(exc))
            return exc.code
        _traceback_if(args)
        if isinstance(exc, _expected_errors()):
            written = "" if getattr(args, "command", "") == "info" else "\nno outputs were written"
            console.error(f"{exc}{written}")
        else:  # a bug: say so briefly, the traceback is one flag away
            console.error(
                f"internal error: {type(exc).__name__}: {exc}"
                + ("" if args.debug else " (run with --debug for the traceback)")
            )
        return EXIT_FAILED


def _traceback_if(args: argparse.Namespace) -> None:
    if args.debug:
        traceback.print_exc()


def _print_config_error(exc: ConfigError) -> None:
    err = console.stderr()
    if len(exc.problems) == 1:
        err.print(f"[bold red]error:[/] {console.escape(str(exc.problems[0]))}")
    else:
        err.print(f"[bold red]error:[/] {len(exc.problems)} problems in the configuration:")
        for problem in exc.problems:
            err.print(f"  - {console.escape(str(problem))}")
    err.print("nothing was read or written")


# ---------------------------------------------------------------------------- parser
class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` without abbreviated options (``--res`` is not
    ``--resolution``: a future option could make it ambiguous) whose "unrecognized
    arguments" error suggests the closest option of the command, as the pipeline
    validator does for keys."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self._command: str | None = None

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        words = list(sys.argv[1:] if args is None else args)
        commands = self._commands()
        self._command = next((w for w in words if w in commands), None)
        return super().parse_known_args(words, namespace)

    def _commands(self) -> dict[str, argparse.ArgumentParser]:
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                return dict(action.choices)
        return {}

    def error(self, message: str) -> NoReturn:
        """Exit 2 with ``message``; for unknown options, with the usage of the command
        and the closest known option of each (``--max-egde: did you mean "--max-edge"?``)."""
        prefix = "unrecognized arguments: "
        command = self._commands().get(self._command or "", self)
        if not message.startswith(prefix):
            super().error(message)
        known = [o for a in command._actions for o in a.option_strings if o.startswith("--")]
        for word in message[len(prefix) :].split():
            hint = did_you_mean(word.split("=")[0], known) if word.startswith("-") else ""
            if hint:
                message += f"\n  {word}:{hint[1:]}"
        argparse.ArgumentParser.error(command, message)


def build_parser() -> argparse.ArgumentParser:
    """The ``tin`` parser with its four commands (``run``, ``info``, ``dem``, ``stages``)."""
    from tin._version import __version__

    common = _Parser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    runopts = _Parser(add_help=False)
    runopts.add_argument(
        "--dry-run", action="store_true", help="validate and print the plan; read and write nothing"
    )
    runopts.add_argument(
        "--overwrite",
        action="store_true",
        help="replace outputs that exist and are read-only (links are always written through)",
    )
    runopts.add_argument(
        "--quiet",
        "-q",
        action="store_true",
        help="no progress bars and no summary (warnings and errors still shown)",
    )
    parser = _Parser(
        prog="tin", description="Exact terrain models from LiDAR and elevation points."
    )
    parser.add_argument("--version", action="version", version=f"tin {__version__}")
    # Each command's parser is a _Parser too (argparse makes them of the parent's class).
    sub = cast(
        "_Subparsers", parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    )
    _add_run(sub, [common, runopts])
    _add_info(sub, [common])
    _add_dem(sub, [common, runopts])
    _add_stages(sub, [common])
    add_vector_commands(sub, [common, runopts])  # tin contours, tin voronoi
    add_ground_command(sub, [common, runopts])
    add_mesh_command(sub, [common, runopts])
    return parser


def _add_run(sub: _Subparsers, parents: list[argparse.ArgumentParser]) -> None:
    run = sub.add_parser(
        "run",
        parents=parents,
        help="run a pipeline file (TOML or JSON)",
        description="Run a pipeline: read -> filters -> triangulate -> outputs.",
    )
    run.add_argument("config", help="pipeline file (.toml or .json)")
    run.add_argument(
        "--set",
        action="append",
        metavar="STAGE.KEY=VALUE",
        help="override an option; STAGE is a stage name, type or number, or "
        "'pipeline' (e.g. --set pipeline.output_dir=out --set dem.resolution=2). "
        "Values use TOML syntax. Input paths and output_dir given here are "
        "relative to the current folder; writer paths stay relative to output_dir",
    )
    run.set_defaults(func=cmd_run)


def _add_info(sub: _Subparsers, parents: list[argparse.ArgumentParser]) -> None:
    info = sub.add_parser(
        "info", parents=parents, help="describe a LAS/LAZ, GeoTIFF, text or vector file"
    )
    info.add_argument("file")
    info.add_argument("--json", action="store_true", help="print the facts as JSON")
    info.set_defaults(func=cmd_info)


def _add_dem(sub: _Subparsers, parents: list[argparse.ArgumentParser]) -> None:
    from tin.io.las import RETURNS
    from tin.surface.bands import BANDS, INTERPOLATION_METHODS, SLOPE_METHODS, SLOPE_UNITS

    dem = sub.add_parser(
        "dem",
        parents=parents,
        help="points to a GeoTIFF in one line",
        description="Triangulate INPUT and write one raster band to OUTPUT. Several LAS/LAZ "
        "inputs (files, globs or folders), or --tile-size, make a tiled run: certified equal "
        "to one global run, with memory bounded by a tile.",
    )
    dem.add_argument(
        "input",
        nargs="+",
        help=".las/.laz, .xyz/.csv/.txt or .tif; or several LAS/LAZ files, globs or folders",
    )
    dem.add_argument("output", help="output .tif")
    dem.add_argument("--resolution", "-r", type=float, required=True, help="cell size in CRS units")
    dem.add_argument("--band", default="elevation", choices=BANDS)
    dem.add_argument(
        "--method",
        choices=INTERPOLATION_METHODS,
        help="elevation between the points (default: linear, the TIN's facets)",
    )
    dem.add_argument("--idw-power", dest="idw_power", type=float, help="--method idw: power")
    dem.add_argument(
        "--idw-radius", dest="idw_radius", type=float, help="--method idw: search radius"
    )
    dem.add_argument("--idw-k", dest="idw_k", type=int, help="--method idw: nearest points")
    dem.add_argument("--classes", type=classes_arg, help="LAS classes: auto (default), all, or 2,9")
    dem.add_argument("--returns", choices=RETURNS)
    dem.add_argument(
        "--max-edge",
        dest="max_edge",
        type=max_edge_arg,
        help="leave triangles with a longer edge empty: a length in CRS units, auto "
        "(default: 10 x the mean point spacing) or none",
    )
    dem.add_argument("--nodata", type=_nodata_arg)
    dem.add_argument("--dtype")
    dem.add_argument("--slope-method", dest="slope_method", choices=SLOPE_METHODS)
    dem.add_argument("--crs", help="assign a CRS (e.g. EPSG:2994)")
    dem.add_argument("--z-factor", dest="z_factor", type=float, help="multiply z (unit fix)")
    _add_dem_grid_options(dem, SLOPE_UNITS)
    add_constraint_options(dem)
    add_tiling_options(
        dem,
        "tiled runs (many files, or larger than memory)",
        length=_length_arg,
        buffer_help="first buffer around each tile (default: auto)",
        work_dir_help="folder for the store and resume state",
        on_error=True,
    )
    dem.set_defaults(func=cmd_dem)


def _add_dem_grid_options(dem: argparse.ArgumentParser, slope_units: tuple[str, ...]) -> None:
    """The options of ``tin dem`` for reprojection, the grid, the bands and the file."""
    dem.add_argument(
        "--crs-out",
        dest="crs_out",
        metavar="CRS",
        help="reproject XY to this CRS before triangulating (e.g. EPSG:32632); Z is kept",
    )
    dem.add_argument(
        "--bounds",
        nargs=4,
        type=float,
        metavar=("LEFT", "BOTTOM", "RIGHT", "TOP"),
        help="outer edges of the grid (whole cells); default: the hull, aligned to -r",
    )
    dem.add_argument("--units", choices=slope_units, help="units of the slope band")
    dem.add_argument("--azimuth", type=float, help="hillshade sun azimuth (degrees from north)")
    dem.add_argument("--altitude", type=float, help="hillshade sun altitude (degrees)")
    dem.add_argument(
        "--no-cog",
        dest="cog",
        action="store_false",
        default=None,
        help="write a plain tiled GeoTIFF instead of a Cloud Optimized GeoTIFF",
    )
    dem.add_argument(
        "--cog",
        dest="cog",
        action="store_const",
        const=True,
        default=None,
        help="write a Cloud Optimized GeoTIFF (the default)",
    )


def _add_stages(sub: _Subparsers, parents: list[argparse.ArgumentParser]) -> None:
    stages = sub.add_parser("stages", parents=parents, help="list pipeline stage types and options")
    stages.add_argument("type", nargs="?", help="only this stage type (or 'pipeline')")
    stages.set_defaults(func=cmd_stages)


def _length_arg(text: str) -> float | str:
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected a length in CRS units or auto"
        ) from None


def _nodata_arg(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (nan is allowed)") from None


if __name__ == "__main__":
    sys.exit(main())

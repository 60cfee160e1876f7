"""The ``tin`` command line: ``tin run``, ``tin info``, ``tin dem`` and ``tin stages``.

Exit codes: 0 success; 2 bad configuration or arguments; 1 failure while running;
130 interrupted (Ctrl-C). Expected errors print one clear message; ``--debug`` adds the
traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import traceback
from contextlib import contextmanager
from pathlib import Path

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130


# ---------------------------------------------------------------------------- output
def _stderr():
    from rich.console import Console

    return Console(stderr=True, highlight=False, soft_wrap=True)


def _stdout():
    from rich.console import Console

    # Not a terminal (a log, a pipe): rich would wrap at 80 columns; use a wider page.
    width = None if sys.stdout.isatty() else 120
    return Console(highlight=False, soft_wrap=True, width=width)


def _error(text: str) -> None:
    _stderr().print(f"[bold red]error:[/] {_escape(text)}")


def _warning(text: str) -> None:
    _stderr().print(f"[yellow]warning:[/] {_escape(text)}")


def _escape(text: str) -> str:
    from rich.markup import escape

    return escape(text)


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:,.0f} {unit}" if unit == "B" else f"{n:,.1f} {unit}"
        n /= 1000
    return f"{n} B"


def _shown_path(path: Path) -> str:
    """``path`` relative to the working folder when it is inside it."""
    try:
        return str(Path(path).relative_to(Path.cwd()))
    except ValueError:
        return str(path)


# ---------------------------------------------------------------------------- errors
class _Failure(Exception):
    """Raised inside a command to exit with a code and a message."""

    def __init__(self, code: int, message: str):
        self.code = code
        super().__init__(message)


def _expected_errors():
    from tin.errors import DegenerateInputError
    from tin.io import ReadError
    from tin.pipeline import PipelineError

    return (ReadError, PipelineError, DegenerateInputError, OSError)


@contextmanager
def _sigterm_as_interrupt():
    """Treat SIGTERM like Ctrl-C, so a killed run also cleans up its temporary files."""

    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _guarded(func, args) -> int:
    from tin.pipeline import ConfigError

    try:
        with _sigterm_as_interrupt():
            return func(args)
    except ConfigError as exc:
        if args.debug:
            traceback.print_exc()
        _print_config_error(exc)
        return EXIT_CONFIG
    except _Failure as exc:
        _error(str(exc))
        return exc.code
    except KeyboardInterrupt:
        if args.debug:
            traceback.print_exc()
        _error("interrupted; no outputs were written and earlier outputs are untouched")
        return EXIT_INTERRUPTED
    except _expected_errors() as exc:
        if args.debug:
            traceback.print_exc()
        _error(
            f"{exc}"
            + ("" if getattr(args, "command", "") == "info" else "\nno outputs were written")
        )
        return EXIT_FAILED
    except Exception as exc:  # a bug: say so briefly, the traceback is one flag away
        if args.debug:
            traceback.print_exc()
        _error(
            f"internal error: {type(exc).__name__}: {exc}"
            + ("" if args.debug else " (run with --debug for the traceback)")
        )
        return EXIT_FAILED


def _print_config_error(exc) -> None:
    console = _stderr()
    if len(exc.problems) == 1:
        console.print(f"[bold red]error:[/] {_escape(str(exc.problems[0]))}")
    else:
        console.print(f"[bold red]error:[/] {len(exc.problems)} problems in the configuration:")
        for problem in exc.problems:
            console.print(f"  - {_escape(str(problem))}")
    console.print("nothing was read or written")


# ---------------------------------------------------------------------------- run
def _run_and_report(pipeline, args) -> int:
    from tin.pipeline import run_pipeline
    from tin.progress import Progress, progress_enabled

    if args.dry_run:
        _stdout().print(_escape(pipeline.describe()))
        _stdout().print("dry run: configuration is valid; nothing was read or written")
        return EXIT_OK
    progress = Progress(enabled=progress_enabled(args.quiet))
    result = run_pipeline(
        pipeline,
        progress=progress,
        on_warning=lambda text: (
            progress.print(f"warning: {text}") if progress.enabled else _warning(text)
        ),
    )
    if args.debug:
        for text in result.other_warnings:
            _warning(text)
    if not args.quiet:
        _print_summary(result)
    return EXIT_OK


def cmd_run(args) -> int:
    from tin.pipeline import load_pipeline

    pipeline = load_pipeline(args.config, overrides=args.set or ())
    return _run_and_report(pipeline, args)


def _print_summary(result) -> None:
    from rich.table import Table

    console = _stdout()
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
    console.print(table)
    c = result.counts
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
    if facts:
        console.print(", ".join(facts))
    if result.crs_name or result.units:
        console.print(f"CRS: {result.crs_name or 'none'}; {result.units}")
    if result.outputs:
        console.print("outputs:")
        for out in result.outputs:
            console.print(f"  {_escape(_shown_path(out.path))}  ({_size(out.size)})")
    console.print(
        f"done in {result.seconds:.2f} s (outputs renamed into place in "
        f"{result.commit_seconds:.2f} s)"
    )


def cmd_dem(args) -> int:
    from tin.io import format_of
    from tin.pipeline import pipeline_from_dict

    kind = format_of(args.input)
    if kind is None:
        raise _Failure(
            EXIT_CONFIG,
            f"{args.input}: unknown input type {Path(args.input).suffix!r}"
            " (use .las/.laz, .xyz/.csv/.txt or .tif)",
        )
    read = {"type": f"read.{kind}", "path": args.input}
    if args.classes is not None:
        read["classes"] = args.classes
    for key in ("returns", "crs", "z_factor"):
        value = getattr(args, key)
        if value is not None:
            read[key] = value
    write = {
        "type": "write.raster",
        "path": args.output,
        "band": args.band,
        "resolution": args.resolution,
    }
    for key in ("max_edge", "nodata", "dtype", "slope_method"):
        value = getattr(args, key)
        if value is not None:
            write[key] = value
    data = {
        "pipeline": {"name": f"tin dem {Path(args.input).name}"},
        "stages": [read, {"type": "triangulate"}, write],
    }
    pipeline = pipeline_from_dict(data, base_dir=Path.cwd(), source="tin dem")
    return _run_and_report(pipeline, args)


# ---------------------------------------------------------------------------- info
def cmd_info(args) -> int:
    from tin.io import format_of

    kind = format_of(args.file)
    if kind == "las":
        facts = _las_facts(args.file)
    elif kind == "raster":
        facts = _raster_facts(args.file)
    elif kind == "text":
        facts = _text_facts(args.file)
    else:
        raise _Failure(EXIT_CONFIG, f"{args.file}: unknown file type {Path(args.file).suffix!r}")
    if args.json:
        print(json.dumps(facts, indent=2))
    else:
        _print_facts(facts)
    return EXIT_OK


def _crs_facts(crs) -> dict:
    if crs is None:
        return {"name": None, "epsg": None}
    return {"name": crs.name, "epsg": crs.to_epsg()}


def _units_facts(units) -> dict:
    return {
        "horizontal": units.horizontal,
        "vertical": units.vertical,
        "vertical_source": units.vertical_source,
        "mismatch": units.mismatch(),
    }


def _las_facts(path) -> dict:
    from tin.io import las_info
    from tin.progress import Progress

    with Progress() as progress:
        info = las_info(path, progress=progress.callback("reading"))
    xmin, ymin, zmin, xmax, ymax, zmax = info.bounds
    return {
        "file": info.path,
        "format": "LAZ" if info.compressed else "LAS",
        "version": info.version,
        "point_format": info.point_format,
        "size": info.file_size,
        "software": info.software,
        "points": info.points,
        "bounds": {"x": [xmin, xmax], "y": [ymin, ymax], "z": [zmin, zmax]},
        "scales": list(info.scales),
        "offsets": list(info.offsets),
        "crs": _crs_facts(info.crs),
        "units": _units_facts(info.units),
        "classes": {str(k): v for k, v in info.classes.items()},
        "returns": {str(k): v for k, v in info.returns.items()},
        "withheld": info.withheld,
        "area": info.area,
        "density": _nan_none(info.density()),
        "ground_density": _nan_none(info.density(2)) if 2 in info.classes else None,
    }


def _nan_none(value):
    return None if value is None or math.isnan(value) else value


def _raster_facts(path) -> dict:
    import numpy as np
    import rasterio

    from tin.io import ReadError, as_crs, units_of
    from tin.io.points import require_input_file

    require_input_file(Path(path))
    try:
        src = rasterio.open(path)
    except rasterio.errors.RasterioIOError as exc:
        raise ReadError(path, f"not a readable raster ({str(exc).splitlines()[0]})") from None
    with src:
        data = src.read(1, masked=True)
        valid = ~np.ma.getmaskarray(data) & np.isfinite(np.ma.getdata(data))
        values = np.ma.getdata(data)[valid]
        crs = as_crs(src.crs.to_wkt()) if src.crs is not None else None
        left, bottom, right, top = src.bounds
        return {
            "file": str(path),
            "format": src.driver,
            "size": Path(path).stat().st_size,
            "width": src.width,
            "height": src.height,
            "bands": src.count,
            "resolution": list(src.res),
            "dtype": src.dtypes[0],
            "nodata": "nan" if src.nodata is not None and math.isnan(src.nodata) else src.nodata,
            "bounds": {
                "x": [left, right],
                "y": [bottom, top],
                "z": [float(values.min()), float(values.max())] if values.size else None,
            },
            "crs": _crs_facts(crs),
            "units": _units_facts(units_of(crs)),
            "valid_cells": int(valid.sum()),
            "points": int(valid.sum()),
        }


def _text_facts(path) -> dict:
    import warnings

    from tin.io import read_text

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cloud = read_text(path)
    xmin, ymin, zmin, xmax, ymax, zmax = cloud.bounds()
    area = (xmax - xmin) * (ymax - ymin)
    return {
        "file": str(path),
        "format": "text",
        "size": Path(path).stat().st_size,
        "layout": cloud.stats.notes[0].removeprefix("layout: ") if cloud.stats.notes else None,
        "points": len(cloud),
        "bounds": {"x": [xmin, xmax], "y": [ymin, ymax], "z": [zmin, zmax]},
        "crs": {"name": None, "epsg": None},
        "area": area,
        "density": len(cloud) / area if area > 0 else None,
    }


def _print_facts(f: dict) -> None:
    from tin.io.las import class_name
    from tin.units import area_unit

    console = _stdout()
    rows = []
    head = f"{Path(f['file']).name}  ({f['format']}"
    if "version" in f:
        head += f" {f['version']}, point format {f['point_format']}"
    head += f", {_size(f['size'])}"
    if f.get("software"):
        head += f", {f['software']}"
    console.print(_escape(head + ")"))
    if "width" in f:
        rows.append(
            (
                "grid",
                f"{f['width']} x {f['height']} cells of {f['resolution'][0]:g} x "
                f"{f['resolution'][1]:g}, {f['bands']} band(s), {f['dtype']}, "
                f"nodata {f['nodata']}",
            )
        )
        rows.append(("valid cells", f"{f['valid_cells']:,}"))
    else:
        rows.append(("points", f"{f['points']:,}"))
    if f.get("layout"):
        rows.append(("layout", f["layout"]))
    b = f["bounds"]
    bounds = f"x {b['x'][0]:,.2f} .. {b['x'][1]:,.2f}   y {b['y'][0]:,.2f} .. {b['y'][1]:,.2f}"
    if b.get("z"):
        bounds += f"   z {b['z'][0]:,.2f} .. {b['z'][1]:,.2f}"
    rows.append(("bounds", bounds))
    crs = f["crs"]
    if crs["name"]:
        rows.append(
            ("CRS", crs["name"] + (f" (EPSG:{crs['epsg']})" if crs["epsg"] else " (no EPSG code)"))
        )
    else:
        rows.append(("CRS", "none recorded"))
    units = f.get("units")
    if units:
        text = f"XY {units['horizontal'] or 'unknown'}, Z {units['vertical'] or 'unknown'}"
        if units["vertical_source"] != "unknown":
            text += f" ({units['vertical_source']})"
        rows.append(("units", text))
        if units["mismatch"]:
            rows.append(("warning", units["mismatch"]))
    if f.get("classes"):
        total = f["points"] or 1
        rows.append(
            (
                "classes",
                "; ".join(
                    f"{k} {class_name(int(k))}: {v:,} ({100 * v / total:.1f}%)"
                    for k, v in f["classes"].items()
                ),
            )
        )
    if f.get("returns"):
        rows.append(("returns", "; ".join(f"return {k}: {v:,}" for k, v in f["returns"].items())))
    if "withheld" in f:
        rows.append(("withheld", f"{f['withheld']:,}"))
    if f.get("density"):
        unit = area_unit((units or {}).get("horizontal"))
        text = f"{f['density']:.4g} points / {unit}"
        if f.get("ground_density"):
            text += f"; ground {f['ground_density']:.4g} / {unit}"
        rows.append(("density", text + " (XY bounding box)"))
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        console.print(f"{key:<{width}}  {_escape(value)}")


# ---------------------------------------------------------------------------- stages
def cmd_stages(args) -> int:
    from tin.pipeline.spec import INHERITED, PIPELINE_OPTIONS, REQUIRED, STAGES
    from tin.suggest import did_you_mean

    console = _stdout()
    wanted = args.type
    if wanted and wanted not in STAGES and wanted != "pipeline":
        raise _Failure(EXIT_CONFIG, f"unknown stage type {wanted!r}" + did_you_mean(wanted, STAGES))
    items = [("pipeline", "[pipeline] settings", PIPELINE_OPTIONS)]
    items += [(t, s.help, s.options) for t, s in STAGES.items()]
    for kind, help_text, options in items:
        if wanted and kind != wanted:
            continue
        console.print(f"[bold]{kind}[/]  {_escape(help_text)}")
        for key, opt in options.items():
            if opt.default is REQUIRED:
                default = "required"
            elif opt.default is INHERITED:
                default = "default from [pipeline]"
            elif opt.default is None:
                default = "optional"
            elif isinstance(opt.default, float) and math.isnan(opt.default):
                default = "default nan"
            else:
                default = f"default {json.dumps(opt.default)}"
            console.print(
                f"    {key:<17} {_escape(opt.describe_type())}; {_escape(default)}. "
                f"{_escape(opt.help)}"
            )
        console.print()
    return EXIT_OK


# ---------------------------------------------------------------------------- parser
def _classes_arg(text: str):
    if text in ("auto", "all"):
        return text
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected auto, all or comma-separated class codes like 2,9"
        ) from None


def _nodata_arg(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (nan is allowed)") from None


def build_parser() -> argparse.ArgumentParser:
    from tin._version import __version__
    from tin.io.las import RETURNS
    from tin.surface.options import BANDS, SLOPE_METHODS

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    runopts = argparse.ArgumentParser(add_help=False)
    runopts.add_argument(
        "--dry-run", action="store_true", help="validate and print the plan; read and write nothing"
    )
    runopts.add_argument(
        "--quiet",
        "-q",
        action="store_true",
        help="no progress bars and no summary (warnings and errors still shown)",
    )

    parser = argparse.ArgumentParser(
        prog="tin", description="Exact terrain models from LiDAR and elevation points."
    )
    parser.add_argument("--version", action="version", version=f"tin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser(
        "run",
        parents=[common, runopts],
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

    info = sub.add_parser("info", parents=[common], help="describe a LAS/LAZ, GeoTIFF or text file")
    info.add_argument("file")
    info.add_argument("--json", action="store_true", help="print the facts as JSON")
    info.set_defaults(func=cmd_info)

    dem = sub.add_parser(
        "dem",
        parents=[common, runopts],
        help="points to a GeoTIFF in one line",
        description="Triangulate INPUT and write one raster band to OUTPUT.",
    )
    dem.add_argument("input", help=".las/.laz, .xyz/.csv/.txt or .tif")
    dem.add_argument("output", help="output .tif")
    dem.add_argument("--resolution", "-r", type=float, required=True, help="cell size in CRS units")
    dem.add_argument("--band", default="elevation", choices=BANDS)
    dem.add_argument(
        "--classes", type=_classes_arg, help="LAS classes: auto (default), all, or 2,9"
    )
    dem.add_argument("--returns", choices=RETURNS)
    dem.add_argument(
        "--max-edge", dest="max_edge", type=float, help="leave triangles with a longer edge empty"
    )
    dem.add_argument("--nodata", type=_nodata_arg)
    dem.add_argument("--dtype")
    dem.add_argument("--slope-method", dest="slope_method", choices=SLOPE_METHODS)
    dem.add_argument("--crs", help="assign a CRS (e.g. EPSG:2994)")
    dem.add_argument("--z-factor", dest="z_factor", type=float, help="multiply z (unit fix)")
    dem.set_defaults(func=cmd_dem)

    stages = sub.add_parser(
        "stages", parents=[common], help="list pipeline stage types and options"
    )
    stages.add_argument("type", nargs="?", help="only this stage type (or 'pipeline')")
    stages.set_defaults(func=cmd_stages)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``tin`` and ``python -m tin``; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 for bad arguments, 0 for --help
        return int(exc.code or 0)
    return _guarded(args.func, args)


if __name__ == "__main__":
    sys.exit(main())

"""``tin ground INPUT... OUTPUT``: classify the ground of LAS/LAZ files.

Every point keeps every attribute byte for byte (coordinates, intensity, returns, GPS
time, extra bytes, the VLRs and so the CRS); only the classification becomes 2 (ground)
or 1 (unclassified). Noise (7, 18) and water (9) keep their class and take no part unless
``--reclassify``. One input gives the file OUTPUT; several give one file each, of the same
name, in the folder OUTPUT. Several inputs, a folder or a glob (or ``--tile-size``) make
a tiled run (:mod:`tin.tiling.ground`): the files are classified together, in tiles with a
buffer, so that tile and file borders give the classes of one run over all the points,
with memory bounded by a tile. Each output is written to a temporary name and renamed when
complete (a tiled run renames all of them once all are written); an output that is an
input is refused unless ``--overwrite``.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path
from typing import Any

from tin.cli import console
from tin.cli.args import add_tiling_options
from tin.cli.exits import EXIT_CONFIG, EXIT_OK, Failure

__all__ = ["add_ground_command", "cmd_ground"]

KEPT_CLASSES = (7, 9, 18)  # low noise, water, high noise
GROUND, UNCLASSIFIED = 2, 1


def add_ground_command(sub: Any, parents: list[argparse.ArgumentParser]) -> None:
    ground = sub.add_parser(
        "ground",
        parents=parents,
        help="classify ground points of LAS/LAZ files (class 2 or 1)",
        description="Classify every point of INPUT as ground (2) or unclassified (1) by "
        "progressive TIN densification, and write OUTPUT with every other attribute "
        "unchanged. Noise (7, 18) and water (9) keep their class unless --reclassify.",
    )
    ground.add_argument(
        "input",
        nargs="+",
        help=".las/.laz files, folders or globs (several, or a folder: OUTPUT is a folder)",
    )
    ground.add_argument("output", help="output .las/.laz, or a folder for several inputs")
    ground.add_argument(
        "--reclassify",
        action="store_true",
        help="classify noise (7, 18) and water (9) points too",
    )
    ground.add_argument("--cell", type=float, help="seed cell in metres (default 40)")
    ground.add_argument(
        "--max-angle", dest="max_angle", type=float, help="degrees (default: from the slope)"
    )
    ground.add_argument(
        "--max-distance", dest="max_distance", type=float, help="metres (default 1.2)"
    )
    ground.add_argument(
        "--tolerance", type=float, help="metres above the ground TIN still ground (0.15)"
    )
    add_tiling_options(
        ground,
        "tiled runs (several files, a folder, or --tile-size)",
        length=_length_arg,
        buffer_help="points around each tile classified with it, CRS units (default auto: 2 "
        "seed cells)",
        work_dir_help="folder for the temporary point store",
        on_error=False,
    )
    ground.set_defaults(func=cmd_ground)


def _length_arg(text: str) -> float | str:
    if text == "auto":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a length or auto, got {text!r}") from None
    if not (value >= 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a length >= 0 or auto, got {text!r}")
    return value


def _is_tiled(args: argparse.Namespace) -> bool:
    """Several inputs, a folder or a glob, or --tile-size: one tiled run over all of them."""
    given = [str(p) for p in args.input]
    return (
        args.tile_size is not None
        or len(given) > 1
        or any(Path(p).is_dir() or any(c in p for c in "*?[") for p in given)
    )


def _targets(args: argparse.Namespace) -> list[tuple[Path, Path]]:
    inputs = [Path(p) for p in args.input]
    output = Path(args.output)
    for path in inputs:
        if path.suffix.lower() not in (".las", ".laz"):
            raise Failure(EXIT_CONFIG, f"{path}: tin ground reads .las or .laz files")
        if not path.is_file():
            raise Failure(EXIT_CONFIG, f"{path}: no such file")
    if len(inputs) == 1 and not output.is_dir():
        pairs = [(inputs[0], output)]
        if output.suffix.lower() not in (".las", ".laz"):
            raise Failure(EXIT_CONFIG, f"{output}: the output must be a .las or .laz file")
    else:  # a folder, made when the first file is written (as tin dem makes its folders)
        if output.exists() and not output.is_dir():
            raise Failure(EXIT_CONFIG, f"{output}: several inputs need an output folder")
        pairs = [(p, output / p.name) for p in inputs]
        seen: dict[str, Path] = {}
        for src, _ in pairs:
            if src.name in seen and seen[src.name].resolve() != src.resolve():
                raise Failure(
                    EXIT_CONFIG,
                    f"{src} and {seen[src.name]} would both be written to {output / src.name}",
                )
            seen.setdefault(src.name, src)
    for src, dst in pairs:
        if dst.exists() and dst.resolve() == src.resolve() and not args.overwrite:
            raise Failure(
                EXIT_CONFIG, f"{dst}: the output is the input; give --overwrite to replace it"
            )
    return pairs


def _params(args: argparse.Namespace) -> dict[str, Any]:
    names = ("cell", "max_angle", "max_distance", "tolerance")
    return {n: getattr(args, n) for n in names if getattr(args, n) is not None}


def cmd_ground(args: argparse.Namespace) -> int:
    from tin.errors import TinWarning
    from tin.ground import check_parameters

    params = _params(args)
    for name, value in params.items():  # checked before any file is read
        try:
            check_parameters({name: value})
        except ValueError as exc:
            raise Failure(EXIT_CONFIG, f"--{name.replace('_', '-')}: {exc}") from None
    if _is_tiled(args):
        return _cmd_tiled(args, params)
    for flag in ("buffer", "workers", "executor", "scheduler", "work_dir"):
        if getattr(args, flag) is not None:
            raise Failure(
                EXIT_CONFIG,
                f"--{flag.replace('_', '-')} is for tiled runs (several inputs, a folder, or "
                "--tile-size)",
            )
    pairs = _targets(args)
    out = console.stdout()
    for src, dst in pairs:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", TinWarning)
            summary = classify_file(src, dst, params, args)
        for w in caught:  # one "warning: ..." line each, as the other commands print them
            if issubclass(w.category, TinWarning):
                console.warning(str(w.message))
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if not args.quiet:
            out.print(summary)
    return EXIT_OK


def classify_file(src: Path, dst: Path, params: dict[str, Any], args: argparse.Namespace) -> str:
    """Classify one file into ``dst`` (atomically); return its summary line."""
    import laspy
    import numpy as np

    from tin._files import atomic_output
    from tin.errors import DegenerateInputError, ReadError, TinWarning
    from tin.ground import classify
    from tin.io import read_las
    from tin.progress import Progress

    started = time.perf_counter()
    try:
        las = laspy.read(src)
    except Exception as exc:  # laspy raises its own errors for damaged files
        raise ReadError(src, f"cannot read as LAS/LAZ: {exc}") from None
    if len(las.points) == 0:  # name the file, as tin dem does, rather than "got 0"
        raise ReadError(src, "holds no points; ground classification needs at least 3")
    with warnings.catch_warnings():  # the readers' advice on a CRS does not apply here
        warnings.filterwarnings(
            "ignore", message=".*the header records no CRS", category=TinWarning
        )
        cloud = read_las(src, classes="all", exclude_noise=False, exclude_withheld=False)
    if cloud.crs is None:
        console.warning(f"{src}: the header records no CRS; its units are taken as metres")
    if len(cloud) != len(las.points):
        raise ReadError(src, f"{len(las.points)} points but {len(cloud)} read")
    classes = np.asarray(las.classification)
    kept = np.zeros(len(classes), bool) if args.reclassify else np.isin(classes, KEPT_CLASSES)
    try:
        with Progress(enabled=None if not args.quiet else False) as progress:
            result = classify(cloud, exclude=kept, progress=progress.callback("ground"), **params)
    except DegenerateInputError as exc:  # too few points, all at one height: name the file
        raise ReadError(src, str(exc)) from None
    new = np.where(result.ground, GROUND, UNCLASSIFIED).astype(classes.dtype)
    new[kept] = classes[kept]
    las.classification = new
    dst.parent.mkdir(parents=True, exist_ok=True)  # as tin dem makes its output's folder
    with atomic_output(dst, overwrite=args.overwrite) as tmp:
        las.write(tmp, do_compress=dst.suffix.lower() == ".laz")
    n_ground = int(np.count_nonzero(new == GROUND))
    seconds = time.perf_counter() - started
    return (
        f"{console.shown_path(dst)}: {len(new):,} points in, {n_ground:,} ground, "
        f"{int(np.count_nonzero(new == UNCLASSIFIED)):,} unclassified, "
        f"{int(kept.sum()):,} kept (noise, water) in {seconds:.1f} s"
    )


def _tiled_targets(args: argparse.Namespace) -> tuple[list[Path], list[Path]]:
    """The input files and their outputs; refuses an output that is an input."""
    from tin.errors import ReadError
    from tin.io.sources import expand_inputs

    try:
        inputs = expand_inputs(args.input)
    except ReadError as exc:
        raise Failure(EXIT_CONFIG, str(exc)) from None
    output = Path(args.output)
    if len(inputs) == 1 and not output.is_dir() and len(args.input) == 1:
        if output.suffix.lower() not in (".las", ".laz"):
            raise Failure(EXIT_CONFIG, f"{output}: the output must be a .las or .laz file")
        outputs = [output]
    elif output.exists() and not output.is_dir():
        raise Failure(EXIT_CONFIG, f"{output}: several inputs need an output folder")
    else:  # a folder, made before the first file is written (as tin dem makes its folders)
        outputs = [output / p.name for p in inputs]
    names: dict[Path, Path] = {}
    for src, dst in zip(inputs, outputs, strict=True):
        if dst in names:
            raise Failure(EXIT_CONFIG, f"{src} and {names[dst]} would both be written to {dst}")
        names[dst] = src
        if dst.exists() and dst.resolve() == src.resolve() and not args.overwrite:
            raise Failure(
                EXIT_CONFIG,
                f"{dst}: the output is the input (output folder = input folder); "
                "give --overwrite to replace the inputs",
            )
    return inputs, outputs


def _cmd_tiled(args: argparse.Namespace, params: dict[str, Any]) -> int:
    inputs, outputs = _tiled_targets(args)
    if args.workers is not None and args.workers < 1:
        raise Failure(EXIT_CONFIG, f"--workers must be 1 or more, got {args.workers}")
    if args.scheduler is not None and args.executor != "dask":
        raise Failure(EXIT_CONFIG, "--scheduler needs --executor dask")
    if args.work_dir is not None and not Path(args.work_dir).is_dir():
        raise Failure(EXIT_CONFIG, f"--work-dir {args.work_dir}: no such folder")
    from tin._files import make_folders, remove_empty_folders

    # as tin dem makes its output's folder (the default work folder)
    made = [f for parent in sorted({dst.parent for dst in outputs}) for f in make_folders(parent)]
    try:
        return _run_tiled(args, params, inputs, outputs)
    except BaseException:  # nothing written: no empty output folder left behind either
        remove_empty_folders(made)
        raise


def _run_tiled(
    args: argparse.Namespace, params: dict[str, Any], inputs: list[Path], outputs: list[Path]
) -> int:
    from tin.progress import Progress
    from tin.tiling.ground import GroundTiled, classify_tiled

    run = GroundTiled(
        inputs=tuple(inputs),
        outputs=tuple(outputs),
        params=params,
        reclassify=args.reclassify,
        tile_size=args.tile_size if args.tile_size is not None else "auto",
        buffer=args.buffer if args.buffer is not None else "auto",
        workers=args.workers,
        executor=args.executor or "local",
        scheduler=args.scheduler,
        work_dir=Path(args.work_dir) if args.work_dir else None,
        overwrite=args.overwrite,
    )
    try:
        with Progress(enabled=None if not args.quiet else False) as progress:
            result = classify_tiled(run, progress=progress.callback)
    except ValueError as exc:  # a setting (--tile-size 0) or the points (fewer than 3)
        raise Failure(EXIT_CONFIG, f"tin ground: {exc}") from None
    if not args.quiet:
        out = console.stdout()
        for note in result.notes:
            out.print(note)
        folder = {f.output.parent for f in result.files}
        where = console.shown_path(next(iter(folder))) if len(folder) == 1 else "their folders"
        out.print(
            f"{len(result.files)} file(s) written to {where}: {result.points:,} points in, "
            f"{result.ground:,} ground, {result.unclassified:,} unclassified, "
            f"{result.kept:,} kept (noise, water) in {result.seconds:.1f} s"
        )
        out.print(
            f"{result.tiles} tile(s) of {result.tile_size:.6g} with a buffer of "
            f"{result.buffer:.6g} (CRS units); spacing {result.spacing:.4g}, seed cell "
            f"{result.cell:.6g}, max angle {result.max_angle:.3g} degrees"
        )
    return EXIT_OK

"""``tin ground INPUT... OUTPUT``: classify the ground of LAS/LAZ files.

Every point keeps every attribute byte for byte (coordinates, intensity, returns, GPS
time, extra bytes, the VLRs and so the CRS); only the classification becomes 2 (ground)
or 1 (unclassified). Noise (7, 18) and water (9) keep their class and take no part unless
``--reclassify``. One input gives the file OUTPUT; several give one file each, of the same
name, in the folder OUTPUT (each classified on its own). Each output is written to a
temporary name and renamed when complete; an output that is an input is refused unless
``--overwrite``.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path
from typing import Any

from tin.cli import console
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
    ground.add_argument("input", nargs="+", help=".las/.laz files (several: OUTPUT is a folder)")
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
    ground.set_defaults(func=cmd_ground)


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

    pairs = _targets(args)
    params = _params(args)
    for name, value in params.items():  # checked before any file is read
        try:
            check_parameters({name: value})
        except ValueError as exc:
            raise Failure(EXIT_CONFIG, f"--{name.replace('_', '-')}: {exc}") from None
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
    from tin.errors import ReadError, TinWarning
    from tin.ground import classify
    from tin.io import read_las
    from tin.progress import Progress

    started = time.perf_counter()
    try:
        las = laspy.read(src)
    except Exception as exc:  # laspy raises its own errors for damaged files
        raise ReadError(src, f"cannot read as LAS/LAZ: {exc}") from None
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
    with Progress(enabled=None if not args.quiet else False) as progress:
        result = classify(cloud, exclude=kept, progress=progress.callback("ground"), **params)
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

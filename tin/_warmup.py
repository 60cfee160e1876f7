"""Compile tin's numba kernels ahead of use, and tell when a run will compile them.

numba caches each compiled kernel on disk (``cache=True``): in ``__pycache__`` beside the
module, or under ``NUMBA_CACHE_DIR`` when that is set. The first run with an empty
cache compiles every kernel it calls, which stalls for :data:`COMPILE_SECONDS` or so
with nothing else to show. So:

* ``python -m tin._warmup`` (run by ``.ci/setup.sh``) runs a small pipeline through
  every kernel the main pipeline uses (walk-mode triangulation with duplicates, the
  elevation, slope and hillshade rasters, the PLY mesh and the PNG quicklook), so that
  the README's main command then runs warm;
* :func:`compile_notice` wraps a CLI command: when the cache is cold it says so once on
  stderr as the first kernel that is not cached starts compiling (numba's
  ``numba:compile`` event; a command that fails before that says nothing), and after a
  command that returned records that the cache is warm. ``run`` and
  ``dem`` share the main pipeline's stamp (the one the warm-up writes); ``contours``,
  ``voronoi``, ``mesh`` and ``ground`` call kernels the warm-up does not, so each has a
  stamp of its own and says so on its own first run.

Whether the cache is cold is decided without importing a kernel (importing
:mod:`tin.predicates` already compiles its eagerly typed kernels): a *stamp* file beside
the cache holds a key (tin, numba and Python versions and a hash of the kernel sources)
and the names of the cache index files the warm-up (or the first run) left. The cache
is warm when the stamp's key matches and every index it lists is still there; a changed
kernel source, a new numba or a deleted cache all read as cold.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from tin._version import __version__

if TYPE_CHECKING:
    import numpy as np

__all__ = [
    "COMPILE_SECONDS",
    "cache_is_cold",
    "compile_notice",
    "kernel_cache_dirs",
    "mark_warm",
    "warm_up",
]

#: Cold compile of the main pipeline's kernels measured on the project's 2-core machine
#: (``benchmarks/bench_startup.py``), rounded up: the figure the notice quotes.
COMPILE_SECONDS = 20

#: The packages whose modules hold numba kernels with ``cache=True``.
KERNEL_PACKAGES = (
    "predicates",
    "delaunay",
    "surface",
    "mesh",
    "interpolate",
    "analysis",
    "ground",
    "raster",
    "tiling",
)

#: CLI commands that run kernels (``--dry-run`` does not), each with the stamp it checks:
#: ``"main"`` is the main pipeline's, which the warm-up writes.
COMPILING_COMMANDS = {
    "run": "main",
    "dem": "main",
    "contours": "contours",
    "voronoi": "voronoi",
    "mesh": "mesh",
    "ground": "ground",
}

STAMP_NAME = "tin-kernels.stamp"
NOTICE = "compiling tin's kernels, first run only, about {seconds} s"
#: The notice of a command beyond the main pipeline (its compile time is not measured).
COMMAND_NOTICE = "compiling tin's kernels for `tin {command}`, first run only"

_PACKAGE_DIR = Path(__file__).resolve().parent


def _cache_root() -> Path | None:
    """The folder numba caches tin's kernels under; None for ``__pycache__`` in the tree.

    numba's locators, in its order: ``NUMBA_CACHE_DIR``; the source's own
    ``__pycache__`` when the package folder is writable; else the user-wide cache
    (``$XDG_CACHE_HOME/numba``, by default ``~/.cache/numba``) for a read-only install.
    """
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        return Path(root)
    if os.access(_PACKAGE_DIR, os.W_OK):
        return None
    home = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(home) / "numba"


def kernel_cache_dirs() -> list[Path]:
    """Where numba caches the kernels of each of :data:`KERNEL_PACKAGES`.

    Under a cache root (:func:`_cache_root`): ``<root>/<package>_<sha1 of its folder>``
    (numba's ``_CacheLocator.get_suitable_cache_subpath``); otherwise the package's own
    ``__pycache__``.
    """
    root = _cache_root()
    dirs = []
    for name in KERNEL_PACKAGES:
        folder = _PACKAGE_DIR / name
        if root is not None:
            digest = hashlib.sha1(str(folder).encode()).hexdigest()
            dirs.append(root / f"{folder.name}_{digest}")
        else:
            dirs.append(folder / "__pycache__")
    return dirs


def _stamp_path(group: str = "main") -> Path:
    root = _cache_root()
    name = STAMP_NAME if group == "main" else f"tin-kernels-{group}.stamp"
    return (_PACKAGE_DIR / "__pycache__" if root is None else root) / name


def _numba_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("numba")
    except PackageNotFoundError:
        return "none"


def stamp_key() -> str:
    """The versions and the kernel sources a warm cache belongs to (one line)."""
    digest = hashlib.sha1()
    for name in KERNEL_PACKAGES:
        for source in sorted((_PACKAGE_DIR / name).glob("*.py")):
            digest.update(source.name.encode())
            digest.update(source.read_bytes())
    python = "{}.{}".format(*sys.version_info[:2])
    return f"tin {__version__}; numba {_numba_version()}; python {python}; {digest.hexdigest()}"


def _index_files() -> list[Path]:
    return sorted(p for d in kernel_cache_dirs() if d.is_dir() for p in d.glob("*.nbi"))


def cache_is_cold(group: str = "main") -> bool:
    """True unless the stamp of ``group`` (a value of :data:`COMPILING_COMMANDS`) matches
    :func:`stamp_key` and lists index files that exist."""
    try:
        lines = _stamp_path(group).read_text().splitlines()
    except (OSError, UnicodeDecodeError):
        return True
    if not lines or lines[0] != stamp_key() or len(lines) < 2:
        return True
    return not all(os.path.exists(line) for line in lines[1:])


def mark_warm(group: str = "main") -> None:
    """Record that the kernels of ``group`` are cached: the key and the index files there
    now.

    Best effort: a cache folder that cannot be written only means the notice shows again.
    """
    indexes = _index_files()
    if not indexes:
        return
    stamp = _stamp_path(group)
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
        tmp.write_text("\n".join([stamp_key(), *map(str, indexes)]) + "\n")
        os.replace(tmp, stamp)
    except OSError:
        pass


def _stamp_group(args: argparse.Namespace) -> str | None:
    """The stamp a command checks; None for a command (or a dry run) that runs no kernel."""
    if getattr(args, "dry_run", False):
        return None
    return COMPILING_COMMANDS.get(getattr(args, "command", None) or "")


def _notice_on_compile(notice: str, stream: TextIO | None) -> Any:
    """A numba ``numba:compile`` listener that prints ``notice`` once, as the first kernel
    that is not in the cache starts compiling (numba fires the event on a cache miss
    only), so a command that stops before any kernel runs says nothing."""
    from numba.core import event

    class NoticeOnCompile(event.Listener):
        shown = False

        def on_start(self, ev: event.Event) -> None:
            if not self.shown:
                self.shown = True
                # sys.stderr as it is now: rich's live progress display redirects it,
                # so the line is printed above the bars rather than through them.
                out = stream if stream is not None else sys.stderr
                print(notice, file=out, flush=True)

        def on_end(self, ev: event.Event) -> None:
            pass

    return NoticeOnCompile()


@contextmanager
def compile_notice(args: argparse.Namespace, stream: TextIO | None = None) -> Iterator[None]:
    """Around a CLI command: the cold-cache notice at its first compile, the stamp after.

    Only commands that run kernels are checked. When the stamp says the cache is cold,
    the notice (one line on ``stream``, stderr by default) is printed as the first kernel
    that is not cached starts compiling, not before the command: a command that fails
    before it runs a kernel (a missing file, a bad option) compiles nothing and says
    nothing, so the run that does compile is the one that says so. The stamp is written
    only if the command returned.
    """
    group = _stamp_group(args)
    if group is None or not cache_is_cold(group):
        yield
        return
    from numba.core import event

    if group == "main":
        notice = NOTICE.format(seconds=COMPILE_SECONDS)
    else:
        notice = COMMAND_NOTICE.format(command=args.command)
    listener = _notice_on_compile(notice, stream)
    event.register("numba:compile", listener)
    try:
        yield
    finally:
        event.unregister("numba:compile", listener)
    mark_warm(group)


def _sample_points(n_side: int = 48) -> np.ndarray:
    """Jittered grid points on a smooth surface, with a few exact XY duplicates."""
    import numpy as np  # noqa: F811 (the TYPE_CHECKING import is for the annotation)

    rng = np.random.default_rng(0)
    g = np.arange(n_side, dtype=np.float64)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    x = x + rng.uniform(-0.3, 0.3, x.size)
    y = y + rng.uniform(-0.3, 0.3, y.size)
    z = 0.05 * x + np.sin(y / 5.0)
    xyz = np.column_stack([x, y, z])
    return np.concatenate([xyz, xyz[::97]])  # duplicates: the merge path


def warm_up(folder: str | os.PathLike[str] | None = None) -> float:
    """Compile (or load) every kernel of the main pipeline; returns the seconds it took.

    Runs read.text -> triangulate (walk, ``duplicate_policy = "lowest"``) -> elevation,
    slope and hillshade rasters, a PLY mesh and a PNG quicklook on about 2,300 points,
    in ``folder`` (a temporary one by default, removed after), then writes the stamp.
    """
    import time

    import numpy as np

    from tin.pipeline import pipeline_from_dict, run_pipeline

    began = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="tin-warmup-", dir=folder) as work:
        points = Path(work) / "points.xyz"
        np.savetxt(points, _sample_points(), fmt="%.6f")
        raster = {"type": "write.raster", "resolution": 1.0, "max_edge": 5.0}
        stages = [
            {"type": "read.text", "path": str(points), "crs": "EPSG:32632"},
            {"type": "triangulate", "duplicate_policy": "lowest"},
            {**raster, "path": "dem.tif", "band": "elevation"},
            {**raster, "path": "slope.tif", "band": "slope"},
            {**raster, "path": "hs.tif", "band": "hillshade", "dtype": "uint8", "nodata": 0},
            {"type": "write.mesh", "path": "tin.ply"},
            {"type": "write.png", "path": "quicklook.png", "resolution": 1.0},
        ]
        pipeline = pipeline_from_dict(
            {"pipeline": {"name": "warmup", "output_dir": work}, "stages": stages},
            base_dir=work,
        )
        run_pipeline(pipeline)
    mark_warm()
    return time.perf_counter() - began


def main(argv: list[str] | None = None) -> int:
    """``python -m tin._warmup``: compile and cache the kernels, say how long it took."""
    parser = argparse.ArgumentParser(
        prog="python -m tin._warmup",
        description="Compile and cache tin's numba kernels (the main pipeline's).",
    )
    parser.parse_args(argv)
    was_cold = cache_is_cold()
    seconds = warm_up()
    state = "compiled and cached" if was_cold else "already cached; checked"
    print(f"tin kernels {state} in {seconds:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

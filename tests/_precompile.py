"""Compile tin's numba kernels once before a parallel test session (``pytest -n 2``).

With an empty kernel cache every pytest-xdist worker compiles each kernel the first time
one of its tests calls it, and two workers often compile the same kernel at the same
moment: the suite paid for most compiles twice. ``conftest.py`` runs this script in two
processes side by side before the workers start, into two cache folders:

* first ``python -m tin._warmup`` (the set-up's warm-up of the main pipeline, which also
  compiles the predicates and the triangulation every other command needs) into the
  session's cache, and a copy of that cache as it is right after the warm-up, which
  ``test_warmup_compiles_everything_the_main_pipeline_uses`` checks instead of compiling
  a cache of its own;
* then the commands beyond the main pipeline on the bundled sample, in two halves side
  by side (``a``: contours, Voronoi, natural/Laplace/nearest rasters, point and grid
  simplification; ``b``: IDW, ground, breaklines and a boundary, tiled runs: split by
  their compile times, which the session's precompile line prints), each in a copy
  of the warm cache that is then merged into the session's cache.

Nothing here is checked: a kernel this misses is compiled by the first test that calls
it, as before.

Usage: ``python tests/_precompile.py a|b WORK_DIR`` (``NUMBA_CACHE_DIR`` set by the
caller).
"""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path

#: Set (in the workers' environment) to the copy of the kernel cache taken right after
#: ``python -m tin._warmup`` compiled into the empty session cache.
WARMUP_SNAPSHOT_VAR = "TIN_TEST_WARMUP_SNAPSHOT"

_REPO = Path(__file__).resolve().parents[1]
_SAMPLES = _REPO / "data_samples"


def _commands(half: str, work: Path) -> list[list[str]]:
    laz, dem = str(_SAMPLES / "autzen_trim.laz"), str(_SAMPLES / "autzen_dem_10ft.tif")
    lines = str(_SAMPLES / "autzen_breaklines.gpkg")
    boundary = str(_SAMPLES / "autzen_boundary.gpkg")
    q = ["--quiet"]
    if half == "a":
        return [
            ["contours", laz, str(work / "c.gpkg"), "--interval", "5", *q],
            ["voronoi", laz, str(work / "v.gpkg"), *q],
            *(
                ["dem", laz, str(work / f"{m}.tif"), "-r", "10", "--method", m, *q]
                for m in ("natural", "laplace", "nearest")
            ),
            ["mesh", laz, str(work / "m.ply"), "--max-error", "1", *q],
            ["mesh", dem, str(work / "g.ply"), "--max-error", "1", *q],
        ]
    tiled = ["--tile-size", "500", "--workers", "1"]
    constrained = ["--breaklines", lines, "--boundary", boundary]
    return [
        ["dem", laz, str(work / "i.tif"), "-r", "10", "--method", "idw", *q],
        ["ground", laz, str(work / "g.laz"), *q],
        ["dem", laz, str(work / "b.tif"), "-r", "10", *constrained, *q],
        ["dem", laz, str(work / "t.tif"), "-r", "10", *tiled, *q],
        [
            "dem",
            laz,
            str(work / "tb.tif"),
            "-r",
            "10",
            *tiled,
            *constrained,
            "--max-edge",
            "none",
            *q,
        ],  # fmt: skip
    ]


def run_half(half: str, work: Path) -> None:
    from tin.cli.main import main

    for argv in _commands(half, work):
        text = io.StringIO()
        with contextlib.redirect_stdout(text), contextlib.redirect_stderr(text):
            code = main(argv)
        if code != 0:  # say, an option renamed: only leaves its kernels cold
            print(f"precompile: tin {' '.join(argv[:2])} exited {code}: {text.getvalue()}")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("a", "b"):
        sys.exit(__doc__)
    run_half(sys.argv[1], Path(sys.argv[2]))

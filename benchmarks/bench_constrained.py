"""Speed of ``tin.triangulate(points, segments)`` against Triangle ``-pc`` and pythoncdt.

Usage::

    python benchmarks/bench_constrained.py [--n 1e6] [--short 1e5] [--long 100]
                                           [--repeats 3] [--out results.md]

Data (deterministic, seed 0): ``n`` points uniform in the 1000 m square
(``_common.make_points("uniform", n)``), and two sets of constraints on them, each a
separate case:

``short``
    ``--short`` segments that do not cross: the square is cut into cells of about 9
    points (3 x 3 point spacings), and each segment joins two random points of its own
    cell, in ``--short`` random cells (about 1.5 spacings long on average). Short
    segments that cross are in the tests; pythoncdt gives up on some of them
    ("computed split vertex is invalid"), which would leave it out of the comparison.
``long``
    ``--long`` long segments that cross: half from a point with x < 50 m to one with
    x > 950 m, half from y < 50 m to y > 950 m, so every west-east segment crosses every
    south-north one (and many cross within their group).

and ``points``: the same points without constraints (every library's own baseline).

Libraries, all on the same float64 arrays in the same process, warmed up first (numba
compile excluded):

* tin: ``tin.triangulate(xy, segments)``;
* Triangle: ``triangle.triangulate({"vertices": xy, "segments": segs}, "pcQ")`` (the
  binding adds ``z``): the CDT inside the convex hull;
* pythoncdt: ``Triangulation(AUTO, TRY_RESOLVE, 0.0)``, ``insert_vertices``,
  ``insert_edges``, ``erase_super_triangle`` (what leaves the CDT of the hull).

Each case is timed ``--repeats`` times per library, the libraries taking turns, and the
best wall time (and, separately, the best CPU time: process time, all threads) is
reported. The report (markdown, on stdout and in ``--out``) has the times,
the ratios, tin's cost per short segment over its own unconstrained build, the
triangle and vertex counts, and the targets with PASS/FAIL.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402

LIBRARIES = ("tin", "triangle", "pythoncdt")
LABELS = {"tin": "tin", "triangle": "Triangle -pc", "pythoncdt": "pythoncdt"}
CASES = ("points", "short", "long")
POINTS_PER_CELL = 9  # a short segment joins two points of one cell of about 9 points
EDGE_BAND = 50.0  # long segments start and end within 50 m of the square's sides
TRIANGLE_SWITCHES = "pcQ"
WARMUP_POINTS = 2000


# ------------------------------------------------------------------ data
def short_segments(xy: np.ndarray, k: int, seed: int) -> np.ndarray:
    """k non-crossing segments, each between two random points of its own grid cell
    (cells of about POINTS_PER_CELL points; k of them chosen at random)."""
    rng = np.random.default_rng([seed, k, 1])
    lo = xy.min(axis=0)
    side = int(np.sqrt(xy.shape[0] / POINTS_PER_CELL))
    size = (xy.max(axis=0) - lo) / side * (1 + 1e-12)
    ij = np.minimum(((xy - lo) / size).astype(np.int64), side - 1)
    cell = ij[:, 0] * side + ij[:, 1]
    order = np.argsort(cell, kind="stable")
    starts = np.searchsorted(cell[order], np.arange(side * side + 1))
    counts = np.diff(starts)
    candidates = np.flatnonzero(counts >= 2)
    chosen = rng.choice(candidates, size=min(k, candidates.size), replace=False)
    first = rng.integers(0, counts[chosen])
    second = (first + rng.integers(1, counts[chosen])) % counts[chosen]
    return np.column_stack([order[starts[chosen] + first], order[starts[chosen] + second]]).astype(
        np.int64
    )


def long_segments(xy: np.ndarray, k: int, seed: int) -> np.ndarray:
    """k long segments, half west-east and half south-north, between random rows."""
    rng = np.random.default_rng([seed, k, 2])
    lo, hi = EDGE_BAND, 1000.0 - EDGE_BAND
    pairs = []
    for axis, count in ((0, k // 2), (1, k - k // 2)):
        starts = np.flatnonzero(xy[:, axis] < lo)
        ends = np.flatnonzero(xy[:, axis] > hi)
        pairs.append(
            np.column_stack(
                [rng.choice(starts, count, replace=False), rng.choice(ends, count, replace=False)]
            )
        )
    return np.concatenate(pairs).astype(np.int64)


# ------------------------------------------------------------------ adapters
def _run_tin(xy: np.ndarray, segs: np.ndarray | None) -> tuple[int, int]:
    import tin

    tri = tin.triangulate(xy, segs)
    return tri.n_triangles, tri.n_points


def _run_triangle(xy: np.ndarray, segs: np.ndarray | None) -> tuple[int, int]:
    import triangle

    data: dict[str, Any] = {"vertices": xy}
    if segs is not None:
        data["segments"] = segs.astype(np.int32)
    out = triangle.triangulate(data, TRIANGLE_SWITCHES if segs is not None else "Q")
    return len(out["triangles"]), len(out["vertices"])


def _run_pythoncdt(xy: np.ndarray, segs: np.ndarray | None) -> tuple[int, int]:
    import pythoncdt as cdt

    t = cdt.Triangulation(
        cdt.VertexInsertionOrder.AUTO, cdt.IntersectingConstraintEdges.TRY_RESOLVE, 0.0
    )
    t.insert_vertices(xy)
    if segs is not None:
        t.insert_edges(np.ascontiguousarray(segs, dtype=np.uint32))
    t.erase_super_triangle()
    return t.triangles_count(), t.vertices_count()


RUNNERS: dict[str, Callable[[np.ndarray, np.ndarray | None], tuple[int, int]]] = {
    "tin": _run_tin,
    "triangle": _run_triangle,
    "pythoncdt": _run_pythoncdt,
}


# ------------------------------------------------------------------ measuring
def measure(
    libs: list[str], data: dict[str, tuple[np.ndarray, np.ndarray | None]], repeats: int
) -> dict[tuple[str, str], dict]:
    """Best wall and CPU time (process time: all threads) and the counts of every
    (library, case); libraries take turns."""
    results: dict[tuple[str, str], dict] = {}
    for case, (xy, segs) in data.items():
        for _ in range(repeats):
            for lib in libs:
                try:
                    seconds, cpu, (triangles, vertices) = common.timed_cpu(RUNNERS[lib], xy, segs)
                except Exception as exc:  # a peer that fails is reported, not fatal
                    results[(lib, case)] = {"error": f"{type(exc).__name__}: {exc}"}
                    continue
                best = results.get((lib, case))
                if best is None or "error" in best or seconds < best["time"]:
                    results[(lib, case)] = {
                        "time": seconds,
                        "cpu": min(cpu, best.get("cpu", cpu)) if best else cpu,
                        "triangles": triangles,
                        "vertices": vertices,
                    }
                elif "cpu" in best:
                    best["cpu"] = min(best["cpu"], cpu)
    return results


def warm_up(libs: list[str], xy: np.ndarray) -> None:
    """Small calls of each library, with crossing segments too, so that every kernel
    tin compiles (or loads from numba's cache) is ready before the timed runs."""
    small = xy[:WARMUP_POINTS]
    for lib in libs:
        RUNNERS[lib](small, None)
        RUNNERS[lib](small, short_segments(small, WARMUP_POINTS // 10, 1))
        RUNNERS[lib](small, long_segments(small, 10, 1))


# ------------------------------------------------------------------ report
def _time(results: dict, lib: str, case: str) -> float | None:
    r = results.get((lib, case))
    return None if r is None or "error" in r else float(r["time"])


def _ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or b == 0 else a / b


def _case_rows(results: dict, libs: list[str], cell: Callable[[dict], str]) -> list[list[str]]:
    """A table row per case: the case, then ``cell`` of each library's result ({} if none)."""
    return [[case] + [cell(results.get((lib, case), {})) for lib in libs] for case in CASES]


def _per_short_segment(results: dict, key: str, short: int) -> float | None:
    """Seconds (``key``: "time", wall, or "cpu") per short segment that tin's ``short``
    case takes over its unconstrained build; None when either is missing or no segment."""
    constrained = results.get(("tin", "short"), {}).get(key)
    points = results.get(("tin", "points"), {}).get(key)
    if constrained is None or points is None or short == 0:
        return None
    return (constrained - points) / short


def render(results: dict, libs: list[str], args: argparse.Namespace, load: str) -> str:
    headers = ["case", "segments"] + [f"{LABELS[lib]} (s)" for lib in libs]
    headers += ["tin / Triangle", "tin / pythoncdt"]
    counts = {"points": 0, "short": args.short, "long": args.long}
    rows = []
    for case in CASES:
        row = [case, str(counts[case])]
        for lib in libs:
            r = results.get((lib, case), {})
            row.append(f"{r['time']:.3f}" if "time" in r else r.get("error", "–"))
        for peer in ("triangle", "pythoncdt"):
            ratio = _ratio(_time(results, "tin", case), _time(results, peer, case))
            row.append(f"{ratio:.2f}×" if ratio is not None else "–")
        rows.append(row)
    cpu_rows = _case_rows(results, libs, lambda r: f"{r['cpu']:.3f}" if "cpu" in r else "–")
    cpu_per_segment = _per_short_segment(results, "cpu", args.short)
    cpu_us = None if cpu_per_segment is None else 1e6 * cpu_per_segment
    sanity_rows = _case_rows(
        results, libs, lambda r: f"{r['triangles']} / {r['vertices']}" if "time" in r else "–"
    )
    per_segment = _per_short_segment(results, "time", args.short)
    targets = []
    for case in ("short", "long"):
        for peer, limit in (("triangle", 0.6), ("pythoncdt", 0.5)):
            ratio = _ratio(_time(results, "tin", case), _time(results, peer, case))
            status = "n/a" if ratio is None else ("PASS" if ratio <= limit else "FAIL")
            measured = "–" if ratio is None else f"{ratio:.2f}×"
            targets.append([f"tin ≤ {limit}× {LABELS[peer]} ({case})", measured, status])
    us = None if per_segment is None else 1e6 * per_segment
    targets.append(
        [
            "tin: about 1 µs or less per short segment over its unconstrained build",
            "–" if us is None else f"{us:.2f} µs",
            "n/a" if us is None else ("PASS" if us <= 1.0 else "FAIL"),
        ]
    )
    return (
        "\n\n".join(
            [
                "# tin constrained Delaunay benchmark",
                f"{time.strftime('%Y-%m-%d %H:%M')} · {common.machine_summary()} · "
                f"load before the run: {load}",
                f"{common.format_count(args.n)} uniform points; best of {args.repeats}.",
                "## Times",
                common.markdown_table(headers, rows, "lr" + "r" * (len(headers) - 2)),
                "## CPU time (s, best)",
                common.markdown_table(["case"] + [LABELS[lib] for lib in libs], cpu_rows),
                "tin's CPU time per short segment over its unconstrained build: "
                + ("–" if cpu_us is None else f"{cpu_us:.2f} µs"),
                "## Sanity: triangles / vertices",
                common.markdown_table(["case"] + [LABELS[lib] for lib in libs], sanity_rows),
                "## Targets",
                common.markdown_table(["target", "measured", "status"], targets, "lrl"),
            ]
        )
        + "\n"
    )


def _load() -> str:
    try:
        with open("/proc/loadavg") as fh:
            return " ".join(fh.read().split()[:3])
    except OSError:
        return "unknown"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", default="1e6", help="points (default 1e6)")
    parser.add_argument("--short", default="1e5", help="short segments (default 1e5)")
    parser.add_argument("--long", default="100", help="long crossing segments (default 100)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per case (3)")
    parser.add_argument("--libs", default=",".join(LIBRARIES), help="subset of the libraries")
    parser.add_argument("--out", type=Path, help="also write the markdown report here")
    args = parser.parse_args(argv)
    args.n = common.parse_count(args.n)
    args.short = common.parse_count(args.short)
    args.long = common.parse_count(args.long)
    libs = [lib for lib in args.libs.split(",") if lib]
    unknown = [lib for lib in libs if lib not in LIBRARIES]
    if unknown:
        parser.error(f"--libs: unknown {unknown}; choose from {','.join(LIBRARIES)}")
    xy = common.make_points("uniform", args.n, 0)
    data: dict[str, tuple[np.ndarray, np.ndarray | None]] = {
        "points": (xy, None),
        "short": (xy, short_segments(xy, args.short, 0)),
        "long": (xy, long_segments(xy, args.long, 0)),
    }
    load = _load()
    warm_up(libs, xy)
    report = render(measure(libs, data, args.repeats), libs, args, load)
    print(report)
    if args.out:
        args.out.write_text(report, encoding="utf-8")


if __name__ == "__main__":
    main()

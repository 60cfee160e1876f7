"""Speed and memory benchmark of ``tin.triangulate`` against Triangle, scipy and startinpy.

Usage::

    python benchmarks/bench_triangulate.py [--sizes 1e4,1e5,1e6] [--big 1e7] [--quick]
                                           [--out results.md]

Every (library, distribution, n) is measured in its own fresh subprocess (this script
re-run with ``--worker``), so the peak RSS reported is that library's own. A worker

1. imports the library and loads the points from a .npy written once by the parent (all
   libraries see byte-identical input; loading makes no transient allocations),
2. converts them to the library's input format (untimed; e.g. XYZ with z = 0 for
   startinpy) and warms up on the first few hundred rows (numba compile excluded),
3. resets the kernel's RSS high-water mark and runs the triangulation once: wall time
   (``time.perf_counter``) and peak RSS increase over the baseline (input already loaded),
4. repeats the call for timing only (best of 5 at n <= 1e4, 3 at <= 1e5, 1 above).

Distributions (see ``_common.make_points``): ``uniform`` in a 1000 m square, ``lidar``
(UTM offsets, 1 cm quantisation, 2 % exact XY duplicates) and ``grid`` (the shuffled
1000 x 1000 integer grid, only at n = 1e6); two hostile ones, ``outliers`` (``lidar`` with
0.1 % of the points 50 km away and one at (0, 0)) and ``cluster`` (90 % of the points in
1 % of the area). ``--big`` runs tin walk alone on uniform and lidar at that size.
numba's first-call compile time is measured separately, in fresh processes with an empty
and then a warm ``NUMBA_CACHE_DIR``.

``random-queries`` (tin walk only, at every n): ``Triangulation.locate`` of n queries (the
centres of a row-major grid of cells over the lidar tile, ``_common.make_queries``) on the
triangulation of the n-point lidar tile, timed with the queries in raster order and in a
random order (same queries; best of 3 runs each, alternating); the build is not timed.

The report (markdown, on stdout and in ``--out``) has the results table, the compile
times, a triangle-count sanity check and the performance targets with PASS/FAIL.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402

# ------------------------------------------------------------------ configuration
LIBRARY_LABELS = {
    "tin-walk": "tin walk",
    "tin-dag": "tin dag",
    "triangle": "Triangle",
    "scipy": "scipy Delaunay",
    "startinpy": "startinpy",
}
LIBRARIES = tuple(LIBRARY_LABELS)
MAIN_DISTRIBUTIONS = ("uniform", "lidar", "outliers", "cluster")  # run at every --sizes n
QUERIES = "random-queries"  # tin walk's locate, random vs raster order, at every --sizes n
QUERY_LIBRARY = "tin-walk"
QUERY_DATA = "lidar"  # the points triangulated for the query benchmark
QUERY_REPEATS = 3
GRID_N = 1000 * 1000  # grid only at this n
BIG_LIBRARY = "tin-walk"  # the only library run at --big n
BIG_DISTRIBUTIONS = ("uniform", "lidar")
DEFAULT_SIZES = "1e4,1e5,1e6"
QUICK_SIZES = "1e4,1e5"
DEFAULT_BIG = "1e7"
WARMUP_POINTS = 300
ALL_DISTS = (*common.DISTRIBUTIONS, QUERIES)
CLASSIC_DISTRIBUTIONS = ("uniform", "lidar", "grid")  # with the scipy and dag targets
TRIANGLE_SWITCHES = "Q"  # plain Delaunay of the vertices (no 'p'); divide-and-conquer
STARTINPY_JUMP_AND_WALK = True  # startinpy's documented setting for unsorted input
RESULT_PREFIX = "RESULT:"


# ------------------------------------------------------------------ library adapters
@dataclass(frozen=True)
class Adapter:
    """How to drive one library: untimed input conversion, the timed call, its output."""

    prepare: Callable[[np.ndarray], Any]  # (n, 2) float64 -> library input
    run: Callable[[Any], Any]  # library input -> triangulation
    triangles: Callable[[Any], np.ndarray]  # triangulation -> (m, 3) vertex ids
    details: Callable[[Any], dict]  # triangulation -> extra facts to report


def _no_details(result) -> dict:
    return {}


def _tin_adapter(locate: str) -> Adapter:
    import numba

    import tin

    return Adapter(
        prepare=lambda xy: xy,
        run=lambda xy: tin.triangulate(xy, locate=locate),
        triangles=lambda tri: tri.triangles,
        details=lambda tri: {
            "merged_duplicates": int(tri.stats.get("duplicates", 0)),
            "numba_threads": int(numba.get_num_threads()),
            **({"walk_steps": int(tri.stats["walk_steps"])} if "walk_steps" in tri.stats else {}),
        },
    )


def _triangle_adapter() -> Adapter:
    import triangle

    return Adapter(
        prepare=lambda xy: {"vertices": xy},
        run=lambda inp: triangle.triangulate(inp, TRIANGLE_SWITCHES),
        triangles=lambda out: out["triangles"],
        details=_no_details,
    )


def _scipy_adapter() -> Adapter:
    from scipy.spatial import Delaunay

    return Adapter(
        prepare=lambda xy: xy,
        run=Delaunay,
        triangles=lambda d: d.simplices,
        details=lambda d: {"coplanar_dropped": int(d.coplanar.shape[0])},
    )


def _startinpy_prepare(xy: np.ndarray) -> np.ndarray:
    """startinpy wants XYZ rows: z = 0."""
    xyz = np.zeros((xy.shape[0], 3))
    xyz[:, :2] = xy
    return xyz


def _startinpy_run(xyz: np.ndarray):
    import startinpy

    dt = startinpy.DT()
    dt.jump_and_walk = STARTINPY_JUMP_AND_WALK
    dt.insert(xyz)
    return dt


def _startinpy_adapter() -> Adapter:
    import startinpy  # noqa: F401  (imported before the baseline is taken)

    return Adapter(
        prepare=_startinpy_prepare,
        run=_startinpy_run,
        triangles=lambda dt: dt.triangles,
        details=lambda dt: {
            "snap_tolerance": float(dt.snap_tolerance),
            "vertices_kept": int(dt.number_of_vertices()),
        },
    )


ADAPTERS: dict[str, Callable[[], Adapter]] = {
    "tin-walk": lambda: _tin_adapter("walk"),
    "tin-dag": lambda: _tin_adapter("dag"),
    "triangle": _triangle_adapter,
    "scipy": _scipy_adapter,
    "startinpy": _startinpy_adapter,
}


# ------------------------------------------------------------------ worker side
def measure(library: str, data_path: str, repeats: int) -> dict:
    """Time and measure one library on one data set (runs inside the worker process)."""
    adapter = ADAPTERS[library]()
    xy = common.load_points(Path(data_path))
    n = xy.shape[0]
    library_input = adapter.prepare(xy)
    adapter.run(adapter.prepare(xy[:WARMUP_POINTS]))  # compile / lazy init

    with common.PeakRSS() as mem:
        first_time, result = common.timed(adapter.run, library_input)
    triangles = np.asarray(adapter.triangles(result))
    report = {
        "n": n,
        "triangles": int(triangles.shape[0]),
        "vertices_used": int(np.unique(triangles).size),
        "peak_increase": mem.increase,
        "baseline_rss": mem.baseline,
        "memory_method": mem.method,
        **adapter.details(result),
    }
    del result, triangles

    times = [first_time]
    for _ in range(repeats - 1):
        gc.collect()
        elapsed, result = common.timed(adapter.run, library_input)
        del result
        times.append(elapsed)
    report.update(time=min(times), times=times)
    return report


def measure_queries(data_path: str, repeats: int) -> dict:
    """locate() of raster-order and random-order queries on a triangulation (worker side)."""
    import tin

    xy = common.load_points(Path(data_path))
    tri = tin.triangulate(xy)
    qx, qy, perm = common.make_queries(xy.shape[0])
    rx, ry = qx[perm], qy[perm]
    tri.locate(qx[:WARMUP_POINTS], qy[:WARMUP_POINTS])  # compile
    times: dict[str, list[float]] = {"sorted": [], "random": []}
    for _ in range(repeats):
        for name, (x, y) in (("sorted", (qx, qy)), ("random", (rx, ry))):
            gc.collect()
            elapsed, found = common.timed(tri.locate, x, y)
            times[name].append(elapsed)
            if name == "sorted":
                reference = found
            elif not np.array_equal(found >= 0, reference[perm] >= 0):
                raise RuntimeError("random-order queries found inside/outside differently")
    # a query on an edge or vertex may get any triangle touching it (its walk decides)
    differ = np.flatnonzero(found != reference[perm])
    ties = _queries_in_both(tri, rx[differ], ry[differ], found[differ], reference[perm][differ])
    if not ties.all():
        raise RuntimeError(f"{int((~ties).sum())} random-order answers do not hold their query")
    return {
        "n": int(xy.shape[0]),
        "queries": int(qx.size),
        "inside": int((reference >= 0).sum()),
        "tie_answers": int(differ.size),
        "sorted_time": min(times["sorted"]),
        "random_time": min(times["random"]),
        "times": times,
    }


def _queries_in_both(tri, x, y, t1, t2) -> np.ndarray:
    """Whether each (x[i], y[i]) is in the closed triangles t1[i] and t2[i] (tolerant)."""
    inside = np.ones(x.size, bool)
    for t in (t1, t2):
        corners = tri.points[tri.triangles[t]]  # (k, 3, 2)
        for k in range(3):
            a, b = corners[:, k], corners[:, (k + 1) % 3]
            side = (b[:, 0] - a[:, 0]) * (y - a[:, 1]) - (b[:, 1] - a[:, 1]) * (x - a[:, 0])
            inside &= side >= -1e-9
    return inside


def compile_probe() -> dict:
    """First-call times of tin in this (fresh) process: imports, then walk, then dag."""
    import importlib

    xy = common.make_points("uniform", 100, 0)
    t_numba, _ = common.timed(importlib.import_module, "numba")
    t_tin, tin = common.timed(importlib.import_module, "tin")
    t_walk, _ = common.timed(lambda: tin.triangulate(xy, locate="walk"))
    t_dag, _ = common.timed(lambda: tin.triangulate(xy, locate="dag"))
    t_again, _ = common.timed(lambda: tin.triangulate(xy, locate="walk"))
    return {
        "import_numba": t_numba,
        "import_tin": t_tin,
        "first_walk": t_walk,
        "first_dag": t_dag,
        "steady_walk": t_again,
    }


def worker_main(spec: str) -> None:
    """Entry point of a worker: run the job described by the JSON ``spec``, print JSON."""
    job = json.loads(spec)
    if job["kind"] == "compile":
        result = compile_probe()
    elif job["kind"] == "queries":
        result = measure_queries(job["data"], job["repeats"])
    else:
        result = measure(job["library"], job["data"], job["repeats"])
    print(RESULT_PREFIX + json.dumps(result), flush=True)


# ------------------------------------------------------------------ parent side
@dataclass
class Case:
    """One (library, distribution, n) measurement and its outcome."""

    library: str
    dist: str
    n: int
    result: dict | None = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.result is not None

    @property
    def data(self) -> str:
        """The point distribution triangulated for this case."""
        return QUERY_DATA if self.dist == QUERIES else self.dist


def run_worker(job: dict, timeout: float, env: dict | None = None) -> dict:
    """Run this script with ``--worker job`` in a fresh interpreter; return its JSON."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", json.dumps(job)]
    proc = subprocess.run(
        cmd, capture_output=True, text=True, timeout=timeout, env={**os.environ, **(env or {})}
    )
    for line in proc.stdout.splitlines():
        if line.startswith(RESULT_PREFIX):
            return json.loads(line[len(RESULT_PREFIX) :])
    tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
    raise RuntimeError(f"worker exited with code {proc.returncode}: {tail}")


def plan_cases(
    sizes: list[int], big: int | None, libraries: list[str], dists: list[str]
) -> list[Case]:
    """All cases of the run, grouped by data set (distribution, n)."""
    cases = []
    for dist in (d for d in MAIN_DISTRIBUTIONS if d in dists):
        for n in sizes:
            cases += [Case(lib, dist, n) for lib in libraries]
    if "grid" in dists and GRID_N in sizes:
        cases += [Case(lib, "grid", GRID_N) for lib in libraries]
    if big and BIG_LIBRARY in libraries:
        cases += [Case(BIG_LIBRARY, dist, big) for dist in BIG_DISTRIBUTIONS if dist in dists]
    if QUERIES in dists and QUERY_LIBRARY in libraries:
        cases += [Case(QUERY_LIBRARY, QUERIES, n) for n in sizes]
    return cases


def run_cases(
    cases: list[Case], workdir: Path, seed: int, timeout: float, worker_env: dict
) -> dict[tuple[str, int], int]:
    """Run every case (data written once per data set); return distinct rows per data set."""
    distinct = {}
    for i, case in enumerate(cases, 1):
        key = (case.data, case.n)
        path = workdir / f"{case.data}_{case.n}_{seed}.npy"
        if not path.exists():
            for stale in workdir.glob("*.npy"):
                stale.unlink()  # keep one data set on disk at a time
            points = common.make_points(case.data, case.n, seed)
            np.save(path, points)
            distinct[key] = common.count_distinct_rows(points)
            del points
        label = (
            f"[{i}/{len(cases)}] {LIBRARY_LABELS[case.library]} {case.dist} "
            f"n={common.format_count(case.n)}"
        )
        print(label + " ...", end=" ", file=sys.stderr, flush=True)
        job = {
            "kind": "queries" if case.dist == QUERIES else "measure",
            "library": case.library,
            "data": str(path),
            "repeats": QUERY_REPEATS if case.dist == QUERIES else common.default_repeats(case.n),
        }
        try:
            case.result = run_worker(job, timeout, worker_env)
            r = case.result
            done = (
                f"{r['sorted_time']:.3f} s sorted, {r['random_time']:.3f} s random"
                if case.dist == QUERIES
                else f"{r['time']:.3f} s"
            )
            print(done, file=sys.stderr, flush=True)
        except subprocess.TimeoutExpired:
            case.error = f"timeout (> {timeout:g} s)"
        except RuntimeError as exc:
            case.error = str(exc)
        if case.error:
            print("FAILED: " + case.error, file=sys.stderr, flush=True)
    return distinct


def run_compile_probes(workdir: Path, timeout: float, worker_env: dict) -> dict:
    """First-call timings with an empty numba cache, then with the cache it left."""
    cache_dir = workdir / "numba_cache"
    env = {**worker_env, "NUMBA_CACHE_DIR": str(cache_dir)}
    probes = {}
    for name in ("empty cache", "warm cache"):
        print(f"numba compile probe ({name}) ...", end=" ", file=sys.stderr, flush=True)
        before = _cache_snapshot(cache_dir)
        try:
            probes[name] = run_worker({"kind": "compile"}, timeout, env)
            print(f"{probes[name]['first_walk']:.2f} s", file=sys.stderr, flush=True)
        except (RuntimeError, subprocess.TimeoutExpired) as exc:
            probes[name] = {"error": str(exc)}
            print("FAILED: " + str(exc), file=sys.stderr, flush=True)
            continue
        if name == "warm cache" and _cache_snapshot(cache_dir) != before:
            probes[name]["cache_missed"] = True  # it compiled and rewrote cache files
    return probes


def _cache_snapshot(cache_dir: Path) -> dict[str, int]:
    """Cache files and their mtimes: a warm run that only reads the cache leaves it as is."""
    if not cache_dir.exists():
        return {}
    return {str(p): p.stat().st_mtime_ns for p in cache_dir.rglob("*") if p.is_file()}


# ------------------------------------------------------------------ report
class Results:
    """Lookup of measured cases by (library, distribution, n)."""

    def __init__(self, cases: list[Case]):
        self.all_cases = cases
        self.cases = [c for c in cases if c.dist != QUERIES]  # triangulation cases
        self.queries = [c for c in cases if c.dist == QUERIES]
        self._by_key = {(c.library, c.dist, c.n): c for c in cases}

    def get(self, library: str, dist: str, n: int) -> dict | None:
        case = self._by_key.get((library, dist, n))
        return case.result if case is not None and case.ok else None

    def time(self, library: str, dist: str, n: int) -> float | None:
        r = self.get(library, dist, n)
        return r["time"] if r else None

    def sizes(self, dist: str) -> list[int]:
        return sorted({c.n for c in self.cases if c.dist == dist and c.ok})


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def results_table(results: Results) -> str:
    """The main markdown table, one row per case."""
    headers = [
        "library",
        "distribution",
        "n",
        "time (s)",
        "µs/point",
        "× Triangle",
        "peak bytes/point",
        "walk steps/point",
        "triangles",
        "vertices used",
    ]
    order = {d: i for i, d in enumerate(common.DISTRIBUTIONS)}
    rows = []
    for c in sorted(results.cases, key=lambda c: (order[c.dist], c.n, LIBRARIES.index(c.library))):
        name, n_text = LIBRARY_LABELS[c.library], common.format_count(c.n)
        if not c.ok:
            rows.append([name, c.dist, n_text, "FAILED", c.error, "", "", "", "", ""])
            continue
        r = c.result
        vs_triangle = _ratio(r["time"], results.time("triangle", c.dist, c.n))
        rows.append(
            [
                name,
                c.dist,
                n_text,
                f"{r['time']:.4f}",
                f"{1e6 * r['time'] / c.n:.3f}",
                f"{vs_triangle:.2f}×" if vs_triangle is not None else "–",
                f"{r['peak_increase'] / c.n:.1f}",
                f"{r['walk_steps'] / c.n:.2f}" if "walk_steps" in r else "–",
                str(r["triangles"]),
                str(r["vertices_used"]),
            ]
        )
    return common.markdown_table(headers, rows, "llrrrrrrrr")


def queries_section(results: Results) -> str:
    """Markdown for the random-order query benchmark."""
    if not results.queries:
        return f"skipped (add {QUERIES} to --dists)"
    headers = [
        "points (lidar)",
        "queries",
        "inside hull",
        "raster order (s)",
        "random order (s)",
        "random / raster",
        "µs/query (random)",
        "tie answers",
    ]
    rows = []
    for c in sorted(results.queries, key=lambda c: c.n):
        n_text = common.format_count(c.n)
        if not c.ok:
            rows.append([n_text, "FAILED", c.error, "", "", "", "", ""])
            continue
        r = c.result
        rows.append(
            [
                n_text,
                str(r["queries"]),
                str(r["inside"]),
                f"{r['sorted_time']:.4f}",
                f"{r['random_time']:.4f}",
                f"{r['random_time'] / r['sorted_time']:.2f}×",
                f"{1e6 * r['random_time'] / r['queries']:.3f}",
                str(r["tie_answers"]),
            ]
        )
    note = (
        f"tin walk `Triangulation.locate` on the triangulation of the n-point {QUERY_DATA} "
        f"tile (build not timed); queries are the centres of a row-major grid of cells over "
        f"the tile, then the same queries shuffled; best of {QUERY_REPEATS} runs each. The "
        "random-order answers are checked against the raster-order ones: the same inside / "
        "outside status, and where the triangle differs (*tie answers*: a query on an edge "
        "or vertex gets any triangle touching it) both triangles hold the query."
    )
    return common.markdown_table(headers, rows, "rrrrrrrr") + "\n\n" + note


def compile_section(probes: dict) -> str:
    """Markdown for the numba first-call timings."""
    if not probes:
        return "skipped (--no-compile-probe)"
    headers = [
        "numba cache",
        "import numba (s)",
        "import tin (s)",
        "first walk call, 100 pts (s)",
        "then first dag call (s)",
        "steady call (s)",
        "import tin + first call (s)",
    ]
    rows = []
    for name, p in probes.items():
        if "error" in p:
            rows.append([name, "FAILED", p["error"], "", "", "", ""])
            continue
        cells = [
            p[k] for k in ("import_numba", "import_tin", "first_walk", "first_dag", "steady_walk")
        ] + [p["import_tin"] + p["first_walk"]]
        label = name + (
            " (⚠ cache missed: tin's sources changed during the run?)"
            if p.get("cache_missed")
            else ""
        )
        rows.append([label] + [f"{v:.3f}" for v in cells])
    note = (
        "Each row is a fresh process with `NUMBA_CACHE_DIR` set to a new directory: "
        "first empty (compile and write the cache), then the cache that run left."
    )
    return common.markdown_table(headers, rows, "lrrrrrr") + "\n\n" + note


def sanity_section(results: Results, distinct: dict[tuple[str, int], int]) -> str:
    """Triangle and vertex counts of every library per data set, flagged where they differ."""
    libs = [lib for lib in LIBRARIES if any(c.library == lib for c in results.cases)]
    headers = ["distribution", "n", "distinct XY"] + [LIBRARY_LABELS[lib] for lib in libs]
    rows = []
    for dist, n in sorted(distinct, key=lambda k: (common.DISTRIBUTIONS.index(k[0]), k[1])):
        reference = results.get("tin-walk", dist, n)
        row = [dist, common.format_count(n), str(distinct[(dist, n)])]
        for lib in libs:
            r = results.get(lib, dist, n)
            if r is None:
                row.append("–")
                continue
            cell = f"{r['triangles']} / {r['vertices_used']}"
            off = (reference is not None and r["triangles"] != reference["triangles"]) or r[
                "vertices_used"
            ] != distinct[(dist, n)]
            row.append(cell + (" ⚠" if off else ""))
        rows.append(row)
    note = (
        "Cells are `triangles / vertices used`. ⚠ marks a triangle count different from "
        "tin walk's or a vertex count different from the number of distinct XY rows."
    )
    return common.markdown_table(headers, rows) + "\n\n" + note


@dataclass(frozen=True)
class Target:
    """A performance target: ``value(results, n)`` compared with ``limit`` at size ``n``."""

    label: str
    n: int
    value: Callable[[Results, int], float | None]
    op: str  # "<=", ">=" or "<"
    limit: float
    unit: str = "×"
    fallback: bool = True  # report an indicative value at a smaller n if n is missing

    def evaluate(self, results: Results) -> list[str]:
        value = self.value(results, self.n)
        if value is not None:
            ok = {"<=": value <= self.limit, ">=": value >= self.limit, "<": value < self.limit}[
                self.op
            ]
            return [self.label, self._fmt(value), "PASS" if ok else "FAIL"]
        hint = ""
        if self.fallback:
            smaller = sorted({c.n for c in results.cases if c.ok and c.n < self.n}, reverse=True)
            for n in smaller:
                v = self.value(results, n)
                if v is not None:
                    hint = f"; at n={common.format_count(n)}: {self._fmt(v)}"
                    break
        return [self.label, f"not measured at n={common.format_count(self.n)}{hint}", "n/a"]

    def _fmt(self, value: float) -> str:
        return f"{value:.2f}{self.unit}" if self.unit == "×" else f"{value:.1f} {self.unit}"


def _time_ratio(lib_a: str, lib_b: str, dist: str):
    return lambda R, n: _ratio(R.time(lib_a, dist, n), R.time(lib_b, dist, n))


def _bytes_per_point(lib: str, dist: str):
    def value(R: Results, n: int):
        r = R.get(lib, dist, n)
        return r["peak_increase"] / n if r else None

    return value


def _us_per_point_growth(dist: str, n_ref: int):
    def value(R: Results, n: int):
        if n <= n_ref:
            return None
        return _ratio(
            _ratio(R.time("tin-walk", dist, n), n), _ratio(R.time("tin-walk", dist, n_ref), n_ref)
        )

    return value


def _query_ratio(R: Results, n: int) -> float | None:
    case = next((c for c in R.queries if c.n == n and c.ok), None)
    return case.result["random_time"] / case.result["sorted_time"] if case else None


def build_targets(big: int) -> list[Target]:
    """The targets of the task, evaluated on this run's measurements."""
    n6, n5 = 10**6, 10**5
    big_text = common.format_count(big)
    targets = [
        Target(
            "tin walk ≤ 0.8× Triangle (uniform, 1e6)",
            n6,
            _time_ratio("tin-walk", "triangle", "uniform"),
            "<=",
            0.8,
        ),
        Target(
            "tin walk ≤ 0.8× Triangle (lidar, 1e6)",
            n6,
            _time_ratio("tin-walk", "triangle", "lidar"),
            "<=",
            0.8,
        ),
        Target(
            "tin walk ≤ 1.0× Triangle (grid, 1e6)",
            GRID_N,
            _time_ratio("tin-walk", "triangle", "grid"),
            "<=",
            1.0,
            fallback=False,
        ),
    ]
    for dist in CLASSIC_DISTRIBUTIONS:
        targets.append(
            Target(
                f"scipy time ≥ 10× tin walk ({dist}, 1e6)",
                n6,
                _time_ratio("scipy", "tin-walk", dist),
                ">=",
                10.0,
                fallback=dist != "grid",
            )
        )
    for dist in CLASSIC_DISTRIBUTIONS:
        targets.append(
            Target(
                f"tin dag ≤ 3× tin walk ({dist}, 1e6)",
                n6,
                _time_ratio("tin-dag", "tin-walk", dist),
                "<=",
                3.0,
                fallback=dist != "grid",
            )
        )
    for dist, clean in (("outliers", "lidar"), ("cluster", "uniform")):
        targets.append(
            Target(
                f"tin walk {dist} ≤ 1.3× {clean} (1e6)",
                n6,
                lambda R, n, dist=dist, clean=clean: _ratio(
                    R.time("tin-walk", dist, n), R.time("tin-walk", clean, n)
                ),
                "<=",
                1.3,
            )
        )
    targets.append(
        Target(
            "locate: random order ≤ 2× raster order (1e6 queries, 1e6 points)",
            n6,
            _query_ratio,
            "<=",
            2.0,
        )
    )
    for dist in BIG_DISTRIBUTIONS:
        targets.append(
            Target(
                f"tin walk peak memory < 100 bytes/point beyond input ({dist}, {big_text})",
                big,
                _bytes_per_point("tin-walk", dist),
                "<",
                100.0,
                unit="B/pt",
            )
        )
    targets.append(
        Target(
            f"tin walk µs/point at {big_text} ≤ 1.5× µs/point at 1e5 (uniform)",
            big,
            _us_per_point_growth("uniform", n5),
            "<=",
            1.5,
        )
    )
    return targets


def targets_section(results: Results, big: int) -> str:
    rows = [t.evaluate(results) for t in build_targets(big)]
    return common.markdown_table(["target", "measured", "status"], rows, "lrl")


def notes_section(results: Results) -> str:
    """How the peers were configured and what they did with duplicates in this run."""
    methods = sorted({c.result["memory_method"] for c in results.cases if c.ok})
    threads = sorted(
        {c.result["numba_threads"] for c in results.cases if c.ok and "numba_threads" in c.result}
    )
    lines = [
        f"- Peak memory: RSS high-water mark over the baseline taken just before the call, "
        f"with the input already loaded and converted (method: {', '.join(methods) or '–'}); "
        f"it includes the library's output. Timing: best of 5 (n ≤ 1e4), 3 (≤ 1e5), 1 run.",
        f"- tin: numba threads = {', '.join(map(str, threads)) or '–'} (the BRIO key pass is "
        f"parallel); all other libraries are single-threaded.",
        f"- Triangle: `triangle.triangulate({{'vertices': xy}}, '{TRIANGLE_SWITCHES}')` (the "
        f"binding prepends `Qz`): Delaunay triangulation of the vertices, divide-and-conquer.",
        f"- startinpy: XYZ input with z = 0, `jump_and_walk = {STARTINPY_JUMP_AND_WALK}`, "
        f"default insertion order `AsIs` and default snapping.",
    ]
    for lib, key, what in (
        ("scipy", "coplanar_dropped", "points Qhull left out as coplanar"),
        ("tin-walk", "merged_duplicates", "rows tin merged as duplicates"),
        ("startinpy", "vertices_kept", "vertices startinpy kept"),
    ):
        facts = [
            f"{c.dist} {common.format_count(c.n)}: {c.result[key]}"
            for c in results.cases
            if c.library == lib and c.ok and key in c.result
        ]
        if facts:
            lines.append(f"- {what}: " + ", ".join(facts))
    return "\n".join(lines)


def render_report(
    results: Results, probes: dict, distinct: dict, big: int, args: argparse.Namespace
) -> str:
    """The whole markdown report."""
    return (
        "\n\n".join(
            [
                "# tin.triangulate benchmark",
                f"{time.strftime('%Y-%m-%d %H:%M')} · {common.machine_summary()} "
                f"· seed {args.seed}",
                "## Results",
                results_table(results),
                "## numba first-call (compile) time of tin",
                compile_section(probes),
                "## Random-order queries",
                queries_section(results),
                "## Sanity: triangle counts",
                sanity_section(results, distinct),
                "## Targets",
                targets_section(results, big),
                "## Notes",
                notes_section(results),
            ]
        )
        + "\n"
    )


# ------------------------------------------------------------------ command line
def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--sizes",
        help=f"comma-separated n for all libraries "
        f"(default {DEFAULT_SIZES}; {QUICK_SIZES} with --quick)",
    )
    parser.add_argument(
        "--big",
        help=f"n for tin walk alone on uniform and lidar "
        f"(default {DEFAULT_BIG}; 0 = skip; skipped with --quick)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: default sizes 1e4,1e5, no grid, no big size unless --big is given",
    )
    parser.add_argument("--out", type=Path, help="also write the markdown report here")
    parser.add_argument(
        "--libs",
        default=",".join(LIBRARIES),
        help=f"comma-separated subset of {','.join(LIBRARIES)}",
    )
    parser.add_argument(
        "--dists",
        default=",".join(ALL_DISTS),
        help=f"comma-separated subset of {','.join(ALL_DISTS)}",
    )
    parser.add_argument("--seed", type=int, default=0, help="data seed (default 0)")
    parser.add_argument(
        "--timeout",
        type=float,
        default=3600.0,
        help="seconds allowed per worker process (default 3600)",
    )
    parser.add_argument(
        "--numba-threads",
        type=int,
        help="NUMBA_NUM_THREADS for the workers (default: numba's default)",
    )
    parser.add_argument(
        "--no-compile-probe", action="store_true", help="skip the numba first-call measurement"
    )
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    args.sizes = [
        common.parse_count(s)
        for s in (args.sizes or (QUICK_SIZES if args.quick else DEFAULT_SIZES)).split(",")
    ]
    args.big = common.parse_count(args.big or ("0" if args.quick else DEFAULT_BIG))
    args.libs = _checked_list(parser, "--libs", args.libs, LIBRARIES)
    args.dists = _checked_list(parser, "--dists", args.dists, ALL_DISTS)
    if args.quick:
        args.dists = [d for d in args.dists if d != "grid"]
    return args


def _checked_list(parser, option: str, text: str, allowed: tuple[str, ...]) -> list[str]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    unknown = [s for s in items if s not in allowed]
    if unknown:
        parser.error(f"{option}: unknown {unknown}; choose from {','.join(allowed)}")
    return items


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    if args.worker:
        worker_main(args.worker)
        return
    worker_env = {"NUMBA_NUM_THREADS": str(args.numba_threads)} if args.numba_threads else {}
    cases = plan_cases(args.sizes, args.big, args.libs, args.dists)
    with tempfile.TemporaryDirectory(prefix="tin-bench-") as tmp:
        workdir = Path(tmp)
        probes = (
            {} if args.no_compile_probe else run_compile_probes(workdir, args.timeout, worker_env)
        )
        distinct = run_cases(cases, workdir, args.seed, args.timeout, worker_env)
    report = render_report(Results(cases), probes, distinct, args.big or 10**7, args)
    print(report)
    if args.out:
        args.out.write_text(report, encoding="utf-8")
        print(f"report written to {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()

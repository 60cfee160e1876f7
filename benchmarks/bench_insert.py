"""Speed of ``Triangulation.insert`` and ``locate``: one point at a time (at a random
position, and near the previous one), one large batch, against startinpy.

Usage::

    python benchmarks/bench_insert.py [--n 1e6] [--singles 1e4] [--batch 1e5]
                                      [--locates 1e4] [--repeats 3]
                                      [--baseline /work/baseline] [--no-startinpy]
                                      [--max-seconds 20] [--out results.md]

Each tree (this one, and ``--baseline``, an older checkout of tin) is measured in its own
subprocess (this script re-run with ``--worker`` and ``PYTHONPATH`` set to the tree), so
all see byte-identical points in one run on one machine. A tin worker

1. warms numba up on a small triangulation (compile time excluded),
2. triangulates ``--n`` uniform points in the 1000 m square (``locate="walk"``) and
   times the first ``insert()`` of one point on its own (it makes the buffers' room and
   the grid of walk starts: one-off costs, O(n)),
3. inserts ``--singles`` further points one ``insert()`` call each, timing the loop (µs
   per insert): **random**, uniform over the square (each far from the previous one),
   then **local**, a random walk with 0.5 m steps (each near the previous one); a tree
   whose inserts are slow stops after ``--max-seconds`` and reports the mean over the
   inserts done (the table says how many),
4. locates ``--locates`` random points one ``locate()`` call each (µs per call), and
   the same points in one call (µs per point),
5. triangulates the same ``--n`` points afresh and inserts ``--batch`` points in one call
   (µs per point),
6. with 100 constrained segments (chords of the square between base points), random
   single inserts again,

and repeats 2-5 ``--repeats`` times, keeping the best (the machine may be shared). The
single-call rows give wall and CPU time (``time.process_time``) per call: on a loaded
machine the wall time is mostly waiting for a core, the CPU time is the work. The
inserted points lie strictly inside the square [1, 999]^2, below the highest base point,
so no insert takes the rebuild path (a point above p0).

The peer is startinpy (``DT.insert_one_pt``, ``DT.locate``; base points inserted in a
Hilbert order, else its build of 10^6 points takes minutes), with its default walk from
the last triangle and with ``jump_and_walk = True``, on the same points. The report
prints the tables and the ratio of the random single-insert time to the target (20 µs
per insert at n = 1e6).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402

TARGET_SINGLE_US = 20.0
RESULT_PREFIX = "RESULT:"
LOCAL_STEP = 0.5  # metres between consecutive "local" inserts
N_SEGMENTS = 100


def _insert_points(n: int, seed: int, y_max: float) -> np.ndarray:
    """(n, 2) uniform points in [1, 999]^2, strictly below ``y_max``."""
    rng = np.random.default_rng([seed, n, 99])
    xy = rng.uniform(1.0, 999.0, size=(n, 2))
    xy[:, 1] = np.minimum(xy[:, 1], np.nextafter(y_max, -np.inf))
    return xy


def _local_points(n: int, seed: int, y_max: float) -> np.ndarray:
    """(n, 2) points of a random walk with LOCAL_STEP steps, reflected into [1, 999]^2
    and kept strictly below ``y_max``: each near the previous one."""
    rng = np.random.default_rng([seed, n, 98])
    steps = rng.normal(0.0, LOCAL_STEP, size=(n, 2))
    v = (500.0 + np.cumsum(steps, axis=0) - 1.0) % 1996.0
    xy = 1.0 + np.where(v > 998.0, 1996.0 - v, v)  # reflected at the sides of [1, 999]
    xy[:, 1] = np.minimum(xy[:, 1], np.nextafter(y_max, -np.inf))
    return xy


def _loop(fn, rows: list, max_seconds: float) -> tuple[float, int, float]:
    """Mean wall seconds per ``fn(row)`` over ``rows`` (stopping after ``max_seconds``),
    the calls done, and the mean CPU seconds of this process per call (on a loaded
    machine the wall time is mostly waiting for a core)."""
    done = 0
    c0 = time.process_time()
    t0 = time.perf_counter()
    for row in rows:
        fn(row)
        done += 1
        if done % 8 == 0 and time.perf_counter() - t0 > max_seconds:
            break
    wall = time.perf_counter() - t0
    return wall / done, done, (time.process_time() - c0) / done


def _segments(base: np.ndarray) -> np.ndarray:
    """N_SEGMENTS disjoint-ish chords: pairs of base rows near opposite sides."""
    rng = np.random.default_rng(7)
    rows = rng.choice(base.shape[0], size=(N_SEGMENTS, 2), replace=False)
    return rows.astype(np.int64)


def _best(
    store: dict, key: str, value: float, count: int | None = None, cpu: float | None = None
) -> None:
    if value < store.get(key, np.inf):
        store[key] = value
        if count is not None:
            store[key + "_count"] = count
        if cpu is not None:
            store[key + "_cpu"] = cpu
    if cpu is not None:  # the least CPU of the repeats, whichever had the least wall
        store[key + "_cpu_best"] = min(cpu, store.get(key + "_cpu_best", np.inf))


def worker(args: argparse.Namespace) -> dict:
    """Measure the tin on sys.path (see the module docstring)."""
    import tin

    warm = common.make_points("uniform", 2000, 1)
    for segs in (None, np.array([[0, 1]])):
        tri = tin.triangulate(warm, segments=segs)
        for p in _insert_points(50, 2, warm[:, 1].max()):
            tri.insert(p[None, :])
        tri.insert(_insert_points(500, 3, warm[:, 1].max()))
        tri.locate(500.0, 500.0)
        tri.locate(*_insert_points(100, 4, warm[:, 1].max()).T)
        tri.locate(*_insert_points(1000, 5, warm[:, 1].max()).T)
    base = common.make_points("uniform", args.n, 0)
    y_max = float(base[:, 1].max())
    first = _insert_points(1, 9, y_max)
    singles = [p[None, :] for p in _insert_points(args.singles, 10, y_max)]
    local = [p[None, :] for p in _local_points(args.singles, 12, y_max)]
    batch = _insert_points(args.batch, 11, y_max)
    queries = _insert_points(args.locates, 13, y_max)
    segments = _segments(base)
    r: dict = {"tin": str(Path(tin.__file__).resolve().parent.parent)}
    for _ in range(args.repeats):
        tri = tin.triangulate(base)
        t0 = time.perf_counter()
        tri.insert(first)
        _best(r, "first_ms", (time.perf_counter() - t0) * 1e3)
        per, done, cpu = _loop(tri.insert, singles, args.max_seconds)
        _best(r, "random_us", per * 1e6, done, cpu * 1e6)
        per, done, cpu = _loop(tri.insert, local, args.max_seconds)
        _best(r, "local_us", per * 1e6, done, cpu * 1e6)
        assert tri.n_points == base.shape[0] + 1 + r["random_us_count"] + r["local_us_count"]
        tri.neighbors  # noqa: B018 - made once, then kept up to date: not timed below
        per, done, cpu = _loop(lambda q, tri=tri: tri.locate(q[0], q[1]), list(queries), 10.0)
        _best(r, "locate_one_us", per * 1e6, done, cpu * 1e6)
        t0 = time.perf_counter()
        tri.locate(queries[:, 0], queries[:, 1])
        _best(r, "locate_batch_us", (time.perf_counter() - t0) / queries.shape[0] * 1e6)
        tri = tin.triangulate(base)
        t0 = time.perf_counter()
        tri.insert(batch)
        _best(r, "batch_us", (time.perf_counter() - t0) / batch.shape[0] * 1e6)
    tri = tin.triangulate(base, segments=segments)
    tri.insert(first)
    per, done, cpu = _loop(tri.insert, singles, args.max_seconds)
    _best(r, "constrained_us", per * 1e6, done, cpu * 1e6)
    return r


def startin_worker(args: argparse.Namespace) -> dict:
    """startinpy on the same points (see the module docstring)."""
    import startinpy

    from tin.ordering import query_order

    base = common.make_points("uniform", args.n, 0)
    y_max = float(base[:, 1].max())
    base = base[query_order(base[:, 0], base[:, 1])]
    xyz = np.column_stack([base, np.zeros(base.shape[0])])
    singles = [[float(x), float(y), 0.0] for x, y in _insert_points(args.singles, 10, y_max)]
    local = [[float(x), float(y), 0.0] for x, y in _local_points(args.singles, 12, y_max)]
    queries = [[float(x), float(y)] for x, y in _insert_points(args.locates, 13, y_max)]
    r: dict = {}
    for jump in (False, True):
        key = "jump" if jump else "walk"
        dt = startinpy.DT()
        dt.jump_and_walk = jump
        dt.insert(xyz)
        per, done, cpu = _loop(dt.insert_one_pt, singles, args.max_seconds)
        _best(r, f"{key}_random_us", per * 1e6, done, cpu * 1e6)
        per, done, cpu = _loop(dt.insert_one_pt, local, args.max_seconds)
        _best(r, f"{key}_local_us", per * 1e6, done, cpu * 1e6)
        per, done, cpu = _loop(dt.locate, queries, args.max_seconds)
        _best(r, f"{key}_locate_one_us", per * 1e6, done, cpu * 1e6)
    return r


def _run_worker(tree: str, args: argparse.Namespace, flag: str) -> dict:
    """Run a worker (``flag``) with ``tree`` first on PYTHONPATH; return its result."""
    env = dict(os.environ, PYTHONPATH=tree)
    cmd = [sys.executable, __file__, flag]
    for name in ("n", "singles", "batch", "locates", "repeats", "max_seconds"):
        cmd += [f"--{name.replace('_', '-')}", str(getattr(args, name))]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    line = next(ln for ln in out.splitlines() if ln.startswith(RESULT_PREFIX))
    return json.loads(line[len(RESULT_PREFIX) :])


def _us(r: dict, key: str) -> str:
    if key not in r:
        return "-"
    count = r.get(key + "_count")
    cpu = r.get(key + "_cpu")
    return (
        f"{r[key]:.1f}"
        + (f" / {cpu:.1f}" if cpu is not None else "")
        + (f" ({count})" if count is not None else "")
    )


def report(results: dict[str, dict], peer: dict | None, args: argparse.Namespace) -> str:
    """The markdown report: one row per tree, one per startinpy mode."""
    this = results["this"]
    rows = []
    for label, r in results.items():
        rows.append(
            [
                f"tin {label}",
                _us(r, "random_us"),
                _us(r, "local_us"),
                _us(r, "locate_one_us"),
                f"{r['locate_batch_us']:.2f}" if "locate_batch_us" in r else "-",
                f"{r['batch_us']:.2f}" if "batch_us" in r else "-",
                f"{r['first_ms']:.0f}" if "first_ms" in r else "-",
                _us(r, "constrained_us"),
            ]
        )
    if peer:
        for key, label in (("walk", "startinpy (walk)"), ("jump", "startinpy jump_and_walk")):
            rows.append(
                [
                    label,
                    _us(peer, f"{key}_random_us"),
                    _us(peer, f"{key}_local_us"),
                    _us(peer, f"{key}_locate_one_us"),
                    "-",
                    "-",
                    "-",
                    "-",
                ]
            )
    table = common.markdown_table(
        [
            "",
            "insert, random (µs)",
            "insert, local (µs)",
            "locate 1 point (µs/call)",
            f"locate {common.format_count(args.locates)} in one call (µs/point)",
            f"batch of {common.format_count(args.batch)} (µs/point)",
            "first insert (ms)",
            f"insert, random, {N_SEGMENTS} segments (µs)",
        ],
        rows,
        "lrrrrrrr",
    )
    lines = [
        f"# Triangulation.insert and locate at n = {common.format_count(args.n)} (uniform, walk)",
        "",
        common.machine_summary(),
        f"load average before the run: {args.load}, after: {args.load_after}; "
        f"best of {args.repeats} (tin); "
        "wall / CPU µs of the run with the least wall time; (count) = calls timed",
        "",
        table,
        "",
    ]
    ratios = []
    if "baseline" in results:
        b = results["baseline"]
        for key, name in (
            ("random_us", "random insert"),
            ("local_us", "local insert"),
            ("locate_one_us", "locate of 1 point"),
            ("constrained_us", "constrained random insert"),
        ):
            if key in b and key in this:
                ratios.append(f"{name} {b[key] / this[key]:.1f}x")
    if ratios:
        lines.append("this tree faster than the baseline: " + ", ".join(ratios))
    if peer:
        peer_ratios = []
        for key in ("random_us", "local_us", "locate_one_us"):
            fastest = min(peer[f"walk_{key}"], peer[f"jump_{key}"])
            peer_ratios.append(f"{key.removesuffix('_us')} {fastest / this[key]:.2f}x")
        lines.append("tin against startinpy's faster mode: " + ", ".join(peer_ratios))
    verdict = "PASS" if this["random_us"] <= TARGET_SINGLE_US else "FAIL"
    lines.append(
        f"target single insert at a random position <= {TARGET_SINGLE_US:.0f} µs: "
        f"{this['random_us']:.1f} µs = {this['random_us'] / TARGET_SINGLE_US:.2f} x target, "
        f"{verdict} (wall)"
    )
    cpu = this["random_us_cpu_best"]
    verdict = "PASS" if cpu <= TARGET_SINGLE_US else "FAIL"
    lines.append(
        f"the same in CPU time (least of the repeats): {cpu:.1f} µs = "
        f"{cpu / TARGET_SINGLE_US:.2f} x target, {verdict}"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=common.parse_count, default=1_000_000)
    parser.add_argument("--singles", type=common.parse_count, default=10_000)
    parser.add_argument("--batch", type=common.parse_count, default=100_000)
    parser.add_argument("--locates", type=common.parse_count, default=10_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--max-seconds", type=float, default=20.0)
    parser.add_argument("--baseline", default="/work/baseline", help="'' to skip")
    parser.add_argument("--no-startinpy", action="store_true")
    parser.add_argument("--out", type=Path)
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--startin-worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(RESULT_PREFIX + json.dumps(worker(args)))
        return
    if args.startin_worker:
        print(RESULT_PREFIX + json.dumps(startin_worker(args)))
        return
    args.load = " ".join(f"{v:.1f}" for v in os.getloadavg())
    this_tree = str(Path(__file__).resolve().parent.parent)
    results = {"this": _run_worker(this_tree, args, "--worker")}
    if args.baseline:
        results["baseline"] = _run_worker(args.baseline, args, "--worker")
    peer = None if args.no_startinpy else _run_worker(this_tree, args, "--startin-worker")
    args.load_after = " ".join(f"{v:.1f}" for v in os.getloadavg())
    text = report(results, peer, args)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()

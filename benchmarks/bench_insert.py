"""Speed of ``Triangulation.insert``: one point at a time, and one large batch.

Usage::

    python benchmarks/bench_insert.py [--n 1e6] [--singles 1e4] [--batch 1e5]
                                      [--repeats 3] [--baseline /work/baseline]
                                      [--max-seconds 20] [--out results.md]

Each tree (this one, and ``--baseline``, an older checkout of tin) is measured in its own
subprocess (this script re-run with ``--worker`` and ``PYTHONPATH`` set to the tree), so
both see byte-identical points in one run on one machine. A worker

1. warms numba up on a small triangulation (compile time excluded),
2. triangulates ``--n`` uniform points in the 1000 m square (``locate="walk"``),
3. inserts ``--singles`` further uniform points one ``insert()`` call each, timing the
   loop (µs per insert); a tree whose inserts are slow stops after ``--max-seconds`` and
   reports the mean over the inserts done (the table says how many),
4. triangulates the same ``--n`` points afresh and inserts ``--batch`` points in one call
   (µs per point),

and repeats 2-4 ``--repeats`` times, keeping the best (the machine may be shared). The
inserted points lie strictly inside the square [1, 999]^2, below the highest base point,
so no insert takes the rebuild path (a point above p0).

The report prints a table of both trees and the ratio of the single-insert time to the
target (20 µs per insert at n = 1e6).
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


def _insert_points(n: int, seed: int, y_max: float) -> np.ndarray:
    """(n, 2) uniform points in [1, 999]^2, strictly below ``y_max``."""
    rng = np.random.default_rng([seed, n, 99])
    xy = rng.uniform(1.0, 999.0, size=(n, 2))
    xy[:, 1] = np.minimum(xy[:, 1], np.nextafter(y_max, -np.inf))
    return xy


def _singles(tin, base: np.ndarray, extra: np.ndarray, max_seconds: float) -> tuple[float, int]:
    """Mean seconds per single-point insert, and how many were done."""
    tri = tin.triangulate(base)
    rows = [extra[i : i + 1] for i in range(extra.shape[0])]
    done = 0
    t0 = time.perf_counter()
    for row in rows:
        tri.insert(row)
        done += 1
        if done % 8 == 0 and time.perf_counter() - t0 > max_seconds:
            break
    elapsed = time.perf_counter() - t0
    assert tri.n_points == base.shape[0] + done
    return elapsed / done, done


def _batch(tin, base: np.ndarray, extra: np.ndarray) -> float:
    """Seconds per point of one insert() of all of ``extra``."""
    tri = tin.triangulate(base)
    t0 = time.perf_counter()
    tri.insert(extra)
    elapsed = time.perf_counter() - t0
    assert tri.n_points == base.shape[0] + extra.shape[0]
    return elapsed / extra.shape[0]


def worker(args: argparse.Namespace) -> dict:
    """Measure the tin on sys.path (see the module docstring)."""
    import tin

    warm = common.make_points("uniform", 2000, 1)
    tri = tin.triangulate(warm)
    for p in _insert_points(50, 2, warm[:, 1].max()):
        tri.insert(p[None, :])
    tri.insert(_insert_points(500, 3, warm[:, 1].max()))
    base = common.make_points("uniform", args.n, 0)
    y_max = float(base[:, 1].max())
    singles = _insert_points(args.singles, 10, y_max)
    batch = _insert_points(args.batch, 11, y_max)
    best_single, n_single, best_batch = np.inf, 0, np.inf
    for _ in range(args.repeats):
        per, done = _singles(tin, base, singles, args.max_seconds)
        if per < best_single:
            best_single, n_single = per, done
        best_batch = min(best_batch, _batch(tin, base, batch))
    return {
        "tin": str(Path(tin.__file__).resolve().parent.parent),
        "single_us": best_single * 1e6,
        "single_count": n_single,
        "batch_us_per_point": best_batch * 1e6,
    }


def _run_tree(tree: str, args: argparse.Namespace) -> dict:
    """Run the worker with ``tree`` first on PYTHONPATH; return its result."""
    env = dict(os.environ, PYTHONPATH=tree)
    cmd = [sys.executable, __file__, "--worker"]
    for name in ("n", "singles", "batch", "repeats", "max_seconds"):
        cmd += [f"--{name.replace('_', '-')}", str(getattr(args, name))]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    line = next(ln for ln in out.splitlines() if ln.startswith(RESULT_PREFIX))
    return json.loads(line[len(RESULT_PREFIX) :])


def report(results: dict[str, dict], args: argparse.Namespace) -> str:
    """The markdown report: one row per tree."""
    rows = []
    for label, r in results.items():
        rows.append(
            [
                label,
                r["tin"],
                f"{r['single_us']:.1f}",
                str(r["single_count"]),
                f"{r['single_us'] / TARGET_SINGLE_US:.2f}",
                f"{r['batch_us_per_point']:.2f}",
            ]
        )
    table = common.markdown_table(
        [
            "tree",
            "tin from",
            "single insert (µs)",
            "inserts timed",
            f"÷ {TARGET_SINGLE_US:.0f} µs target",
            f"batch of {common.format_count(args.batch)} (µs/point)",
        ],
        rows,
        "llrrrr",
    )
    lines = [
        f"# Triangulation.insert at n = {common.format_count(args.n)} (uniform, walk)",
        "",
        common.machine_summary(),
        f"best of {args.repeats}",
        "",
        table,
    ]
    if "this" in results and "baseline" in results:
        a, b = results["this"], results["baseline"]
        lines += [
            "",
            f"single insert: {b['single_us'] / a['single_us']:.0f}x faster than the baseline; "
            f"batch: {b['batch_us_per_point'] / a['batch_us_per_point']:.2f}x",
        ]
    verdict = "PASS" if results["this"]["single_us"] <= TARGET_SINGLE_US else "FAIL"
    lines.append(f"target single insert <= {TARGET_SINGLE_US:.0f} µs: {verdict}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=common.parse_count, default=1_000_000)
    parser.add_argument("--singles", type=common.parse_count, default=10_000)
    parser.add_argument("--batch", type=common.parse_count, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--max-seconds", type=float, default=20.0)
    parser.add_argument("--baseline", default="/work/baseline", help="'' to skip")
    parser.add_argument("--out", type=Path)
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(RESULT_PREFIX + json.dumps(worker(args)))
        return
    this_tree = str(Path(__file__).resolve().parent.parent)
    results = {"this": _run_tree(this_tree, args)}
    if args.baseline:
        results["baseline"] = _run_tree(args.baseline, args)
    text = report(results, args)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()

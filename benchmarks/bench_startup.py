"""Start-up and compile benchmark of the ``tin`` command and package.

Usage::

    python benchmarks/bench_startup.py [-n 7] [--cold-runs 1] [--no-compile] [--out FILE]

Every figure is a whole process, started as a user starts it; the start-up commands run
in turn, round after round (``-n`` rounds), beside a bare ``python -c pass`` in the same
rounds, and each is quoted as its minimum (the least disturbed run on a shared machine)
with wall and CPU (user + system) seconds. Targets (issue 10):

* ``tin --version`` and ``tin --help``: at most 0.3 s more than ``python -c pass``;
* ``tin info data_samples/autzen_trim.laz``: at most 1 s;
* ``python -c "import tin"``: at most 1 s;
* the cold compile of the main pipeline, ``tin run pipelines/lidar_to_dem.toml`` with an
  empty ``NUMBA_CACHE_DIR``, minus the same run warm: at most 20 s.

The compile rows run the main pipeline with a fresh, empty ``NUMBA_CACHE_DIR`` (a
temporary folder; ``--cold-runs`` times, each in a new folder), then warm in the same
folder; then ``python -m tin._warmup`` (the set-up step) in another empty folder and the
main pipeline after it, which must be as fast as a warm run. Outputs go to a temporary
folder. The ``tin`` command is the console script beside this Python if there is one,
else ``python -m tin``; the ``tin`` imported is whatever this Python imports (set
``PYTHONPATH`` to measure a checkout).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "data_samples" / "autzen_trim.laz"
PIPELINE = ROOT / "pipelines" / "lidar_to_dem.toml"

STARTUP_EXTRA_S = 0.3  # tin --version / --help: over python -c pass
INFO_S = 1.0
IMPORT_S = 1.0
COMPILE_S = 20.0


@dataclass
class Timing:
    """The runs of one command: wall and CPU (user + system) seconds of each."""

    label: str
    wall: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)
    codes: set[int] = field(default_factory=set)

    @property
    def best_wall(self) -> float:
        return min(self.wall)

    @property
    def best_cpu(self) -> float:
        return min(self.cpu)


def tin_command() -> list[str]:
    """The ``tin`` console script beside this Python, else ``python -m tin``."""
    script = Path(sys.executable).with_name("tin")
    return [str(script)] if script.exists() else [sys.executable, "-m", "tin"]


def run_once(argv: Sequence[str], timing: Timing, env: dict[str, str] | None = None) -> None:
    """Run ``argv`` to the end (output discarded); add its wall and CPU seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    began = time.perf_counter()
    done = subprocess.run(
        list(argv),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        check=False,
    )
    wall = time.perf_counter() - began
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    timing.wall.append(wall)
    timing.cpu.append(cpu)
    timing.codes.add(done.returncode)


def measure_startup(rounds: int) -> tuple[Timing, list[tuple[Timing, str, bool]]]:
    """The start-up commands, ``rounds`` rounds in turn (one warm-up round first).

    Returns the ``python -c pass`` timing and, per command, (timing, target, met)."""
    tin = tin_command()
    commands = {
        "python -c pass": [sys.executable, "-c", "pass"],
        "tin --version": [*tin, "--version"],
        "tin --help": [*tin, "--help"],
        'python -c "import tin"': [sys.executable, "-c", "import tin"],
        f"tin info {SAMPLE.relative_to(ROOT)}": [*tin, "info", str(SAMPLE)],
    }
    timings = {label: Timing(label) for label in commands}
    for round_no in range(rounds + 1):
        for label, argv in commands.items():
            run_once(argv, timings[label] if round_no else Timing(label))
    base = timings.pop("python -c pass")
    rows = []
    for label, timing in timings.items():
        if label.startswith(("tin --version", "tin --help")):
            target = f"<= pass + {STARTUP_EXTRA_S} s"
            met = timing.best_wall - base.best_wall <= STARTUP_EXTRA_S
        else:
            limit = IMPORT_S if "import" in label else INFO_S
            target = f"<= {limit} s"
            met = timing.best_wall <= limit
        rows.append((timing, target, met and timing.codes == {0}))
    return base, rows


def _env(cache_dir: str) -> dict[str, str]:
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = cache_dir
    return env


def measure_compile(cold_runs: int) -> list[Timing]:
    """Main pipeline cold (empty cache), warm, and after ``python -m tin._warmup``."""
    out = tempfile.mkdtemp(prefix="bench-startup-out-")
    run = [*tin_command(), "run", str(PIPELINE), "-q", "--overwrite"]
    run += ["--set", f"pipeline.output_dir={out}"]
    cold = Timing("tin run (main pipeline), empty NUMBA_CACHE_DIR")
    warm = Timing("tin run (main pipeline), warm cache")
    for _ in range(cold_runs):
        with tempfile.TemporaryDirectory(prefix="bench-startup-numba-") as cache:
            run_once(run, cold, _env(cache))
            for _ in range(3):
                run_once(run, warm, _env(cache))
    setup = Timing("python -m tin._warmup (set-up step), empty NUMBA_CACHE_DIR")
    after = Timing("tin run (main pipeline) after the set-up step")
    with tempfile.TemporaryDirectory(prefix="bench-startup-numba-") as cache:
        run_once([sys.executable, "-m", "tin._warmup"], setup, _env(cache))
        run_once(run, after, _env(cache))
    return [cold, warm, setup, after]


def report(
    base: Timing, rows: list[tuple[Timing, str, bool]], compile_rows: list[Timing], load: str
) -> str:
    """The markdown tables."""
    lines = [
        f"Start-up (min of {len(base.wall)} runs each; load average {load}):",
        "",
        "| command | wall (s) | CPU (s) | × python -c pass | target | met |",
        "| :--- | ---: | ---: | ---: | :--- | :--- |",
        f"| python -c pass | {base.best_wall:.3f} | {base.best_cpu:.3f} | 1.0 | – | – |",
    ]
    for timing, target, met in rows:
        ratio = timing.best_wall / base.best_wall
        lines.append(
            f"| {timing.label} | {timing.best_wall:.3f} | {timing.best_cpu:.3f} | "
            f"{ratio:.1f} | {target} | {'yes' if met else 'NO'} |"
        )
    if compile_rows:
        cold, warm, setup, after = compile_rows
        compile_wall = cold.best_wall - warm.best_wall
        compile_cpu = cold.best_cpu - warm.best_cpu
        lines += [
            "",
            "Compile (numba; min over the runs):",
            "",
            "| run | runs | wall (s) | CPU (s) |",
            "| :--- | ---: | ---: | ---: |",
        ]
        for timing in compile_rows:
            lines.append(
                f"| {timing.label} | {len(timing.wall)} | {timing.best_wall:.2f} | "
                f"{timing.best_cpu:.2f} |"
            )
        ok = cold.codes == {0}
        wall_met = "met" if ok and compile_wall <= COMPILE_S else "NOT met"
        cpu_met = "met" if ok and compile_cpu <= COMPILE_S else "NOT met"
        stall = after.best_wall - warm.best_wall
        lines += [
            "",
            f"Cold compile of the main pipeline (cold - warm): {compile_wall:.1f} s wall, "
            f"{compile_cpu:.1f} s CPU; target <= {COMPILE_S:.0f} s: wall {wall_met}, CPU "
            f"{cpu_met} (the compile is single-threaded: on an idle machine wall ~ CPU).",
            f"Main pipeline after the set-up step - warm: {stall:+.2f} s "
            f"(target: no stall over 1 s: {'met' if stall <= 1.0 else 'NOT met'}).",
        ]
    return "\n".join(lines) + "\n"


def _load() -> str:
    return " ".join(f"{v:.1f}" for v in os.getloadavg())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-n", type=int, default=7, help="rounds of the start-up commands")
    parser.add_argument("--cold-runs", type=int, default=1, help="cold runs of the pipeline")
    parser.add_argument("--no-compile", action="store_true", help="skip the compile rows")
    parser.add_argument("--out", type=Path, help="also write the report here")
    args = parser.parse_args(argv)
    load_before = _load()
    base, rows = measure_startup(args.n)
    compile_rows = [] if args.no_compile else measure_compile(args.cold_runs)
    text = report(base, rows, compile_rows, f"{load_before} before, {_load()} after")
    print(text, end="")
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

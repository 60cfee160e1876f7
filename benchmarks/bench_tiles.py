"""Benchmark of tiled ``tin dem`` runs over many LAZ files (issue 9), against decode-only.

Usage::

    python benchmarks/bench_tiles.py [--points 1e8] [--data DIR] [--workers 1,2]
                                     [--dask on|off] [--repeat 1] [--out results.md]
    python benchmarks/bench_tiles.py --points 1e7,1e8          # + the memory-growth ratio
    python benchmarks/bench_tiles.py --decode-only --points 1e7 # the ceiling alone
    python benchmarks/bench_tiles.py --seams --points 1e7       # tiled vs single run

Data: ``--data DIR`` (default ``/tmp/tin-bench-lidar-<points>``) holds the LAZ tiles of
``make_lidar.py`` (run here with its defaults when the folder lacks them: 4 points/m^2,
1 km tiles, seed 0). With several ``--points`` sizes, ``--data`` is a parent folder of one
``tin-bench-lidar-<points>`` folder per size.

For every worker count N of ``--workers``, in the same run (peers):

* **decode-only ceiling**: N worker processes (spawned, laspy imported, then started
  together) each decode an equal share of the points (the files in order, cut at point
  indices: a worker seeks into a file it shares) with laspy in chunks of 500 000 points
  and do nothing else; timed from the start signal to the last worker's end. Decoded
  with each of ``--backends``: ``lazrs`` (one thread per process) and ``lazrs-parallel``
  (the backend ``tin`` reads with, which decompresses LAZ chunks on several threads) and
  ``lazrs-xyz`` (one thread, only the LAZ 1.4 layers tin's stream decodes: XY with the
  returns, Z, the classes and their flags; tin's pool workers decode that way).
* **end to end**: ``python -m tin dem DATA_DIR OUT.tif --resolution 1 --cog --workers N
  --executor local --quiet`` in a subprocess (and ``--executor dask`` at the largest N
  with ``--dask on``), timed as a whole (start-up, reading, tiling, writing the COG),
  after one untimed run on the first file that fills numba's cache (``warm_up``).

Points/s are the input points (the sum of the LAS header point counts) over the wall time.
The ground points tin keeps (class 2, not withheld) are counted once per data set (a
decoding pass cached in ``DIR/census.json``, not timed).

Memory: a sampler thread sums the RSS of the measured process and all its descendants
(pool workers; dask scheduler, nannies and workers) every 0.1 s and keeps the peak. RSS
counts shared pages (libraries, copy-on-write) once per process, so the sum is an upper
bound of the physical memory used.

Temporary disk: every run gets a fresh folder with ``out/`` (the output) and ``tmp/``
(``TMPDIR``, where ``tempfile`` puts files, dask's scratch space included); the sampler
sums the bytes of both, the finished output file excepted, every 0.1 s (an output still
being written counts: the figure is an upper bound). Whatever is left in them at the end,
the output excepted, is listed as leftover.

CPU seconds (user + system, every thread): the decode workers' own ``process_time``; for
``tin dem`` the ``RUSAGE_CHILDREN`` delta of this process (the tin process and every
descendant it reaped), or the sum of every process's own CPU time as the memory sampler
last read it, when that is larger (the local pool's workers are forked by a forkserver,
not by tin: a 10^7 run's RUSAGE_CHILDREN held 6 s where its tiles alone took 11 s).
On a shared machine points per CPU second say more than the wall time, which other load
inflates.

Repeats: the time and CPU are the minimum of ``--repeat`` runs, the peaks their maximum.

``--seams``: one tiled run (the default tile size) and one single run (all points in memory:
no tiling) of the same inputs, compared cell by cell (:func:`compare_rasters`).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import queue
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402
import make_lidar  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA_PREFIX = "tin-bench-lidar-"
SAMPLE_PERIOD = 0.1  # s
DECODE_CHUNK = 500_000  # points per read (tin's DEFAULT_CHUNK)
RESOLUTION = 1.0  # m
NEW_OPTIONS = ("--workers", "--executor", "--cog", "--tile-size")  # issue 9's dem options
# The untiled reference of --seams: every file read into memory, one global TIN, the same
# 1 m COG with max_edge "auto" (what tin dem does for one file, here for all files at once).
SINGLE_RUN = """
import sys
import numpy as np
from tin import io
from tin.io.sources import expand_inputs
from tin.surface import TIN
clouds = [io.read_las(p) for p in expand_inputs(sys.argv[1])]
xyz = np.concatenate([c.xyz for c in clouds])
TIN.from_points(xyz, crs=clouds[0].crs).write_raster(sys.argv[2], 1.0, cog=True, max_edge="auto")
"""
TIMEOUT = 3 * 3600.0  # s, per end-to-end run
BACKENDS = {"lazrs": "Lazrs", "lazrs-parallel": "LazrsParallel", "lazrs-xyz": "Lazrs"}
# backends that decompress only the LAZ 1.4 layers tin reads (XY with the returns, Z,
# classes and flags: tin.io.las.open_las(xyz_only=True)); older formats decode all
SELECTIVE = {"lazrs-xyz"}
GIB = 2**30
DEFAULT_POINTS = 100_000_000
SEAMS_POINTS = 10_000_000  # the seams target is at 10^7 points


# ----------------------------------------------------------------------------- sampling
def tree_rss(root: Any) -> int:
    """The sum of the RSS (bytes) of psutil process ``root`` and all its descendants."""
    import psutil

    total = 0
    try:
        procs = [root, *root.children(recursive=True)]
    except psutil.Error:
        return 0
    for proc in procs:
        try:
            total += proc.memory_info().rss
        except psutil.Error:  # ended between the listing and the read
            pass
    return total


def tree_bytes(path: Path, exclude: Path | None = None) -> int:
    """Bytes of the regular files under ``path`` (``exclude`` not counted), racing-safe."""
    total = 0
    stack = [path]
    while stack:
        try:
            entries = list(os.scandir(stack.pop()))
        except OSError:
            continue
        for entry in entries:
            try:
                if entry.is_dir(follow_symlinks=False):
                    stack.append(Path(entry.path))
                elif entry.is_file(follow_symlinks=False) and Path(entry.path) != exclude:
                    total += entry.stat(follow_symlinks=False).st_size
            except OSError:
                pass
    return total


class Sampler:
    """Thread that samples, every SAMPLE_PERIOD s, the RSS of a process tree and a disk use.

    >>> with Sampler(pid, disk=lambda: tree_bytes(tmp)) as s:
    ...     proc.wait()
    >>> s.peak_rss, s.peak_disk, s.samples
    """

    def __init__(self, pid: int, disk: Any = None, period: float = SAMPLE_PERIOD) -> None:
        import psutil

        self.root = psutil.Process(pid)
        self.disk = disk
        self.period = period
        self.peak_rss = 0
        self.peak_disk = 0
        self.peak_processes = 0
        self.samples = 0
        self.cpu = 0.0  # CPU seconds of the tree, when the caller measures them
        self.seen_cpu: dict[int, float] = {}  # pid -> its own user + system, last sampled
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def sample(self) -> None:
        """Take one sample now (also called by the thread)."""
        import psutil

        self.peak_rss = max(self.peak_rss, tree_rss(self.root))
        try:
            procs = [self.root, *self.root.children(recursive=True)]
            self.peak_processes = max(self.peak_processes, len(procs))
        except psutil.Error:
            procs = []
        for proc in procs:
            try:
                t = proc.cpu_times()
                self.seen_cpu[proc.pid] = t.user + t.system
            except psutil.Error:  # ended between the listing and the read
                pass
        if self.disk is not None:
            self.peak_disk = max(self.peak_disk, int(self.disk()))
        self.samples += 1

    def _run(self) -> None:
        while not self._stop.is_set():
            self.sample()
            self._stop.wait(self.period)

    def __enter__(self) -> Sampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


# ----------------------------------------------------------------------------- data
def las_files(data_dir: Path) -> list[Path]:
    """The .las/.laz files of a data folder, sorted."""
    return sorted(p for p in data_dir.iterdir() if p.suffix.lower() in (".las", ".laz"))


def header_points(files: list[Path]) -> list[int]:
    """Point counts from the LAS headers (no decoding)."""
    import laspy

    counts = []
    for path in files:
        with laspy.open(path) as reader:
            counts.append(int(reader.header.point_count))
    return counts


def ensure_data(data_dir: Path, points: int, workers: int) -> None:
    """Make the make_lidar tile set of ``points`` in ``data_dir`` unless it is there."""
    params = make_lidar.Params(points, 4.0, 1.0, 0)
    if make_lidar.is_complete(data_dir, params):
        return
    if (
        data_dir.exists()
        and las_files(data_dir)
        and not (data_dir / make_lidar.STAMP_NAME).exists()
    ):
        return  # a folder of the user's own LAS files: use as is
    print(f"making {points} points of synthetic LiDAR in {data_dir} ...", file=sys.stderr)
    make_lidar.generate(data_dir, params, workers)


def _census_worker(path: str) -> dict[str, int]:
    import laspy

    counts = {"points": 0, "ground_kept": 0, "withheld": 0, "noise": 0}
    with laspy.open(path) as reader:
        for chunk in reader.chunk_iterator(DECODE_CHUNK):
            cls = np.asarray(chunk.classification)
            withheld = np.asarray(chunk.withheld, dtype=bool)
            counts["points"] += len(chunk)
            counts["ground_kept"] += int(np.count_nonzero((cls == 2) & ~withheld))
            counts["withheld"] += int(np.count_nonzero(withheld))
            counts["noise"] += int(np.count_nonzero(np.isin(cls, (7, 18))))
    return counts


def census(data_dir: Path, workers: int) -> dict[str, int]:
    """Points, ground kept by tin's default filters, withheld and noise (cached, untimed)."""
    files = las_files(data_dir)
    key = [[p.name, p.stat().st_size, p.stat().st_mtime_ns] for p in files]
    cache = data_dir / "census.json"
    try:
        stored = json.loads(cache.read_text())
        if stored["key"] == key:
            return stored["counts"]
    except (OSError, ValueError, KeyError):
        pass
    print(f"counting the classes of {data_dir} (once) ...", file=sys.stderr)
    with mp.get_context("spawn").Pool(workers) as pool:
        parts = pool.map(_census_worker, [str(p) for p in files])
    counts = {k: sum(part[k] for part in parts) for k in parts[0]}
    try:
        cache.write_text(json.dumps({"key": key, "counts": counts}))
    except OSError:
        pass
    return counts


# ----------------------------------------------------------------------------- decode
def split_points(files: list[Path], points: list[int], parts: int) -> list[list[tuple]]:
    """Split the files' points into ``parts`` runs of equal size: (path, start, stop) lists.

    The files are taken in order and cut at point indices, so every worker decodes the
    same number of points whatever the file sizes (a file cut in two is read from a
    seek to ``start``, which LAZ's chunk table makes cheap).
    """
    total = sum(points)
    bounds = [round(total * k / parts) for k in range(parts + 1)]
    groups: list[list[tuple]] = [[] for _ in range(parts)]
    first = 0  # global index of the current file's first point
    for path, n in zip(files, points, strict=True):
        for k in range(parts):
            lo, hi = max(bounds[k], first), min(bounds[k + 1], first + n)
            if lo < hi:
                groups[k].append((str(path), lo - first, hi - first))
        first += n
    return groups


def _decode_worker(ranges: list[tuple], backend: str, ready: Any, go: Any, results: Any) -> None:
    """Decode the (path, start, stop) point ranges chunk by chunk, once ``go`` is set."""
    import laspy

    laz_backend = getattr(laspy.LazBackend, BACKENDS[backend])
    layers = laspy.DecompressionSelection.all()
    if backend in SELECTIVE:
        layers = laspy.DecompressionSelection.XY_RETURNS_CHANNEL | laspy.DecompressionSelection.Z
        layers |= laspy.DecompressionSelection.CLASSIFICATION | laspy.DecompressionSelection.FLAGS
    ready.put(os.getpid())
    go.wait()
    t0, cpu0 = time.perf_counter(), time.process_time()
    points = 0
    for path, start, stop in ranges:
        with laspy.open(path, laz_backend=laz_backend, decompression_selection=layers) as reader:
            if start:
                reader.seek(start)
            left = stop - start
            while left > 0:
                chunk = reader.read_points(min(DECODE_CHUNK, left))
                if len(chunk) == 0:
                    break
                points += len(chunk)
                left -= len(chunk)
    results.put((points, time.perf_counter() - t0, time.process_time() - cpu0))


@dataclass
class Measure:
    """One measured configuration: times of the repeats, peaks, counts, problems."""

    label: str
    points: int
    workers: int
    times: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)  # CPU seconds of the measured processes
    peak_rss: int = 0
    peak_disk: int | None = None
    leftover: list[str] = field(default_factory=list)
    error: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def time(self) -> float | None:
        return min(self.times) if self.times else None

    @property
    def cpu_time(self) -> float | None:
        return min(self.cpu) if self.cpu else None

    @property
    def rate(self) -> float | None:
        """Input points per second (best repeat)."""
        return self.points / self.time if self.time else None


def _gather(messages: Any, procs: list[Any]) -> list[Any]:
    """One message per process from the queue; RuntimeError if a process dies first."""
    got: list[Any] = []
    while len(got) < len(procs):
        try:
            got.append(messages.get(timeout=1.0))
        except queue.Empty:
            dead = [p.exitcode for p in procs if p.exitcode not in (None, 0)]
            if dead:
                raise RuntimeError(f"a decode worker failed: exit codes {dead}") from None
    return got


def decode_only(
    files: list[Path], counts: list[int], workers: int, backend: str, m: Measure
) -> tuple[float, int, int]:
    """One decode-only run: (seconds, points decoded, peak RSS of this process + workers).

    Appends the workers' CPU seconds (all threads) to ``m.cpu``.
    """
    ctx = mp.get_context("spawn")
    ready, results, go = ctx.Queue(), ctx.Queue(), ctx.Event()
    groups = [g for g in split_points(files, counts, workers) if g]
    procs = [
        ctx.Process(target=_decode_worker, args=(g, backend, ready, go, results)) for g in groups
    ]
    for p in procs:
        p.start()
    try:
        _gather(ready, procs)
        with Sampler(os.getpid()) as sampler:
            t0 = time.perf_counter()
            go.set()
            done = _gather(results, procs)
            elapsed = time.perf_counter() - t0
    finally:
        for p in procs:
            if p.is_alive() and not go.is_set():
                p.terminate()
    for p in procs:
        p.join()
    if any(p.exitcode for p in procs):
        raise RuntimeError(f"a decode worker failed: exit codes {[p.exitcode for p in procs]}")
    m.cpu.append(sum(cpu for _, _, cpu in done))
    return elapsed, sum(n for n, _, _ in done), sampler.peak_rss


def measure_decode(
    files: list[Path], counts: list[int], workers: int, backend: str, repeat: int
) -> Measure:
    """Decode-only ceiling with ``workers`` processes, best of ``repeat``."""
    m = Measure(f"decode only ({backend})", sum(counts), workers)
    for _ in range(repeat):
        elapsed, decoded, peak = decode_only(files, counts, workers, backend, m)
        if decoded != m.points:
            m.error = f"decoded {decoded} points, the headers say {m.points}"
        m.times.append(elapsed)
        m.peak_rss = max(m.peak_rss, peak)
    return m


# ----------------------------------------------------------------------------- tin dem
class CliMissing(RuntimeError):
    """``tin dem`` does not accept the options of issue 9 yet."""


def check_cli() -> None:
    """Raise CliMissing unless ``tin dem --help`` lists the options the benchmark uses."""
    env = {**os.environ, "PYTHONPATH": _pythonpath()}
    proc = subprocess.run(
        [sys.executable, "-m", "tin", "dem", "--help"], capture_output=True, text=True, env=env
    )
    missing = [opt for opt in NEW_OPTIONS if opt not in proc.stdout]
    if proc.returncode != 0 or missing:
        raise CliMissing(
            f"`tin dem` (from {_tin_location()}) does not accept {', '.join(missing)} yet: "
            "the end-to-end and --seams parts need issue 9's options "
            "(--tile-size, --workers, --executor local|dask, --cog). Run with --decode-only "
            "for the decode-only ceiling."
        )


def _pythonpath() -> str:
    """PYTHONPATH for the subprocesses: this checkout first."""
    rest = os.environ.get("PYTHONPATH", "")
    return str(ROOT) + (os.pathsep + rest if rest else "")


def _tin_location() -> str:
    return str(ROOT / "tin")


def dem_command(data_dir: Path, out: Path, workers: int, executor: str, *extra: str) -> list[str]:
    """The end-to-end command (issue 9's ``tin dem`` interface)."""
    return [
        sys.executable, "-m", "tin", "dem", str(data_dir), str(out),
        "--resolution", f"{RESOLUTION:g}", "--cog", "--workers", str(workers),
        "--executor", executor, "--quiet", *extra,
    ]  # fmt: skip


def run_dem(cmd: list[str], run_dir: Path, out: Path) -> tuple[float, Sampler, list[str]]:
    """Run one ``tin dem`` command in ``run_dir``: (wall s, its sampler, leftover files).

    ``run_dir/tmp`` is the process's TMPDIR; the output folder and TMPDIR are sampled for
    temporary disk (the finished output excepted).
    """
    tmp = run_dir / "tmp"
    tmp.mkdir(parents=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": _pythonpath(), "TMPDIR": str(tmp)}

    def disk() -> int:
        return tree_bytes(out.parent, exclude=out) + tree_bytes(tmp)

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    with Sampler(proc.pid, disk=disk) as sampler:
        try:
            stdout, stderr = proc.communicate(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            raise RuntimeError(f"timeout (> {TIMEOUT:g} s)") from None
        elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    reaped = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    # Pool workers forked by a forkserver are not tin's children: their CPU did not reach
    # RUSAGE_CHILDREN. The sampler's last reading of every process of the tree counts
    # them (less their last 0.1 s); the larger of the two is the tree's CPU.
    sampler.cpu = max(reaped, sum(sampler.seen_cpu.values()))
    sampler.sample()  # the state after the end: the leftover disk use
    if proc.returncode != 0:
        text = (stderr.decode(errors="replace") or stdout.decode(errors="replace")).strip()
        if "unrecognized arguments" in text or "no such option" in text:
            raise CliMissing(f"`tin dem` rejected the command: {text.splitlines()[-1]}")
        tail = "\n".join(text.splitlines()[-5:]) or "no output"
        raise RuntimeError(f"exit code {proc.returncode}: {tail}")
    if not out.is_file():
        raise RuntimeError(f"exit code 0 but no output file {out}")
    leftover = [
        str(p.relative_to(run_dir))
        for base in (out.parent, tmp)
        for p in sorted(base.rglob("*"))
        if p != out and not p.is_dir()
    ]
    return elapsed, sampler, leftover


def measure_dem(
    data_dir: Path, points: int, workers: int, executor: str, repeat: int, scratch: Path
) -> Measure:
    """End to end ``tin dem`` with ``workers`` on ``executor``: best time of ``repeat``."""
    m = Measure(f"tin dem, {executor}", points, workers, peak_disk=0)
    for i in range(repeat):
        run_dir = scratch / f"dem-{executor}-{workers}-{i}"
        out = run_dir / "out" / "dem.tif"
        try:
            elapsed, sampler, leftover = run_dem(
                dem_command(data_dir, out, workers, executor), run_dir, out
            )
        except CliMissing:
            raise
        except RuntimeError as exc:
            m.error = str(exc)
            break
        m.times.append(elapsed)
        m.cpu.append(sampler.cpu)
        m.peak_rss = max(m.peak_rss, sampler.peak_rss)
        m.peak_disk = max(m.peak_disk or 0, sampler.peak_disk)
        m.leftover += leftover
        m.extra["processes"] = max(m.extra.get("processes", 0), sampler.peak_processes)
        m.extra["output_bytes"] = out.stat().st_size
        shutil.rmtree(run_dir, ignore_errors=True)
    return m


# ----------------------------------------------------------------------------- seams
def compare_rasters(path_a: Path, path_b: Path) -> dict[str, Any]:
    """Cell-by-cell comparison of two single-band rasters.

    Returns ``same_grid`` (shape, transform and CRS equal), ``cells``, ``nodata_mismatch``
    (cells with data in one raster only), ``value_mismatch`` (cells with data in both whose
    values differ bit for bit), ``differing_cells`` (their sum; every cell if the grids
    differ) and ``identical`` (``np.array_equal`` of the arrays and of the nodata masks).
    """
    import rasterio

    with rasterio.open(path_a) as a, rasterio.open(path_b) as b:
        same_grid = a.shape == b.shape and a.transform == b.transform and a.crs == b.crs
        if not same_grid:
            grid = f"{a.shape} {a.transform!r} {a.crs} vs {b.shape} {b.transform!r} {b.crs}"
            return {
                "same_grid": False,
                "grid": grid,
                "cells": a.width * a.height,
                "differing_cells": max(a.width * a.height, b.width * b.height),
                "identical": False,
            }
        va, vb = a.read(1, masked=True), b.read(1, masked=True)
    mask_a, mask_b = np.ma.getmaskarray(va), np.ma.getmaskarray(vb)
    data_a, data_b = np.ma.getdata(va), np.ma.getdata(vb)
    both = ~mask_a & ~mask_b
    bits_a = data_a.view(f"u{data_a.dtype.itemsize}") if data_a.dtype.kind == "f" else data_a
    bits_b = data_b.view(f"u{data_b.dtype.itemsize}") if data_b.dtype.kind == "f" else data_b
    nodata_mismatch = int(np.count_nonzero(mask_a != mask_b))
    value_mismatch = int(np.count_nonzero(both & (bits_a != bits_b)))
    return {
        "same_grid": True,
        "cells": int(mask_a.size),
        "cells_with_data": int(np.count_nonzero(both)),
        "nodata_mismatch": nodata_mismatch,
        "value_mismatch": value_mismatch,
        "differing_cells": nodata_mismatch + value_mismatch,
        "identical": bool(
            np.array_equal(mask_a, mask_b)
            and np.array_equal(np.where(mask_a, 0, bits_a), np.where(mask_b, 0, bits_b))
        ),
    }


def run_seams(data_dir: Path, points: int, workers: int, scratch: Path) -> dict[str, Any]:
    """A tiled run (default tile size) and a single in-memory run (SINGLE_RUN), compared."""
    outs = {}
    for name in ("tiled", "single"):
        run_dir = scratch / f"seams-{name}"
        out = run_dir / "out" / "dem.tif"
        if name == "tiled":
            cmd = dem_command(data_dir, out, workers, "local")
        else:
            cmd = [sys.executable, "-c", SINGLE_RUN, str(data_dir), str(out)]
        print(f"seams: {name} run: {' '.join(cmd[2:])}", file=sys.stderr, flush=True)
        elapsed, _, _ = run_dem(cmd, run_dir, out)
        outs[name] = (out, elapsed)
    result = compare_rasters(outs["tiled"][0], outs["single"][0])
    result.update(points=points, tiled_s=outs["tiled"][1], single_s=outs["single"][1])
    print(
        f"seams: {result['differing_cells']} differing cells of {result['cells']} "
        f"(tiled vs single run, {common.format_count(points)} points)",
        file=sys.stderr,
    )
    return result


# ----------------------------------------------------------------------------- report
def _fmt(value: float | None, spec: str, suffix: str = "") -> str:
    return "–" if value is None else f"{value:{spec}}{suffix}"


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def _rate(m: Measure | None) -> float | None:
    return m.rate if m is not None else None


def _time(m: Measure | None) -> float | None:
    return m.time if m is not None else None


def _peak(m: Measure | None) -> float | None:
    return float(m.peak_rss) if m is not None else None


def results_table(measures: list[Measure], ground: dict[int, int]) -> str:
    """One row per measured configuration."""
    headers = [
        "points", "what", "workers", "time (s)", "M points/s", "CPU s", "M points/CPU s",
        "ground kept",
        "peak RSS, all processes (GiB)", "temp disk peak (B/point)", "left over",
        "× decode (same workers)",
    ]  # fmt: skip
    rows = []
    for m in measures:
        ceiling = _ceiling(measures, m.points, m.workers)
        is_dem = m.label.startswith("tin dem")
        rows.append(
            [
                common.format_count(m.points),
                m.label + (f" — FAILED: {m.error}" if m.error else ""),
                str(m.workers),
                _fmt(m.time, ".2f"),
                _fmt(m.rate and m.rate / 1e6, ".3f"),
                _fmt(m.cpu_time, ".1f"),
                _fmt(_ratio(m.points / 1e6, m.cpu_time), ".3f"),
                str(ground.get(m.points, "–")) if is_dem else "",
                _fmt(m.peak_rss / GIB if m.peak_rss else None, ".3f"),
                _fmt(m.peak_disk / m.points if m.peak_disk is not None else None, ".2f"),
                (", ".join(m.leftover[:3]) or "none") if is_dem and m.times else "",
                _fmt(_ratio(m.rate, _rate(ceiling)), ".2f", "×") if is_dem else "",
            ]
        )
    return common.markdown_table(headers, rows, "llrrrrrrrrlr")


def _ceiling(measures: list[Measure], points: int, workers: int) -> Measure | None:
    """The fastest decode-only run of that size and worker count."""
    decodes = [
        m
        for m in measures
        if m.label.startswith("decode") and m.points == points and m.workers == workers and m.time
    ]
    return max(decodes, key=lambda m: m.rate or 0.0, default=None)


def _find(measures: list[Measure], label: str, points: int, workers: int) -> Measure | None:
    for m in measures:
        if m.label == label and m.points == points and m.workers == workers and m.time:
            return m
    return None


def _target(label: str, goal: str, value: float | None, text: str, ok: bool) -> list[str]:
    """A row of the targets table: PASS/FAIL, or "–" when not measured."""
    return [label, goal, text if value is not None else "–", "–" if value is None else
            "PASS" if ok else "FAIL"]  # fmt: skip


def targets_table(measures: list[Measure], seams: dict | None, workers: list[int]) -> str:
    """Issue 19's targets (issue 9's where 19 has none) beside the measured figures (at the
    largest size and worker count); the decode-only ratio also against the full decode
    (every LAZ field), the reference issue 19 was written against."""
    big = max((m.points for m in measures), default=0)
    small = min((m.points for m in measures), default=0)
    n, size = max(workers), common.format_count(big)
    e2e = _find(measures, "tin dem, local", big, n)
    rate = e2e.rate if e2e else None
    ceiling = _ceiling(measures, big, n)
    vs_decode = _ratio(rate, _rate(ceiling))
    full = _full_decode(measures, big, n)
    vs_full = _ratio(rate, _rate(full))
    peak = e2e.peak_rss / GIB if e2e else None
    e2e_small = _find(measures, "tin dem, local", small, n) if small != big else None
    growth = _ratio(_peak(e2e), _peak(e2e_small))
    disk = e2e.peak_disk / e2e.points if e2e and e2e.peak_disk is not None else None
    gone = e2e is not None and not e2e.leftover
    one = _find(measures, "tin dem, local", big, 1)
    speedup = _ratio(_time(one), _time(e2e)) if n > 1 else None
    dask = _find(measures, "tin dem, dask", big, n)
    vs_local = _ratio(_time(dask), _time(e2e))
    cells = seams["differing_cells"] if seams else None
    rows = [
        _target(f"end to end, {n} workers, {size} points", "≥ 1.0 M points/s", rate,
                f"{(rate or 0) / 1e6:.3f} M points/s", (rate or 0) >= 1.0e6),
        _target(f"end to end / fastest decode-only ({ceiling.label if ceiling else '-'}), "
                f"{n} workers", "≥ 0.25×", vs_decode, f"{vs_decode or 0:.2f}×",
                (vs_decode or 0) >= 0.25),
        _target(f"end to end / full decode-only ({full.label if full else '-'}), {n} workers",
                "≥ 0.25×", vs_full, f"{vs_full or 0:.2f}×", (vs_full or 0) >= 0.25),
        _target(f"peak memory, all processes, {size} points", "≤ 2 GiB", peak,
                f"{peak or 0:.3f} GiB", (peak or 0) <= 2.0),
        _target(f"peak memory {size} / {common.format_count(small)} points" if small != big
                else "peak memory 1e8 / 1e7 points (--points 1e7,1e8)", "≤ 1.15×", growth,
                f"{growth or 0:.2f}×", (growth or 0) <= 1.15),
        _target("temporary disk", "≤ 30 B/point, removed at the end", disk,
                f"{disk or 0:.2f} B/point, " + ("removed" if gone else "LEFT OVER"),
                (disk or 0) <= 30.0 and gone),
        _target(f"1 → {n} workers", "≥ 1.8× speed-up", speedup, f"{speedup or 0:.2f}×",
                (speedup or 0) >= 1.8),
        _target(f"dask LocalCluster / local pool, {n} workers", "≤ 1.15× the time", vs_local,
                f"{vs_local or 0:.2f}×", (vs_local or 0) <= 1.15),
        _target("seams: tiled vs single run" + (f", {common.format_count(seams['points'])} "
                "points" if seams else " (--seams)"), "0 differing cells", cells,
                f"{cells}", cells == 0),
    ]  # fmt: skip
    note = (
        "Figures at the largest size and worker count measured; *decode-only* is the faster "
        "backend's ceiling; the memory ratio needs two sizes (`--points 1e7,1e8`)."
    )
    return common.markdown_table(["target", "issue 19 (9)", "measured", ""], rows, "llrl") + (
        "\n\n" + note
    )


def _full_decode(measures: list[Measure], points: int, workers: int) -> Measure | None:
    """The fastest decode-only run of that size and worker count that decodes every field."""
    decodes = [
        m
        for m in measures
        if m.label.startswith("decode") and m.points == points and m.workers == workers
        and m.time and not any(b in m.label for b in SELECTIVE)
    ]  # fmt: skip
    return max(decodes, key=lambda m: m.rate or 0.0, default=None)


def decode_section(measures: list[Measure]) -> str:
    """Decode-only speed-ups (N workers over 1 worker) per backend."""
    lines = []
    for m in measures:
        if not m.label.startswith("decode") or m.workers == 1 or not m.time:
            continue
        one = _find(measures, m.label, m.points, 1)
        t1, r1, rn = _time(one), _rate(one), m.rate
        if t1 and r1 and rn:
            lines.append(
                f"- {m.label}, {common.format_count(m.points)} points: 1 → {m.workers} workers "
                f"{t1 / m.time:.2f}× ({r1 / 1e6:.3f} → {rn / 1e6:.3f} M points/s)"
            )
    return "\n".join(lines)


# ----------------------------------------------------------------------------- self-test
SELF_TEST_MB = 200  # per child process


def _allocating_child(mb: int, seconds: float) -> None:
    block = np.ones(mb * 2**20 // 8)  # touched: resident
    time.sleep(seconds)
    del block


def _allocating_tree(mb: int, children: int) -> None:
    """A process whose ``children`` spawned children each hold ``mb`` MiB for 1.5 s."""
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_allocating_child, args=(mb, 1.5)) for _ in range(children)]
    for p in procs:
        p.start()
    for p in procs:
        p.join()


def _write_test_raster(path: Path, values: np.ndarray) -> None:
    import rasterio
    from rasterio.transform import from_origin

    profile = {"driver": "GTiff", "width": values.shape[1], "height": values.shape[0],
               "count": 1, "dtype": "float32", "nodata": -9999.0, "crs": "EPSG:32610",
               "transform": from_origin(500000, 4100010, 1, 1)}  # fmt: skip
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(values.astype(np.float32), 1)


def self_test(scratch: Path) -> list[str]:
    """Checks of the sampler, the decode-only runner and compare_rasters; the failures."""
    failures = []
    ctx = mp.get_context("spawn")
    tree = ctx.Process(target=_allocating_tree, args=(SELF_TEST_MB, 2))
    tree.start()
    assert tree.pid is not None
    with Sampler(tree.pid) as sampler:
        tree.join()
    low, high = 2 * SELF_TEST_MB * 2**20, (2 * SELF_TEST_MB + 4 * 150) * 2**20
    mib = sampler.peak_rss / 2**20
    print(
        f"sampler: peak {mib:.0f} MiB over {sampler.peak_processes} processes "
        f"(expected {low / 2**20:.0f}..{high / 2**20:.0f})",
        file=sys.stderr,
    )
    if not low <= sampler.peak_rss <= high:
        failures.append(f"sampler peak {sampler.peak_rss} not in [{low}, {high}]")

    data = scratch / "lidar"
    make_lidar.generate(data, make_lidar.Params(300_000, 4.0, 0.2, 0), 2, quiet=True)
    files = las_files(data)
    counts = header_points(files)
    for n in (1, 2, 3):
        for backend in BACKENDS:
            elapsed, decoded, _ = decode_only(files, counts, n, backend, Measure("t", 0, n))
            line = f"decode-only {backend} x{n}: {decoded} points in {elapsed:.3f} s"
            print(line, file=sys.stderr)
            if decoded != sum(counts) or sum(counts) != 300_000:
                failures.append(f"decode-only {backend} x{n} decoded {decoded} of {sum(counts)}")
    for n in (1, 2, 3, 7):
        ranges = [r for g in split_points(files, counts, n) for r in g]
        sizes = [sum(stop - start for _, start, stop in g) for g in split_points(files, counts, n)]
        if sum(sizes) != sum(counts) or max(sizes) - min(sizes) > 1 or len(ranges) > 2 + n:
            failures.append(f"split_points x{n}: {sizes}")
    if census(data, 2)["points"] != 300_000:
        failures.append("census point count")
    if tree_bytes(data) != sum(p.stat().st_size for p in data.iterdir()):
        failures.append("tree_bytes")

    base = np.arange(12.0).reshape(3, 4)
    changed, hole = base.copy(), base.copy()
    changed[1, 2] += 1e-3
    hole[0, 0] = -9999.0
    paths = {}
    for name, values in (("a", base), ("b", base), ("c", changed), ("d", hole)):
        paths[name] = scratch / f"{name}.tif"
        _write_test_raster(paths[name], values)
    for other, expected in (("b", 0), ("c", 1), ("d", 1)):
        got = compare_rasters(paths["a"], paths[other])
        if got["differing_cells"] != expected or got["identical"] != (expected == 0):
            failures.append(f"compare_rasters a vs {other}: {got}")
    return failures


# ----------------------------------------------------------------------------- driver
def _int_list(text: str) -> list[int]:
    return [common.parse_count(t) for t in text.split(",") if t.strip()]


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--points",
        type=_int_list,
        default=None,
        help="e.g. 1e7,1e8 (default 1e8; 1e7 with --seams)",
    )
    parser.add_argument("--data", type=Path, default=None, help="LAZ folder (see module doc)")
    parser.add_argument("--workers", type=_int_list, default=[1, 2], help="default 1,2")
    parser.add_argument("--dask", choices=("on", "off"), default="on")
    parser.add_argument("--repeat", type=int, default=1, help="runs per configuration")
    parser.add_argument("--backends", default="lazrs,lazrs-parallel,lazrs-xyz", help="decode-only")
    parser.add_argument("--decode-only", action="store_true", help="skip tin dem")
    parser.add_argument("--seams", action="store_true", help="tiled vs single run only")
    parser.add_argument("--self-test", action="store_true", help="check the tools, ~30 s")
    parser.add_argument("--scratch", type=Path, default=None, help="parent of the run folders")
    parser.add_argument("--out", type=Path, default=None, help="also write the report here")
    args = parser.parse_args(argv)
    if args.points is None:
        args.points = [SEAMS_POINTS if args.seams else DEFAULT_POINTS]
    args.backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    unknown = [b for b in args.backends if b not in BACKENDS]
    if unknown:
        parser.error(f"unknown --backends {unknown}; expected some of {list(BACKENDS)}")
    if args.repeat < 1 or min(args.workers) < 1:
        parser.error("--repeat and --workers must be at least 1")
    return args


def data_dir_for(args: argparse.Namespace, points: int) -> Path:
    """The LAZ folder of one size (see the module doc for --data)."""
    name = DATA_PREFIX + common.format_count(points)
    if args.data is None:
        return Path(tempfile.gettempdir()) / name
    return args.data / name if len(args.points) > 1 else args.data


def measure_size(
    args: argparse.Namespace, data_dir: Path, scratch: Path, measures: list[Measure]
) -> None:
    """All configurations of one data set, peers interleaved per worker count."""
    files = las_files(data_dir)
    counts = header_points(files)
    points = sum(counts)
    size = common.format_count(points)
    if not args.decode_only:
        warm_up(files[0], max(args.workers), scratch)
    for n in args.workers:
        for backend in args.backends:
            print(f"[{size}] decode only, {backend}, {n} workers ...", end=" ", file=sys.stderr)
            m = measure_decode(files, counts, n, backend, args.repeat)
            print(f"{m.time:.2f} s", file=sys.stderr, flush=True)
            measures.append(m)
        if not args.decode_only:
            measures.append(_dem_case(data_dir, points, n, "local", args.repeat, scratch))
    if not args.decode_only and args.dask == "on":
        n = max(args.workers)
        measures.append(_dem_case(data_dir, points, n, "dask", args.repeat, scratch))


def warm_up(first_file: Path, workers: int, scratch: Path) -> None:
    """One untimed ``tin dem`` of the first file: numba compiles each kernel on its first
    call and caches it, and a cold run would time that compile (60 s of a 10^7 run
    with one worker), not the run."""
    folder = scratch / "warm-up-input"
    folder.mkdir(parents=True, exist_ok=True)
    link = folder / first_file.name
    if not link.exists():
        link.symlink_to(first_file.resolve())
    print(f"warm-up: tin dem {first_file.name} (untimed) ...", end=" ", file=sys.stderr)
    started = time.perf_counter()
    out = scratch / "warm-up" / "out" / "dem.tif"
    run_dem(dem_command(folder, out, workers, "local"), scratch / "warm-up", out)
    shutil.rmtree(scratch / "warm-up", ignore_errors=True)
    shutil.rmtree(folder, ignore_errors=True)
    print(f"{time.perf_counter() - started:.1f} s", file=sys.stderr, flush=True)


def _dem_case(
    data_dir: Path, points: int, workers: int, executor: str, repeat: int, scratch: Path
) -> Measure:
    size = common.format_count(points)
    print(f"[{size}] tin dem, {executor}, {workers} workers ...", end=" ", file=sys.stderr)
    m = measure_dem(data_dir, points, workers, executor, repeat, scratch)
    print(f"FAILED: {m.error}" if m.error else f"{m.time:.2f} s", file=sys.stderr, flush=True)
    return m


def report(
    args: argparse.Namespace, measures: list[Measure], ground: dict[int, int], seams: dict | None
) -> str:
    load = os.getloadavg()
    parts = [
        "# tin tiled runs (issue 9)",
        "",
        f"{common.machine_summary()} · load average {load[0]:.2f} at the end",
        f"command: `python benchmarks/bench_tiles.py {' '.join(sys.argv[1:])}`",
        "",
    ]
    if measures:
        parts += [results_table(measures, ground), "", decode_section(measures), ""]
    if not args.decode_only:
        parts += ["## Targets", "", targets_table(measures, seams, args.workers), ""]
    if seams:
        parts += ["## Seams", "", "```", json.dumps(seams, indent=1), "```", ""]
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.self_test:
        with tempfile.TemporaryDirectory(prefix="tin-bench-tiles-test-") as tmp:
            failures = self_test(Path(tmp))
        print("self-test: " + ("; ".join(failures) if failures else "all checks passed"))
        return 1 if failures else 0
    if not args.decode_only:
        try:
            check_cli()
        except CliMissing as exc:
            print(f"bench_tiles: {exc}", file=sys.stderr)
            return 2
    scratch = Path(tempfile.mkdtemp(prefix="tin-bench-tiles-", dir=args.scratch))
    measures: list[Measure] = []
    ground: dict[int, int] = {}
    seams = None
    try:
        for points in args.points:
            data_dir = data_dir_for(args, points)
            ensure_data(data_dir, points, max(args.workers))
            counted = census(data_dir, max(args.workers))
            ground[counted["points"]] = counted["ground_kept"]
            if args.seams:
                seams = run_seams(data_dir, counted["points"], max(args.workers), scratch)
            else:
                measure_size(args, data_dir, scratch, measures)
    except CliMissing as exc:
        print(f"bench_tiles: {exc}", file=sys.stderr)
        return 2
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    text = report(args, measures, ground, seams)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

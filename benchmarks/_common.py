"""Shared helpers for the benchmarks: test data, peak-RSS measurement, timing, output.

Everything here is deterministic and has no dependency beyond numpy and the standard
library (psutil is used only as a fallback for reading the current RSS; pyogrio and
shapely only by :func:`write_vector`).

Data sets
---------
``make_points(dist, n, seed)`` returns an (n, 2) float64 array of XY rows:

``uniform``
    n points uniform in the 1000 m x 1000 m square [0, 1000)^2.
``lidar``
    LiDAR-like tile: UTM-like offsets (x ~ 500000, y ~ 5000000) over ~1000 m, coordinates
    quantised to 1 cm with ``np.round(v, 2)``, and 2 % of the n rows exact XY copies of
    random other rows, shuffled in among them.
``grid``
    The integer grid of side sqrt(n) (n must be a perfect square, e.g. 1000 x 1000 for
    n = 10^6), rows in shuffled order.
``outliers``
    ``lidar``, with 0.1 % of the rows replaced by points scattered on a circle 50 km from
    the tile's centre and one more by the point (0, 0), shuffled in (hostile input for a
    bounding-box spatial sort).
``cluster``
    n points in the 1000 m square, 90 % of them in the 100 m square [400, 500)^2 (1 % of
    the area), shuffled.

``make_queries(n, seed)`` returns the centres of a row-major sqrt(n) x sqrt(n) grid of
cells over the ``lidar`` tile (query points in raster order) and a random permutation of
them.

Peak memory
-----------
:class:`PeakRSS` measures how much a block of code raises the process's resident set
size above what it was just before the block. On Linux it resets the kernel's high-water
mark first (``echo 5 > /proc/self/clear_refs``) and reads ``VmHWM`` afterwards, so the
result is exact to the page and independent of anything the process did earlier. Where
that is not possible it falls back to the ``ru_maxrss`` delta, which underestimates when
the earlier high-water mark exceeds the current RSS (``method`` tells which was used).
"""

from __future__ import annotations

import gc
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

DISTRIBUTIONS = ("uniform", "lidar", "grid", "outliers", "cluster")
LIDAR_X0, LIDAR_Y0 = 500_000.0, 5_000_000.0
LIDAR_EXTENT = 1000.0
LIDAR_DUPLICATE_FRACTION = 0.02
OUTLIER_FRACTION = 0.001  # of the rows, on a circle OUTLIER_DISTANCE from the tile centre
OUTLIER_DISTANCE = 50_000.0
CLUSTER_FRACTION = 0.9  # of the rows, in CLUSTER_SQUARE (1 % of the 1000 m square)
CLUSTER_SQUARE = (400.0, 500.0)


# --------------------------------------------------------------------------- data
def make_points(dist: str, n: int, seed: int = 0) -> np.ndarray:
    """Deterministic (n, 2) float64 test points of distribution ``dist`` (see module doc)."""
    rng = np.random.default_rng([seed, n, DISTRIBUTIONS.index(dist)])
    if dist == "uniform":
        return rng.uniform(0.0, 1000.0, size=(n, 2))
    if dist == "lidar":
        return _lidar_points(rng, n)
    if dist == "grid":
        return _grid_points(rng, n)
    if dist == "outliers":
        return _outlier_points(rng, n)
    if dist == "cluster":
        return _cluster_points(rng, n)
    raise ValueError(f"unknown distribution {dist!r}; expected one of {DISTRIBUTIONS}")


def _lidar_points(rng: np.random.Generator, n: int) -> np.ndarray:
    """UTM-offset points on a 1 cm lattice, 2 % of the rows exact copies of others."""
    n_dup = int(round(LIDAR_DUPLICATE_FRACTION * n))
    n_base = n - n_dup
    xy = np.empty((n, 2))
    xy[:n_base] = rng.uniform(0.0, LIDAR_EXTENT, size=(n_base, 2))
    xy[:n_base, 0] += LIDAR_X0
    xy[:n_base, 1] += LIDAR_Y0
    np.round(xy[:n_base], 2, out=xy[:n_base])
    xy[n_base:] = xy[rng.integers(0, n_base, size=n_dup)]
    return xy[rng.permutation(n)]


def _grid_points(rng: np.random.Generator, n: int) -> np.ndarray:
    """The side x side integer grid (n = side^2) in shuffled row order."""
    side = int(round(n**0.5))
    if side * side != n:
        raise ValueError(f"grid needs a perfect square n, got {n}")
    order = rng.permutation(n)
    return np.column_stack([order % side, order // side]).astype(np.float64)


def _outlier_points(rng: np.random.Generator, n: int) -> np.ndarray:
    """``lidar`` rows, 0.1 % of them moved 50 km away and one to (0, 0), shuffled."""
    xy = _lidar_points(rng, n)
    k = min(n, int(round(OUTLIER_FRACTION * n)))
    angle = rng.uniform(0.0, 2.0 * np.pi, k)
    centre_x = LIDAR_X0 + LIDAR_EXTENT / 2
    centre_y = LIDAR_Y0 + LIDAR_EXTENT / 2
    xy[:k, 0] = np.round(centre_x + OUTLIER_DISTANCE * np.cos(angle), 2)
    xy[:k, 1] = np.round(centre_y + OUTLIER_DISTANCE * np.sin(angle), 2)
    if k < n:
        xy[k] = 0.0
    return xy[rng.permutation(n)]


def _cluster_points(rng: np.random.Generator, n: int) -> np.ndarray:
    """90 % of n points in a 100 m square, the rest over the 1000 m square, shuffled."""
    k = int(round(CLUSTER_FRACTION * n))
    xy = np.empty((n, 2))
    xy[:k] = rng.uniform(*CLUSTER_SQUARE, size=(k, 2))
    xy[k:] = rng.uniform(0.0, 1000.0, size=(n - k, 2))
    return xy[rng.permutation(n)]


def make_queries(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(qx, qy, perm): centres of a row-major grid of about n cells over the lidar tile.

    The side is round(sqrt(n)) cells; ``perm`` is a random permutation of the queries
    (``qx[perm], qy[perm]`` are the same queries in random order).
    """
    side = max(1, int(round(n**0.5)))
    centres = (np.arange(side) + 0.5) * (LIDAR_EXTENT / side)
    gx, gy = np.meshgrid(LIDAR_X0 + centres, LIDAR_Y0 + centres)
    perm = np.random.default_rng([seed, side]).permutation(side * side)
    return gx.ravel(), gy.ravel(), perm


def terrain_z(xy: np.ndarray) -> np.ndarray:
    """A smooth deterministic elevation (m) for XY points, for benchmarks that need z."""
    x = xy[:, 0] - xy[:, 0].min()
    y = xy[:, 1] - xy[:, 1].min()
    return 100.0 + 20.0 * np.sin(x / 97.0) * np.cos(y / 131.0) + 0.01 * x


def count_distinct_rows(xy: np.ndarray) -> int:
    """Number of distinct XY rows of an (n, 2) float64 array (exact comparison)."""
    as_complex = np.ascontiguousarray(xy[:, :2], dtype=np.float64).view(np.complex128)
    return int(np.unique(as_complex.ravel()).size)


def save_points(directory: Path, dist: str, n: int, seed: int) -> Path:
    """Generate the data set once and write it to ``directory`` as .npy; return the path."""
    path = Path(directory) / f"{dist}_{n}_{seed}.npy"
    if not path.exists():
        np.save(path, make_points(dist, n, seed))
    return path


def load_points(path: Path) -> np.ndarray:
    """Load a data set written by :func:`save_points` (one allocation, no transients)."""
    return np.load(path)


def write_vector(path: Path, geometries, crs, fields: dict | None = None) -> Path:
    """A one-layer GeoPackage (layer ``features``) of shapely ``geometries``, all of the
    first one's type, in ``crs`` (a :class:`pyproj.CRS`), with optional attribute
    ``fields`` (name -> values). Also the constraint files of the tiled-run tests
    (``tests/_lidar.py``)."""
    import warnings

    import pyogrio.raw
    import shapely

    fields = fields or {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        pyogrio.raw.write(
            str(path), shapely.to_wkb(np.array(geometries, dtype=object)),
            [np.asarray(v) for v in fields.values()], list(fields), layer="features",
            driver="GPKG", geometry_type=geometries[0].geom_type, crs=crs.to_wkt(),
        )  # fmt: skip
    return path


# ------------------------------------------------------------------------- memory
def _proc_status_kib(field: str) -> int | None:
    """A ``kB`` field of /proc/self/status (e.g. VmRSS, VmHWM), or None if unavailable."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def current_rss_bytes() -> int:
    """The process's resident set size now."""
    kib = _proc_status_kib("VmRSS")
    if kib is not None:
        return kib * 1024
    import psutil

    return int(psutil.Process().memory_info().rss)


def _maxrss_bytes() -> int:
    """getrusage high-water mark of this process in bytes (KiB on Linux, bytes on macOS)."""
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return maxrss if sys.platform == "darwin" else maxrss * 1024


def _reset_peak_rss() -> bool:
    """Reset the kernel's RSS high-water mark to the current RSS (Linux >= 4.0)."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        return False
    return _proc_status_kib("VmHWM") is not None


class PeakRSS:
    """Context manager: peak RSS increase (bytes) of the enclosed block.

    >>> with PeakRSS() as mem:
    ...     work()
    >>> mem.increase, mem.method
    """

    def __enter__(self) -> PeakRSS:
        gc.collect()
        if _reset_peak_rss():
            self.method = "VmHWM reset"
            self.baseline = current_rss_bytes()
        else:
            self.method = "ru_maxrss delta"
            self.baseline = _maxrss_bytes()
        return self

    def __exit__(self, *exc) -> None:
        if self.method == "VmHWM reset":
            self.peak = _proc_status_kib("VmHWM") * 1024
        else:
            self.peak = _maxrss_bytes()
        self.increase = max(0, self.peak - self.baseline)


# ------------------------------------------------------------------------- timing
def timed(fn, *args):
    """Run ``fn(*args)``; return (wall seconds, result)."""
    t0 = time.perf_counter()
    result = fn(*args)
    return time.perf_counter() - t0, result


def timed_cpu(fn, *args, **kwargs):
    """Run ``fn(*args, **kwargs)``; return (wall seconds, CPU seconds, result). CPU time is
    ``time.process_time`` (this process, all threads): on a loaded machine the wall time
    is mostly waiting for a core."""
    c0 = time.process_time()
    t0 = time.perf_counter()
    result = fn(*args, **kwargs)
    return time.perf_counter() - t0, time.process_time() - c0, result


def default_repeats(n: int) -> int:
    """Timing repeats for size n: 5 up to 1e4, 3 up to 1e5, 1 beyond."""
    return 5 if n <= 10_000 else 3 if n <= 100_000 else 1


# ------------------------------------------------------------------------- output
def parse_count(text: str) -> int:
    """'1e6' / '1000000' / '1_000_000' -> 1000000."""
    value = float(text.replace("_", ""))
    if value != int(value) or value < 0:
        raise ValueError(f"not a non-negative whole number: {text!r}")
    return int(value)


def format_count(n: int) -> str:
    """1000000 -> '1e6'; other numbers as plain integers."""
    if n >= 10 and 10 ** round(np.log10(n)) == n:
        return f"1e{round(np.log10(n))}"
    return str(n)


def markdown_table(headers: list[str], rows: list[list[str]], align: str = "") -> str:
    """A GitHub markdown table; ``align`` has one 'l' or 'r' per column (default 'l')."""
    align = align or "l" * len(headers)
    rule = ["---:" if a == "r" else ":---" for a in align]
    lines = ["| " + " | ".join(headers) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def machine_summary() -> str:
    """One line describing the machine and Python, for the report header."""
    import platform

    return (
        f"{platform.platform()} · {os.cpu_count()} CPUs · "
        f"Python {platform.python_version()} · numpy {np.__version__}"
    )

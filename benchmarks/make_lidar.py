"""Synthetic LiDAR as LAZ tiles, for the tiled-run benchmark (issue 9).

Usage::

    python benchmarks/make_lidar.py OUT_DIR [--points 1e8] [--density 4] [--tile-km 1]
                                            [--workers 2] [--seed 0]

The defaults give 10^8 points: 25 tiles of 1 km x 1 km at 4 points/m^2, in a 5 x 5 block.
``--points 1e7`` gives 2.5 tiles (the last one a half tile: the density stays 4 points/m^2)
and ``--points 5e8`` 125 tiles in a 12 x 11 block (the last row partly filled).

Files
-----
LAS 1.4, point format 6, LAZ (lazrs), scale 0.01 m on x, y and z, offsets (500000, 4100000,
0) in every tile, CRS EPSG:32610 (WGS 84 / UTM zone 10N) in a WKT VLR. Tile ``k`` of the
block is column ``k % cols``, row ``k // cols`` (rows from south to north); its file is
``tile_<xmin>_<ymin>.laz`` (metres) and it holds the half-open square
[xmin, xmin + side) x [ymin, ymin + side), so no point belongs to two tiles.

Points
------
Positions are uniform random on the 1 cm lattice of the tile (not a grid), written in
strips of about ``CHUNK_POINTS`` points, each sorted along 2 m scan lines (boustrophedon),
the way a sensor's points arrive, which is also what LAZ compresses well.

The ground is a function of the global x, y only (continuous across tiles and the same for
any tile size or worker count): a regional slope, fractal value noise (fBm, 9 octaves from
1.6 km down to 6 m wavelength), hills and hollows (one compactly supported bump per 800 m
cell, hashed from the seed) and valleys carved along the zero lines of a low-frequency
noise field, plus 3 cm of measurement noise per point.

Each point is ground (class 2) or vegetation (class 1) with a vegetation probability that is
a smooth cover field (mean about 0.37: 63.5 % ground at seed 0); vegetation points lie between
the ground and a canopy height field (4 to 30 m). Returns: ground is the last return of its
pulse (``return_number == number_of_returns``, 1 to 3 returns) except 3 % which are the first
of two; vegetation is 1 to 4 returns, never the last of more than one, higher for earlier
returns. 0.1 % of the points are low noise (class 7, 5 to 60 m below the ground, or birds up
to 120 m above it) and 0.2 % are flagged withheld. Intensity, scan angle, GPS time (a
100 kHz pulse clock) and point source (strip id) are filled in too.

Everything is deterministic from ``--seed``: a chunk's random numbers are seeded with (seed,
tile, chunk), so the files are byte-identical whatever ``--workers`` is.

Idempotence
-----------
``OUT_DIR/make_lidar.json`` records the parameters and, once done, the files and their
sizes. A re-run with the same parameters and all files present does nothing; one that was
interrupted keeps the tiles already finished (each is written to a temporary name and
renamed into place) and makes the others; other parameters remove the old tiles first.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import multiprocessing as mp
import os
import queue
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

GENERATOR_VERSION = 1  # bump when the output for given parameters changes
STAMP_NAME = "make_lidar.json"
X0, Y0 = 500_000.0, 4_100_000.0  # lower-left corner of the block and the LAS offsets (m)
EPSG = 32610  # WGS 84 / UTM zone 10N
SCALE = 0.01  # m, on x, y and z
CHUNK_POINTS = 1_000_000  # points per strip (one LAZ write, one random stream)
SCAN_LINE = 2.0  # m between the scan lines a strip is sorted along
PULSE_RATE = 100_000.0  # Hz, the GPS-time clock

# terrain (m)
BASE_Z = 200.0
SLOPE = (0.012, 0.006)  # regional gradient along x and y
FBM_WAVELENGTH, FBM_AMPLITUDE, FBM_OCTAVES = 1600.0, 45.0, 9  # halving per octave
HILL_CELL = 800.0  # one hill or hollow per cell of this side
HILL_HEIGHT = (-25.0, 60.0)  # uniform between these
HILL_RADIUS = (150.0, 400.0)  # support radius of the (1 - r^2/R^2)^2 bump
VALLEY_WAVELENGTH, VALLEY_WIDTH, VALLEY_DEPTH = 2500.0, 0.12, 18.0
GROUND_NOISE = 0.03
# vegetation
COVER_WAVELENGTH = 350.0
COVER_MEAN, COVER_SPREAD, COVER_MAX = 0.4, 0.6, 0.9
CANOPY_WAVELENGTH = 120.0
CANOPY_HEIGHT = (4.0, 30.0)
VEG_RETURNS_P = (0.15, 0.35, 0.30, 0.20)  # P(number_of_returns = 1..4) for vegetation
GROUND_RETURNS_P = (0.70, 0.20, 0.10)  # P(number_of_returns = 1..3) for ground
GROUND_FIRST_OF_TWO = 0.03  # ground points that are the first of two returns
NOISE_FRACTION, WITHHELD_FRACTION = 0.001, 0.002
NOISE_CLASS, GROUND_CLASS, VEGETATION_CLASS = 7, 2, 1


# ----------------------------------------------------------------------------- terrain
# Scalar numba kernels, one call per point (about 25 noise lookups): the numpy version's
# temporaries made the terrain 10x slower than the LAZ compression. uint64 arithmetic wraps.
@njit(cache=True)
def _hash01(ix, iy, key):
    """A uniform [0, 1) value per integer lattice node (ix, iy), for the stream ``key``."""
    h = np.uint64(ix) * np.uint64(0x9E3779B97F4A7C15)
    h ^= np.uint64(iy) * np.uint64(0xC2B2AE3D27D4EB4F)
    h ^= np.uint64(key)
    h ^= h >> np.uint64(30)
    h *= np.uint64(0xBF58476D1CE4E5B9)
    h ^= h >> np.uint64(27)
    h *= np.uint64(0x94D049BB133111EB)
    h ^= h >> np.uint64(31)
    return float(h >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


@njit(cache=True)
def _value_noise(u, v, wavelength, key):
    """Smooth (C2, quintic-faded) value noise in [-1, 1] of lattice spacing ``wavelength``."""
    fu, fv = u / wavelength, v / wavelength
    iu, iv = math.floor(fu), math.floor(fv)
    tu, tv = _fade(fu - iu), _fade(fv - iv)
    i, j = np.int64(iu), np.int64(iv)
    c00 = _hash01(i, j, key)
    c10 = _hash01(i + 1, j, key)
    c01 = _hash01(i, j + 1, key)
    c11 = _hash01(i + 1, j + 1, key)
    bottom = c00 + (c10 - c00) * tu
    top = c01 + (c11 - c01) * tu
    return 2.0 * (bottom + (top - bottom) * tv) - 1.0


@njit(cache=True)
def _fbm(u, v, keys):
    """Fractal value noise (m): FBM_OCTAVES octaves, wavelength and amplitude halving."""
    z, wavelength, amplitude = 0.0, FBM_WAVELENGTH, FBM_AMPLITUDE
    for octave in range(FBM_OCTAVES):
        z += amplitude * _value_noise(u, v, wavelength, keys[octave])
        wavelength, amplitude = wavelength / 2.0, amplitude / 2.0
    return z


@njit(cache=True)
def _hills(u, v, keys):
    """One (1 - r^2/R^2)^2 bump per HILL_CELL cell (R <= HILL_CELL: 3 x 3 cells suffice)."""
    cu, cv = np.int64(math.floor(u / HILL_CELL)), np.int64(math.floor(v / HILL_CELL))
    z = 0.0
    for iu in range(cu - 1, cu + 2):
        for iv in range(cv - 1, cv + 2):
            du = u - (iu + _hash01(iu, iv, keys[0])) * HILL_CELL
            dv = v - (iv + _hash01(iu, iv, keys[1])) * HILL_CELL
            radius = HILL_RADIUS[0] + (HILL_RADIUS[1] - HILL_RADIUS[0]) * _hash01(iu, iv, keys[2])
            r2 = (du * du + dv * dv) / (radius * radius)
            if r2 < 1.0:
                rise = HILL_HEIGHT[0] + (HILL_HEIGHT[1] - HILL_HEIGHT[0]) * _hash01(iu, iv, keys[3])
                z += rise * (1.0 - r2) ** 2
    return z


@njit(cache=True)
def _valley(u, v, keys):
    """Valley depth (m, >= 0) along the zero lines of a two-octave noise field."""
    n = _value_noise(u, v, VALLEY_WAVELENGTH, keys[0])
    n += 0.35 * _value_noise(u, v, VALLEY_WAVELENGTH / 3.0, keys[1])
    t = 1.0 - abs(n) / VALLEY_WIDTH
    return VALLEY_DEPTH * t * t if t > 0.0 else 0.0


@njit(cache=True)
def _surfaces(x, y, fbm_keys, hill_keys, valley_keys, cover_keys, canopy_key):
    """Ground z (m), vegetation cover probability and canopy height (m) at each x, y."""
    n = x.shape[0]
    ground, cover, canopy = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        u, v = x[i] - X0, y[i] - Y0
        z = BASE_Z + SLOPE[0] * u + SLOPE[1] * v + _fbm(u, v, fbm_keys)
        ground[i] = z + _hills(u, v, hill_keys) - _valley(u, v, valley_keys)
        c = _value_noise(u, v, COVER_WAVELENGTH, cover_keys[0])
        c += 0.5 * _value_noise(u, v, COVER_WAVELENGTH / 4.0, cover_keys[1])
        cover[i] = min(max(COVER_MEAN + COVER_SPREAD * c / 1.5, 0.0), COVER_MAX)
        h = _value_noise(u, v, CANOPY_WAVELENGTH, canopy_key)
        canopy[i] = CANOPY_HEIGHT[0] + (CANOPY_HEIGHT[1] - CANOPY_HEIGHT[0]) * 0.5 * (h + 1.0)
    return ground, cover, canopy


def _key(seed: int, stream: int) -> int:
    """The hash key of one noise stream, as a signed 64-bit integer (numba's int64)."""
    k = (seed * 0x9E3779B97F4A7C15 + (stream + 1) * 0xD1B54A32D192ED03) & (2**64 - 1)
    return k - 2**64 if k >= 2**63 else k


def surfaces(x: np.ndarray, y: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ground z, vegetation cover, canopy height) at global coordinates x, y (m).

    Ground z is the noise-free elevation (m): regional slope + fBm + hills - valleys.
    Cover is the probability that a point there is vegetation, in [0, COVER_MAX]; canopy
    is the canopy top above the ground (m). All are functions of (x, y, seed) only.
    """

    def keys(*streams: int) -> np.ndarray:
        return np.array([_key(seed, s) for s in streams], dtype=np.int64)

    return _surfaces(
        np.ascontiguousarray(x, dtype=np.float64),
        np.ascontiguousarray(y, dtype=np.float64),
        keys(*range(100, 100 + FBM_OCTAVES)),
        keys(1, 2, 3, 4),
        keys(5, 6),
        keys(7, 8),
        _key(seed, 9),
    )


# ----------------------------------------------------------------------------- labelled scenes
SCENES = ("forest", "city", "steep", "outliers", "mixed")


def _buildings(x: np.ndarray, y: np.ndarray, rng: np.random.Generator, side: float, count: int):
    """Roof height above the ground (0 outside) of ``count`` random boxes on a square of
    ``side`` m: 8 to 45 m wide, 3 to 25 m tall, flat or gabled roofs, some rotated."""
    height = np.zeros(x.shape[0])
    for _ in range(count):
        cx, cy = rng.uniform(0.1 * side, 0.9 * side, 2)
        w, d = rng.uniform(8.0, 45.0, 2)
        h = rng.uniform(3.0, 25.0)
        a = rng.uniform(0.0, math.pi)
        u = (x - cx) * math.cos(a) + (y - cy) * math.sin(a)
        v = -(x - cx) * math.sin(a) + (y - cy) * math.cos(a)
        inside = (np.abs(u) < w / 2) & (np.abs(v) < d / 2)
        roof = h + (rng.random() < 0.5) * 0.4 * (d / 2 - np.abs(v))  # gabled: 22 degrees
        height = np.where(inside, np.maximum(height, roof), height)
    return height


def scene(
    kind: str, *, side: float = 200.0, density: float = 4.0, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """A labelled scene for the ground-filter tests and benchmark: ``(xyz, ground)``.

    ``xyz`` (n, 3) metres, ``ground`` (n,) bool, the true labels. The ground surface is the
    one of the tiles (``surfaces``, 3 cm noise) at an origin picked per kind; points are
    uniform random at ``density`` points/m^2 on a square of ``side`` m; building walls
    are not modelled (the laser sees roofs); every kind has some vegetation:

    * ``forest``: the tiles' cover and canopy (4 to 30 m), about 37 % vegetation;
    * ``city``: flat-ish ground (a tenth of the relief), 25 buildings per hectare-scale
      square (up to 45 m wide, 25 m tall), sparse trees and 1 % low clutter (cars,
      hedges: 0.3 to 2 m);
    * ``steep``: the relief multiplied so that slopes reach 30 to 45 degrees, forest on it;
    * ``outliers``: forest with 0.3 % low outliers (2 to 40 m below ground, a third of them
      in clusters of 5 within 1 m) and 0.2 % high ones;
    * ``mixed``: buildings in one half, forest in the other, relief of the tiles.
    """
    if kind not in SCENES:
        raise ValueError(f"kind must be one of {SCENES}, got {kind!r}")
    rng = np.random.default_rng([seed, SCENES.index(kind)])
    n = int(round(side * side * density))
    x0, y0 = X0 + 1000.0 * (1 + SCENES.index(kind)), Y0 + 777.0
    x = np.round(rng.uniform(0.0, side, n), 2)
    y = np.round(rng.uniform(0.0, side, n), 2)
    ground, cover, canopy = surfaces(x + x0, y + y0, seed)
    ground -= ground.mean()
    if kind == "city":
        ground *= 0.1
    elif kind == "steep":
        ground *= 6.0
    ground += rng.normal(0.0, GROUND_NOISE, n)
    if kind == "city":
        cover = np.full(n, 0.08)
    is_veg = rng.random(n) < cover
    fraction = np.clip(rng.beta(2.0, 1.2, n), 0.02, 1.0)
    z = np.where(is_veg, ground + fraction * canopy, ground)
    label = ~is_veg
    if kind in ("city", "mixed"):
        roof = _buildings(x, y, rng, side, 25 if kind == "city" else 12)
        if kind == "mixed":
            roof[x > side / 2] = 0.0
        on = roof > 0
        z[on] = ground[on] + roof[on]
        label[on] = False
    if kind == "city":
        clutter = (rng.random(n) < 0.01) & label
        z[clutter] += rng.uniform(0.3, 2.0, int(clutter.sum()))
        label[clutter] = False
    if kind == "outliers":
        low = rng.random(n) < 0.003
        z[low] = ground[low] - rng.uniform(2.0, 40.0, int(low.sum()))
        idx = np.flatnonzero(low)[::3]
        for i in idx:  # clusters of 5 within 1 m
            near = rng.integers(0, n, 4)
            x[near] = x[i] + rng.uniform(-0.5, 0.5, 4)
            y[near] = y[i] + rng.uniform(-0.5, 0.5, 4)
            z[near] = z[i] + rng.uniform(-0.3, 0.3, 4)
            label[near] = False
        label[low] = False
        high = rng.random(n) < 0.002
        z[high] = ground[high] + rng.uniform(20.0, 120.0, int(high.sum()))
        label[high] = False
    xyz = np.column_stack([x + x0, y + y0, z + BASE_Z])
    return xyz, label


# ----------------------------------------------------------------------------- layout
@dataclass(frozen=True)
class Params:
    """What decides the files' content (the stamp compares these)."""

    points: int
    density: float  # points per m^2
    tile_km: float
    seed: int
    generator_version: int = GENERATOR_VERSION

    @property
    def side(self) -> float:
        """Tile side (m)."""
        return self.tile_km * 1000.0

    @property
    def points_per_tile(self) -> int:
        return int(round(self.density * self.side * self.side))


@dataclass(frozen=True)
class Tile:
    """One LAZ file of the block: its index, its lower-left corner (m) and its points."""

    index: int
    xmin: float
    ymin: float
    width: float  # m
    height: float  # m (less than the side for a partial last tile)
    points: int

    @property
    def name(self) -> str:
        return f"tile_{self.xmin:.0f}_{self.ymin:.0f}.laz"


def plan_tiles(params: Params) -> list[Tile]:
    """The tiles of the block: full tiles, then a partial one with the remaining points."""
    per_tile = params.points_per_tile
    if per_tile <= 0 or params.points <= 0:
        raise ValueError("--points, --density and --tile-km must be positive")
    count = math.ceil(params.points / per_tile)
    cols = math.ceil(math.sqrt(count))
    side = params.side
    tiles = []
    for k in range(count):
        n = min(per_tile, params.points - k * per_tile)
        height = side if n == per_tile else round(n / (params.density * side), 2)
        height = max(height, SCALE)
        tiles.append(Tile(k, X0 + (k % cols) * side, Y0 + (k // cols) * side, side, height, n))
    return tiles


# ----------------------------------------------------------------------------- writing
def _header(tile: Tile) -> Any:
    import laspy
    import pyproj

    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = np.array([SCALE, SCALE, SCALE])
    header.offsets = np.array([X0, Y0, 0.0])
    header.add_crs(pyproj.CRS.from_epsg(EPSG))
    header.system_identifier = "tin benchmarks"
    header.generating_software = "benchmarks/make_lidar.py"
    header.creation_date = datetime.date(2026, 1, 1)  # fixed: byte-identical re-runs
    return header


def _strip_points(tile: Tile, chunk: int, y_lo: float, y_hi: float, n: int, seed: int) -> dict:
    """The fields of the ``n`` points of one strip [y_lo, y_hi) of a tile (numpy arrays)."""
    rng = np.random.default_rng([seed, tile.index, chunk])
    x_lo_cm = round((tile.xmin - X0) / SCALE)
    ix = rng.integers(x_lo_cm, x_lo_cm + round(tile.width / SCALE), n)
    iy = rng.integers(round((y_lo - Y0) / SCALE), round((y_hi - Y0) / SCALE), n)
    line = (iy * SCALE // SCAN_LINE).astype(np.int64)
    along = np.where(line % 2 == 0, ix, -ix)  # boustrophedon scan lines
    order = np.lexsort((along, line))
    ix, iy = ix[order], iy[order]
    x, y = X0 + ix * SCALE, Y0 + iy * SCALE

    ground, cover, canopy = surfaces(x, y, seed)
    ground += rng.normal(0.0, GROUND_NOISE, n)
    is_veg = rng.random(n) < cover
    cls = np.where(is_veg, VEGETATION_CLASS, GROUND_CLASS).astype(np.uint8)
    draw = rng.random(n)
    nr = 1 + np.where(
        is_veg,
        np.searchsorted(np.cumsum(VEG_RETURNS_P)[:-1], draw, side="right"),
        np.searchsorted(np.cumsum(GROUND_RETURNS_P)[:-1], draw, side="right"),
    )
    rn = nr.copy()  # ground: the last return
    first_of_two = ~is_veg & (rng.random(n) < GROUND_FIRST_OF_TWO)
    nr[first_of_two], rn[first_of_two] = 2, 1
    multi = is_veg & (nr > 1)  # vegetation: any return but the last
    rn[multi] = 1 + np.floor(rng.random(int(multi.sum())) * (nr[multi] - 1)).astype(np.int64)
    rn[is_veg & (nr == 1)] = 1
    # height fraction of the canopy: near the top for first returns, lower for later ones
    top = 1.0 - (rn - 1) / np.maximum(nr, 1)
    fraction = np.clip(top - 0.35 * rng.random(n), 0.02, 1.0)
    z = np.where(is_veg, ground + fraction * canopy, ground)

    noise = rng.random(n) < NOISE_FRACTION
    k = int(noise.sum())
    below = rng.random(k) < 0.7
    z[noise] = ground[noise] + np.where(below, -rng.uniform(5, 60, k), rng.uniform(20, 120, k))
    cls[noise], rn[noise], nr[noise] = NOISE_CLASS, 1, 1

    intensity = np.where(is_veg, 120.0 + 60.0 * rn, 380.0) + rng.normal(0.0, 40.0, n)
    return {
        "X": ix,  # raw integers: the offsets are (X0, Y0, 0)
        "Y": iy,
        "Z": np.round(z / SCALE).astype(np.int64),
        "classification": cls,
        "return_number": rn,
        "number_of_returns": nr,
        "withheld": rng.random(n) < WITHHELD_FRACTION,
        "intensity": np.clip(intensity, 0, 65535).astype(np.uint16),
        "scan_angle": np.round(rng.uniform(-20.0, 20.0, n) / 0.006).astype(np.int16),
        "point_source_id": np.full(n, 1 + tile.index, np.uint16),
        "gps_time": (tile.index * 1e4 + chunk * CHUNK_POINTS + np.arange(n)) / PULSE_RATE,
    }


def _fill(record: Any, fields: dict) -> None:
    for name, values in fields.items():
        record[name] = values


def _count_classes(counts: dict[str, int], fields: dict) -> None:
    """Add a strip's points per class (keys "1", "2", "7") and withheld to ``counts``."""
    classes, k = np.unique(fields["classification"], return_counts=True)
    for c, n in zip(classes.tolist(), k.tolist(), strict=True):
        counts[str(c)] = counts.get(str(c), 0) + n
    counts["withheld"] = counts.get("withheld", 0) + int(fields["withheld"].sum())


_progress: Any = None  # a multiprocessing queue in pool workers (set by _init_worker)


def _init_worker(progress_queue: Any) -> None:
    global _progress
    _progress = progress_queue


def write_tile(tile: Tile, out_dir: str, seed: int) -> dict:
    """Write one tile (in strips, atomically); return its class counts and size."""
    import laspy

    header = _header(tile)
    final = Path(out_dir) / tile.name
    partial = final.with_name(f".{tile.name}.{os.getpid()}.part")
    strips = max(1, math.ceil(tile.points / CHUNK_POINTS))
    counts: dict[str, int] = {}
    try:
        with laspy.open(
            partial, mode="w", header=header, do_compress=True, laz_backend=laspy.LazBackend.Lazrs
        ) as writer:
            for chunk in range(strips):
                n = tile.points // strips + (1 if chunk < tile.points % strips else 0)
                y_lo = tile.ymin + tile.height * chunk / strips
                y_hi = tile.ymin + tile.height * (chunk + 1) / strips
                y_lo, y_hi = round(y_lo, 2), round(y_hi, 2)
                fields = _strip_points(tile, chunk, y_lo, y_hi, n, seed)
                record = laspy.ScaleAwarePointRecord.zeros(n, header=header)
                _fill(record, fields)
                writer.write_points(record)
                _count_classes(counts, fields)
                del fields, record
                if _progress is not None:
                    _progress.put(n)
        os.replace(partial, final)
    finally:
        partial.unlink(missing_ok=True)
    return {"name": tile.name, "points": tile.points, "bytes": final.stat().st_size, **counts}


# ----------------------------------------------------------------------------- driver
def _read_stamp(out_dir: Path) -> dict | None:
    try:
        return json.loads((out_dir / STAMP_NAME).read_text())
    except (OSError, ValueError):
        return None


def _write_stamp(out_dir: Path, stamp: dict) -> None:
    tmp = out_dir / (STAMP_NAME + ".tmp")
    tmp.write_text(json.dumps(stamp, indent=1) + "\n")
    os.replace(tmp, out_dir / STAMP_NAME)


def is_complete(out_dir: Path, params: Params) -> bool:
    """Whether ``out_dir`` holds the finished tiles of ``params`` (stamp and file sizes)."""
    stamp = _read_stamp(out_dir)
    if not stamp or stamp.get("params") != asdict(params) or not stamp.get("complete"):
        return False
    return all(
        (out_dir / f["name"]).is_file() and (out_dir / f["name"]).stat().st_size == f["bytes"]
        for f in stamp["files"]
    )


def _progress_line(done: int, total: int, tiles_done: int, tiles: int, t0: float) -> str:
    elapsed = time.perf_counter() - t0
    rate = done / elapsed if elapsed > 0 else 0.0
    left = (total - done) / rate if rate > 0 else float("nan")
    return (
        f"  {tiles_done}/{tiles} tiles, {done / 1e6:.1f}/{total / 1e6:.1f} M points, "
        f"{rate / 1e6:.2f} M points/s, {elapsed:.0f} s, ~{left:.0f} s left   "
    )


def generate(out_dir: Path, params: Params, workers: int, quiet: bool = False) -> dict:
    """Make (or complete) the tile set in ``out_dir``; return the stamp (see module doc)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if is_complete(out_dir, params):
        stamp = _read_stamp(out_dir)
        assert stamp is not None
        if not quiet:
            print(f"{out_dir}: already holds these tiles ({STAMP_NAME}); skipped", file=sys.stderr)
        return {**stamp, "skipped": True}
    tiles = plan_tiles(params)
    stamp = _read_stamp(out_dir)
    if stamp is None or stamp.get("params") != asdict(params):
        for old in out_dir.glob("tile_*.laz"):
            old.unlink()
    _write_stamp(out_dir, {"params": asdict(params), "complete": False})
    todo = [t for t in tiles if not (out_dir / t.name).is_file()]
    total = sum(t.points for t in todo)
    t0 = time.perf_counter()
    ctx = mp.get_context("spawn")  # no inherited state; the same on every platform
    progress_queue = ctx.Queue()
    done_points, results = 0, []
    tty, last_print = sys.stderr.isatty(), t0
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_init_worker, initargs=(progress_queue,)
    ) as pool:
        pending: set[Future] = {pool.submit(write_tile, t, str(out_dir), params.seed) for t in todo}
        while pending:
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            results += [f.result() for f in finished]
            while True:
                try:
                    done_points += progress_queue.get_nowait()
                except queue.Empty:
                    break
            now = time.perf_counter()
            if not quiet and (tty or now - last_print >= 10.0 or not pending):
                line = _progress_line(done_points, total, len(results), len(todo), t0)
                print("\r" + line if tty else line, end="" if tty else "\n", file=sys.stderr)
                last_print = now
    elapsed = time.perf_counter() - t0
    if not quiet and tty:
        print(file=sys.stderr)
    files = []
    for t in tiles:
        files.append(
            {"name": t.name, "points": t.points, "bytes": (out_dir / t.name).stat().st_size}
        )
    made = {r["name"]: r for r in results}
    stamp = {
        "params": asdict(params),
        "complete": True,
        "tiles": len(tiles),
        "points": sum(t.points for t in tiles),
        "bytes": sum(f["bytes"] for f in files),
        "files": files,
        "last_run": {
            "tiles_made": len(todo),
            "points_made": total,
            "seconds": round(elapsed, 2),
            "workers": workers,
            "classes": _sum_counts(made.values()),
        },
        "crs": f"EPSG:{EPSG}",
    }
    _write_stamp(out_dir, stamp)
    return stamp


def _sum_counts(rows: Any) -> dict[str, int]:
    total: dict[str, int] = {}
    for row in rows:
        for key, value in row.items():
            if key not in ("name", "points", "bytes"):
                total[key] = total.get(key, 0) + value
    return total


def _count(text: str) -> int:
    value = float(text.replace("_", ""))
    if value != int(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"not a positive whole number: {text!r}")
    return int(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--points", type=_count, default=100_000_000, help="default 1e8")
    parser.add_argument("--density", type=float, default=4.0, help="points per m^2")
    parser.add_argument("--tile-km", type=float, default=1.0, help="tile side (km)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    params = Params(args.points, args.density, args.tile_km, args.seed)
    stamp = generate(args.out_dir, params, args.workers, args.quiet)
    run = stamp.get("last_run", {})
    line = f"{stamp['tiles']} tiles, {stamp['points']} points, {stamp['bytes']} bytes"
    line += f" ({stamp['bytes'] / stamp['points']:.2f} bytes/point)"
    if stamp.get("skipped"):
        line += " (already there)"
    elif run.get("tiles_made"):
        line += (
            f"; made {run['points_made']} points in {run['seconds']:.1f} s with "
            f"{run['workers']} workers ({run['points_made'] / run['seconds'] / 1e6:.2f} M points/s)"
        )
    print(f"{args.out_dir}: {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

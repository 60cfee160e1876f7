"""Insertion orders for the incremental Delaunay algorithm, and a locality order for queries.

* :func:`random_order` - a seeded uniform permutation (the seed algorithm's order, used
  with the history DAG).
* :func:`brio_order` - Biased Randomized Insertion Order (Amenta, Choi & Rote 2003):
  points are dealt into rounds (round k holds about twice as many as round k-1, each
  point's round drawn at random), and inside each round they follow a Hilbert curve, so
  consecutive points are close and a walk from the last triangle is short.
* :func:`query_order` - the same Hilbert order (without rounds) for query points, so that
  a walk from the previous answer is short.

The Hilbert curve runs in *rank space*, not on the bounding box: each coordinate is
replaced by its (estimated) rank among the points, so every grid column and every grid
row holds about the same number of points, whatever the spread of the data. A bounding
box grid collapses the data into one cell as soon as one stray point lies far away (one
point at (0, 0) beside a UTM tile made the walk 180x longer); ranks are unchanged by it.
This is the same idea as CGAL's ``hilbert_sort`` with its median policy (split at
medians, not at midpoints), done per axis in one O(n) pass: the ranks are interpolated
between 1024 quantiles of a fixed sample (the rank map is monotone, so points close in
rank space are close in the plane along each axis).
"""

from __future__ import annotations

from collections.abc import Callable

import numba as nb
import numpy as np

SAMPLE_SIZE = 1 << 15  # points sampled for the quantiles of each axis
N_KNOTS = 1 << 10  # quantile intervals of the rank map (a power of two)
_HALVES = tuple(N_KNOTS >> k for k in range(1, N_KNOTS.bit_length()))  # 512, 256, ..., 1
MIN_SORTED_QUERIES = 64  # query_order leaves fewer queries as they are
MIN_PARALLEL_QUERIES = 1 << 16  # fewer points (queries, rows) get their keys on one thread


@nb.njit(cache=True)
def bounding_box(xy):
    """(xmin, ymin, xmax, ymax) of an (n, 2) array in one pass (numpy's axis-0 min is slow)."""
    xmin = xmax = xy[0, 0]
    ymin = ymax = xy[0, 1]
    for i in range(1, xy.shape[0]):
        x = xy[i, 0]
        y = xy[i, 1]
        xmin = min(xmin, x)
        xmax = max(xmax, x)
        ymin = min(ymin, y)
        ymax = max(ymax, y)
    return xmin, ymin, xmax, ymax


@nb.njit(cache=True, inline="always")
def _splitmix64(z):
    """A well-mixed 64-bit hash (SplitMix64's finaliser) used as a counter-based RNG."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


_DE_BRUIJN_32 = np.array(
    [0, 1, 28, 2, 29, 14, 24, 3, 30, 22, 20, 15, 25, 17, 4, 8]
    + [31, 27, 13, 23, 21, 19, 16, 7, 26, 12, 18, 6, 11, 5, 10, 9],
    dtype=np.int64,
)


@nb.njit(cache=True, inline="always")
def _trailing_zeros32(word):
    """Number of trailing zero bits of a non-zero uint32 (branch-free, de Bruijn table)."""
    lowest = word & (~word + np.uint32(1))
    return _DE_BRUIJN_32[(np.uint32(lowest * np.uint32(0x077CB531)) & np.uint32(0xFFFFFFFF)) >> 27]


@nb.njit(cache=True, inline="always")
def _rank_cell(v, knots, cell_per_knot, top):
    """Grid cell (0..top) of coordinate ``v`` in rank space.

    ``knots`` holds N_KNOTS + 1 increasing quantiles; the rank is the index of the knot
    interval holding ``v`` plus the linear position inside it, times ``cell_per_knot``
    cells per interval. Values beyond the end knots go to the end cells, NaN to cell 0.
    The search is branch-free: a fixed number of halvings (5x faster than a loop that
    ends on the size, whose branches the CPU cannot predict).
    """
    lo = 0
    for half in _HALVES:
        lo += half * (knots[lo + half] <= v)
    a = knots[lo]
    width = knots[lo + 1] - a
    f = (v - a) / width if width > 0.0 else 0.0
    if not f >= 0.0:  # below the first knot, or NaN
        f = 0.0
    elif f > 1.0:
        f = 1.0
    return min(int((lo + f) * cell_per_knot), top)


@nb.njit(cache=True, inline="always")
def _interleave16(v):
    """The 16 low bits of ``v`` spread to the even bits of a 32-bit word."""
    v = (v | (v << 8)) & 0x00FF00FF
    v = (v | (v << 4)) & 0x0F0F0F0F
    v = (v | (v << 2)) & 0x33333333
    return (v | (v << 1)) & 0x55555555


@nb.njit(cache=True, inline="always")
def _hilbert_index(qx, qy, bits):
    """Index of cell (qx, qy) along the Hilbert curve of a 2**bits x 2**bits grid (bits <= 16).

    The classic curve (start at (0, 0), end at (2**bits - 1, 0)), computed without a loop
    over the levels: the quadrant rotations of all levels are combined by a parallel
    prefix scan over the bits (F. Giesen's branch-free formulation, public domain). It
    costs the same for any ``bits`` (a level loop with a run-time count was 3x slower).
    """
    x = qx << (16 - bits)
    y = qy << (16 - bits)
    a = x ^ y
    b = 0xFFFF ^ a
    c = 0xFFFF ^ (x | y)
    d = x & (y ^ 0xFFFF)
    pa = a | (b >> 1)
    pb = (a >> 1) ^ a
    pc = ((c >> 1) ^ (b & (d >> 1))) ^ c
    pd = ((a & (c >> 1)) ^ (d >> 1)) ^ d
    for shift in (2, 4):
        a, b, c, d = pa, pb, pc, pd
        pa = (a & (a >> shift)) ^ (b & (b >> shift))
        pb = (a & (b >> shift)) ^ (b & ((a ^ b) >> shift))
        pc ^= (a & (c >> shift)) ^ (b & (d >> shift))
        pd ^= (b & (c >> shift)) ^ ((a ^ b) & (d >> shift))
    a, b, c, d = pa, pb, pc, pd
    pc ^= (a & (c >> 8)) ^ (b & (d >> 8))
    pd ^= (b & (c >> 8)) ^ ((a ^ b) & (d >> 8))
    a = pc ^ (pc >> 1)
    b = pd ^ (pd >> 1)
    i0 = x ^ y
    i1 = b | (0xFFFF ^ (i0 | a))
    return ((_interleave16(i1) << 1) | _interleave16(i0)) >> (32 - 2 * bits)


@nb.njit(cache=True, inline="always")
def _brio_key(x, y, i, knots_x, knots_y, per_knot, top, bits, n_rounds, base):
    """The BRIO key of the point (x, y) at position i (see :func:`_brio_keys`)."""
    qx = _rank_cell(x, knots_x, per_knot, top)
    qy = _rank_cell(y, knots_y, per_knot, top)
    d = _hilbert_index(qx, qy, bits)
    # trailing zeros of a random word: 0 w.p. 1/2, 1 w.p. 1/4, ... (at most 31)
    word = _splitmix64(base + np.uint64(i) * np.uint64(0xD1B54A32D192ED03))
    lv = _trailing_zeros32(np.uint32(word & np.uint64(0xFFFFFFFF)) | np.uint32(1 << 31))
    rnd = n_rounds - 1 - min(lv, n_rounds - 1)
    return np.uint32((rnd << (2 * bits)) | d)


@nb.njit(cache=True, parallel=True)
def _brio_keys(xy, rows, knots_x, knots_y, bits, n_rounds, seed):
    """Sort key of each row: its BRIO round above its rank-space Hilbert index.

    The round is drawn from a geometric law (last round w.p. 1/2, the one before w.p.
    1/4, ...) by hashing (seed, position), so the result does not depend on threads.
    """
    n = rows.shape[0]
    keys = np.empty(n, np.uint32)
    top = (1 << bits) - 1
    per_knot = (1 << bits) / (knots_x.shape[0] - 1)
    base = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
    for i in nb.prange(n):
        r = rows[i]
        keys[i] = _brio_key(
            xy[r, 0], xy[r, 1], i, knots_x, knots_y, per_knot, top, bits, n_rounds, base
        )
    return keys


@nb.njit(cache=True)
def _brio_keys_serial(xy, rows, knots_x, knots_y, bits, n_rounds, seed):
    """:func:`_brio_keys` on one thread, for a few rows (the same keys): a parallel
    region costs waking the other threads, up to 30 ms on a loaded machine."""
    n = rows.shape[0]
    keys = np.empty(n, np.uint32)
    top = (1 << bits) - 1
    per_knot = (1 << bits) / (knots_x.shape[0] - 1)
    base = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
    for i in range(n):
        r = rows[i]
        keys[i] = _brio_key(
            xy[r, 0], xy[r, 1], i, knots_x, knots_y, per_knot, top, bits, n_rounds, base
        )
    return keys


@nb.njit(cache=True, parallel=True)
def _query_keys(qx, qy, knots_x, knots_y, bits):
    """Rank-space Hilbert index of each query point (uint32)."""
    n = qx.shape[0]
    keys = np.empty(n, np.uint32)
    top = (1 << bits) - 1
    per_knot = (1 << bits) / (knots_x.shape[0] - 1)
    for i in nb.prange(n):
        cx = _rank_cell(qx[i], knots_x, per_knot, top)
        cy = _rank_cell(qy[i], knots_y, per_knot, top)
        keys[i] = np.uint32(_hilbert_index(cx, cy, bits))
    return keys


@nb.njit(cache=True)
def _query_keys_serial(qx, qy, knots_x, knots_y, bits):
    """:func:`_query_keys` on one thread, for a few queries: a parallel region costs
    waking the other threads, up to 30 ms for 1,000 queries on a loaded machine."""
    n = qx.shape[0]
    keys = np.empty(n, np.uint32)
    top = (1 << bits) - 1
    per_knot = (1 << bits) / (knots_x.shape[0] - 1)
    for i in range(n):
        cx = _rank_cell(qx[i], knots_x, per_knot, top)
        cy = _rank_cell(qy[i], knots_y, per_knot, top)
        keys[i] = np.uint32(_hilbert_index(cx, cy, bits))
    return keys


@nb.njit(cache=True)
def _digit_offsets(keys, shift):
    """Start of each 16-bit digit's bucket (counting sort of ``keys >> shift``)."""
    count = np.zeros(65537, np.int64)
    for i in range(keys.shape[0]):
        count[((keys[i] >> shift) & 0xFFFF) + 1] += 1
    for b in range(65536):
        count[b + 1] += count[b]
    return count


@nb.njit(cache=True)
def _radix_argsort(keys):
    """Stable argsort (int32) of uint32 keys: two counting-sort passes of 16 bits (O(n)).

    The first pass reads the keys in order (the permutation is still the identity).
    """
    n = keys.shape[0]
    low = np.empty(n, np.int32)
    start = _digit_offsets(keys, np.int64(0))  # not a literal: one signature
    for i in range(n):
        d = keys[i] & 0xFFFF
        low[start[d]] = i
        start[d] += 1
    perm = np.empty(n, np.int32)
    start = _digit_offsets(keys, np.int64(16))  # not a literal: one signature
    for i in range(n):
        p = low[i]
        d = keys[p] >> 16
        perm[start[d]] = p
        start[d] += 1
    return perm


#: Below this many keys numpy's stable sort is faster than the two radix passes, whose
#: two 65,537-slot counts cost about half a millisecond whatever the size. (The set-up's
#: warm-up triangulates about 2,300 points, so it compiles the radix kernel.)
_RADIX_MIN_KEYS = 2048


def _stable_argsort(keys: np.ndarray) -> np.ndarray:
    """Stable argsort (int32) of uint32 keys: the same permutation by either method."""
    if keys.shape[0] < _RADIX_MIN_KEYS:
        return np.argsort(keys, kind="stable").astype(np.int32)
    return _radix_argsort(keys)


def _sample_positions(n: int) -> np.ndarray:
    """Up to SAMPLE_SIZE evenly strided positions in range(n) (deterministic)."""
    m = min(n, SAMPLE_SIZE)
    return (np.arange(m, dtype=np.int64) * n) // m


def _quantile_knots(sample: np.ndarray) -> np.ndarray:
    """N_KNOTS + 1 increasing quantiles (float64) of the finite values of ``sample``.

    From the sorted sample s of size m, knot i is s[i (m - 1) // N_KNOTS]: the first is
    the sample's minimum, the last its maximum. An empty sample gives all-zero knots.
    """
    s = np.sort(sample[np.isfinite(sample)])
    if s.size == 0:
        return np.zeros(N_KNOTS + 1)
    return s[(np.arange(N_KNOTS + 1, dtype=np.int64) * (s.size - 1)) // N_KNOTS]


def _grid_bits(n: int, cap: int) -> int:
    """Hilbert grid bits for n points: about 4n cells (2 sqrt(n) a side), 2..cap."""
    return int(min(cap, max(2, np.ceil(np.log2(max(n, 1)) / 2) + 1)))


def random_order(rows: np.ndarray, seed: int) -> np.ndarray:
    """``rows`` in a uniformly random order drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return rng.permutation(rows).astype(np.int32)


def brio_order(xy: np.ndarray, rows: np.ndarray, seed: int) -> np.ndarray:
    """``rows`` of ``xy`` in BRIO order with a rank-space Hilbert order in each round (int32).

    ``xy`` is an (N, 2) float64 array of finite coordinates, ``rows`` the int32 row
    indices to order. Round k holds about 2**k times the points of round 0; the last
    round about half of them. The Hilbert curve runs on a grid of about 4n cells over
    rank space (see the module docstring), so far-away points or dense clusters do not
    collapse the order. Deterministic: the same (xy, rows, seed) give the same order
    with any number of threads.
    """
    n = rows.shape[0]
    if n == 0:
        return rows.astype(np.int32)
    sample = rows[_sample_positions(n)]
    knots_x = _quantile_knots(xy[sample, 0])
    knots_y = _quantile_knots(xy[sample, 1])
    bits = _grid_bits(n, 13)
    # about 64+ points in the first round; at most 32 rounds so keys fit in 32 bits
    n_rounds = min(32, max(1, int(np.log2(n)) - 5))
    keys_of = _brio_keys if n >= MIN_PARALLEL_QUERIES else _brio_keys_serial
    keys = keys_of(xy, rows, knots_x, knots_y, bits, n_rounds, seed)
    order = _stable_argsort(keys)
    del keys
    return rows[order]


def query_order(qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    """A permutation (int32) putting query points ``(qx, qy)`` in rank-space Hilbert order.

    ``qx`` and ``qy`` are 1-d float64 arrays of one length (any values: NaN and inf are
    allowed). Answering queries in this order lets a walk start from the previous
    answer; ``out[perm] = answers`` restores the caller's order. Deterministic.
    """
    n = qx.shape[0]
    pos = _sample_positions(n)
    knots_x = _quantile_knots(qx[pos])
    knots_y = _quantile_knots(qy[pos])
    keys_of = _query_keys if n >= MIN_PARALLEL_QUERIES else _query_keys_serial
    keys = keys_of(qx, qy, knots_x, knots_y, _grid_bits(n, 16))
    return _stable_argsort(keys)


def in_query_order(
    answer: Callable[[np.ndarray, np.ndarray], np.ndarray], qx: np.ndarray, qy: np.ndarray
) -> np.ndarray:
    """``answer(qx, qy)`` (one result per point) computed in :func:`query_order`.

    ``qx`` and ``qy`` are 1-d float64 arrays of one length; the result is in their order.
    Fewer than MIN_SORTED_QUERIES points are answered as they come.
    """
    if qx.shape[0] < MIN_SORTED_QUERIES:
        return answer(qx, qy)
    perm = query_order(qx, qy)
    in_order = answer(qx[perm], qy[perm])
    out = np.empty_like(in_order)
    out[perm] = in_order
    return out

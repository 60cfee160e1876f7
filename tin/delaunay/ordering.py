"""Insertion orders for the incremental Delaunay algorithm.

* :func:`random_order` - a seeded uniform permutation (the seed algorithm's order, used
  with the history DAG).
* :func:`brio_order` - Biased Randomized Insertion Order (Amenta, Choi & Rote 2003):
  points are dealt into rounds (round k holds about twice as many as round k-1, each
  point's round drawn at random), and inside each round they follow a Hilbert curve, so
  consecutive points are close and a walk from the last triangle is short.
"""

from __future__ import annotations

import numba as nb
import numpy as np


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


@nb.njit(cache=True, parallel=True)
def _brio_keys(xy, rows, xmin, ymin, scale, bits, n_rounds, seed):
    """Sort key of each row: its BRIO round above its Hilbert index on a 2**bits grid.

    The round is drawn from a geometric law (last round w.p. 1/2, the one before w.p.
    1/4, ...) by hashing (seed, position), so the result does not depend on threads.
    The Hilbert index is computed branch-free: the state (swap, complement) accumulates
    the quadrant rotations of the classic algorithm.
    """
    n = rows.shape[0]
    keys = np.empty(n, np.uint32)
    top = (1 << bits) - 1
    base = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
    for i in nb.prange(n):
        r = rows[i]
        qx = min(max(int((xy[r, 0] - xmin) * scale), 0), top)
        qy = min(max(int((xy[r, 1] - ymin) * scale), 0), top)
        d = 0
        sw = 0
        cp = 0
        for level in range(bits - 1, -1, -1):
            bx = ((qx >> level) & 1) ^ cp
            by = ((qy >> level) & 1) ^ cp
            t = (bx ^ by) & sw
            bx ^= t
            by ^= t
            d = (d << 2) | ((3 * bx) ^ by)
            cp ^= (1 - by) & bx
            sw ^= 1 - by
        # trailing zeros of a random word: 0 w.p. 1/2, 1 w.p. 1/4, ...
        word = _splitmix64(base + np.uint64(i) * np.uint64(0xD1B54A32D192ED03))
        word |= np.uint64(1) << np.uint64(40)
        lv = 0
        while (word & np.uint64(1)) == np.uint64(0):
            word >>= np.uint64(1)
            lv += 1
        rnd = n_rounds - 1 - min(lv, n_rounds - 1)
        keys[i] = np.uint32((rnd << (2 * bits)) | d)
    return keys


@nb.njit(cache=True)
def _radix_argsort(keys):
    """Stable argsort of uint32 keys: two counting-sort passes of 16 bits (O(n))."""
    n = keys.shape[0]
    perm = np.arange(n).astype(np.int32)
    tmp = np.empty(n, np.int32)
    count = np.empty(65537, np.int64)
    for shift in (0, 16):
        count[:] = 0
        for i in range(n):
            count[((keys[perm[i]] >> shift) & 0xFFFF) + 1] += 1
        for b in range(65536):
            count[b + 1] += count[b]
        for i in range(n):
            p = perm[i]
            d = (keys[p] >> shift) & 0xFFFF
            tmp[count[d]] = p
            count[d] += 1
        perm, tmp = tmp, perm
    return perm


def random_order(rows: np.ndarray, seed: int) -> np.ndarray:
    """``rows`` in a uniformly random order drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return rng.permutation(rows).astype(np.int32)


def brio_order(xy: np.ndarray, rows: np.ndarray, seed: int) -> np.ndarray:
    """``rows`` of ``xy`` in BRIO order with Hilbert order inside each round (int32).

    Round k holds about 2**k times the points of round 0; the last round about half of
    them. The Hilbert curve runs on a grid of about 4n cells over the bounding square.
    """
    n = rows.shape[0]
    if n == 0:
        return rows.astype(np.int32)
    # the bounding box of all rows is good enough for the grid (and needs no gather)
    xmin, ymin, xmax, ymax = bounding_box(xy)
    bits = int(min(13, max(2, np.ceil(np.log2(n) / 2) + 1)))
    span = max(xmax - xmin, ymax - ymin)
    scale = ((1 << bits) - 1) / span if span > 0 else 0.0
    # about 64+ points in the first round; at most 32 rounds so keys fit in 32 bits
    n_rounds = min(32, max(1, int(np.log2(n)) - 5))
    keys = _brio_keys(xy, rows, xmin, ymin, scale, bits, n_rounds, seed)
    order = _radix_argsort(keys)
    del keys
    return rows[order]

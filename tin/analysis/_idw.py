"""Numba kernels of inverse distance weighting: a 2-D KD-tree and its queries.

The tree is implicit and balanced: the node ``j`` of depth ``d`` (heap number
``2**d - 1 + j``) holds the points ``[j * n >> d, (j + 1) * n >> d)`` of the tree order,
split at the median of its wider side into its two children; the leaves are the nodes
of depth ``depth``. Every node keeps the tight bounding box of its points, which prunes
better than the splitting planes. The points are stored in tree order (``px``, ``py``,
``pz``, and ``pid`` their input index), so that a leaf is one contiguous run.

Neighbours are ranked by ``(squared distance, input index)``: the k nearest are well
defined even with ties, and equal a stable sort of the brute-force distances.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["build_tree", "idw_knn", "idw_radius"]


@numba.njit(cache=True)
def _select(key, order, lo, hi, nth):
    """Partition ``order[lo:hi]`` so that ``order[nth]`` has the nth smallest ``key``
    (ties by the index itself), smaller ones before it and larger ones after."""
    while hi - lo > 1:
        mid = (lo + hi) // 2
        a, b, c = order[lo], order[mid], order[hi - 1]  # median of three as pivot
        ka, kb, kc = (key[a], a), (key[b], b), (key[c], c)
        if (ka <= kb) == (kb <= kc):
            pivot = kb
        elif (kb <= ka) == (ka <= kc):
            pivot = ka
        else:
            pivot = kc
        i, j = lo, hi - 1
        while i <= j:
            while (key[order[i]], order[i]) < pivot:
                i += 1
            while (key[order[j]], order[j]) > pivot:
                j -= 1
            if i <= j:
                order[i], order[j] = order[j], order[i]
                i += 1
                j -= 1
        if nth <= j:
            hi = j + 1
        elif nth >= i:
            lo = i
        else:
            return


@numba.njit(cache=True)
def _box(x, y, order, lo, hi):
    """Bounding box of the points ``order[lo:hi]``."""
    x0, y0, x1, y1 = np.inf, np.inf, -np.inf, -np.inf
    for i in range(lo, hi):
        p = order[i]
        x0 = min(x0, x[p])
        x1 = max(x1, x[p])
        y0 = min(y0, y[p])
        y1 = max(y1, y[p])
    return x0, y0, x1, y1


@numba.njit(parallel=True, cache=True)
def build_tree(x, y, z, leaf_size):
    """The tree of the points: (depth, boxes (nodes, 4), px, py, pz, pid).

    ``boxes[node] = (xmin, ymin, xmax, ymax)``; leaves hold at most ``leaf_size`` points
    (at least ``leaf_size // 2`` when there are more points than ``leaf_size``)."""
    n = x.shape[0]
    depth = 0
    while (n >> depth) > leaf_size:
        depth += 1
    order = np.arange(n)
    for d in range(depth):
        for j in numba.prange(1 << d):
            lo, hi = (j * n) >> d, ((j + 1) * n) >> d
            x0, y0, x1, y1 = _box(x, y, order, lo, hi)
            key = x if x1 - x0 >= y1 - y0 else y
            _select(key, order, lo, hi, ((2 * j + 1) * n) >> (d + 1))
    boxes = np.empty(((2 << depth) - 1, 4))
    first = (1 << depth) - 1
    for j in numba.prange(1 << depth):
        lo, hi = (j * n) >> depth, ((j + 1) * n) >> depth
        boxes[first + j] = _box(x, y, order, lo, hi)
    for node in range(first - 1, -1, -1):
        a, b = boxes[2 * node + 1], boxes[2 * node + 2]
        boxes[node] = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
    return depth, boxes, x[order], y[order], z[order], order


@numba.njit(cache=True, inline="always")
def _box_d2(boxes, node, qx, qy):
    """Squared distance from q to the box of ``node`` (0 inside)."""
    dx = max(boxes[node, 0] - qx, 0.0, qx - boxes[node, 2])
    dy = max(boxes[node, 1] - qy, 0.0, qy - boxes[node, 3])
    return dx * dx + dy * dy


@numba.njit(cache=True, inline="always")
def _weight(d2, power):
    """``1 / d**power`` from the squared distance ``d2 > 0``."""
    if power == 2.0:
        return 1.0 / d2
    return d2 ** (-0.5 * power)


@numba.njit(cache=True, inline="always")
def _insert(bd, bi, pid, m, k, d2, p):
    """Insert point ``p`` at squared distance ``d2`` into the ranked ``bd``/``bi`` of
    ``m`` entries (at most ``k``: the last drops out); the new count."""
    s = m if m < k else k - 1
    while s > 0 and (bd[s - 1] > d2 or (bd[s - 1] == d2 and pid[bi[s - 1]] > pid[p])):
        bd[s] = bd[s - 1]
        bi[s] = bi[s - 1]
        s -= 1
    bd[s] = d2
    bi[s] = p
    return m + 1 if m < k else k


@numba.njit(cache=True)
def _knn(depth, boxes, px, py, pid, qx, qy, k, r2, bd, bi, m0, stack, stack_d2):
    """The k nearest points within ``sqrt(r2)`` of q into ``bd`` (squared distances,
    ascending) and ``bi`` (tree positions); their count.

    On entry ``bi[:m0]`` are candidates (the previous query's neighbours, in raster
    order close to the answer): ranking them first gives the search a tight bound from
    its start. They are skipped when the search meets them again."""
    n = px.shape[0]
    m = 0
    for s in range(m0):
        stack[s] = bi[s]  # the stack as scratch for the candidates
    for s in range(m0):
        p = stack[s]
        dx, dy = px[p] - qx, py[p] - qy
        d2 = dx * dx + dy * dy
        if d2 <= r2:
            m = _insert(bd, bi, pid, m, k, d2, p)
    m_seeded = m
    first = (1 << depth) - 1
    bound = bd[k - 1] if m == k else r2
    stack[0] = _subtree(depth, boxes, n, bi[0] if m else -1, qx, qy, bound)
    stack_d2[0] = 0.0
    top = 1
    while top > 0:
        top -= 1
        node = stack[top]
        bound = bd[k - 1] if m == k else r2
        if stack_d2[top] > bound:
            continue
        if node >= first:
            j = node - first
            for p in range((j * n) >> depth, ((j + 1) * n) >> depth):
                dx, dy = px[p] - qx, py[p] - qy
                d2 = dx * dx + dy * dy
                if d2 > bound or (m == k and d2 == bound and pid[p] > pid[bi[k - 1]]):
                    continue
                if m_seeded and _ranked(bi, m, p):
                    continue
                m = _insert(bd, bi, pid, m, k, d2, p)
                bound = bd[k - 1] if m == k else r2
            continue
        near, far = 2 * node + 1, 2 * node + 2
        d_near, d_far = _box_d2(boxes, near, qx, qy), _box_d2(boxes, far, qx, qy)
        if d_near > d_far:
            near, far, d_near, d_far = far, near, d_far, d_near
        if d_far <= bound:
            stack[top] = far  # the nearer child is popped first
            stack_d2[top] = d_far
            top += 1
        if d_near <= bound:
            stack[top] = near
            stack_d2[top] = d_near
            top += 1
    return m


@numba.njit(cache=True, inline="always")
def _subtree(depth, boxes, n, p, qx, qy, bound):
    """A node whose subtree holds every point within ``sqrt(bound)`` of q: the lowest
    ancestor of the leaf of tree position ``p`` (-1: the root) whose box holds that disc
    strictly, else the root. (A node's box lies inside its KD cell, which holds all the
    points of the plane inside it.) The disc's radius is rounded up."""
    if p < 0 or bound == np.inf:
        return 0
    r = np.sqrt(bound) * (1.0 + 1e-9) + 1e-300
    node = (1 << depth) - 1 + (((p + 1) << depth) - 1) // n
    while node > 0:
        b = boxes[node]
        if b[0] < qx - r and qx + r < b[2] and b[1] < qy - r and qy + r < b[3]:
            return node
        node = (node - 1) >> 1
    return 0


@numba.njit(cache=True, inline="always")
def _ranked(bi, m, p):
    """Whether point ``p`` is among ``bi[:m]``."""
    for s in range(m):
        if bi[s] == p:
            return True
    return False


@numba.njit(parallel=True, cache=True)
def idw_knn(depth, boxes, px, py, pz, pid, qx, qy, k, r2, power, min_points, out, n_chunks):
    """IDW of the k nearest points within ``sqrt(r2)`` (``inf``: any distance) at each
    query; NaN with fewer than ``min_points``. ``n_chunks`` parallel runs of consecutive
    queries (raster order stays local in each)."""
    nq = qx.shape[0]
    for chunk in numba.prange(n_chunks):
        bd = np.empty(k)
        bi = np.empty(k, dtype=np.int64)
        stack = np.empty(max(2 * depth + 2, k), dtype=np.int64)
        stack_d2 = np.empty(stack.shape[0])
        m = 0
        for i in range(chunk * nq // n_chunks, (chunk + 1) * nq // n_chunks):
            m = _knn(depth, boxes, px, py, pid, qx[i], qy[i], k, r2, bd, bi, m, stack, stack_d2)
            if m < min_points:
                out[i] = np.nan
            elif bd[0] == 0.0:
                total, hits = 0.0, 0
                for s in range(m):
                    if bd[s] == 0.0:
                        total += pz[bi[s]]
                        hits += 1
                out[i] = total / hits
            else:
                num, den = 0.0, 0.0
                for s in range(m):
                    w = _weight(bd[s], power)
                    num += w * pz[bi[s]]
                    den += w
                out[i] = num / den
    return out


@numba.njit(cache=True)
def _sums(depth, boxes, px, py, pz, qx, qy, r2, power, stack):
    """(sum of w z, sum of w, count, sum of z at distance 0, count at distance 0) over
    the points within ``sqrt(r2)`` of q."""
    n = px.shape[0]
    first = (1 << depth) - 1
    num, den, m, zero_z, zeros = 0.0, 0.0, 0, 0.0, 0
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        node = stack[top]
        if _box_d2(boxes, node, qx, qy) > r2:
            continue
        if node < first:
            stack[top] = 2 * node + 1
            stack[top + 1] = 2 * node + 2
            top += 2
            continue
        j = node - first
        for p in range((j * n) >> depth, ((j + 1) * n) >> depth):
            dx, dy = px[p] - qx, py[p] - qy
            d2 = dx * dx + dy * dy
            if d2 > r2:
                continue
            m += 1
            if d2 == 0.0:
                zero_z += pz[p]
                zeros += 1
            else:
                w = _weight(d2, power)
                num += w * pz[p]
                den += w
    return num, den, m, zero_z, zeros


@numba.njit(parallel=True, cache=True)
def idw_radius(depth, boxes, px, py, pz, qx, qy, r2, power, min_points, out, n_chunks):
    """IDW of all the points within ``sqrt(r2)`` of each query (``inf``: all points);
    NaN with fewer than ``min_points``. Chunks as :func:`idw_knn`."""
    nq = qx.shape[0]
    for chunk in numba.prange(n_chunks):
        stack = np.empty(2 * depth + 2, dtype=np.int64)
        for i in range(chunk * nq // n_chunks, (chunk + 1) * nq // n_chunks):
            num, den, m, zero_z, zeros = _sums(
                depth, boxes, px, py, pz, qx[i], qy[i], r2, power, stack
            )
            if m < min_points:
                out[i] = np.nan
            elif zeros:
                out[i] = zero_z / zeros
            else:
                out[i] = num / den
    return out

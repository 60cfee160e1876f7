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
def _weight(d2, d2_min, power):
    """``(d_min / d)**power`` from the squared distances ``d2 >= d2_min > 0``: the weight
    ``1 / d**power`` scaled by the nearest one's, so that it is at most 1 (and 1 at the
    nearest) and no power can overflow the sums (a far point's weight may underflow to 0,
    as it should beside the nearest one's 1)."""
    if power == 2.0:
        return d2_min / d2
    return (d2_min / d2) ** (0.5 * power)


# --- The k nearest so far ---------------------------------------------------------------
#
# ``bd``/``bi`` hold the k nearest points found so far (squared distances, tree positions),
# ranked by (squared distance, input index ``pid``). Up to SORTED_MAX_K they are kept sorted
# by insertion, the farthest last (fastest for small k: the points mostly come nearest
# first); above it as a binary max-heap, the farthest at the root ``bd[0]`` (O(log k) per
# point where insertion costs O(k)), sorted once per query before the sums. ``heap``
# says which. :func:`_insert` is inlined into the scan loops and :func:`_push` is not:
# with both inlined, the loops of the sorted form measured 30 % slower at k = 8.

SORTED_MAX_K = 64
"""Largest k whose neighbours are kept sorted by insertion; a heap above (measured: the
two cost the same near k = 64; at k = 8 insertion is 3 times faster, at k = 1000 the
heap 5 times)."""


@numba.njit(cache=True, inline="always")
def _kth(bd, k, heap):
    """The squared distance of the k-th nearest (the farthest kept) of a full ``bd``."""
    return bd[0] if heap else bd[k - 1]


@numba.njit(cache=True, inline="always")
def _insert(bd, bi, pid, m, k, d2, p):
    """Insert point ``p`` at squared distance ``d2`` into the ranked ``bd``/``bi`` of
    ``m`` entries (at most ``k``: the last drops out); the new count. With ``m == k``
    the caller has made sure that ``p`` ranks before the last (``d2 < bound``, or
    ``d2 == bound`` and a smaller ``pid``): that test in here, or one in the caller on
    ``bd[k - 1]`` rather than the ``bound`` it holds in a register, measured 20 to 40 %
    slower at k = 12 (2026-12-18)."""
    s = m if m < k else k - 1
    while s > 0 and (bd[s - 1] > d2 or (bd[s - 1] == d2 and pid[bi[s - 1]] > pid[p])):
        bd[s] = bd[s - 1]
        bi[s] = bi[s - 1]
        s -= 1
    bd[s] = d2
    bi[s] = p
    return m + 1 if m < k else k


@numba.njit(cache=True, inline="always")
def _sift_down(bd, bi, pid, s, m, d2, p):
    """Put point ``p`` at squared distance ``d2`` at the slot ``s`` of the max-heap
    ``bd[:m]``/``bi[:m]`` and move it down to its place."""
    while True:
        c = 2 * s + 1
        if c >= m:
            break
        dc = bd[c]
        if c + 1 < m:
            dn = bd[c + 1]
            if dn > dc or (dn == dc and pid[bi[c + 1]] > pid[bi[c]]):
                c += 1
                dc = dn
        if dc < d2 or (dc == d2 and pid[bi[c]] < pid[p]):
            break
        bd[s] = dc
        bi[s] = bi[c]
        s = c
    bd[s] = d2
    bi[s] = p


@numba.njit(cache=True, inline="always")
def _push(bd, bi, pid, m, k, d2, p):
    """:func:`_insert` for the max-heap: below k entries ``p`` is added; at k it
    replaces the root if it ranks before it. O(log k); the new count."""
    if m < k:
        s = m
        while s > 0:
            up = (s - 1) >> 1
            du = bd[up]
            if du > d2 or (du == d2 and pid[bi[up]] > pid[p]):
                break
            bd[s] = du
            bi[s] = bi[up]
            s = up
        bd[s] = d2
        bi[s] = p
        return m + 1
    d0 = bd[0]
    if d0 > d2 or (d0 == d2 and pid[bi[0]] > pid[p]):
        _sift_down(bd, bi, pid, 0, k, d2, p)
    return k


@numba.njit(cache=True, inline="always")
def _offer(bd, bi, pid, m, k, d2, p, heap):
    """Rank point ``p`` at squared distance ``d2`` into the k nearest so far (``m`` of
    them, in the form ``heap`` says); the new count."""
    if heap:
        return _push(bd, bi, pid, m, k, d2, p)
    return _insert(bd, bi, pid, m, k, d2, p)


@numba.njit(cache=True)
def _sort_heap(bd, bi, pid, m):
    """Sort the max-heap ``bd[:m]``/``bi[:m]`` in place into ascending rank (heapsort,
    O(m log m)): the sums then run in one order whatever path filled the heap, so a value
    does not depend on how the queries were split into blocks or threads."""
    for end in range(m - 1, 0, -1):
        d2, p = bd[end], bi[end]
        bd[end], bi[end] = bd[0], bi[0]
        _sift_down(bd, bi, pid, 0, end, d2, p)


@numba.njit(cache=True)
def _knn(depth, boxes, px, py, pid, qx, qy, k, r2, bd, bi, m0, stack, stack_d2, heap):
    """The k nearest points within ``sqrt(r2)`` of q into ``bd``/``bi`` (sorted, or a
    heap if ``heap``: see :data:`SORTED_MAX_K`); their count.

    On entry ``bd[:m0]``/``bi[:m0]`` are the k nearest of a partial search (the block's
    column scan): when it found k points, the k-th distance among them bounds the
    answer's from the start, and its nearest point tells where to start in the tree.
    The search then starts afresh with that bound (inclusive), so that no point is
    ranked twice (no O(k) membership test per point)."""
    n = px.shape[0]
    limit = _kth(bd, k, heap) if m0 == k else r2
    near_p, near_d2 = -1, np.inf
    for s in range(m0):
        if bd[s] < near_d2:
            near_p, near_d2 = bi[s], bd[s]
    m = 0
    first = (1 << depth) - 1
    stack[0] = _subtree(depth, boxes, n, near_p, qx, qy, limit)
    stack_d2[0] = 0.0
    top = 1
    while top > 0:
        top -= 1
        node = stack[top]
        bound = _kth(bd, k, heap) if m == k else limit
        if stack_d2[top] > bound:
            continue
        if node >= first:
            j = node - first
            for p in range((j * n) >> depth, ((j + 1) * n) >> depth):
                dx, dy = px[p] - qx, py[p] - qy
                d2 = dx * dx + dy * dy
                if d2 > bound or (not heap and m == k and d2 == bound and pid[p] > pid[bi[k - 1]]):
                    continue  # see _insert; the heap's _push tests ties itself
                m = _offer(bd, bi, pid, m, k, d2, p, heap)
                if m == k:
                    bound = _kth(bd, k, heap)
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
def _accumulate(num, den, ref, d2, z, power):
    """Add a point at squared distance ``d2 > 0`` with value ``z`` to ``num`` (sum of
    w z) and ``den`` (sum of w), whose weights are scaled by the nearest point's so far
    (``ref``, its squared distance; inf before any, see :func:`_weight`). A nearer point
    rescales both sums to itself. Returns (num, den, ref)."""
    if d2 < ref:
        if den > 0.0:
            factor = _weight(ref, d2, power)
            num *= factor
            den *= factor
        ref = d2
    w = _weight(d2, ref, power)
    return num + w * z, den + w, ref


@numba.njit(cache=True)
def _sums(depth, boxes, px, py, pz, qx, qy, r2, power, stack):
    """(sum of w z, sum of w, count, sum of z at distance 0, count at distance 0) over
    the points within ``sqrt(r2)`` of q, the weights scaled by the nearest's (so that
    ``sum of w >= 1`` whenever a point is at a distance > 0; :func:`_accumulate`)."""
    n = px.shape[0]
    first = (1 << depth) - 1
    num, den, m, zero_z, zeros, ref = 0.0, 0.0, 0, 0.0, 0, np.inf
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
                num, den, ref = _accumulate(num, den, ref, d2, pz[p], power)
    return num, den, m, zero_z, zeros


# --- Blocks of consecutive queries (raster order) ---------------------------------------
#
# A run of consecutive queries within a small box (cells of a raster row) gathers the
# points of its box grown by a reach R from the tree once, and sorts them into columns of
# width about R / 4 (a power of 2; a counting sort). Each query then scans the columns
# outward from its own, until their x-distance exceeds its k-th distance so far or the
# reach. Its answer is exact when R covers the search radius, or when its k-th distance
# is below R: every point left out is farther than R. Otherwise the query falls back to
# the tree search. R follows the largest k-th distance of the last block. The gather and
# scan windows are a little wider than R (``reach_box``), so that the rounding of their
# edges cannot leave out a point within R.

BLOCK_QUERIES = 512
"""Most queries in a block."""
BLOCK_SIDE = 128.0
"""Most extent of a block's queries, in reaches R."""
MAX_CANDIDATES = 1 << 18
"""More points than this in a block's box: its queries use the tree one by one."""


@numba.njit(cache=True)
def _gather(depth, boxes, px, py, x0, y0, x1, y1, cand, stack):
    """Tree positions of the points in ``[x0, x1] x [y0, y1]`` into ``cand`` (grown);
    (count, cand), count -1 past ``MAX_CANDIDATES``."""
    n = px.shape[0]
    first = (1 << depth) - 1
    c = 0
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        node = stack[top]
        if boxes[node, 0] > x1 or boxes[node, 2] < x0 or boxes[node, 1] > y1:
            continue
        if boxes[node, 3] < y0:
            continue
        if node < first:
            stack[top] = 2 * node + 1
            stack[top + 1] = 2 * node + 2
            top += 2
            continue
        j = node - first
        lo, hi = (j * n) >> depth, ((j + 1) * n) >> depth
        if c + hi - lo > MAX_CANDIDATES:
            return -1, cand
        if c + hi - lo > cand.shape[0]:
            grown = np.empty(2 * cand.shape[0] + hi - lo, dtype=np.int64)
            grown[:c] = cand[:c]
            cand = grown
        for p in range(lo, hi):
            if x0 <= px[p] <= x1 and y0 <= py[p] <= y1:
                cand[c] = p
                c += 1
    return c, cand


@numba.njit(cache=True, inline="always")
def _column_of(v, left, width, nb):
    """Column of ``v`` among ``nb`` of ``width`` (a power of 2) from ``left`` (a multiple
    of it): ``floor(v / width) - left / width``, clipped (monotone in v). The quotients
    are exact (a product by a power of 2), so a point's column lies on one global lattice
    whatever the block: the radius sums then run in an order of the query alone."""
    inv = 1.0 / width
    return min(max(int(np.floor(v * inv)) - int(left * inv), 0), nb - 1)


@numba.njit(cache=True)
def _columns(px, py, cand, c, left, width, nb, cs):
    """Counting sort of the points ``cand[:c]`` into ``nb`` columns: ``cs`` (cx, cy, cp,
    start), grown as needed, with column b in ``start[b]:start[b + 1]``."""
    cx, cy, cp, start = cs
    if cx.shape[0] < c:
        cx, cy, cp = np.empty(2 * c), np.empty(2 * c), np.empty(2 * c, dtype=np.int64)
    if start.shape[0] < nb + 1:
        start = np.empty(2 * nb + 1, dtype=np.int64)
    start[: nb + 1] = 0
    for s in range(c):
        start[_column_of(px[cand[s]], left, width, nb) + 1] += 1
    for b in range(nb):
        start[b + 1] += start[b]
    for s in range(c):
        p = cand[s]
        b = _column_of(px[p], left, width, nb)
        at = start[b]
        start[b] = at + 1
        cx[at], cy[at], cp[at] = px[p], py[p], p
    for b in range(nb, 0, -1):
        start[b] = start[b - 1]
    start[0] = 0
    return cx, cy, cp, start


@numba.njit(cache=True)
def _block(qx, qy, i, end, side):
    """End ``e`` of the block of queries ``i..e-1`` (at most ``BLOCK_QUERIES``, within a
    box of ``side``), and that box: (e, x0, y0, x1, y1)."""
    x0, y0, x1, y1 = qx[i], qy[i], qx[i], qy[i]
    e = i + 1
    while e < end and e - i < BLOCK_QUERIES:
        nx0, nx1 = min(x0, qx[e]), max(x1, qx[e])
        ny0, ny1 = min(y0, qy[e]), max(y1, qy[e])
        if nx1 - nx0 > side or ny1 - ny0 > side:
            break
        x0, y0, x1, y1 = nx0, ny0, nx1, ny1
        e += 1
    return e, x0, y0, x1, y1


@numba.njit(cache=True)
def _block_points(depth, boxes, px, py, qx, qy, i, end, reach, slack, cand, stack, cs):
    """The block from query ``i`` for the reach R = ``reach``: (e, count, cand, cs,
    left, width, nb, reach_box), count -1 when it has too many points."""
    reach_box = reach * 1.001 + slack
    e, x0, y0, x1, y1 = _block(qx, qy, i, end, BLOCK_SIDE * reach)
    c, cand = _gather(
        depth,
        boxes,
        px,
        py,
        x0 - reach_box,
        y0 - reach_box,
        x1 + reach_box,
        y1 + reach_box,
        cand,
        stack,
    )
    width = 2.0 ** np.floor(np.log2(0.25 * reach))
    if max(abs(x0), abs(x1)) + reach_box > 2.0**50 * width:
        return e, -1, cand, cs, 0.0, width, 1, reach_box  # columns too fine to count
    left = np.floor((x0 - reach_box) / width) * width
    nb = min(int(np.floor((x1 + reach_box) / width) - left / width) + 1, 1 << 16)
    if c >= 0:
        cs = _columns(px, py, cand, c, left, width, nb, cs)
    return e, c, cand, cs, left, width, nb, reach_box


@numba.njit(cache=True, inline="always")
def _idw_value(bd, bi, pid, pz, m, power, min_points, heap):
    """IDW of the neighbours ``bd``/``bi`` (m of them; a heap is sorted here, so that
    the sums run nearest first); NaN below ``min_points``, the mean z of those at
    distance 0 if any. The weights are scaled by the nearest one's (:func:`_weight`), so
    any power works."""
    if m < min_points:
        return np.nan
    if heap:
        _sort_heap(bd, bi, pid, m)
    d2_min = bd[0]
    if d2_min == 0.0:
        total, hits = 0.0, 0
        for s in range(m):
            if bd[s] == 0.0:
                total += pz[bi[s]]
                hits += 1
        return total / hits
    num, den = 0.0, 0.0  # den >= 1: the nearest one's weight is 1
    for s in range(m):
        w = _weight(bd[s], d2_min, power)
        num += w * pz[bi[s]]
        den += w
    return num / den


@numba.njit(cache=True)
def _scan_column(cs, b, qx, qy, k, r2, m, bd, bi, pid, heap):
    """Rank the points of column ``b`` into the k nearest of q so far (``m`` of them,
    within ``sqrt(r2)``); the new count. One loop per form (see :data:`SORTED_MAX_K`)."""
    if heap:
        return _scan_column_heap(cs, b, qx, qy, k, r2, m, bd, bi, pid)
    cx, cy, cp, start = cs
    bound = bd[k - 1] if m == k else r2
    for s in range(start[b], start[b + 1]):
        dx, dy = cx[s] - qx, cy[s] - qy
        d2 = dx * dx + dy * dy
        if d2 > bound or (m == k and d2 == bound and pid[cp[s]] > pid[bi[k - 1]]):
            continue  # beyond the k-th, or tied with it and ranked after (see _insert)
        m = _insert(bd, bi, pid, m, k, d2, cp[s])
        if m == k:
            bound = bd[k - 1]
    return m


@numba.njit(cache=True)
def _scan_column_heap(cs, b, qx, qy, k, r2, m, bd, bi, pid):
    """:func:`_scan_column` of the heap."""
    cx, cy, cp, start = cs
    bound = bd[0] if m == k else r2
    for s in range(start[b], start[b + 1]):
        dx, dy = cx[s] - qx, cy[s] - qy
        d2 = dx * dx + dy * dy
        if d2 > bound:
            continue
        m = _push(bd, bi, pid, m, k, d2, cp[s])
        if m == k:
            bound = bd[0]
    return m


@numba.njit(cache=True)
def _scan_knn(cs, left, width, nb, qx, qy, reach_box, slack, k, r2, bd, bi, pid, heap):
    """The k nearest of q (within ``sqrt(r2)``) among the block's columns within
    ``reach_box`` of it, into ``bd``/``bi``; their count. Columns are taken outward from
    q's own; a side stops at a column whose x-distance from q exceeds the k-th distance
    found (less ``slack``: the rounding of the column edges cannot stop it early)."""
    m = 0
    c0 = _column_of(qx, left, width, nb)
    lo = _column_of(qx - reach_box, left, width, nb)
    hi = _column_of(qx + reach_box, left, width, nb)
    m = _scan_column(cs, c0, qx, qy, k, r2, m, bd, bi, pid, heap)
    west, east = c0 - 1, c0 + 1
    while west >= lo or east <= hi:
        bound = _kth(bd, k, heap) if m == k else r2
        if west >= lo:
            gap = qx - (left + (west + 1) * width) - slack
            if gap > 0.0 and gap * gap > bound:
                west = -1
            else:
                m = _scan_column(cs, west, qx, qy, k, r2, m, bd, bi, pid, heap)
                west -= 1
        bound = _kth(bd, k, heap) if m == k else r2
        if east <= hi:
            gap = (left + east * width) - qx - slack
            if gap > 0.0 and gap * gap > bound:
                east = nb
            else:
                m = _scan_column(cs, east, qx, qy, k, r2, m, bd, bi, pid, heap)
                east += 1
    return m


@numba.njit(cache=True, inline="always")
def _knn_run(tree, qx, qy, lo, hi, k, r2, radius_box, power, min_points, reach, slack, out, heap):
    """IDW of the k nearest (within ``sqrt(r2)``) for queries ``lo..hi-1``, by blocks;
    ``heap`` the form of the k nearest so far (see :data:`SORTED_MAX_K`)."""
    depth, boxes, px, py, pz, pid = tree
    bd, bi = np.empty(k), np.empty(k, dtype=np.int64)
    stack = np.empty(2 * depth + 2, dtype=np.int64)
    stack_d2 = np.empty(stack.shape[0])
    cand = np.empty(1024, dtype=np.int64)
    cs = (np.empty(1024), np.empty(1024), np.empty(1024, dtype=np.int64), np.empty(64, np.int64))
    i = lo
    while i < hi:
        r = min(reach, radius_box)
        e, c, cand, cs, left, width, nb, r_box = _block_points(
            depth, boxes, px, py, qx, qy, i, hi, r, slack, cand, stack, cs
        )
        worst = 0.0
        for j in range(i, e):
            m = 0
            if c >= 0:
                m = _scan_knn(
                    cs, left, width, nb, qx[j], qy[j], r_box, slack, k, r2, bd, bi, pid, heap
                )
            if c < 0 or not (r >= radius_box or (m == k and _kth(bd, k, heap) < r * r)):
                m = _knn(depth, boxes, px, py, pid, qx[j], qy[j], k, r2, bd, bi, m, stack,
                         stack_d2, heap)  # fmt: skip
            if m == k:
                worst = max(worst, _kth(bd, k, heap))
            out[j] = _idw_value(bd, bi, pid, pz, m, power, min_points, heap)
        if worst > 0.0:
            reach = np.sqrt(worst)
        i = e


@numba.njit(cache=True)
def _knn_run_sorted(tree, qx, qy, lo, hi, k, r2, radius_box, power, min_points, reach, slack, out):
    """:func:`_knn_run` of the sorted form: compiled with ``heap`` a constant, which
    measured 30 % faster at k = 8 than one loop testing it."""
    heap = False
    _knn_run(tree, qx, qy, lo, hi, k, r2, radius_box, power, min_points, reach, slack, out, heap)


@numba.njit(cache=True)
def _knn_run_heap(tree, qx, qy, lo, hi, k, r2, radius_box, power, min_points, reach, slack, out):
    """:func:`_knn_run` of the heap."""
    heap = True
    _knn_run(tree, qx, qy, lo, hi, k, r2, radius_box, power, min_points, reach, slack, out, heap)


@numba.njit(cache=True)
def _scan_sums(cs, pz, left, width, nb, qx, qy, reach_box, r2, power):
    """:func:`_sums` over the block's columns within ``reach_box`` of q."""
    cx, cy, cp, start = cs
    num, den, m, zero_z, zeros, ref = 0.0, 0.0, 0, 0.0, 0, np.inf
    lo = start[_column_of(qx - reach_box, left, width, nb)]
    hi = start[_column_of(qx + reach_box, left, width, nb) + 1]
    for s in range(lo, hi):
        dx, dy = cx[s] - qx, cy[s] - qy
        d2 = dx * dx + dy * dy
        if d2 > r2:
            continue
        m += 1
        if d2 == 0.0:
            zero_z += pz[cp[s]]
            zeros += 1
        else:
            num, den, ref = _accumulate(num, den, ref, d2, pz[cp[s]], power)
    return num, den, m, zero_z, zeros


@numba.njit(cache=True)
def _radius_run(tree, qx, qy, lo, hi, r2, radius_box, power, min_points, slack, out):
    """IDW of all the points within ``sqrt(r2)`` for queries ``lo..hi-1``: by blocks
    when r2 is finite (exact: the reach covers the radius), else one by one. A block
    with too many points is tried again as a block of its first query alone, which uses
    the tree only if its own box has too many. So a query's path, and the order of its
    sums (columns on the global lattice of :func:`_column_of`, then the tree's
    depth-first order), depend on the query alone, not on the slices, chunks or threads
    its block came from: the result is deterministic."""
    depth, boxes, px, py, pz, pid = tree
    stack = np.empty(2 * depth + 2, dtype=np.int64)
    cand = np.empty(1024, dtype=np.int64)
    cs = (np.empty(1024), np.empty(1024), np.empty(1024, dtype=np.int64), np.empty(64, np.int64))
    left, width, nb, r_box = 0.0, 1.0, 1, 0.0
    i = lo
    while i < hi:
        e, c = i + 1, -1
        if r2 < np.inf:
            e, c, cand, cs, left, width, nb, r_box = _block_points(
                depth, boxes, px, py, qx, qy, i, hi, radius_box, slack, cand, stack, cs
            )
            if c < 0 and e > i + 1:
                e, c, cand, cs, left, width, nb, r_box = _block_points(
                    depth, boxes, px, py, qx, qy, i, i + 1, radius_box, slack, cand, stack, cs
                )
        for j in range(i, e):
            if c >= 0:
                num, den, m, zero_z, zeros = _scan_sums(
                    cs, pz, left, width, nb, qx[j], qy[j], r_box, r2, power
                )
            else:
                num, den, m, zero_z, zeros = _sums(
                    depth, boxes, px, py, pz, qx[j], qy[j], r2, power, stack
                )
            if m < min_points:
                out[j] = np.nan
            elif zeros:
                out[j] = zero_z / zeros
            else:
                out[j] = num / den
        i = e


@numba.njit(parallel=True, cache=True)
def idw_knn(tree, qx, qy, k, r2, radius_box, power, min_points, reach, slack, out, n_chunks):
    """IDW of the k nearest points within ``sqrt(r2)`` (``inf``: any distance) at each
    query; NaN with fewer than ``min_points``. ``tree`` is :func:`build_tree`'s result;
    ``radius_box`` a bound a little above the radius (inf without one), ``reach`` a
    first guess of the k-th distance, ``slack`` an absolute bound of coordinate
    rounding. ``n_chunks`` parallel runs of consecutive queries (raster order stays
    local in each)."""
    nq = qx.shape[0]
    for chunk in numba.prange(n_chunks):
        lo, hi = chunk * nq // n_chunks, (chunk + 1) * nq // n_chunks
        args = (tree, qx, qy, lo, hi, k, r2, radius_box, power, min_points, reach, slack, out)
        if k > SORTED_MAX_K:
            _knn_run_heap(*args)
        else:
            _knn_run_sorted(*args)
    return out


@numba.njit(parallel=True, cache=True)
def idw_radius(tree, qx, qy, r2, radius_box, power, min_points, slack, out, n_chunks):
    """IDW of all the points within ``sqrt(r2)`` of each query (``inf``: all points);
    NaN with fewer than ``min_points``. Arguments as :func:`idw_knn`."""
    nq = qx.shape[0]
    for chunk in numba.prange(n_chunks):
        lo, hi = chunk * nq // n_chunks, (chunk + 1) * nq // n_chunks
        _radius_run(tree, qx, qy, lo, hi, r2, radius_box, power, min_points, slack, out)
    return out

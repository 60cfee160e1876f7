"""Where a walk starts: a coarse grid of triangle slots (point location for ``insert()``
and ``locate()`` that does not depend on where the last point was).

Not a seed step: the seed locates each point with the history DAG; the walk of walk
mode starts from the last triangle touched, which is close to the next point inside one
BRIO-ordered batch but anywhere for the next call of ``insert()`` or ``locate()`` with
one arbitrary point - a walk across a mesh of n points is O(sqrt(n)) steps (about 1,300
at n = 10^6). The grid remembers, for each cell of a regular grid over the points, one
triangle slot in or near it, so a walk starts nearby.

Chosen by measurement (10^6 uniform points, 2·10^4 random points located, walk steps
per point; ``benchmarks/bench_insert.py`` and docs/benchmarks.md): from the previous
point 1,257 steps; jump-and-walk (Mücke, Saias & Zhu) from the nearest of m^(1/3) = 126
slot samples 109 steps, of 1,000 samples 36; this grid (m/32 cells) 7.6 steps, in
7.5 µs per point against 28-67 µs for jump-and-walk and 766 µs from the previous point
(a loaded machine). A hierarchy was not tried: the grid's walks are already a few
steps.

The full grid (:func:`new_grid`, about ``TRIANGLES_PER_CELL`` triangles per cell) is
built from ``SAMPLES_PER_CELL`` strided slot samples per cell, and a cell that got no
sample takes a neighbouring cell's slot; its frame is the bounding box of the samples
(a point outside goes to the nearest cell), so building it costs O(cells), never a pass
over all points. :func:`small_grid` makes a coarser one, sized to the few queries of one
``locate()`` call, for a mesh that has no full grid yet.

A slot in the grid may since have been rewritten by splits and flips, or moved by the
partition of real and symbolic slots; its triangle then lies elsewhere, but any slot is
a valid start for the walk (a grid entry that is not a real triangle is never used on
the real mesh), so a stale entry costs steps, never correctness. ``insert()`` records
each new point's slot in its cell and rebuilds the grid when the mesh has doubled.

``frame`` is the float64 array (xmin, ymin, cells per unit in x, in y, nx, ny).
"""

from __future__ import annotations

import numba as nb
import numpy as np

TRIANGLES_PER_CELL = 32
SAMPLES_PER_CELL = 2  # strided slot samples per cell; an empty cell takes a neighbour's
NO_GRID = np.empty(0, np.int32)  # stand-ins where a kernel is given no grid
NO_FRAME = np.zeros(6, np.float64)


@nb.njit(cache=True, inline="always")
def _cell_xy(frame, x, y):
    """Column and row of the grid cell of (x, y); outside the box: the nearest cell."""
    fx = (x - frame[0]) * frame[2]
    fy = (y - frame[1]) * frame[3]
    fx = 0.0 if not fx >= 0.0 else min(fx, frame[4] - 1.0)  # NaN (inf * 0) goes to 0 too
    fy = 0.0 if not fy >= 0.0 else min(fy, frame[5] - 1.0)
    return int(fx), int(fy)


@nb.njit(cache=True, inline="always")
def _cell(frame, x, y):
    """Index of the grid cell of (x, y); points outside the box go to the nearest cell."""
    ix, iy = _cell_xy(frame, x, y)
    return iy * int(frame[4]) + ix


@nb.njit(cache=True)
def _frame_of(xs, ys, cells):
    """The frame of a grid of about ``cells`` cells over the box of the samples."""
    xmin = xs.min()
    ymin = ys.min()
    w = xs.max() - xmin
    h = ys.max() - ymin
    if w > 0.0 and h > 0.0:
        nx = int(min(max(1.0, np.round(np.sqrt(cells * (w / h)))), cells))
    else:
        nx = cells if w > 0.0 else 1
    ny = max(1, cells // nx)
    frame = np.empty(6, np.float64)
    frame[0] = xmin
    frame[1] = ymin
    frame[2] = nx / w if w > 0.0 else 0.0  # may be inf for a tiny w: _cell_xy copes
    frame[3] = ny / h if h > 0.0 else 0.0
    frame[4] = nx
    frame[5] = ny
    return frame


@nb.njit(cache=True)
def _fill_empty(grid, nx, ny):
    """Give each cell without a slot (-1) the slot of the nearest filled cell in its
    row, and a row without any the nearest filled row's (all -1 only if no cell had
    one)."""
    row_full = np.zeros(ny, np.bool_)
    for iy in range(ny):
        base = iy * nx
        last = -1
        for ix in range(nx):  # forward: the last slot seen to the left
            v = grid[base + ix]
            if v >= 0:
                last = v
            elif last >= 0:
                grid[base + ix] = last
        if last < 0:
            continue  # no slot in this row at all
        row_full[iy] = True
        first = -1
        for ix in range(nx - 1, -1, -1):  # backward: the cells before the first slot
            v = grid[base + ix]
            if v >= 0:
                first = v
            else:
                grid[base + ix] = first
    last_row = -1
    for iy in range(ny):  # empty rows copy the nearest full row below, then above
        if row_full[iy]:
            last_row = iy
        elif last_row >= 0:
            grid[iy * nx : (iy + 1) * nx] = grid[last_row * nx : (last_row + 1) * nx]
            row_full[iy] = True
            last_row = iy
    next_row = -1
    for iy in range(ny - 1, -1, -1):
        if row_full[iy]:
            next_row = iy
        elif next_row >= 0:
            grid[iy * nx : (iy + 1) * nx] = grid[next_row * nx : (next_row + 1) * nx]


@nb.njit(cache=True)
def _build_grid(xy, V, m, cells):
    """(grid, frame) of about ``cells`` cells over the real slots [0, m) (m >= 1): one
    vertex of every ``stride``-th slot (``SAMPLES_PER_CELL`` per cell), the last sample
    of a cell kept. The reads of ``xy`` are random (slots and rows are in different
    orders): the cost of a build is theirs, O(cells)."""
    stride = max(1, m // max(1, SAMPLES_PER_CELL * cells))
    k = (m + stride - 1) // stride
    xs = np.empty(k, np.float64)
    ys = np.empty(k, np.float64)
    for i in range(k):
        a = V[3 * (i * stride)]
        xs[i] = xy[a, 0]
        ys[i] = xy[a, 1]
    frame = _frame_of(xs, ys, cells)
    nx = int(frame[4])
    ny = int(frame[5])
    grid = np.full(nx * ny, -1, np.int32)
    for i in range(k):
        grid[_cell(frame, xs[i], ys[i])] = i * stride
    _fill_empty(grid, nx, ny)
    return grid, frame


@nb.njit(cache=True)
def grid_start(grid, frame, xy, r, fallback):
    """The slot to start the walk to point r from: its cell's slot, else ``fallback``."""
    t = grid[_cell(frame, xy[r, 0], xy[r, 1])]
    return fallback if t < 0 else t


@nb.njit(cache=True)
def grid_remember(grid, frame, xy, r, t):
    """Record slot t (which holds point r) for r's cell."""
    grid[_cell(frame, xy[r, 0], xy[r, 1])] = t


def full_cells(m: int) -> int:
    """The cell count of the full grid of a mesh of m real triangles."""
    return max(1, m // TRIANGLES_PER_CELL)


def new_grid(xy: np.ndarray, V: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """(grid, frame) for the real triangles [0, m) (m >= 1) of a mesh over ``xy``,
    about ``TRIANGLES_PER_CELL`` triangles per cell."""
    result: tuple[np.ndarray, np.ndarray] = _build_grid(xy, V, m, full_cells(m))
    return result


def small_grid_cells(k: int, m: int) -> int:
    """Cells of a grid for one call that locates k points in m triangles (0: none).

    The queries of a call are answered in a Hilbert order, each walk starting from the
    last answer: about sqrt(m / k) steps apart. A grid of C cells costs about 2C random
    reads to make and leaves walks of about sqrt(m / C) steps, so it helps only for
    C > k, and the k walks and the grid cost least near C = (k sqrt(m) / 4)^(2/3); that
    is more than k only while k < m / 16. About 50 cells for one point at m = 2·10^6
    (~100 samples and ~200 steps instead of ~1,400); never more than the full grid's.
    """
    if 16 * k >= m:
        return 0
    best = (k * np.sqrt(m) / 4.0) ** (2.0 / 3.0)
    return int(min(max(1.0, round(best)), full_cells(m)))


def small_grid(xy: np.ndarray, V: np.ndarray, m: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(grid, frame) of :func:`small_grid_cells` cells, for one call locating k points
    (``NO_GRID`` when none would help)."""
    cells = small_grid_cells(k, m)
    if cells == 0:
        return NO_GRID, NO_FRAME
    result: tuple[np.ndarray, np.ndarray] = _build_grid(xy, V, m, cells)
    return result

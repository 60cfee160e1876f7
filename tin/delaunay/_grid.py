"""Where to start the walk of an ``insert()``: a coarse grid of triangle slots.

Not a seed step: the seed locates each point with the history DAG; the walk of walk
mode starts from the last triangle touched, which is close to the next point inside one
BRIO-ordered batch but anywhere for the next call of ``insert()`` with one arbitrary
point - a walk across a mesh of n points is O(sqrt(n)) steps. The grid remembers, for
each cell of a regular grid over the points' bounding box, one triangle slot near it
(about 32 triangles per cell), so the walk of a new call starts nearby: O(1) expected
steps for points spread like the mesh.

A slot in the grid may since have been rewritten by splits and flips; its triangle then
lies in the same neighbourhood (an insertion changes triangles around the point only),
and any slot is a valid start for the walk, so a stale entry costs steps, never
correctness. The grid is rebuilt when the mesh has doubled since it was made.

``frame`` is the float64 array (xmin, ymin, cells per unit in x, in y, nx, ny).
"""

from __future__ import annotations

import numba as nb
import numpy as np

TRIANGLES_PER_CELL = 32
SAMPLE_EVERY = 4  # the grid is filled from every 4th slot (8 per cell on average)


@nb.njit(cache=True, inline="always")
def _cell(frame, x, y):
    """Index of the grid cell of (x, y); points outside the box go to the nearest cell."""
    nx = frame[4]
    fx = (x - frame[0]) * frame[2]
    fy = (y - frame[1]) * frame[3]
    fx = 0.0 if not fx >= 0.0 else min(fx, nx - 1.0)  # NaN (inf * 0) goes to 0 too
    fy = 0.0 if not fy >= 0.0 else min(fy, frame[5] - 1.0)
    return int(fy) * int(nx) + int(fx)


@nb.njit(cache=True)
def _fill_grid(xy, V, m, frame, grid):
    """Each cell gets the last sampled real slot in [0, m) whose first vertex lies in it,
    or -1. One vertex of every ``SAMPLE_EVERY``-th slot: the reads of ``xy`` are random
    (slots and rows are in different orders), the cost of a fill is theirs."""
    grid[:] = -1
    for t in range(0, m, SAMPLE_EVERY):
        a = V[3 * t]
        grid[_cell(frame, xy[a, 0], xy[a, 1])] = t


@nb.njit(cache=True)
def grid_start(grid, frame, xy, r, fallback):
    """The slot to start the walk to point r from: its cell's slot, else ``fallback``."""
    t = grid[_cell(frame, xy[r, 0], xy[r, 1])]
    return fallback if t < 0 else t


@nb.njit(cache=True)
def grid_remember(grid, frame, xy, r, t):
    """Record slot t (which holds point r) for r's cell."""
    grid[_cell(frame, xy[r, 0], xy[r, 1])] = t


def new_grid(xy: np.ndarray, V: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """(grid, frame) for the real triangles [0, m) of a mesh over the points ``xy``."""
    xmin, ymin = float(xy[:, 0].min()), float(xy[:, 1].min())
    w = max(float(xy[:, 0].max()) - xmin, 0.0)
    h = max(float(xy[:, 1].max()) - ymin, 0.0)
    cells = max(1, m // TRIANGLES_PER_CELL)
    if w > 0 and h > 0:
        nx = int(min(max(1, round(np.sqrt(cells * w / h))), cells))
    else:
        nx = cells if w > 0 else 1
    ny = max(1, cells // nx)
    sx = nx / w if w > 0 else 0.0  # may be inf for a tiny w: _cell copes
    sy = ny / h if h > 0 else 0.0
    frame = np.array([xmin, ymin, sx, sy, nx, ny], np.float64)
    grid = np.empty(nx * ny, np.int32)
    _fill_grid(xy, V, m, frame, grid)
    return grid, frame

"""Progressive TIN densification (Axelsson 2000) on tin's incremental exact triangulation.

The steps, each a numba kernel (no Python loop per point or per round):

1. **Spacing.** The mean point spacing ``s`` from the cells of a grid that hold points
   (so gaps and water do not count), unless given.
2. **Isolated points.** A point with fewer than 3 others within ``4 s`` in XY and
   ``outlier_height`` in Z is an outlier (multipath, below-ground noise, birds): it never
   seeds nor joins the ground.
3. **Candidates.** The lowest remaining point of every cell of side ``2 s``: a thinned
   cloud that holds every patch of open ground.
4. **Seeds.** The lowest candidate of every cell of side ``cell`` (larger than the largest
   building), triangulated with four virtual corners outside the data (z of the nearest
   seed) so that every point lies in a triangle.
5. **Densification** (:func:`tin.delaunay.densify.progressive_densification`, one
   compiled call). Each round tests the candidates of the triangles that changed in the
   round before (all of them in the first): the distance to the triangle's plane
   (``max_distance``) and the largest angle between that plane and the lines to the
   triangle's three vertices (``max_angle``); each triangle takes the passing candidate
   nearest its plane. The picks are inserted into the incremental exact triangulation
   and the candidates of the triangles they rewrote are put back into the new ones (a
   short walk from their old slot, once a round). Rounds go on until none passes (or
   ``max_iterations``).
6. **All points.** Every usable point whose height above the final TIN lies within
   ``[-max_distance, tolerance + gradient * 2 s]`` is ground: the candidates carried the
   surface, this puts back the points the thinning left out (each located by a walk
   from the previous one, in cell order).

Every row goes to the kernel in cell order (the grid of step 3): the walks are short and
memory is read in runs, which alone halved the time. ``GroundResult.stages`` gives the
CPU seconds of each step.

Defaults from the data: ``max_angle`` from the 90th percentile of the seed TIN's facet
slopes (10 to 40 degrees); lengths in metres, converted with the points' unit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from tin.delaunay import triangulate
from tin.delaunay.densify import progressive_densification
from tin.ground import _kernels as k
from tin.progress import ProgressCallback

__all__ = ["GroundParameters", "GroundResult", "progressive_tin"]

MAX_CELLS_PER_POINT = 16  # a grid never has more cells than this many per point


@dataclass(frozen=True)
class GroundParameters:
    """The parameters of one run, in the points' own unit (degrees for the angle)."""

    spacing: float
    cell: float
    max_distance: float
    max_angle: float
    tolerance: float
    outlier_height: float
    max_iterations: int


@dataclass
class GroundResult:
    """What :func:`progressive_tin` found: the ground mask and how it got there.

    ``stages``: CPU seconds (``time.process_time``) of each step, in order."""

    ground: np.ndarray
    outliers: np.ndarray
    parameters: GroundParameters
    seeds: int = 0
    iterations: int = 0
    tin_points: int = 0
    seconds: float = 0.0
    rounds: list[int] = field(default_factory=list)
    stages: dict[str, float] = field(default_factory=dict)


class _Grid:
    """A grid of square cells over the XY bounds, as a CSR table of the point indices."""

    def __init__(self, x: np.ndarray, y: np.ndarray, cell: float, x0: float, y0: float):
        width, height = float(x.max() - x0), float(y.max() - y0)
        limit = MAX_CELLS_PER_POINT * x.shape[0] + 1024
        while (width / cell + 1) * (height / cell + 1) > limit:
            cell *= 2.0
        self.cell = cell
        self.nx = int(width / cell) + 1
        self.ny = int(height / cell) + 1
        self.ids = k.cell_ids(x, y, x0, y0, cell, self.nx, self.ny)
        self.order, self.starts = k.csr(self.ids, self.nx * self.ny)


def estimate_spacing(x: np.ndarray, y: np.ndarray) -> float:
    """Mean spacing of the points over the area they occupy (cells of about 4 points)."""
    x0, y0 = float(x.min()), float(y.min())
    area = max(float(x.max() - x0) * float(y.max() - y0), 0.0)
    n = x.shape[0]
    if area <= 0.0:
        return 0.0
    cell = 2.0 * math.sqrt(area / n)
    grid = _Grid(x, y, cell, x0, y0)
    occupied = int(np.count_nonzero(np.diff(grid.starts)))
    return math.sqrt(occupied * grid.cell * grid.cell / n)


def progressive_tin(
    xyz: np.ndarray,
    usable: np.ndarray,
    *,
    spacing: float,
    cell: float,
    max_distance: float,
    max_angle: float | None,
    tolerance: float,
    outlier_height: float,
    max_iterations: int,
    progress: ProgressCallback | None = None,
) -> GroundResult:
    """Classify ``xyz`` (finite, checked) into ground and not; ``usable`` rows only."""
    started = time.perf_counter()
    clock = _Clock()
    x, y, z = (np.ascontiguousarray(xyz[:, j]) for j in range(3))
    x0, y0 = float(x.min()), float(y.min())
    fine = _Grid(x, y, 4.0 * spacing, x0, y0)
    outliers = k.isolated(
        x, y, z, fine.order, fine.starts, fine.nx, fine.ny, fine.cell, outlier_height, 3, usable
    )
    if np.count_nonzero(usable & ~outliers) >= 3:  # else too few points to judge
        usable = usable & ~outliers
    else:
        outliers[:] = False
    clock.lap("isolated points")
    thin = _Grid(x, y, 2.0 * spacing, x0, y0)
    candidates = k.lowest_per_cell(z, thin.order, thin.starts, usable)
    clock.lap("candidates")
    candidates = _drop_low_outliers(x, y, z, candidates, spacing, outlier_height, outliers)
    clock.lap("low outliers")
    coarse = _Grid(x[candidates], y[candidates], cell, x0, y0)
    seeds = candidates[
        k.lowest_per_cell(z[candidates], coarse.order, coarse.starts, usable[candidates])
    ]
    corners = _corners(x, y, z, seeds, max(cell, 10.0 * spacing))
    if max_angle is None:
        vx = np.concatenate([x[seeds], corners[:, 0]])
        vy = np.concatenate([y[seeds], corners[:, 1]])
        vz = np.concatenate([z[seeds], corners[:, 2]])
        seed_tin = triangulate(np.column_stack([vx, vy]))
        max_angle = _default_angle(seed_tin.triangles, vx, vy, vz, len(seeds))
    params = GroundParameters(
        spacing, cell, max_distance, max_angle, tolerance, outlier_height, max_iterations
    )
    clock.lap("seeds")
    if progress is not None:
        progress(0, max_iterations)
    # the rows of the TIN's kernel: the corners, the seeds, the other candidates, then
    # every usable point to measure; all in cell order (short walks, memory in runs)
    is_seed = np.zeros(x.shape[0], np.bool_)
    is_seed[seeds] = True
    rest = candidates[~is_seed[candidates]]
    queries = thin.order[usable[thin.order]]
    ids = np.concatenate([seeds, rest, queries])
    rows_xy, rows_z = k.gather_rows(x, y, z, corners, ids)
    n_fixed = 4 + seeds.size
    n_cand = n_fixed + rest.size
    out = progressive_densification(
        rows_xy,
        rows_z,
        np.arange(n_fixed),
        np.arange(n_fixed, n_cand),
        max_distance=max_distance,
        max_angle=max_angle,
        max_rounds=max_iterations,
        queries=np.arange(n_cand, rows_z.shape[0]),
    )
    clock.lap("densification and final pass")
    if progress is not None:
        progress(max_iterations, max_iterations)
    in_tin = np.zeros(x.shape[0], np.bool_)
    kept = ids[out.kept[out.kept >= 4] - 4]
    in_tin[kept] = True
    above = tolerance + out.gradient * 2.0 * spacing
    keep = (out.dz >= -max_distance) & (out.dz <= above)
    ground = np.zeros(x.shape[0], np.bool_)
    ground[queries[keep]] = True
    ground[in_tin] = True
    clock.lap("result")
    return GroundResult(
        ground=ground,
        outliers=outliers,
        parameters=params,
        seeds=int(seeds.size),
        iterations=len(out.rounds),
        tin_points=int(kept.size),
        seconds=time.perf_counter() - started,
        rounds=out.rounds,
        stages=clock.stages,
    )


class _Clock:
    """CPU seconds per stage (``time.process_time``), for :attr:`GroundResult.stages`."""

    def __init__(self) -> None:
        self.stages: dict[str, float] = {}
        self._last = time.process_time()

    def lap(self, name: str) -> None:
        now = time.process_time()
        self.stages[name] = self.stages.get(name, 0.0) + now - self._last
        self._last = now


def _drop_low_outliers(x, y, z, candidates, spacing, rise, outliers):  # type: ignore[no-untyped-def]
    """The candidates without those below all their neighbours (marked in ``outliers``):
    within ``8 s``, fewer than 8 other candidates rise less than ``rise`` + 45 degrees."""
    cx, cy, cz = x[candidates], y[candidates], z[candidates]
    grid = _Grid(cx, cy, 8.0 * spacing, float(x.min()), float(y.min()))
    low = k.low_outliers(
        cx, cy, cz, grid.order, grid.starts, grid.nx, grid.ny, grid.cell, rise, 1.0, 8
    )
    if np.count_nonzero(~low) < 3:  # too few points to judge
        return candidates
    outliers[candidates[low]] = True
    return candidates[~low]


def _corners(
    x: np.ndarray, y: np.ndarray, z_of: np.ndarray, seeds: np.ndarray, margin: float
) -> np.ndarray:
    """Four virtual TIN vertices ``margin`` outside the bounds, each at the z of the seed
    nearest to it, so that every point lies inside the TIN."""
    xs = (float(x.min()) - margin, float(x.max()) + margin)
    ys = (float(y.min()) - margin, float(y.max()) + margin)
    out = np.empty((4, 3))
    for j, (cx, cy) in enumerate([(xs[0], ys[0]), (xs[1], ys[0]), (xs[1], ys[1]), (xs[0], ys[1])]):
        near = seeds[int(np.argmin((x[seeds] - cx) ** 2 + (y[seeds] - cy) ** 2))]
        out[j] = (cx, cy, z_of[near])
    return out


def _default_angle(
    triangles: np.ndarray, vx: np.ndarray, vy: np.ndarray, vz: np.ndarray, n_seeds: int
) -> float:
    """10 degrees plus the 90th percentile of the seed facets' slope, at most 40."""
    real = (triangles < n_seeds).all(axis=1)
    grad, area = k.facet_slopes(np.ascontiguousarray(triangles[real]), vx, vy, vz)
    if grad.size == 0:
        return 10.0
    order = np.argsort(grad)
    weights = np.cumsum(area[order])
    p90 = grad[order][min(int(np.searchsorted(weights, 0.9 * weights[-1])), grad.size - 1)]
    return float(min(10.0 + math.degrees(math.atan(p90)), 40.0))

"""Reference outputs for issue 19's second speed pass (IDW sweep, raster scan), saved
from the code before it (main at aa77afc), for ``test_reference_sweep.py``.

Run ``PYTHONPATH=$PWD python tests/interpolate/_reference_sweep.py`` to (re)write
``tests/interpolate/data/reference_sweep.npz``; only on code whose outputs are the
reference (the file records the commit it was made on).

The cases add what ``_reference.py`` does not stress: many consecutive raster rows (the
sweep carries neighbours from cell to cell and from block to block), rows longer than
one block, cells much finer and much coarser than the point spacing, a dense cluster
beside an empty lake (the k-th distance jumps from cell to cell), k on both sides of
the sorted/heap switch (64, 65), k with a radius that often cuts it, ``min_points``,
queries in column order and in reverse raster order, and the linear scan's owners and
elevations (with the cells on vertices, edges and hull vertices of the integer grid).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

import tin
from tin.interpolate.idw import InverseDistance

DATA = Path(__file__).resolve().parent / "data" / "reference_sweep.npz"

X0, Y0 = 500_000.0, 5_000_000.0

IDW_SETS = (
    {"k": 12, "power": 2.0, "radius": None, "min_points": 1},
    {"k": 1, "power": 2.0, "radius": None, "min_points": 1},
    {"k": 4, "power": 1.0, "radius": None, "min_points": 1},
    {"k": 24, "power": 2.5, "radius": None, "min_points": 1},
    {"k": 64, "power": 2.0, "radius": None, "min_points": 1},
    {"k": 65, "power": 2.0, "radius": None, "min_points": 1},
    {"k": 12, "power": 2.0, "radius": 1.2, "min_points": 1},
    {"k": 16, "power": 2.0, "radius": 2.0, "min_points": 5},
)
"""IDW parameters of the sweep cases (metres)."""


def lidar_points() -> np.ndarray:
    """12,000 points over 120 x 100 m at UTM offsets, 1 cm lattice, 1 % duplicates: a
    cluster 10 times denser in one corner, no points in a 30 m lake."""
    rng = np.random.default_rng(23)
    xy = rng.uniform(0.0, [120.0, 100.0], size=(10_000, 2))
    lake = np.hypot(xy[:, 0] - 70.0, xy[:, 1] - 55.0) < 15.0
    xy = xy[~lake]
    cluster = rng.uniform(0.0, 15.0, size=(12_000 - xy.shape[0], 2)) + 5.0
    xy = np.round(np.concatenate([xy, cluster]) + [X0, Y0], 2)
    xy = np.concatenate([xy, xy[rng.integers(0, xy.shape[0], 120)]])
    x, y = xy[:, 0] - X0, xy[:, 1] - Y0
    z = 80.0 + 3.0 * np.sin(x / 9.0) + 0.05 * y + rng.normal(0, 0.05, xy.shape[0])
    return np.column_stack([xy, np.round(z, 2)])


def grid_points() -> np.ndarray:
    """The 41 x 33 integer grid (shuffled), z with a ridge: cells on vertices, edges,
    cocircular squares and hull vertices."""
    g = np.mgrid[0:41, 0:33].reshape(2, -1).T.astype(np.float64)
    g = g[np.random.default_rng(11).permutation(g.shape[0])]
    return np.column_stack([g, 0.2 * g[:, 0] - 0.1 * g[:, 1] + np.abs(g[:, 0] - 20.0)])


LIDAR_RASTERS = (
    (1.0, None),
    (0.25, (X0 + 2.0, Y0 + 40.0, X0 + 118.0, Y0 + 52.0)),  # rows of 464 cells, 48 rows
    (3.0, None),
    (0.5, (X0 - 3.0, Y0 - 3.0, X0 + 123.0, Y0 + 10.0)),  # beyond the hull on three sides
)
GRID_RASTERS = ((1.0, (-0.5, -0.5, 40.5, 32.5)), (0.5, (-0.25, -0.25, 40.25, 32.25)))


def _orders(n: int, rows: int, cols: int) -> dict[str, np.ndarray]:
    """Query orders over a rows x cols grid of n = rows * cols cells."""
    grid = np.arange(n).reshape(rows, cols)
    return {"raster": grid.ravel(), "columns": grid.T.ravel(), "reverse": grid.ravel()[::-1]}


def cases() -> Iterator[tuple[str, Callable[[], np.ndarray]]]:
    """(key, compute) for every reference array, in a fixed order."""
    xyz = lidar_points()
    surface = tin.TIN.from_points(xyz)
    for r, (res, bounds) in enumerate(LIDAR_RASTERS):
        yield (
            f"lidar/raster{r}/linear",
            lambda s=surface, res=res, b=bounds: s.rasterize(res, bounds=b, nodata=np.nan).data,
        )
        for p, o in enumerate(IDW_SETS):
            opts = {"idw_k": o["k"], "idw_power": o["power"], "idw_radius": o["radius"]}
            yield (
                f"lidar/raster{r}/idw{p}",
                lambda s=surface, res=res, b=bounds, o=opts: (
                    s.rasterize(res, bounds=b, method="idw", nodata=np.nan, **o).data
                ),
            )
    tree = InverseDistance(xyz[:, :2], xyz[:, 2])  # the input rows, duplicates included
    rows, cols = 60, 130
    gx, gy = np.meshgrid(X0 - 4.0 + np.arange(cols) * 0.97, Y0 + 99.5 - np.arange(rows) * 1.7)
    for name, order in _orders(rows * cols, rows, cols).items():
        qx, qy = gx.ravel()[order], gy.ravel()[order]
        for p, o in enumerate(IDW_SETS):
            yield (
                f"lidar/direct_{name}/idw{p}",
                lambda t=tree, o=o, qx=qx, qy=qy: t(
                    qx,
                    qy,
                    power=o["power"],
                    radius=o["radius"],
                    k=o["k"],
                    min_points=o["min_points"],
                ),  # fmt: skip
            )
    g = tin.TIN.from_points(grid_points())
    for r, (res, bounds) in enumerate(GRID_RASTERS):
        grid = g.grid(res, bounds)
        for name, keep in (("all", None), ("max_edge", 1.2)):
            yield (
                f"grid/scan{r}_{name}/owner",
                lambda m=g.mesh, grid=grid, keep=keep: m.scan(grid, grid.full, m.keep(keep))[0],
            )
            yield (
                f"grid/scan{r}_{name}/elevation",
                lambda m=g.mesh, grid=grid, keep=keep: m.scan(grid, grid.full, m.keep(keep))[1],
            )
        yield (
            f"grid/raster{r}/idw0",
            lambda s=g, res=res, b=bounds: (
                s.rasterize(res, bounds=b, method="idw", nodata=np.nan, idw_k=12).data
            ),
        )
    lidar_grid = surface.grid(1.0, None)
    yield (
        "lidar/scan/owner",
        lambda m=surface.mesh, grid=lidar_grid: m.scan(grid, grid.full, m.keep(None))[0],
    )


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from _bits import save_reference

    save_reference(DATA, cases())

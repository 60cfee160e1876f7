"""Reference outputs of natural, laplace and idw, saved from the code before issue 19's
speed work (main at 05b5154), for ``test_reference.py``: the faster kernels must give
the same bits.

Run ``PYTHONPATH=$PWD python tests/interpolate/_reference.py`` to (re)write
``tests/interpolate/data/reference.npz``; do that only on code whose outputs are the
reference (the file records the commit it was made on).

The cases (:func:`cases`) are small: random points at UTM offsets quantised to 1 cm
(so with exact ties) and duplicates; the integer grid, whose cell centres at half
steps fall on vertices, edges and the centres of cocircular squares (ties everywhere:
four cocircular points per square, equidistant vertices for IDW); and the Autzen
ground sample. Each case rasterizes a few grids (whole, windows, other resolutions)
and evaluates ``TIN.interpolate`` at scattered points, with several IDW parameter sets,
and the direct :class:`tin.interpolate.idw.InverseDistance` in a random query order.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

import tin
from tin.interpolate.idw import InverseDistance

DATA = Path(__file__).resolve().parent / "data" / "reference.npz"
AUTZEN = Path(__file__).resolve().parents[2] / "data_samples" / "autzen_ground.csv"

IDW_SETS = (
    {"idw_k": 12, "idw_power": 2.0, "idw_radius": None},
    {"idw_k": 1, "idw_power": 2.0, "idw_radius": None},
    {"idw_k": 5, "idw_power": 1.5, "idw_radius": None},
    {"idw_k": 8, "idw_power": 3.0, "idw_radius": 2.5},
    {"idw_k": 100, "idw_power": 2.0, "idw_radius": None},
    {"idw_k": None, "idw_power": 2.0, "idw_radius": 3.0},
)
"""IDW parameters per case, in the units of the random and grid cases (metres); the
Autzen case (feet, 10 times sparser) scales the radius by 6."""


def random_points() -> np.ndarray:
    """2,000 points over 60 x 60 m at UTM offsets, on a 1 cm lattice, 40 duplicated."""
    rng = np.random.default_rng(19)
    xy = np.round(rng.uniform(0.0, 60.0, size=(2000, 2)) + [500_000.0, 5_000_000.0], 2)
    xy = np.concatenate([xy, xy[rng.integers(0, 2000, 40)]])
    z = 100.0 + 5.0 * np.sin(xy[:, 0] / 7.0) * np.cos(xy[:, 1] / 5.0) + rng.normal(0, 0.1, 2040)
    return np.column_stack([xy, z])


def grid_points() -> np.ndarray:
    """The 31 x 25 integer grid (shuffled), a smooth z: cocircular everywhere."""
    g = np.mgrid[0:31, 0:25].reshape(2, -1).T.astype(np.float64)
    g = g[np.random.default_rng(7).permutation(g.shape[0])]
    return np.column_stack([g, 0.1 * g[:, 0] * g[:, 1] + np.sin(g[:, 0] / 3.0)])


def autzen_points() -> np.ndarray:
    """``data_samples/autzen_ground.csv``: 9,395 ground points in feet."""
    return np.loadtxt(AUTZEN, delimiter=",", skiprows=1)


def _queries(xyz: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Scattered queries over the points' box (some outside the hull), the vertices
    themselves and the midpoints of some pairs of them."""
    rng = np.random.default_rng(seed)
    low, high = xyz[:, :2].min(axis=0), xyz[:, :2].max(axis=0)
    q = rng.uniform(low - 0.02 * (high - low), high + 0.02 * (high - low), size=(1500, 2))
    i = rng.integers(0, xyz.shape[0], (200, 2))
    q = np.concatenate([q, xyz[:100, :2], 0.5 * (xyz[i[:, 0], :2] + xyz[i[:, 1], :2])])
    return q[:, 0], q[:, 1]


def _rasters(name: str) -> list[tuple[float, tuple[float, float, float, float] | None]]:
    """(resolution, bounds) of the case's rasters; bounds None is the TIN's default."""
    if name == "random":
        x0, y0 = 500_000.0, 5_000_000.0
        return [(1.0, None), (0.37, (x0 + 10.0, y0 + 20.0, x0 + 30.35, y0 + 31.1))]
    if name == "grid":  # centres on vertices, edge midpoints and square centres
        return [(0.5, (-0.25, -0.25, 30.25, 24.25)), (1.0, (-0.5, -0.5, 30.5, 24.5))]
    return [(10.0, None), (3.0, (636300.0, 849100.0, 636600.0, 849301.0))]


def cases() -> Iterator[tuple[str, Callable[[], np.ndarray]]]:
    """(key, compute) for every reference array, in a fixed order (each ``compute``
    binds its own inputs: the list may be taken whole before any is called)."""
    for name, make, scale in (
        ("random", random_points, 1.0),
        ("grid", grid_points, 1.0),
        ("autzen", autzen_points, 6.0),
    ):
        xyz = make()
        surface = tin.TIN.from_points(xyz)
        qx, qy = _queries(xyz, 3)
        for r, (res, bounds) in enumerate(_rasters(name)):
            for method in ("natural", "laplace"):
                yield (
                    f"{name}/raster{r}/{method}",
                    lambda s=surface, res=res, b=bounds, m=method: (
                        s.rasterize(res, bounds=b, method=m, nodata=np.nan).data
                    ),
                )
            for p, opts in enumerate(IDW_SETS):
                o = dict(opts)
                if o["idw_radius"] is not None:
                    o["idw_radius"] *= scale
                yield (
                    f"{name}/raster{r}/idw{p}",
                    lambda s=surface, res=res, b=bounds, o=o: (
                        s.rasterize(res, bounds=b, method="idw", nodata=np.nan, **o).data
                    ),
                )
        for method in ("natural", "laplace"):
            yield (
                f"{name}/points/{method}",
                lambda s=surface, m=method, qx=qx, qy=qy: s.interpolate(qx, qy, m),
            )
        for p, opts in enumerate(IDW_SETS):
            o = dict(opts)
            if o["idw_radius"] is not None:
                o["idw_radius"] *= scale
            yield (
                f"{name}/points/idw{p}",
                lambda s=surface, o=o, qx=qx, qy=qy: s.interpolate(qx, qy, "idw", **o),
            )
        tree = InverseDistance(xyz[:, :2], xyz[:, 2])  # the input rows, duplicates included
        order = np.random.default_rng(5).permutation(qx.size)
        dx, dy = qx[order], qy[order]
        for p, opts in enumerate(IDW_SETS):
            radius = None if opts["idw_radius"] is None else opts["idw_radius"] * scale
            yield (
                f"{name}/direct/idw{p}",
                lambda t=tree, o=opts, r=radius, dx=dx, dy=dy: t(
                    dx, dy, power=o["idw_power"], radius=r, k=o["idw_k"]
                ),
            )
        yield (
            f"{name}/direct/idw_min3",
            lambda t=tree, dx=dx, dy=dy, r=2.0 * scale: t(dx, dy, radius=r, k=6, min_points=3),
        )


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from _bits import save_reference

    save_reference(DATA, cases())

"""Point filters: grid thinning, outlier removal and voxel downsampling.

Each filter takes an ``(n, 3)`` array or a :class:`~tin.io.PointCloud` and returns a
:class:`FilterResult`: the rows kept, and so how many were removed (:func:`apply` gives
the cloud of those rows). Filters that move points (voxel downsampling) also return the
new coordinates.

Outlier removal and voxel downsampling use open3d, imported only when they run. The
points are handed to open3d relative to their minimum corner, so large projected
coordinates keep their precision.

    >>> res = thin_grid(xyz, cell_size=2.0, mode="lowest")
    >>> res.removed, str(res)
    (1234, 'thin (grid 2 lowest): removed 1,234 of 26,107 points (4.7%)')
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from tin.io.points import PointCloud

__all__ = [
    "FilterResult",
    "thin_grid",
    "statistical_outliers",
    "radius_outliers",
    "voxel_downsample",
    "apply",
    "THIN_MODES",
]

THIN_MODES = ("lowest", "highest", "random")


@dataclass(frozen=True)
class FilterResult:
    """What a filter kept.

    ``index`` holds the kept input rows in ascending order. ``xyz`` is ``None`` when the
    kept points are unchanged, else the new coordinates (one row per ``index`` entry).
    """

    name: str
    n_in: int
    index: np.ndarray
    xyz: np.ndarray | None = None

    @property
    def kept(self) -> int:
        return int(self.index.shape[0])

    @property
    def removed(self) -> int:
        return self.n_in - self.kept

    def __str__(self) -> str:
        share = 100.0 * self.removed / self.n_in if self.n_in else 0.0
        return f"{self.name}: removed {self.removed:,} of {self.n_in:,} points ({share:.1f}%)"


def _points(xyz: ArrayLike | PointCloud) -> np.ndarray:
    """``xyz`` (or a point cloud's ``xyz``) as an ``(n, 3)`` float64 array of finite real
    numbers, or ``ValueError``."""
    cloud_xyz = getattr(xyz, "xyz", None)  # a PointCloud (tin.io sits above this module)
    given = np.asarray(cloud_xyz if isinstance(cloud_xyz, np.ndarray) else xyz)
    if np.iscomplexobj(given):  # float64 would drop the imaginary part with a warning
        raise ValueError(f"points must be real numbers, got {given.dtype} values")
    arr = np.asarray(given, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3); got {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(f"points row {row} is not finite: {arr[row].tolist()}")
    return arr


def _positive(name: str, value: float) -> float:
    number = float(value)
    if not number > 0 or not np.isfinite(number):
        raise ValueError(f"{name} must be a positive number, got {number!r}")
    return number


# ---------------------------------------------------------------------------- thinning
def thin_grid(
    xyz: ArrayLike | PointCloud, cell_size: float, mode: str = "lowest", *, seed: int = 0
) -> FilterResult:
    """Keep one point per square XY cell of ``cell_size``: the lowest, highest or a random one.

    Cells are aligned to multiples of ``cell_size``. Ties keep the earliest row. ``seed``
    makes ``random`` reproducible. A ``cell_size`` finer than float64 can resolve at the
    coordinates (``max(|x|, |y|) / cell_size >= 2**52``) is a ``ValueError``.
    """
    pts = _points(xyz)
    cell = _positive("cell_size", cell_size)
    if mode not in THIN_MODES:
        raise ValueError(f"mode must be one of {THIN_MODES}, got {mode!r}")
    n = pts.shape[0]
    name = f"thin (grid {cell:g} {mode})"
    if n == 0:
        return FilterResult(name, 0, np.zeros(0, dtype=np.int64))
    _check_cell_fits(pts, cell)
    ix = np.floor(pts[:, 0] / cell).astype(np.int64)
    iy = np.floor(pts[:, 1] / cell).astype(np.int64)
    score: np.ndarray
    if mode == "lowest":
        score = pts[:, 2]
    elif mode == "highest":
        score = -pts[:, 2]
    else:
        score = np.random.default_rng(seed).random((n,))
    order = np.lexsort((np.arange(n), score, iy, ix))
    sx, sy = ix[order], iy[order]
    first = np.r_[True, (sx[1:] != sx[:-1]) | (sy[1:] != sy[:-1])]
    return FilterResult(name, n, np.sort(order[first]))


_EXACT_CELLS = 2**52  # cell indices up to here are exact in float64 (and fit int64)


def _check_cell_fits(pts: np.ndarray, cell: float) -> None:
    """Refuse a cell so small that ``coordinate / cell`` is no longer an exact cell index:
    the cells would be narrower than the spacing of float64 numbers at the coordinates."""
    reach = float(np.abs(pts[:, :2]).max())
    if reach / cell < _EXACT_CELLS:
        return
    smallest = reach / _EXACT_CELLS
    raise ValueError(
        f"cell_size {cell:g} is too small for these coordinates: at |x|, |y| up to "
        f"{reach:,.6g} a cell index would be {reach / cell:.3g}, beyond the 2**52 that "
        f"float64 counts exactly (cells below the coordinates' precision); use a "
        f"cell_size of at least {smallest:.2g}"
    )


# ---------------------------------------------------------------------------- open3d
def _o3d_cloud(pts: np.ndarray, caller: str) -> tuple[Any, np.ndarray]:
    try:
        import open3d as o3d
    except ImportError as exc:
        if _interrupted(exc):  # pybind11: Ctrl-C during init -> "initialization failed"
            raise KeyboardInterrupt from exc
        message = f"tin.filters.{caller} needs open3d ({exc}); install tin[filters]"
        raise ImportError(message) from exc

    origin = pts.min(axis=0) if pts.shape[0] else np.zeros(3)
    cloud = o3d.geometry.PointCloud()
    cloud.points = o3d.utility.Vector3dVector(pts - origin)
    return cloud, origin


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` was raised from (or while handling) a ``KeyboardInterrupt``."""
    cause = exc.__cause__ or exc.__context__
    for _ in range(100):  # a chain is short; the bound guards against a cycle
        if cause is None:
            return False
        if isinstance(cause, KeyboardInterrupt):
            return True
        cause = cause.__cause__ or cause.__context__
    return False


def statistical_outliers(
    xyz: ArrayLike | PointCloud, neighbors: int = 20, std_ratio: float = 2.0
) -> FilterResult:
    """Remove points whose mean distance to their ``neighbors`` nearest points is more than
    ``std_ratio`` standard deviations above the average (open3d ``remove_statistical_outlier``)."""
    pts = _points(xyz)
    neighbors = int(neighbors)
    if neighbors < 1:
        raise ValueError(f"neighbors must be at least 1, got {neighbors}")
    std_ratio = _positive("std_ratio", std_ratio)
    name = f"statistical outliers ({neighbors} neighbours, {std_ratio:g} sd)"
    if pts.shape[0] <= neighbors:
        return FilterResult(name, pts.shape[0], np.arange(pts.shape[0]))
    cloud, _ = _o3d_cloud(pts, "statistical_outliers")
    _, index = cloud.remove_statistical_outlier(nb_neighbors=neighbors, std_ratio=std_ratio)
    return FilterResult(name, pts.shape[0], np.sort(np.asarray(index, dtype=np.int64)))


def radius_outliers(
    xyz: ArrayLike | PointCloud, radius: float, min_points: int = 2
) -> FilterResult:
    """Remove points with fewer than ``min_points`` other points within ``radius`` (3D)
    (open3d ``remove_radius_outlier``)."""
    pts = _points(xyz)
    radius = _positive("radius", radius)
    min_points = int(min_points)
    if min_points < 1:
        raise ValueError(f"min_points must be at least 1, got {min_points}")
    name = f"radius outliers ({min_points} points within {radius:g})"
    if pts.shape[0] == 0:
        return FilterResult(name, 0, np.zeros(0, dtype=np.int64))
    cloud, _ = _o3d_cloud(pts, "radius_outliers")
    # open3d counts the point itself among those within the radius.
    _, index = cloud.remove_radius_outlier(nb_points=min_points + 1, radius=radius)
    return FilterResult(name, pts.shape[0], np.sort(np.asarray(index, dtype=np.int64)))


def voxel_downsample(xyz: ArrayLike | PointCloud, voxel_size: float) -> FilterResult:
    """One point per cubic voxel of ``voxel_size``: the centroid of the voxel's points
    (open3d ``voxel_down_sample``). ``index`` gives, per voxel, its first input row, whose
    attributes the new point carries."""
    pts = _points(xyz)
    size = _positive("voxel_size", voxel_size)
    name = f"voxel downsample ({size:g})"
    if pts.shape[0] == 0:
        return FilterResult(name, 0, np.zeros(0, dtype=np.int64))
    cloud, origin = _o3d_cloud(pts, "voxel_downsample")
    lo = np.zeros(3)
    hi = pts.max(axis=0) - origin
    down, _, traces = cloud.voxel_down_sample_and_trace(size, lo, hi)
    first = np.fromiter((min(t) for t in traces), dtype=np.int64, count=len(traces))
    centroids = np.asarray(down.points) + origin
    order = np.argsort(first)
    return FilterResult(name, pts.shape[0], first[order], xyz=centroids[order])


# ---------------------------------------------------------------------------- clouds
def apply(cloud: PointCloud, result: FilterResult) -> PointCloud:
    """The :class:`~tin.io.PointCloud` of the rows ``result`` kept (attributes follow)."""
    if result.n_in != len(cloud):
        raise ValueError(f"the filter ran on {result.n_in} points but the cloud has {len(cloud)}")
    return cloud.take(result.index, xyz=result.xyz)

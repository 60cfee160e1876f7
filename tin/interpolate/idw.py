"""Inverse distance weighting (IDW) at query points, as gdal_grid's invdist / invdistnn.

:func:`idw` is the one-shot entry point; :class:`InverseDistance` builds the KD-tree once
for many calls (``TIN.interpolate(method="idw")`` and ``TIN.rasterize`` are for the lead
to wire to them). The kernels are :mod:`tin.interpolate._idw`.

Conventions
-----------
* The value at q is ``sum(w_i z_i) / sum(w_i)`` with ``w_i = 1 / d_i**power`` over q's
  neighbours, ``d_i`` the XY distance in CRS units:

  - ``k`` and ``radius`` both None: every data point (gdal_grid ``invdist`` without a
    search ellipse; O(n) per query, for small sets only);
  - ``radius`` only: every point with ``d <= radius`` (``invdist`` with a circle);
  - ``k`` only: the ``k`` nearest (``invdistnn`` without a radius);
  - both: the ``k`` nearest among those with ``d <= radius`` (``invdistnn``).

  Neighbours are ranked by (distance, input index): at equal distances the point given
  first wins, so the selection is well defined.
* A query exactly on a data point (``d == 0``) takes its z; if several selected
  neighbours are at ``d == 0`` (coincident points), the mean of their z. With ``k``, these
  are the coincident points among the ``k`` selected (the first ``k`` given, if more
  coincide).
* Fewer than ``min_points`` neighbours (e.g. none within ``radius``): NaN.
* Distances are computed in a local frame, relative to the centre of the data's bounding
  box, so that UTM-sized coordinates keep their precision (a coordinate difference is
  then exact when the subtraction is, as for points of one survey).

The KD-tree is written in numba (:mod:`tin.interpolate._idw`), not taken from
``scipy.spatial.cKDTree``, by measurement. Runs of consecutive queries in a small box
(a raster row) gather their points from the tree once and scan them column by column,
falling back to the tree search where that cannot prove the answer; consecutive queries
stay on one thread. Measured on this 2-core machine, shared with other jobs (CPU
seconds, so that the other jobs' load does not count): 10^6 random points over
1000 x 1000 m at UTM offsets, the 10^6 centres of its 1 m grid in raster order, k = 8,
power 2: ``cKDTree.query(k=8, workers=1)`` plus the NumPy weighting 2.29 CPU s; this
module 0.51 CPU s (about 2 M cells per CPU second; k = 12: 1.5 M; radius 2 m only:
3.9 M); building the tree 0.3 to 0.7 s. Two idle cores would give about 4 M cells/s
for k = 8, short of the issue's 5 M by about 20 %: each cell still ranks some 30
candidate points and pays a share of its block's gather. The numba tree also ranks ties
deterministically, sums the weights without (q, k) arrays, and needs no scipy at run
time.
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

import numba
import numpy as np

from tin._slices import in_slices
from tin.errors import TinWarning
from tin.interpolate import _idw
from tin.interpolate.options import checked_options

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.mesh.lifted import LiftedMesh

__all__ = ["LEAF_SIZE", "InverseDistance", "checked_options", "idw", "mesh_idw"]

LEAF_SIZE = 8
"""Most points in a KD-tree leaf (4 to 32 measured within 15 % of each other)."""


class InverseDistance:
    """A KD-tree over data points ``(x, y)`` with values ``z``, for :meth:`__call__`.

    ``points_xy`` is (n, 2) (or (n, >= 2): the first two columns), ``z`` (n,), CRS and
    z units, all finite. Building costs O(n log n); the tree is reused by every call.
    """

    def __init__(self, points_xy: ArrayLike, z: ArrayLike) -> None:
        xy = np.asarray(points_xy, dtype=np.float64)
        if xy.ndim != 2 or xy.shape[1] < 2:
            raise ValueError(f"points_xy must be an (n, 2) array, got shape {xy.shape}")
        zs = np.asarray(z, dtype=np.float64).ravel()
        if zs.shape[0] != xy.shape[0]:
            raise ValueError(f"z must have one value per point ({xy.shape[0]}), got {zs.size}")
        _finite("points_xy", xy[:, :2])
        _finite("z", zs)
        self.size = int(xy.shape[0])
        """The number of data points."""
        if self.size:
            low, high = xy[:, :2].min(axis=0), xy[:, :2].max(axis=0)
            self.origin = (float(0.5 * (low[0] + high[0])), float(0.5 * (low[1] + high[1])))
        else:
            self.origin = (0.0, 0.0)
        """The local frame's origin, CRS units: distances are computed relative to it."""
        x = np.ascontiguousarray(xy[:, 0] - self.origin[0])
        y = np.ascontiguousarray(xy[:, 1] - self.origin[1])
        tree = _idw.build_tree(x, y, np.ascontiguousarray(zs), LEAF_SIZE)
        self._depth, self._boxes, self._px, self._py, self._pz, self._pid = tree
        box = self._boxes[0]
        self._scale = float(np.abs(box).max()) if self.size else 0.0
        extent = np.maximum(box[2:] - box[:2], 0.0) if self.size else np.zeros(2)
        # area per point for the first guess of the k-th distance; a line or a point
        # (zero area) takes its length, then 1
        self._area = float(extent[0] * extent[1]) or float(extent.max() ** 2) or 1.0

    def __call__(
        self,
        qx: ArrayLike,
        qy: ArrayLike,
        *,
        power: float = 2.0,
        radius: float | None = None,
        k: int | None = None,
        min_points: int = 1,
    ) -> np.ndarray:
        """IDW at the queries ``(qx, qy)`` (one shape, finite): float64, their shape.

        ``power`` >= 0; ``radius`` > 0 (CRS units) or None; ``k`` >= 1 or None;
        ``min_points`` >= 1 (and <= ``k``). See the module docstring for the rules.
        A ``k`` above the number of data points is clamped to it, with a
        :class:`~tin.errors.TinWarning`. The kernel runs on slices of the queries of
        about 0.1 s each (:func:`tin._slices.in_slices`), so that Ctrl-C is answered.
        """
        power, radius, k, min_points = checked_options(power, radius, k, min_points)
        if k is not None and 0 < self.size <= k:
            if k > self.size:
                warnings.warn(
                    f"IDW: k = {k:,} is more than the {self.size:,} data points; "
                    f"all {self.size:,} are used (k = {self.size:,})",
                    TinWarning,
                    stacklevel=2,
                )
            k = None  # the k nearest are all of them: the sums need no ranking
        r2 = math.inf if radius is None else radius**2
        x, y = np.asarray(qx, dtype=np.float64), np.asarray(qy, dtype=np.float64)
        if x.shape != y.shape:
            raise ValueError(f"qx and qy must have one shape, got {x.shape} and {y.shape}")
        _finite("qx", x)
        _finite("qy", y)
        shape = x.shape
        out = np.full(x.size, np.nan)
        if self.size == 0 or x.size == 0:
            return out.reshape(shape)
        x = np.ascontiguousarray(x.ravel() - self.origin[0])
        y = np.ascontiguousarray(y.ravel() - self.origin[1])
        slack = 64 * np.finfo(np.float64).eps * max(self._scale, np.abs(x).max(), np.abs(y).max())
        radius_box = math.inf if radius is None else radius * (1.0 + 1e-9) + slack
        tree = (self._depth, self._boxes, self._px, self._py, self._pz, self._pid)
        threads = numba.get_num_threads()

        def run(lo: int, hi: int) -> None:
            qx, qy, part = x[lo:hi], y[lo:hi], out[lo:hi]
            chunks = max(1, min(8 * threads, (hi - lo) // 4096))
            if k is None:
                _idw.idw_radius(tree, qx, qy, r2, radius_box, power, min_points, slack, part,
                                chunks)  # fmt: skip
            else:
                reach = 1.5 * math.sqrt(k * self._area / (math.pi * self.size))
                args = (r2, radius_box, power, min_points, reach, slack, part, chunks)
                _idw.idw_knn(tree, qx, qy, k, *args)

        in_slices(x.size, run, first=64)
        return out.reshape(shape)


def idw(
    points_xy: ArrayLike,
    z: ArrayLike,
    qx: ArrayLike,
    qy: ArrayLike,
    *,
    power: float = 2.0,
    radius: float | None = None,
    k: int | None = None,
    min_points: int = 1,
) -> np.ndarray:
    """IDW of the data ``(points_xy, z)`` at ``(qx, qy)``: float64, the queries' shape.

    One-shot form of :class:`InverseDistance` (builds the tree, then queries it); the
    arguments and rules are in the module docstring.
    """
    return InverseDistance(points_xy, z)(
        qx, qy, power=power, radius=radius, k=k, min_points=min_points
    )


def _finite(name: str, values: np.ndarray) -> None:
    """``ValueError`` naming ``name`` if ``values`` holds NaN or inf."""
    bad = np.count_nonzero(~np.isfinite(values))
    if bad:
        raise ValueError(f"{name} has {bad} non-finite values (NaN or inf)")


def mesh_idw(
    mesh: LiftedMesh, x: np.ndarray, y: np.ndarray, idw: tuple[float, float | None, int | None]
) -> np.ndarray:
    """IDW of the mesh's vertices at ``(x, y)`` (CRS units), wherever they are, with
    ``idw = (power, radius, k)``; the KD-tree is built once per mesh."""
    tree = mesh.cached("idw", lambda: InverseDistance(mesh.xy, mesh.z))
    power, radius, k = idw
    return np.asarray(tree(x, y, power=power, radius=radius, k=k))

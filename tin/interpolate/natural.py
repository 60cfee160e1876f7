"""Natural-neighbour interpolation on a TIN (Sibson, and Laplace's non-Sibsonian form),
without changing its triangulation.

:meth:`tin.TIN.interpolate` and :meth:`tin.TIN.rasterize` with ``method="natural"`` or
``"laplace"`` come here; the kernels are :mod:`tin.interpolate._natural`.

Conventions
-----------
* Inside the convex hull, ``natural`` is Sibson's value: the z of the natural neighbours
  weighted by the areas q's Voronoi cell would take from theirs. ``laplace`` weights them
  by the length of the Voronoi edge q would share with each, divided by the distance to
  it. Both are exact on planes (linear precision) and equal the vertex z at a vertex.
* Exactly on the hull boundary the cell is unbounded; there the value is the linear one
  along the hull edge (the limit of both coordinates). Outside the hull: NaN, or
  ValueError with ``strict=True``.
* Coordinates in CRS units; the computation runs in the TIN's local frame, relative to
  each query point.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

from tin._slices import in_slices
from tin.interpolate import _natural

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.mesh.lifted import LiftedMesh

__all__ = [
    "NATURAL_METHODS",
    "circumcircles",
    "interpolate_natural",
    "natural_cells",
    "natural_coordinates",
    "support_certified",
    "support_triangles",
]

NATURAL_METHODS = {"natural": _natural.SIBSON, "laplace": _natural.LAPLACE}
"""The interpolation methods of this module, by the name :meth:`tin.TIN.interpolate` takes."""


def circumcircles(mesh: LiftedMesh) -> np.ndarray:
    """The mesh's circumcircle table (see :func:`tin.interpolate._natural.circumcircles`),
    computed once per mesh."""
    return mesh.cached(
        "circumcircles",
        lambda: _natural.circumcircles(mesh.local_x, mesh.local_y, mesh.triangles),
    )


_Arrays5 = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
_Arrays6 = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _kernel_mesh(mesh: LiftedMesh) -> _Arrays6:
    """The arrays the value kernels take: local x, y, z, triangles, neighbours, circles."""
    m = mesh
    return (m.local_x, m.local_y, m.local_z, m.triangles, m.neighbors, circumcircles(m))


def _kernel_plane(mesh: LiftedMesh) -> _Arrays5:
    """The arrays the coordinate kernels take: :func:`_kernel_mesh` without z."""
    m = mesh
    return (m.local_x, m.local_y, m.triangles, m.neighbors, circumcircles(m))


def _code(method: str) -> int:
    if method not in NATURAL_METHODS:
        raise ValueError(f"method must be one of {sorted(NATURAL_METHODS)}, got {method!r}")
    return NATURAL_METHODS[method]


def interpolate_natural(
    mesh: LiftedMesh, x: ArrayLike, y: ArrayLike, *, method: str = "natural", strict: bool = False
) -> np.ndarray:
    """Sibson (``"natural"``) or Laplace (``"laplace"``) interpolation of ``mesh`` at
    ``(x, y)`` (array-likes of one shape); z units, NaN outside the hull."""
    from tin.interpolate.linear import linear

    code = _code(method)
    q = mesh.queries(x, y, strict)
    out = np.empty(q.where.size)
    arrays, threads = _kernel_mesh(mesh), numba.get_num_threads()

    def run(lo: int, hi: int) -> None:  # in slices of about 0.1 s: Ctrl-C is answered
        # scratch per chunk is a few arrays of the mesh's size: chunks only for big calls
        chunks = max(1, min(threads, (hi - lo) // 50_000))
        part = (q.where[lo:hi], q.qx[lo:hi], q.qy[lo:hi], code, out[lo:hi], chunks)
        _natural.natural_values(*arrays, *part)

    in_slices(q.where.size, run)
    if mesh.frame.z_scale != 1.0:
        out /= mesh.frame.z_scale
    on_hull = np.flatnonzero(np.isnan(out) & (q.where >= 0))
    if on_hull.size:
        out[on_hull] = linear(mesh, q.x.ravel()[on_hull], q.y.ravel()[on_hull])
    return out.reshape(q.x.shape)


def natural_coordinates(
    mesh: LiftedMesh, x: float, y: float, *, method: str = "natural"
) -> tuple[np.ndarray, np.ndarray]:
    """The natural neighbours of the point ``(x, y)`` (vertex indices of ``mesh``, the
    rows of ``tin.vertices`` for ``tin.mesh``)
    and their coordinates, which sum to 1: Sibson's (``"natural"``, the share of the
    point's would-be Voronoi cell taken from each neighbour's) or Laplace's.

    Both are non-negative, and ``coordinates @ mesh.xy[ids]`` is ``(x, y)``
    (linear precision). A point on a vertex has that vertex alone. ``ValueError`` for a
    point outside the hull or on its boundary (where the cell is unbounded)."""
    code = _code(method)
    q = mesh.queries(np.asarray([x]), np.asarray([y]), True)
    ids, raw = _natural.coordinates(*_kernel_plane(mesh), q.where[0], q.qx[0], q.qy[0], code)
    total = float(raw.sum())
    if not (np.isfinite(total) and total > 0.0):
        raise ValueError(
            f"({x!r}, {y!r}) is on the TIN's hull boundary: its natural-neighbour cell is unbounded"
        )
    return ids, raw / total


def natural_cells(
    mesh: LiftedMesh,
    method: str,
    owner: np.ndarray,
    linear: np.ndarray,
    grid: tuple[float, float, float, float, int, int],
) -> np.ndarray:
    """Natural-neighbour values of the cells of a raster window (z units, NaN for none).

    ``owner`` and ``linear`` are the scan's triangle per cell (``>= 0`` has a value) and
    linear elevation (z units) of the window; ``grid`` is ``(left, top, xres, yres,
    row_off, col_off)`` in the mesh's local units. Cells on the hull boundary keep their
    linear value (the limit of natural-neighbour coordinates there)."""
    code = _code(method)
    out = np.full(owner.shape, np.nan)
    arrays = _kernel_mesh(mesh)
    threads, cols = numba.get_num_threads(), max(owner.shape[1], 1)
    left, top, xres, yres, row_off, col_off = grid

    def run(r0: int, r1: int) -> None:  # bands of rows of about 0.1 s: Ctrl-C is answered
        bands = max(1, min(threads, r1 - r0, (r1 - r0) * cols // 20_000))
        rows = (left, top, xres, yres, row_off + r0, col_off)
        _natural.natural_window(*arrays, owner[r0:r1], rows, code, out[r0:r1], bands)

    in_slices(owner.shape[0], run, first=max(1, 4096 // cols))
    if mesh.frame.z_scale != 1.0:
        out /= mesh.frame.z_scale
    on_hull = np.isnan(out) & (owner >= 0)
    out[on_hull] = linear[on_hull]
    return out


def support_triangles(
    mesh: LiftedMesh, owner: np.ndarray, grid: tuple[float, float, float, float, int, int]
) -> np.ndarray:
    """(m,) bool: the triangles the natural-neighbour values of the window's cells rest
    on (each cell's cavity and the triangles across its boundary; see
    :func:`tin.interpolate._natural.support_triangles`). ``owner`` and ``grid`` are as
    in :func:`natural_cells`."""
    used = np.zeros(mesh.n_triangles, dtype=bool)
    return _natural.support_triangles(*_kernel_plane(mesh), owner, grid, used)


def support_certified(
    mesh: LiftedMesh,
    owner: np.ndarray,
    grid: tuple[float, float, float, float, int, int],
    good: np.ndarray,
    hull_ok: np.ndarray,
) -> np.ndarray:
    """Per cell of the window: whether every triangle its value rests on is ``good``
    and every hull edge of its cavity is ``hull_ok`` ((m, 3), per triangle edge)."""
    rests = np.zeros(owner.shape, dtype=bool)
    _natural.support_certified(*_kernel_plane(mesh), owner, grid, good, hull_ok, rests)
    return rests

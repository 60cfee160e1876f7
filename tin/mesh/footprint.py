"""Which cells of a grid window the exact scan gives a kept triangle, without the scan.

:func:`footprint` is the mask ``owner >= 0`` of :meth:`tin.mesh.LiftedMesh.scan` (the
same cells, bit for bit) at a few ns per cell instead of the scan's 250 or so: a
method that needs only *whether* a cell is inside the TIN (``idw``) skips the scan.
The kernels, and why the mask is exact, are in :mod:`tin.mesh._footprint`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

from tin.mesh import _footprint

if TYPE_CHECKING:
    from tin.mesh.lifted import LiftedMesh
    from tin.raster.grid import Grid

__all__ = ["footprint"]


def footprint(
    mesh: LiftedMesh, grid: Grid, window: tuple[int, int, int, int], keep: np.ndarray
) -> np.ndarray:
    """``owner >= 0`` of ``mesh.scan(grid, window, keep)``, bool (rows, cols of
    ``window``): the cells whose centre a kept triangle owns. Exact (see the module
    notes); the boundary edges of ``keep``'s region are found once per call (those of
    the whole hull, for all triangles kept, once per mesh)."""
    row_off, col_off, nrows, ncols = window
    out = np.zeros((nrows, ncols), dtype=np.bool_)
    if nrows == 0 or ncols == 0 or mesh.n_triangles == 0:
        return out
    if keep.all():
        edges = mesh.cached(
            "footprint_hull_edges",
            lambda: _footprint.boundary_edges(mesh.triangles, mesh.neighbors, keep),
        )
    else:
        edges = _footprint.boundary_edges(mesh.triangles, mesh.neighbors, keep)
    left, top, xres, yres = grid.local(mesh.frame)
    nbands = max(1, min(numba.get_num_threads(), nrows))
    _footprint.footprint_window(
        mesh.local_x, mesh.local_y, mesh.triangles, mesh.neighbors, edges, left, top, xres,
        yres, row_off, col_off, out, nbands,
    )  # fmt: skip
    return out

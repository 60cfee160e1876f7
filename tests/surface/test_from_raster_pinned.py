"""TIN.from_raster(max_error=): the grid kernel's meshes pinned by hash (issue 20).

Speed work on the grid kernel (memory layout, heap, set-up) must not change any mesh:
the vertices, the triangles (in their order) and the certified error are hashed here on
small grids that exercise its paths: an exact 1 m grid (integer scan, blocks for large
triangles), a terraced one (many ties between cells), a grid whose centres are not an
exact lattice (exact-predicate scan), nodata holes, and the count limits. The hashes
were taken from the kernel before the speed work (main ab3aa2c); the meshes there are
checked against independent references in test_simplify.py and
test_from_raster_nodata.py.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from affine import Affine

import tin


def _terrain(rows: int, cols: int, seed: int) -> np.ndarray:
    """Octaves of random sines with noise: rough at every scale, as a fractal terrain."""
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:rows, 0:cols].astype(np.float64)
    z = 0.05 * r + 0.02 * c
    for k in range(6):
        f = 2.0**k / 64.0
        a, b, p = rng.uniform(0.5, 1.5, 3)
        z += 8.0 / 2.0**k * np.sin(f * a * c + 3 * p) * np.cos(f * b * r + p)
    return z + rng.normal(0, 0.05, z.shape)


def _digest(t: tin.TIN) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(t.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(t.triangles, dtype=np.int64).tobytes())
    h.update(np.float64(t.max_error).tobytes())
    h.update(t.simplification.stopped_by.encode())
    return h.hexdigest()[:16]


def _grid(data: np.ndarray, cell: float = 1.0) -> tin.Raster:
    return tin.Raster(data, Affine(cell, 0, 500000.0, 0, -cell, 4100000.0), crs="EPSG:32610")


def _cases() -> dict[str, tuple[tin.Raster, float, dict[str, int]]]:
    z = _terrain(230, 270, 0)
    holes = z.copy()
    r, c = np.mgrid[0:230, 0:270]
    holes[(r - 100) ** 2 + (c - 120) ** 2 < 300] = np.nan
    holes[:4, :] = np.nan
    holes[(r + c) < 30] = np.nan
    return {
        "exact-1": (_grid(z), 1.0, {}),
        "exact-0.25": (_grid(z), 0.25, {}),
        "terraced": (_grid(np.round(z)), 0.5, {}),
        "not-a-lattice": (_grid(z[:120, :150], 0.1), 0.25, {}),
        "nodata": (_grid(holes), 0.25, {}),
        "max-triangles": (_grid(z), 0.01, {"max_triangles": 3001}),
        "max-vertices": (_grid(z), 0.01, {"max_vertices": 1000}),
    }


PINNED = {
    "exact-1": "6450125783a65f97",
    "exact-0.25": "5d631a1680977be6",
    "terraced": "1d71079d07d2cf1c",
    "not-a-lattice": "34c8781e6bce6528",
    "nodata": "005fade7e9b7b28a",
    "max-triangles": "f9a6bda84f39f557",
    "max-vertices": "395665735eb65871",
}


@pytest.mark.parametrize("name", sorted(PINNED))
def test_grid_kernel_mesh_is_pinned(name):
    grid, max_error, limits = _cases()[name]
    t = tin.TIN.from_raster(grid, max_error, **limits)
    assert _digest(t) == PINNED[name]

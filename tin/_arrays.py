"""Large arrays from numba's allocator, for the kernels that fill them.

NumPy asks the kernel for huge pages for arrays of 4 MB and more; where the kernel then
compacts memory on the first touch (``transparent_hugepage/defrag = madvise``), the first
write to a 100 MB array cost 0.4 s in the Voronoi benchmark. numba's allocator does not
ask, so the kernels' outputs come from here (see :mod:`tin.delaunay._voronoi`).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["empty"]


@numba.njit(cache=True)
def _bytes(size):
    return np.empty(size, np.uint8)


@numba.njit(cache=True)
def _zero_bytes(size):
    return np.zeros(size, np.uint8)


def empty(
    shape: int | tuple[int, ...], dtype: type = np.float64, *, zeroed: bool = False
) -> np.ndarray:
    """A C-contiguous array from numba's allocator (see the module docstring for why)."""
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    size = int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize
    raw = (_zero_bytes if zeroed else _bytes)(max(size, 1))[:size]
    return raw.view(dtype).reshape(shape)

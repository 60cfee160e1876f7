"""Kernel: Horn's 3x3 gradient of a north-up raster.

See :func:`tin.raster.terrain.horn_gradient`, which loads it on first use.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["horn_kernel"]


@njit(cache=True)
def horn_kernel(elev: np.ndarray, xres: float, yres: float, gx: np.ndarray, gy: np.ndarray) -> None:
    rows, cols = elev.shape
    for i in range(1, rows - 1):
        for j in range(1, cols - 1):
            a, b, c = elev[i - 1, j - 1], elev[i - 1, j], elev[i - 1, j + 1]
            d, e, f = elev[i, j - 1], elev[i, j], elev[i, j + 1]
            g, h, k = elev[i + 1, j - 1], elev[i + 1, j], elev[i + 1, j + 1]
            s = a + b + c + d + e + f + g + h + k
            if math.isnan(s):  # any NaN (or +inf and -inf) in the window
                continue
            gx[i, j] = ((c + 2.0 * f + k) - (a + 2.0 * d + g)) / (8.0 * xres)
            gy[i, j] = ((a + 2.0 * b + c) - (g + 2.0 * h + k)) / (8.0 * yres)

"""Terrain derivatives from surface gradients: slope, aspect, hillshade, and Horn's method.

Conventions (the same as GDAL's ``gdaldem``)
-------------------------------------------
* A gradient is ``(gx, gy) = (dz/dx, dz/dy)`` with x pointing east and y pointing north,
  in z units per horizontal unit. XY and z must share a unit (or use ``z_factor``).
* **Slope** is the angle of steepest descent: ``atan(hypot(gx, gy))`` in degrees (0 for flat,
  towards 90 for vertical), or ``100 * hypot(gx, gy)`` in percent (100 % = 45 degrees).
* **Aspect** is the compass direction the slope *faces* (the downhill direction), in degrees
  clockwise from north in ``[0, 360)``: 0 = north, 90 = east, 180 = south, 270 = west.
  A flat surface (``gx == gy == 0`` exactly) has no aspect; it gets the ``flat`` value,
  NaN by default. ``gdaldem aspect`` writes its nodata value (-9999) there, or 0 with
  ``-zero_for_flat``; pass ``flat=-9999.0`` or ``flat=0.0`` to get the same numbers.
* **Hillshade** is ``1 + 254 * max(0, cos(angle between surface normal and sun))`` for a
  sun at ``azimuth`` (degrees clockwise from north, default 315 = north-west) and
  ``altitude`` (degrees above the horizon, default 45): the formula of
  ``gdaldem hillshade``, whose Byte output is this value rounded (0 is its nodata).
* **Horn's method** estimates the gradient of a raster from the 3x3 window around each cell,
  exactly as ``gdaldem`` does by default: a cell gets a value only when it and all eight
  neighbours are valid, so the outermost ring of the raster and the ring next to nodata
  are nodata (``gdaldem`` without ``-compute_edges``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tin.surface.options import SLOPE_UNITS

__all__ = [
    "SLOPE_UNITS",
    "aspect_from_gradient",
    "hillshade_from_gradient",
    "horn_gradient",
    "slope_from_gradient",
]


def check_units(units: str) -> None:
    if units not in SLOPE_UNITS:
        raise ValueError(f"slope units must be one of {SLOPE_UNITS}, got {units!r}")


def slope_from_gradient(gx: np.ndarray, gy: np.ndarray, units: str = "degrees") -> np.ndarray:
    """Slope from gradients: degrees (``atan(|g|)``) or percent (``100 |g|``). NaN stays NaN."""
    check_units(units)
    steepness = np.hypot(gx, gy)
    if units == "percent":
        return 100.0 * steepness
    return np.degrees(np.arctan(steepness))


def aspect_from_gradient(gx: np.ndarray, gy: np.ndarray, flat: float = np.nan) -> np.ndarray:
    """Downhill direction in degrees clockwise from north, in ``[0, 360)``.

    ``gx == gy == 0`` (flat) gives ``flat``; NaN gradients give NaN.
    """
    gx = np.asarray(gx, dtype=np.float64)
    gy = np.asarray(gy, dtype=np.float64)
    aspect = np.degrees(np.arctan2(-gx, -gy))  # atan2(east, north) of the downhill vector
    aspect = np.where(aspect < 0.0, aspect + 360.0, aspect)
    aspect = np.where(aspect >= 360.0, aspect - 360.0, aspect) + 0.0  # + 0.0 turns -0.0 into 0.0
    return np.where((gx == 0.0) & (gy == 0.0), flat, aspect)


def hillshade_from_gradient(
    gx: np.ndarray, gy: np.ndarray, azimuth: float = 315.0, altitude: float = 45.0
) -> np.ndarray:
    """Hillshade in ``[1, 255]`` (see the module notes); NaN gradients give NaN."""
    az = math.radians(azimuth)
    alt = math.radians(altitude)
    # Unit vector towards the sun (east, north, up) dotted with the normal (-gx, -gy, 1).
    sun_dot = math.sin(alt) - math.cos(alt) * (gx * math.sin(az) + gy * math.cos(az))
    cos_incidence = sun_dot / np.sqrt(1.0 + gx * gx + gy * gy)
    return 1.0 + 254.0 * np.maximum(cos_incidence, 0.0)


@njit(cache=True)
def _horn(elev: np.ndarray, xres: float, yres: float, gx: np.ndarray, gy: np.ndarray) -> None:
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


def horn_gradient(elevation: np.ndarray, xres: float, yres: float) -> tuple[np.ndarray, np.ndarray]:
    """Horn's 3x3 gradient ``(dz/dx east, dz/dy north)`` of a north-up elevation raster.

    ``elevation`` is a 2-D array with row 0 at the top (north) and NaN for nodata;
    ``xres`` and ``yres`` are the positive cell width and height. Returns two arrays of the
    same shape, NaN where the 3x3 window is incomplete (see the module notes).
    """
    elev = np.ascontiguousarray(elevation, dtype=np.float64)
    if elev.ndim != 2:
        raise ValueError(f"elevation must be a 2-D array, got shape {elev.shape}")
    if not (xres > 0 and yres > 0):
        raise ValueError(f"cell sizes must be positive, got xres={xres!r}, yres={yres!r}")
    gx = np.full(elev.shape, np.nan)
    gy = np.full(elev.shape, np.nan)
    _horn(elev, float(xres), float(yres), gx, gy)
    return gx, gy

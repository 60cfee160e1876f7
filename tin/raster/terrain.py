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
* **Horn's method** estimates the gradient of a raster from the 3x3 window around each cell
  (the compiled kernel is in ``_horn``, loaded on first use),
  exactly as ``gdaldem`` does by default: a cell gets a value only when it and all eight
  neighbours are valid, so the outermost ring of the raster and the ring next to nodata
  are nodata (``gdaldem`` without ``-compute_edges``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "HILLSHADE_ALTITUDE",
    "HILLSHADE_AZIMUTH",
    "SLOPE_UNITS",
    "check_units",
    "aspect_from_gradient",
    "hillshade_from_gradient",
    "horn_gradient",
    "slope_from_gradient",
]


SLOPE_UNITS = ("degrees", "percent")
"""Units of the slope band."""

HILLSHADE_AZIMUTH = 315.0
"""The default sun of a hillshade: azimuth in degrees clockwise from north (gdaldem's)."""

HILLSHADE_ALTITUDE = 45.0
"""The default sun of a hillshade: altitude in degrees above the horizon (gdaldem's)."""


def check_units(units: str) -> None:
    """``ValueError`` unless ``units`` is one of :data:`SLOPE_UNITS`."""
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
    gx: np.ndarray,
    gy: np.ndarray,
    azimuth: float = HILLSHADE_AZIMUTH,
    altitude: float = HILLSHADE_ALTITUDE,
) -> np.ndarray:
    """Hillshade in ``[1, 255]`` (see the module notes); NaN gradients give NaN."""
    az = math.radians(azimuth)
    alt = math.radians(altitude)
    # Unit vector towards the sun (east, north, up) dotted with the normal (-gx, -gy, 1).
    sun_dot = math.sin(alt) - math.cos(alt) * (gx * math.sin(az) + gy * math.cos(az))
    cos_incidence = sun_dot / np.sqrt(1.0 + gx * gx + gy * gy)
    return 1.0 + 254.0 * np.maximum(cos_incidence, 0.0)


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
    from tin.raster._horn import horn_kernel

    gx = np.full(elev.shape, np.nan)
    gy = np.full(elev.shape, np.nan)
    horn_kernel(elev, float(xres), float(yres), gx, gy)
    return gx, gy

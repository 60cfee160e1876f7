"""The interpolation choices and the IDW option check, importable without numba.

The pipeline's stage specs, ``tin --help`` and :class:`tin.surface.bands.RasterSpec`
read these; the kernels (:mod:`tin.interpolate.idw`, :mod:`tin.interpolate.natural`)
use the same check.
"""

from __future__ import annotations

import numpy as np

from tin._checks import real_number

__all__ = ["IDW_DEFAULTS", "INTERPOLATION_METHODS", "checked_options"]

INTERPOLATION_METHODS = ("linear", "nearest", "natural", "laplace", "idw")
"""How :meth:`tin.TIN.interpolate` and :meth:`tin.TIN.rasterize` compute z between
vertices: the facet's plane, the nearest vertex's z, Sibson's natural neighbours,
Laplace's (non-Sibsonian) natural neighbours, or inverse distance weighting."""

IDW_DEFAULTS = (2.0, None, 12)
"""``(power, radius, k)`` of ``method = "idw"``: weights 1 / d**2 over the 12 nearest
vertices, with no search radius (gdal_grid ``invdistnn:power=2:max_points=12``)."""


def checked_options(
    power: float, radius: float | None, k: int | None, min_points: int = 1
) -> tuple[float, float | None, int | None, int]:
    """``(power, radius, k, min_points)`` as :meth:`InverseDistance.__call__` takes them,
    checked (``ValueError`` naming the bad one): power >= 0, radius > 0 or None, k >= 1
    or None, 1 <= min_points (<= k)."""
    power = real_number("power", power, low=0.0)
    radius = None if radius is None else real_number("radius", radius, positive=True)
    if k is not None:
        k = _positive("k", k)
    min_points = _positive("min_points", min_points)
    if k is not None and min_points > k:
        raise ValueError(f"min_points ({min_points}) cannot exceed k ({k})")
    return power, radius, k, min_points


def _positive(name: str, value: object) -> int:
    """``value`` as an int >= 1, or ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)

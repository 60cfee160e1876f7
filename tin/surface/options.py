"""The choices the surface offers, as plain tuples: one source for the TIN, the pipeline
and the command line.

This module imports nothing, so that the pipeline's stage specs and ``tin --help`` can
list the choices without loading numba (which :mod:`tin.surface.model` needs).
"""

from __future__ import annotations

__all__ = [
    "BANDS",
    "DUPLICATE_POLICIES",
    "GRID_FIT_TOLERANCE",
    "INTERPOLATION_METHODS",
    "SLOPE_METHODS",
    "SLOPE_UNITS",
]

DUPLICATE_POLICIES = ("first", "last", "lowest", "highest", "mean")
"""Which z a vertex keeps when several input rows share its XY."""

INTERPOLATION_METHODS = ("linear", "nearest")
"""How :meth:`tin.TIN.interpolate` computes z between vertices."""

BANDS = ("elevation", "slope", "aspect", "hillshade")
"""What :meth:`tin.TIN.rasterize` can compute per cell."""

SLOPE_METHODS = ("tin", "horn")
"""Gradient of slope/aspect/hillshade: the facet under the cell, or Horn's 3x3 method."""

SLOPE_UNITS = ("degrees", "percent")
"""Units of the slope band."""

GRID_FIT_TOLERANCE = 1e-6
"""Relative slack when checking that grid bounds span a whole number of cells."""

"""The choices the surface offers, as plain tuples: one source for the TIN, the pipeline
and the command line.

This module imports nothing, so that the pipeline's stage specs and ``tin --help`` can
list the choices without loading numba (which :mod:`tin.surface.model` needs).
"""

from __future__ import annotations

__all__ = [
    "BANDS",
    "DUPLICATE_POLICIES",
    "INTERPOLATION_METHODS",
    "SLOPE_METHODS",
    "SLOPE_UNITS",
    "is_whole_cells",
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


def is_whole_cells(cells: float) -> bool:
    """Whether a span of ``cells`` cells (span / resolution) is a whole number of cells.

    The float rounding of span / resolution is ~1e-16 relative: anything beyond a
    millionth of a cell (or 1e-12 relative, for very wide grids) is a real fraction of a
    cell, never trimmed silently."""
    return abs(cells - round(cells)) <= max(1e-6, 1e-12 * abs(cells))

"""The choices the surface offers, as plain tuples: one source for the TIN, the pipeline
and the command line.

This module imports nothing, so that the pipeline's stage specs and ``tin --help`` can
list the choices without loading numba (which :mod:`tin.surface.model` needs).
"""

from __future__ import annotations

import math

__all__ = [
    "AUTO_MAX_EDGE_SPACINGS",
    "BANDS",
    "DUPLICATE_POLICIES",
    "IDW_DEFAULTS",
    "INTERPOLATION_METHODS",
    "POINT_BANDS",
    "SLOPE_METHODS",
    "SLOPE_UNITS",
    "SURFACE_BANDS",
    "auto_max_edge",
    "is_whole_cells",
]

DUPLICATE_POLICIES = ("first", "last", "lowest", "highest", "mean")
"""Which z a vertex keeps when several input rows share its XY."""

INTERPOLATION_METHODS = ("linear", "nearest", "natural", "laplace", "idw")
"""How :meth:`tin.TIN.interpolate` and :meth:`tin.TIN.rasterize` compute z between
vertices: the facet's plane, the nearest vertex's z, Sibson's natural neighbours,
Laplace's (non-Sibsonian) natural neighbours, or inverse distance weighting."""

IDW_DEFAULTS = (2.0, None, 12)
"""``(power, radius, k)`` of ``method = "idw"``: weights 1 / d**2 over the 12 nearest
vertices, with no search radius (gdal_grid ``invdistnn:power=2:max_points=12``)."""

SURFACE_BANDS = ("elevation", "slope", "aspect", "hillshade")
"""The bands :meth:`tin.TIN.rasterize` computes from the surface at each cell centre."""

POINT_BANDS = ("count", "density", "min", "max", "mean")
"""The bands :meth:`tin.TIN.rasterize` computes from the points that fall in each cell,
without interpolation (see :mod:`tin.analysis.binning`)."""

BANDS = SURFACE_BANDS + POINT_BANDS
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


AUTO_MAX_EDGE_SPACINGS = 10.0
"""``max_edge = "auto"`` is this many mean point spacings (see :func:`auto_max_edge`)."""


def auto_max_edge(points: int, area: float) -> float | None:
    """The length ``max_edge = "auto"`` stands for: :data:`AUTO_MAX_EDGE_SPACINGS` (10)
    times the mean point spacing ``sqrt(area / points)``, rounded to 3 significant digits.

    ``points`` counts the distinct XY triangulated (the TIN's vertices: a point given
    twice, say by two overlapping files, would make the spacing look 1.4 times denser)
    and ``area`` is the XY area of their convex hull (squared CRS units); the result is
    in CRS units. The mean spacing depends only on the count and the hull, so an
    in-memory run and a tiled run (which counts the distinct XY of its store) agree on
    it; the nearest-neighbour spacing would not, and it is 2 to 3 times shorter than the
    mean along LiDAR scan lines.
    None (no limit) when there is no area (fewer than 3 points, or all collinear).
    """
    if points <= 0 or not area > 0.0 or not math.isfinite(area):
        return None
    length = AUTO_MAX_EDGE_SPACINGS * math.sqrt(area / points)
    digits = 2 - math.floor(math.log10(length))
    return round(length, digits)

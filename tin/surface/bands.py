"""What a raster of a TIN is made of: the band choices and :class:`RasterSpec`.

One source for the TIN, the pipeline stages, tiled runs and the command line: each of
them builds a :class:`RasterSpec` from its options (keyword arguments, a TOML table,
flags), and the spec checks every option once, with a ``ValueError`` that names the key.

This module loads no numba (only the cheap checks of :mod:`tin._checks`,
:mod:`tin.raster.terrain` and :mod:`tin.interpolate.options`), so that the stage specs
and ``tin --help`` can list the choices quickly.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from tin._checks import real_number
from tin.interpolate.options import IDW_DEFAULTS, INTERPOLATION_METHODS, checked_options
from tin.raster import terrain
from tin.raster.terrain import HILLSHADE_ALTITUDE, HILLSHADE_AZIMUTH, SLOPE_UNITS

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
    "RasterSpec",
    "auto_max_edge",
]

DUPLICATE_POLICIES = ("first", "last", "lowest", "highest", "mean")
"""Which z a vertex keeps when several input rows share its XY."""

SURFACE_BANDS = ("elevation", "slope", "aspect", "hillshade")
"""The bands :meth:`tin.TIN.rasterize` computes from the surface at each cell centre."""

POINT_BANDS = ("count", "density", "min", "max", "mean")
"""The bands :meth:`tin.TIN.rasterize` computes from the points that fall in each cell,
without interpolation (see :mod:`tin.analysis.binning`)."""

BANDS = SURFACE_BANDS + POINT_BANDS
"""What :meth:`tin.TIN.rasterize` can compute per cell."""

SLOPE_METHODS = ("tin", "horn")
"""Gradient of slope/aspect/hillshade: the facet under the cell, or Horn's 3x3 method."""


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


def _choice(value: Any, allowed: tuple[str, ...], what: str) -> str:
    if value not in allowed:
        raise ValueError(f"{what} must be one of {allowed}, got {value!r}")
    return str(value)


@dataclass(frozen=True)
class RasterSpec:
    """One raster band of a TIN and every option that makes it, checked once.

    Attributes (the keyword arguments of :meth:`tin.TIN.rasterize` and
    :meth:`tin.TIN.write_raster`, the keys of the ``write.raster`` stage):

    band : str
        One of :data:`BANDS`: ``"elevation"``, ``"slope"``, ``"aspect"``, ``"hillshade"``
        (the surface at cell centres), or ``"count"``, ``"density"`` (per square CRS
        unit), ``"min"``, ``"max"``, ``"mean"`` of the input points in each cell,
        duplicates included (``method`` and ``max_edge`` do not apply to those).
    method : str
        One of :data:`INTERPOLATION_METHODS`: how a cell centre's elevation is
        interpolated (also what Horn's method differentiates). The cells are the linear
        TIN's: inside the hull, in triangles ``max_edge`` keeps.
    max_edge : float, "auto" or None
        Triangles with a longer XY edge (CRS units) leave their cells nodata (LAStools
        ``-kill``, PDAL ``max_triangle_edge_length``); ``"auto"`` is 10 mean point
        spacings (:func:`auto_max_edge`); None keeps every triangle.
    nodata : float
        Value of cells with no data (NaN by default).
    slope_method : {"tin", "horn"}
        Gradient of slope, aspect and hillshade: the facet under the cell centre, or
        Horn's 3x3 method on the elevation grid (gdaldem's formulas, in float64).
    units : {"degrees", "percent"}
        Units of the slope band.
    azimuth, altitude : float
        The hillshade's sun, degrees (gdaldem's 315 and 45 by default).
    z_factor : float
        Vertical exaggeration of the gradients for slope and hillshade (gdaldem ``-z``).
    idw_power, idw_radius, idw_k : float, float or None, int or None
        ``method="idw"``: weights ``1 / d**idw_power`` over the ``idw_k`` nearest vertices
        within ``idw_radius`` (CRS units; None for no limit), as gdal_grid ``invdistnn``.
    """

    band: str = "elevation"
    method: str = "linear"
    max_edge: float | str | None = None
    nodata: float = math.nan
    slope_method: str = "tin"
    units: str = "degrees"
    azimuth: float = HILLSHADE_AZIMUTH
    altitude: float = HILLSHADE_ALTITUDE
    z_factor: float = 1.0
    idw_power: float = IDW_DEFAULTS[0]
    idw_radius: float | None = IDW_DEFAULTS[1]
    idw_k: int | None = IDW_DEFAULTS[2]

    def __post_init__(self) -> None:
        power, radius, k, _ = _idw_checked(self.idw_power, self.idw_radius, self.idw_k)
        terrain.check_units(self.units)
        checked = {
            "band": _choice(self.band, BANDS, "band"),
            "method": _choice(self.method, INTERPOLATION_METHODS, "method"),
            "max_edge": _max_edge(self.max_edge),
            "nodata": real_number("nodata", self.nodata, allow_nan=True),
            "slope_method": _choice(self.slope_method, SLOPE_METHODS, "slope_method"),
            "azimuth": real_number("azimuth", self.azimuth),
            "altitude": real_number("altitude", self.altitude, low=0.0, high=90.0),
            "z_factor": real_number("z_factor", self.z_factor, positive=True),
            "idw_power": power,
            "idw_radius": radius,
            "idw_k": k,
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    @classmethod
    def of(cls, spec: RasterSpec | None = None, /, **options: Any) -> RasterSpec:
        """``spec`` (default: a default spec) with ``options`` replaced; an unknown
        option is a ``TypeError`` that suggests the nearest name."""
        unknown = sorted(set(options) - OPTION_NAMES)
        if unknown:
            from tin.suggest import did_you_mean

            raise TypeError(
                f"unknown raster option {unknown[0]!r}"
                + did_you_mean(unknown[0], sorted(OPTION_NAMES))
            )
        base = cls() if spec is None else spec
        return dataclasses.replace(base, **options) if options else base

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any]) -> RasterSpec:
        """The spec of a pipeline stage's (or the CLI's) options: the keys it knows are
        taken, the others (resolution, path, dtype, ...) ignored."""
        return cls(**{k: v for k, v in options.items() if k in OPTION_NAMES})

    # ---------------------------------------------------------------- what it implies
    @property
    def point_band(self) -> bool:
        """Whether the band counts points per cell (no surface, no triangles)."""
        return self.band in POINT_BANDS

    @property
    def horn(self) -> bool:
        """Whether cells need Horn's 3x3 window (a derived band with ``slope_method="horn"``)."""
        return self.band in ("slope", "aspect", "hillshade") and self.slope_method == "horn"

    @property
    def idw(self) -> tuple[float, float | None, int | None]:
        """``(power, radius, k)`` of IDW."""
        return self.idw_power, self.idw_radius, self.idw_k

    @property
    def unit(self) -> str | None:
        """Unit type of the band's GeoTIFF: ``"degree"`` or ``"percent"`` for slope,
        ``"degree"`` for aspect; None for elevation (the TIN does not know its z unit),
        hillshade (a 0-255 brightness) and the point bands."""
        if self.band == "slope":
            return "degree" if self.units == "degrees" else "percent"
        return "degree" if self.band == "aspect" else None

    @property
    def bytes_per_cell(self) -> int:
        """Bytes per cell a rasterization holds at its peak: the owner (int32) and
        elevation (float64) grids, and for derived bands two gradient grids and the band."""
        return 4 + 8 + 8 if self.band == "elevation" else 4 + 8 + 3 * 8 + 8

    def max_edge_length(self, auto: Callable[[], float | None]) -> float | None:
        """``max_edge`` as a length (CRS units) or None; ``"auto"`` is ``auto()``."""
        if self.max_edge == "auto":
            return auto()
        return None if self.max_edge is None else float(self.max_edge)

    def from_gradient(self, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
        """The band from per-cell gradients ``(dz/dx, dz/dy)``; NaN stays NaN."""
        zf = self.z_factor
        if self.band == "slope":
            return terrain.slope_from_gradient(gx * zf, gy * zf, self.units)
        if self.band == "aspect":
            return terrain.aspect_from_gradient(gx, gy, flat=np.nan)
        return terrain.hillshade_from_gradient(gx * zf, gy * zf, self.azimuth, self.altitude)


OPTION_NAMES = frozenset(f.name for f in dataclasses.fields(RasterSpec))
"""The names of :class:`RasterSpec`'s options."""


def _max_edge(value: Any) -> float | str | None:
    """``max_edge`` checked: None, ``"auto"`` or a positive length."""
    if value is None or (isinstance(value, str) and value == "auto"):
        return value
    return real_number("max_edge", value, positive=True)


def _idw_checked(power: Any, radius: Any, k: Any) -> tuple[float, float | None, int | None, int]:
    """The IDW options checked, with the errors naming the raster spec's keys."""
    try:
        return checked_options(power, radius, k)
    except ValueError as exc:
        message = str(exc)
        for plain in ("power", "radius", "k"):
            if message.startswith(plain + " "):
                message = "idw_" + message
                break
        raise ValueError(message) from None

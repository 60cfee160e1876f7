"""Horizontal and vertical units of point coordinates, and the XY/Z mismatch check.

Slope, aspect and hillshade are only right when XY and Z are in the same unit. Files
often do not say what Z is in; :class:`Units` records what is known and where it came
from, and :meth:`Units.mismatch` says when a ``z_factor`` is needed.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np
    import pyproj

__all__ = [
    "METERS_PER_UNIT",
    "UNIT_ABBREVIATIONS",
    "UNIT_ALIASES",
    "Units",
    "abbreviate",
    "area_unit",
    "linear_unit",
    "linear_unit_from_epsg",
    "require_projected",
    "require_projected_points",
    "units_of",
    "utm_crs_for",
]

_REL_TOL = 1e-9

# Unit names are pyproj's (EPSG's) names: "metre", "foot", "US survey foot", "degree".
METERS_PER_UNIT: dict[str, float] = {"metre": 1.0, "foot": 0.3048, "US survey foot": 1200 / 3937}
"""Metres per unit of the linear units that files name in free text (raster band units)."""

UNIT_ALIASES: dict[str, str] = {
    "m": "metre",
    "meter": "metre",
    "meters": "metre",
    "metre": "metre",
    "metres": "metre",
    "ft": "foot",
    "foot": "foot",
    "feet": "foot",
    "us-ft": "US survey foot",
    "ftus": "US survey foot",
}
"""Lower-case spellings found in files -> the pyproj name of the unit."""

UNIT_ABBREVIATIONS: dict[str, str] = {
    "metre": "m",
    "foot": "ft",
    "US survey foot": "US ft",
    "degree": "°",
}
"""pyproj unit name -> the short form used in summaries, axis labels and densities."""


def abbreviate(unit: str | None) -> str | None:
    """The short form of a pyproj unit name (``"foot"`` -> ``"ft"``); other names unchanged."""
    if unit is None:
        return None
    return UNIT_ABBREVIATIONS.get(unit, unit)


def area_unit(unit: str | None) -> str:
    """The square of a linear unit for densities (``"metre"`` -> ``"m²"``), else ``"unit²"``."""
    if unit in METERS_PER_UNIT:
        return f"{UNIT_ABBREVIATIONS[unit]}²"
    return "unit²"


def linear_unit(text: str) -> tuple[str, float] | None:
    """``(pyproj name, metres per unit)`` for a unit as files spell it (``"ft"``, ``"meters"``)."""
    name = UNIT_ALIASES.get(text.strip().lower())
    return None if name is None else (name, METERS_PER_UNIT[name])


@dataclass(frozen=True)
class Units:
    """Units of a point set.

    ``*_factor`` is metres per unit (``None`` when unknown or angular).
    ``vertical_source`` says where the vertical unit came from: ``"vertical CRS"``,
    ``"GeoTIFF keys"``, ``"raster band"``, ``"assumed same as XY"`` or ``"unknown"``.
    ``z_factor`` is the factor the reader already applied to Z.
    """

    horizontal: str | None = None
    horizontal_factor: float | None = None
    vertical: str | None = None
    vertical_factor: float | None = None
    vertical_source: str = "unknown"
    z_factor: float = 1.0
    geographic: bool = False

    def suggested_z_factor(self) -> float | None:
        """Factor that brings recorded Z units to XY units, or ``None`` if none is needed/known."""
        if self.vertical_source in ("unknown", "assumed same as XY"):
            return None
        h, v = self.horizontal_factor, self.vertical_factor
        if not h or not v or abs(v / h - 1.0) <= _REL_TOL:
            return None
        return v / h

    def mismatch(self) -> str | None:
        """A sentence explaining a unit problem for slope, or ``None`` when consistent."""
        if self.geographic:
            return (
                "XY are in degrees (geographic CRS): slope, aspect and hillshade need "
                "projected coordinates in the same unit as Z; reproject the points first"
            )
        want = self.suggested_z_factor()
        if want is None:
            return None
        if abs(self.z_factor / want - 1.0) <= 1e-6:
            return None
        return (
            f"XY are in {self.horizontal} but Z is in {self.vertical} ({self.vertical_source}); "
            f"slope would be off by a factor {want:.6g}. Set z_factor = {want:.6g} "
            f"(--z-factor {want:.6g} on the command line) to convert Z to {self.horizontal}"
        )

    def describe(self) -> str:
        """One line for humans: ``XY: foot, Z: foot (assumed same as XY)``, then the
        z factor: the one applied (and to what unit it brought Z) or, when Z and XY
        differ and none was applied, the one slope needs."""
        xy = self.horizontal or "unknown"
        z = self.vertical or "unknown"
        text = f"XY: {xy}, Z: {z}"
        if self.vertical_source not in ("unknown",):
            text += f" ({self.vertical_source})"
        want = self.suggested_z_factor()
        if self.z_factor != 1.0:
            text += f", Z multiplied by z_factor {self.z_factor:g}"
            if want is not None and abs(self.z_factor / want - 1.0) <= 1e-6:
                text += f" ({z} -> {xy})"
        elif want is not None:
            text += f", no z_factor applied (slope needs z_factor = {want:.6g})"
        return text


@cache
def linear_unit_from_epsg(code: int) -> tuple[str, float] | None:
    """``(name, metres per unit)`` for an EPSG linear unit code such as 9002 (foot)."""
    from pyproj.database import get_units_map

    for unit in get_units_map(auth_name="EPSG", category="linear").values():
        if unit.code == str(code):
            return unit.name, float(unit.conv_factor)
    return None


def _axis_unit(crs: pyproj.CRS) -> tuple[str | None, float | None]:
    axes = crs.axis_info
    if not axes:
        return None, None
    ax = axes[0]
    factor = ax.unit_conversion_factor if ax.unit_name not in ("degree", "radian", "grad") else None
    return ax.unit_name, factor


def units_of(
    crs: pyproj.CRS | None,
    *,
    vertical: tuple[str, float | None, str] | None = None,
    z_factor: float = 1.0,
) -> Units:
    """Units for a pyproj CRS (or ``None``).

    ``vertical`` is ``(name, metres per unit, source)`` when the file states the Z unit
    outside the CRS (GeoTIFF vertical keys, raster band units). Otherwise a compound CRS
    gives it, or Z is assumed to be in the XY unit.
    """
    if crs is None:
        if vertical is not None:
            return Units(
                vertical=vertical[0],
                vertical_factor=vertical[1],
                vertical_source=vertical[2],
                z_factor=z_factor,
            )
        return Units(z_factor=z_factor)
    horizontal_crs = crs
    vertical_crs = None
    if crs.is_compound:
        for sub in crs.sub_crs_list:
            if sub.is_vertical:
                vertical_crs = sub
            else:
                horizontal_crs = sub
    h_name, h_factor = _axis_unit(horizontal_crs)
    geographic = bool(horizontal_crs.is_geographic)
    if vertical_crs is not None:
        v_name, v_factor = _axis_unit(vertical_crs)
        v_source = "vertical CRS"
    elif vertical is not None:
        v_name, v_factor, v_source = vertical
    elif not geographic and h_name is not None:
        v_name, v_factor, v_source = h_name, h_factor, "assumed same as XY"
    else:
        v_name, v_factor, v_source = None, None, "unknown"
    return Units(
        horizontal=h_name,
        horizontal_factor=h_factor,
        vertical=v_name,
        vertical_factor=v_factor,
        vertical_source=v_source,
        z_factor=z_factor,
        geographic=geographic,
    )


def utm_crs_for(lon: float, lat: float) -> str | None:
    """``"EPSG:326zz"`` (north) or ``"EPSG:327zz"`` (south): the WGS 84 / UTM zone holding
    the point ``(lon, lat)`` in degrees; ``None`` when it is not a longitude and latitude."""
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        return None
    zone = min(int((lon + 180.0) // 6.0) + 1, 60)
    return f"EPSG:{(32600 if lat >= 0.0 else 32700) + zone}"


def require_projected(crs: pyproj.CRS | None, what: str, center: tuple[float, float]) -> None:
    """Raise :class:`tin.errors.UnitsError` when ``crs`` is geographic (XY in degrees).

    ``what`` names the computation (``"slope"``); ``center`` is ``(x, y)`` of the data, in
    CRS units, used to suggest the UTM zone to reproject to. Slope from degrees of XY and
    metres of Z is meaningless (a 3 degree hill reads as 89.98 degrees), so it is refused.
    """
    if crs is None:
        return
    horizontal = crs
    if crs.is_compound:
        horizontal = next((c for c in crs.sub_crs_list if not c.is_vertical), crs)
    if not horizontal.is_geographic:
        return
    from tin.errors import UnitsError

    target = utm_crs_for(*center)
    example = f'"{target}"' if target else '"EPSG:326zz" (the UTM zone of the data)'
    raise UnitsError(
        f"{what} needs projected coordinates, but the CRS {crs.name} is geographic: XY are "
        "degrees and Z is not, so every slope would read close to 90 degrees. Reproject the "
        f"points when reading them: crs_out = {example} in the read stage, --crs-out "
        f"{target or 'EPSG:326zz'} for tin dem, or read_*(..., crs_out={example})"
    )


def require_projected_points(crs: pyproj.CRS | None, band: str, xy: np.ndarray) -> None:
    """:func:`require_projected` for computing ``band`` from the points ``xy`` (n, 2):
    nothing to check for ``"elevation"`` or no points; the centre of their bounding box
    picks the UTM zone suggested."""
    if band == "elevation" or crs is None or len(xy) == 0:
        return
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    require_projected(crs, band, (float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2))

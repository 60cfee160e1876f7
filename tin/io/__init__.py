"""Readers and writers of points: LAS/LAZ, text XYZ/CSV, GeoTIFF DEMs and NumPy arrays;
readers of lines and polygons (breaklines, boundaries, lakes: :mod:`tin.io.vectors`).

Every reader returns a :class:`PointCloud` (``xyz`` float64 array, ``crs``, ``units``,
``stats``) and raises :class:`ReadError` with the file name and the problem::

    >>> from tin import io
    >>> cloud = io.read_las("data_samples/autzen_trim.laz")          # ground by default
    >>> cloud = io.read_text("points.csv", columns={"z": "elev"})
    >>> cloud = io.read_raster_points("dem.tif")                      # cell centres
    >>> cloud = io.from_array(xyz, crs="EPSG:2994")
    >>> cloud = io.read("anything.laz")                               # by file suffix
    >>> lines = io.read_lines("breaklines.gpkg", crs=cloud.crs)       # Polyline list
    >>> lakes = io.read_polygons("lakes.shp", crs=cloud.crs)          # Polygon list

Readers announce data problems (no CRS, default classes, XY/Z unit mismatch) as
:class:`TinWarning` warnings.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from tin.crs import as_crs
from tin.errors import ReadError, TinWarning
from tin.io.las import (
    GROUND_CLASS,
    LAS_SUFFIXES,
    NOISE_CLASSES,
    LasInfo,
    las_info,
    read_las,
    write_las,
)
from tin.io.points import PointCloud, ReadStats, SourceGrid, from_array
from tin.io.raster_points import RASTER_SUFFIXES, read_raster_points
from tin.io.text import TEXT_SUFFIXES, TextFormat, detect_format, read_text
from tin.io.vectors import (
    VECTOR_SUFFIXES,
    Polygon,
    Polyline,
    VectorLayer,
    read_lines,
    read_polygons,
    vector_layers,
)
from tin.units import Units, units_of

__all__ = [
    "GROUND_CLASS",
    "NOISE_CLASSES",
    "LasInfo",
    "PointCloud",
    "Polygon",
    "Polyline",
    "ReadError",
    "ReadStats",
    "SourceGrid",
    "TextFormat",
    "TinWarning",
    "Units",
    "VECTOR_SUFFIXES",
    "VectorLayer",
    "as_crs",
    "detect_format",
    "format_of",
    "from_array",
    "las_info",
    "read",
    "read_las",
    "read_lines",
    "read_polygons",
    "read_raster_points",
    "read_text",
    "units_of",
    "vector_layers",
    "write_las",
]

SUFFIXES = {"las": LAS_SUFFIXES, "text": TEXT_SUFFIXES, "raster": RASTER_SUFFIXES}


def format_of(path: str | os.PathLike[str]) -> str | None:
    """``"las"``, ``"text"`` or ``"raster"`` from the file suffix, or ``None``."""
    suffix = Path(path).suffix.lower()
    for name, suffixes in SUFFIXES.items():
        if suffix in suffixes:
            return name
    return None


def read(path: str | os.PathLike[str], **options: Any) -> PointCloud:
    """Read ``path`` with the reader its suffix calls for; ``options`` go to that reader."""
    kind = format_of(path)
    if kind == "las":
        return read_las(path, **options)
    if kind == "text":
        return read_text(path, **options)
    if kind == "raster":
        return read_raster_points(path, **options)
    if os.path.isdir(path):  # its "suffix" says nothing: say what it is
        raise ReadError(
            path,
            "is a folder, not a file; tin.read reads one file (a folder of LAS/LAZ tiles "
            "is read by a read.las stage or tin dem FOLDER)",
        )
    known = ", ".join(s for group in SUFFIXES.values() for s in group)
    raise ReadError(path, f"unknown file type {Path(path).suffix!r} (known: {known})")

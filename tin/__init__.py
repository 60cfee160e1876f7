"""tin: exact, fast terrain modelling from elevation points.

    >>> import tin
    >>> tri = tin.triangulate(xy)                       # exact Delaunay triangulation
    >>> surface = tin.TIN.from_points(xyz, crs="EPSG:2994")
    >>> surface.rasterize(5.0, band="slope").to_geotiff("slope.tif")

The package, layer by layer (``docs/architecture.md`` says more): :mod:`tin.predicates`
(exact orientation and in-circle tests) -> :mod:`tin.delaunay` (the triangulation) ->
:mod:`tin.surface` (the TIN: z, slope, interpolation, rasterizing, meshes) ->
:mod:`tin.raster` (rasters and GeoTIFF); beside them :mod:`tin.io` (readers),
:mod:`tin.filters`, :mod:`tin.pipeline` and :mod:`tin.cli`. Every exception derives from
:class:`TinError`. Heavy optional parts (laspy, rasterio, open3d) are imported only when
used.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from tin._version import __version__
from tin.errors import (
    ConfigError,
    DegenerateInputError,
    PipelineError,
    ReadError,
    TinError,
    TinWarning,
    UnitsError,
)

if TYPE_CHECKING:
    from tin import filters, ground, io
    from tin.crs import as_crs
    from tin.delaunay import Triangulation, triangulate
    from tin.ground import classify_ground
    from tin.io import PointCloud, from_array, read, read_las, read_raster_points, read_text
    from tin.pipeline import load_pipeline, run_pipeline
    from tin.raster import BoundingBox, Raster
    from tin.surface import TIN

# Loaded on first use (PEP 562), so that ``tin --help`` and ``tin stages`` start without
# numba, numpy and pyproj: name -> the module that defines it.
_LAZY = {
    "filters": "tin.filters",
    "ground": "tin.ground",
    "classify_ground": "tin.ground",
    "io": "tin.io",
    "as_crs": "tin.crs",
    "Triangulation": "tin.delaunay",
    "triangulate": "tin.delaunay",
    "PointCloud": "tin.io",
    "from_array": "tin.io",
    "read": "tin.io",
    "read_las": "tin.io",
    "read_raster_points": "tin.io",
    "read_text": "tin.io",
    "load_pipeline": "tin.pipeline",
    "run_pipeline": "tin.pipeline",
    "BoundingBox": "tin.raster",
    "Raster": "tin.raster",
    "TIN": "tin.surface",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'tin' has no attribute {name!r}")
    value = (
        import_module(module) if module == f"tin.{name}" else getattr(import_module(module), name)
    )
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "TIN",
    "BoundingBox",
    "ConfigError",
    "DegenerateInputError",
    "PipelineError",
    "PointCloud",
    "Raster",
    "ReadError",
    "TinError",
    "TinWarning",
    "Triangulation",
    "UnitsError",
    "__version__",
    "as_crs",
    "classify_ground",
    "filters",
    "from_array",
    "ground",
    "io",
    "load_pipeline",
    "read",
    "read_las",
    "read_raster_points",
    "read_text",
    "run_pipeline",
    "triangulate",
]

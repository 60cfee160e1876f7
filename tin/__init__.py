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

from tin import filters, io
from tin._version import __version__
from tin.crs import as_crs
from tin.delaunay import Triangulation, triangulate
from tin.errors import (
    ConfigError,
    DegenerateInputError,
    PipelineError,
    ReadError,
    TinError,
    TinWarning,
)
from tin.io import PointCloud, from_array, read, read_las, read_raster_points, read_text
from tin.pipeline import load_pipeline, run_pipeline
from tin.raster import Bounds, Raster
from tin.surface import TIN

__all__ = [
    "TIN",
    "Bounds",
    "ConfigError",
    "DegenerateInputError",
    "PipelineError",
    "PointCloud",
    "Raster",
    "ReadError",
    "TinError",
    "TinWarning",
    "Triangulation",
    "__version__",
    "as_crs",
    "filters",
    "from_array",
    "io",
    "load_pipeline",
    "read",
    "read_las",
    "read_raster_points",
    "read_text",
    "run_pipeline",
    "triangulate",
]

"""tin: exact, fast terrain modelling from elevation points.

    >>> import tin
    >>> tri = tin.triangulate(xy)                       # exact Delaunay triangulation
    >>> surface = tin.TIN.from_points(xyz, crs="EPSG:2994")
    >>> surface.rasterize(5.0, band="slope").to_geotiff("slope.tif")

Heavy optional parts (laspy, rasterio, open3d) are imported only when used.
"""
from tin import filters, io
from tin.errors import DegenerateInputError
from tin.io import (PointCloud, ReadError, TinWarning, from_array, read, read_las,
                    read_raster_points, read_text)
from tin.pipeline import ConfigError, PipelineError, load_pipeline, run_pipeline
from tin.raster import Raster
from tin.tin import TIN
from tin.triangulation import Triangulation, triangulate

__version__ = "0.1.0"

__all__ = [
    "ConfigError", "DegenerateInputError", "PipelineError", "PointCloud", "Raster",
    "ReadError", "TIN", "TinWarning", "Triangulation", "filters", "from_array", "io",
    "load_pipeline", "read", "read_las", "read_raster_points", "read_text", "run_pipeline",
    "triangulate", "__version__",
]

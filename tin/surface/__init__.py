"""The terrain model: a :class:`TIN` facade over a lifted Delaunay mesh.

* :mod:`tin.surface.model` — the :class:`TIN` class (z per vertex, duplicate policies,
  slope/aspect/normals, interpolation, rasterizing, export), delegating to the packages
  below it;
* :mod:`tin.surface.bands` — the band choices and :class:`~tin.surface.bands.RasterSpec`,
  one checked set of raster options for the TIN, the pipeline, tiled runs and the CLI
  (no numba);
* :mod:`tin.surface.cells` — the cells of one band on a window of a grid (the scan, the
  interpolation method, the derived bands, the point bands);
* :mod:`tin.surface.duplicates` — the z of merged XY duplicates;
* :mod:`tin.surface.constraints` — breaklines, boundary, holes and lakes of
  :meth:`TIN.from_points` (the constrained TIN);
* :mod:`tin.surface.export` — PLY/OBJ/trimesh export.

The names below load :mod:`tin.surface.model` (and so numba) on first use, so that
``tin.surface.bands`` stays cheap to import.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tin.surface.bands import RasterSpec
    from tin.surface.duplicates import resolve_duplicates
    from tin.surface.model import TIN, Area

__all__ = ["TIN", "Area", "RasterSpec", "resolve_duplicates"]

_HOME = {
    "TIN": "tin.surface.model",
    "Area": "tin.surface.model",
    "RasterSpec": "tin.surface.bands",
    "resolve_duplicates": "tin.surface.duplicates",
}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        from importlib import import_module

        return getattr(import_module(_HOME[name]), name)
    raise AttributeError(f"module 'tin.surface' has no attribute {name!r}")

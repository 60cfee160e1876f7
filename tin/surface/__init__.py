"""The 2.5D surface: a :class:`TIN` over a Delaunay triangulation, lifted by z.

* :mod:`tin.surface.model` — the :class:`TIN` class (z per vertex, duplicate policies,
  slope/aspect/normals, interpolation, rasterizing, export);
* :mod:`tin.surface.options` — the choices (bands, duplicate policies, slope methods and
  units) as plain tuples, importable without numba;
* :mod:`tin.surface.gradients` — the one plane-gradient formula every part shares;
* :mod:`tin.raster.terrain` — slope, aspect, hillshade and Horn's gradient (gdaldem
  conventions);
* :mod:`tin.surface.mesh` — PLY/OBJ/trimesh export;
* ``_interpolate``, ``_scan``, ``_numbering`` — the compiled kernels behind them.

The names below load :mod:`tin.surface.model` (and so numba) on first use, so that
``tin.surface.options`` stays cheap to import.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tin.surface.model import TIN, Area, resolve_duplicates

__all__ = ["TIN", "Area", "resolve_duplicates"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from tin.surface import model

        return getattr(model, name)
    raise AttributeError(f"module 'tin.surface' has no attribute {name!r}")

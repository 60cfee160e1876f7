"""Small previews for notebooks: the PNG of ``Raster._repr_png_`` and ``TIN._repr_png_``.

matplotlib is imported only when a preview is drawn (through its object API and the Agg
canvas, never ``pyplot``, so no GUI backend and no global figure state are touched).
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from tin.raster import Raster

__all__ = ["PREVIEW_PIXELS", "raster_png", "shade"]

PREVIEW_PIXELS = 320
"""Longest side of a preview, in cells (larger rasters are sampled with a stride)."""


def shade(elevation: np.ndarray, xres: float, yres: float) -> np.ndarray:
    """Hillshade in ``[1, 255]`` (NaN where unknown) of a north-up elevation grid, from
    central differences (``numpy.gradient``; no compiled kernel), sun at 315/45 degrees."""
    from tin.surface.terrain import hillshade_from_gradient

    if min(elevation.shape) < 2:
        return np.full(elevation.shape, np.nan)
    d_row, d_col = np.gradient(elevation, yres, xres)
    return hillshade_from_gradient(d_col, -d_row)  # rows run south: dz/dy north = -dz/drow


def raster_png(raster: Raster) -> bytes:
    """A PNG of at most :data:`PREVIEW_PIXELS` cells a side: an elevation band as a
    hillshade tinted by elevation, other bands in a colour map with a colour bar."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows, cols = raster.shape
    step = max(1, -(-max(rows, cols) // PREVIEW_PIXELS))
    values = np.where(raster.valid, raster.data, np.nan)[::step, ::step]
    xres, yres = raster.res
    b = raster.bounds
    extent = (b.left, b.right, b.bottom, b.top)
    figure = Figure(figsize=(4.0, 4.0 * min(2.0, max(0.5, rows / max(cols, 1)))), dpi=80)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    if raster.band == "elevation":
        axes.imshow(shade(values, xres * step, yres * step), cmap="gray", extent=extent)
        image = axes.imshow(values, cmap="terrain", alpha=0.45, extent=extent)
    else:
        image = axes.imshow(values, cmap="viridis", extent=extent)
    label = raster.band + (f" ({raster.units})" if raster.units else "")
    figure.colorbar(image, ax=axes, shrink=0.8, label=label)
    axes.set_title(f"{raster.band} {cols} x {rows}", fontsize=9)
    axes.tick_params(labelsize=7)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", bbox_inches="tight")
    return buffer.getvalue()

"""The two pictures tin draws: notebook previews and the pipeline's quicklook PNG.

* :func:`raster_png` — the PNG of ``Raster._repr_png_`` and ``TIN._repr_png_``;
* :func:`render_quicklook` — the ``write.quicklook`` stage: a hillshade tinted by slope.

matplotlib is imported only when a picture is drawn (through its object API and the Agg
canvas, never ``pyplot``, so no GUI backend and no global figure state are touched).
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tin.units import abbreviate

if TYPE_CHECKING:
    from tin.raster import Raster

__all__ = ["PREVIEW_PIXELS", "raster_png", "render_quicklook", "shade"]

PREVIEW_PIXELS = 320
"""Longest side of a preview, in cells (larger rasters are sampled with a stride)."""


def shade(elevation: np.ndarray, xres: float, yres: float) -> np.ndarray:
    """Hillshade in ``[1, 255]`` (NaN where unknown) of a north-up elevation grid, from
    central differences (``numpy.gradient``; no compiled kernel), sun at 315/45 degrees."""
    from tin.raster.terrain import hillshade_from_gradient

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


def render_quicklook(
    hillshade: Raster,
    slope: Raster,
    path: str | os.PathLike[str],
    *,
    title: str | None = None,
    slope_max: float | None = None,
    cmap: str = "magma_r",
    dpi: int = 150,
    unit: str | None = None,
    crs_name: str | None = None,
) -> Path:
    """Write a PNG of ``hillshade`` (values 1-255) shaded with ``slope`` (degrees) colours.

    Both are :class:`tin.Raster` objects on the same grid. The colour scale runs from 0 to
    ``slope_max`` (default: the 98th percentile of slope). Cells without data are
    transparent. ``unit`` (such as ``"foot"``) labels the axes; ``crs_name`` is shown
    top right.
    """
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    if hillshade.shape != slope.shape:
        raise ValueError(f"hillshade {hillshade.shape} and slope {slope.shape} grids differ")
    valid = hillshade.valid & slope.valid
    shade = np.where(valid, hillshade.data, np.nan) / 255.0
    steep = np.where(valid, slope.data, np.nan)
    if slope_max is None:
        slope_max = float(np.nanpercentile(steep, 98)) if valid.any() else 1.0
        slope_max = slope_max if slope_max > 0 else 1.0
    norm = Normalize(vmin=0.0, vmax=slope_max, clip=True)
    colormap = colormaps[cmap]
    rgb = colormap(norm(np.nan_to_num(steep)))[..., :3]
    rgb *= (0.25 + 0.75 * np.nan_to_num(shade))[..., None]  # darken by the hillshade
    image = np.dstack([rgb, valid.astype(float)])

    rows, cols = hillshade.shape
    aspect = rows / cols if cols else 1.0
    width = 8.0
    height = float(np.clip(width * aspect * 0.85 + 1.2, 3.0, 14.0))
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    left, bottom, right, top = hillshade.bounds
    ax.imshow(image, extent=(left, right, bottom, top), interpolation="nearest", origin="upper")
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    label = abbreviate(unit)
    ax.set_xlabel(f"x ({label})" if label else "x")
    ax.set_ylabel(f"y ({label})" if label else "y")
    if title:
        ax.set_title(title, loc="left")
    if crs_name:
        ax.set_title(crs_name, loc="right", fontsize="small", color="0.35")
    bar = fig.colorbar(ScalarMappable(norm=norm, cmap=colormap), ax=ax, shrink=0.8, extend="max")
    bar.set_label("slope (degrees)")
    path = Path(path)
    fig.savefig(path, dpi=dpi, format="png")
    return path

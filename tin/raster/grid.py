"""Grids and windows: where the cells of a raster are, as rasterio's ``windows`` module.

Conventions
-----------
* A :class:`Grid` is north-up: ``bounds`` are its outer edges ``(left, bottom, right,
  top)`` in CRS units, cells are ``xres`` by ``yres`` (positive), rows run from the top.
  The centre of cell ``(i, j)`` is ``(left + (j + 0.5) * xres, top - (i + 0.5) * yres)``.
* A :class:`Window` is ``(row_off, col_off, rows, cols)`` of a grid (a tuple, so it
  unpacks as one); note the order, rows first, unlike rasterio's ``Window(col_off,
  row_off, width, height)``.
* Each side of a grid is a whole number of cells (:func:`is_whole_cells`), checked once
  when the grid is made: code that receives a :class:`Grid` never checks it again.

The size checks live here too: :meth:`Grid.check_memory` (a grid held in memory) and
:meth:`Grid.blocks` (a grid written in blocks of rows within a memory budget).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np

from tin._checks import available_memory, format_bytes, real_number
from tin.raster.raster import BoundingBox

if TYPE_CHECKING:
    from affine import Affine

__all__ = [
    "GEOTIFF_MAX_SIDE",
    "MAX_CELLS",
    "Grid",
    "Window",
    "is_whole_cells",
    "resolution_pair",
]

MAX_CELLS = 2_000_000_000
"""Most cells of a grid held in memory: an int32 triangle per cell plus a float64 value
is already about 24 GB."""

GEOTIFF_MAX_SIDE = 2**31 - 1
"""Most rows or columns of a GeoTIFF (GDAL counts them in C ints)."""


def is_whole_cells(cells: float) -> bool:
    """Whether a span of ``cells`` cells (span / resolution) is a whole number of cells.

    The float rounding of span / resolution is ~1e-16 relative: anything beyond a
    millionth of a cell (or 1e-12 relative, for very wide grids) is a real fraction of a
    cell, never trimmed silently."""
    return abs(cells - round(cells)) <= max(1e-6, 1e-12 * abs(cells))


class Window(NamedTuple):
    """Cells ``[row_off, row_off + rows) x [col_off, col_off + cols)`` of a grid."""

    row_off: int
    col_off: int
    rows: int
    cols: int


class _Frame(Protocol):
    """What :meth:`Grid.local` needs of a frame (see :class:`tin.mesh.LocalFrame`)."""

    @property
    def origin_x(self) -> float: ...
    @property
    def origin_y(self) -> float: ...
    @property
    def xy_scale(self) -> float: ...


@dataclass(frozen=True)
class Grid:
    """A north-up grid of ``rows`` x ``cols`` cells of ``xres`` by ``yres`` CRS units
    whose outer edges are ``bounds``. Make one with :meth:`checked` or :meth:`covering`."""

    bounds: BoundingBox
    xres: float
    yres: float

    # ---------------------------------------------------------------- making one
    @classmethod
    def checked(cls, bounds: Any, xres: float, yres: float) -> Grid:
        """The grid of ``bounds`` (left, bottom, right, top): four finite numbers with
        ``left < right`` and ``bottom < top``, each side a whole number of cells
        (``ValueError`` naming the problem otherwise)."""
        try:
            left, bottom, right, top = (real_number("bounds", v) for v in bounds)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"bounds must be (left, bottom, right, top), four finite numbers; got "
                f"{bounds!r}" + (f" ({exc})" if "bounds" in str(exc) else "")
            ) from None
        if not (left < right and bottom < top):
            raise ValueError(f"bounds must have left < right and bottom < top, got {bounds!r}")
        for name, span, res in (("width", right - left, xres), ("height", top - bottom, yres)):
            cells = span / res
            if not is_whole_cells(cells):
                raise ValueError(
                    f"bounds {name} {span!r} is not a whole number of cells of "
                    f"size {res!r} ({cells:.6f} cells)"
                )
        return cls(BoundingBox(left, bottom, right, top), xres, yres)

    @classmethod
    def covering(cls, xy: np.ndarray, xres: float, yres: float) -> Grid:
        """The grid over the bounding box of the points ``xy`` (n, 2), its edges pushed
        out to multiples of the cell size: what ``rasterize`` uses without ``bounds``."""
        lo = xy.min(axis=0)
        hi = xy.max(axis=0)
        return cls(
            BoundingBox(
                float(np.floor(lo[0] / xres) * xres),
                float(np.floor(lo[1] / yres) * yres),
                float(np.ceil(hi[0] / xres) * xres),
                float(np.ceil(hi[1] / yres) * yres),
            ),
            xres,
            yres,
        )

    @classmethod
    def of(cls, bounds: Any, xy: np.ndarray, xres: float, yres: float) -> Grid:
        """:meth:`checked` of ``bounds``, or :meth:`covering` the points when it is None."""
        return cls.covering(xy, xres, yres) if bounds is None else cls.checked(bounds, xres, yres)

    # ---------------------------------------------------------------- its shape
    @property
    def rows_f(self) -> float:
        """Rows as a float (a huge grid must not become a 600-digit integer)."""
        return float(self.bounds.top - self.bounds.bottom) / self.yres

    @property
    def cols_f(self) -> float:
        return float(self.bounds.right - self.bounds.left) / self.xres

    @property
    def rows(self) -> int:
        return int(round(self.rows_f))

    @property
    def cols(self) -> int:
        return int(round(self.cols_f))

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return self.rows, self.cols

    @property
    def cells(self) -> float:
        """Number of cells, as a float."""
        return self.rows_f * self.cols_f

    @property
    def transform(self) -> Affine:
        """The affine transform of cell corners, ``Affine(xres, 0, left, 0, -yres, top)``."""
        from affine import Affine

        return Affine(self.xres, 0.0, self.bounds.left, 0.0, -self.yres, self.bounds.top)

    @property
    def full(self) -> Window:
        """The window of every cell."""
        return Window(0, 0, self.rows, self.cols)

    # ---------------------------------------------------------------- windows
    def bounds_of(self, window: tuple[int, int, int, int]) -> BoundingBox:
        """The rectangle (CRS units) covered by the cells of ``window``."""
        r0, c0, rows, cols = window
        b = self.bounds
        return BoundingBox(
            b.left + c0 * self.xres,
            b.top - (r0 + rows) * self.yres,
            b.left + (c0 + cols) * self.xres,
            b.top - r0 * self.yres,
        )

    def ring(self, window: tuple[int, int, int, int]) -> Window:
        """``window`` and a ring of one cell around it, clipped to the grid: the cells
        Horn's 3x3 method reads for the cells of ``window``."""
        r0, c0 = max(window[0] - 1, 0), max(window[1] - 1, 0)
        r1 = min(window[0] + window[2] + 1, self.rows)
        c1 = min(window[1] + window[3] + 1, self.cols)
        return Window(r0, c0, r1 - r0, c1 - c0)

    def local(self, frame: _Frame) -> tuple[float, float, float, float]:
        """``(left, top, xres, yres)`` in the local coordinates of ``frame``."""
        s = frame.xy_scale
        return (
            (self.bounds.left - frame.origin_x) * s,
            (self.bounds.top - frame.origin_y) * s,
            self.xres * s,
            self.yres * s,
        )

    def cell_centers(
        self, window: tuple[int, int, int, int] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """x of each column and y of each row of ``window`` (all cells by default)."""
        r0, c0, rows, cols = self.full if window is None else window
        x = self.bounds.left + (np.arange(c0, c0 + cols) + 0.5) * self.xres
        y = self.bounds.top - (np.arange(r0, r0 + rows) + 0.5) * self.yres
        return x, y

    # ---------------------------------------------------------------- sizes
    def check_memory(self, bytes_per_cell: int, *, hint: str = "") -> tuple[int, int]:
        """``(rows, cols)``, after checking that the grid fits in :data:`MAX_CELLS` and,
        at ``bytes_per_cell``, in the memory available now. The ``ValueError`` gives
        cells, bytes and the finest resolution that would fit, then ``hint``."""
        rows_f, cols_f, cells = self.rows_f, self.cols_f, self.cells
        available = available_memory()
        fit = MAX_CELLS if available is None else min(MAX_CELLS, available // bytes_per_cell)
        if cells > fit:
            finest = (
                max(self.xres, self.yres) * math.sqrt(rows_f) * math.sqrt(cols_f / max(fit, 1))
            ) * 1.001
            why = (
                f"limit {MAX_CELLS:.3g} cells"
                if fit == MAX_CELLS
                else f"{format_bytes(available or 0)} of memory available"
            )
            size = (
                f"{cells:.3g} cells, {format_bytes(cells * bytes_per_cell)}"
                if math.isfinite(cells * bytes_per_cell)
                else "more than 1e308 cells"
            )
            raise ValueError(
                f"a {rows_f:.6g} x {cols_f:.6g} grid ({size}) is too large to rasterize "
                f"({why}); use a resolution of {finest:.4g} or coarser, or smaller bounds"
                + (f"; {hint}" if hint else "")
            )
        return self.rows, self.cols

    def check_geotiff(self) -> tuple[int, int]:
        """``(rows, cols)``, after checking that a GeoTIFF can hold that many."""
        if max(self.rows_f, self.cols_f) > GEOTIFF_MAX_SIDE:
            raise ValueError(
                f"a {self.rows_f:.6g} x {self.cols_f:.6g} grid is too large for a GeoTIFF "
                f"(at most {GEOTIFF_MAX_SIDE:,} rows and columns); use a coarser resolution"
            )
        return self.rows, self.cols

    def blocks(self, bytes_per_cell: int, budget: int) -> Iterator[Window]:
        """Windows that cover the grid once, in row-major order: full-width blocks of
        rows of at most ``budget`` bytes at ``bytes_per_cell`` (split into columns only
        when one row is over the budget)."""
        nrows, ncols = self.shape
        cells = max(1, budget // bytes_per_cell)
        block_cols = max(1, min(ncols, cells))
        block_rows = max(1, min(nrows, cells // block_cols))
        for row in range(0, nrows, block_rows):
            for col in range(0, ncols, block_cols):
                yield Window(row, col, min(block_rows, nrows - row), min(block_cols, ncols - col))


def resolution_pair(resolution: Any) -> tuple[float, float]:
    """``(xres, yres)`` from a number or a pair, both positive and finite (CRS units)."""
    try:
        res = np.atleast_1d(np.asarray(resolution, dtype=np.float64))
    except (TypeError, ValueError):
        res = None
    if res is not None and res.shape == (1,):
        res = np.repeat(res, 2)
    if res is None or res.shape != (2,) or not (np.isfinite(res).all() and (res > 0).all()):
        raise ValueError(
            f"resolution must be a positive number or (xres, yres), got {resolution!r}"
        )
    if isinstance(resolution, str | bytes):
        raise ValueError(f"resolution must be a number, got {resolution!r} (str)")
    return float(res[0]), float(res[1])

"""The tile grid of a run: tiles of whole output cells, from the grid's top-left corner.

Windows are ``(row_off, col_off, rows, cols)`` of the output grid, rows from the top, as
rasterio's windows; a tile's core is the rectangle of its cells (CRS units), and its key
``r{i}c{j}`` names its row and column in the tile grid.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from tin._checks import real_number
from tin.mesh.frame import LocalFrame
from tin.raster.grid import Grid, Window, is_whole_cells
from tin.raster.raster import BoundingBox

__all__ = ["TileGrid", "Window"]


@dataclass(frozen=True)
class TileGrid:
    """The output grid ``grid`` (CRS units, cells ``xres`` by ``yres``) cut into tiles of
    ``tile_rows`` by ``tile_cols`` cells; the last row and column of tiles may be smaller."""

    grid: BoundingBox
    xres: float
    yres: float
    tile_rows: int
    tile_cols: int

    @classmethod
    def checked(cls, grid: BoundingBox, xres: float, yres: float, tile_size: Any) -> TileGrid:
        """The tile grid for a ``tile_size`` in CRS units, a whole number of cells along
        x and y (ValueError otherwise)."""
        size = real_number("tile_size", tile_size, positive=True)
        cells = []
        for res, axis in ((yres, "y"), (xres, "x")):
            k = size / res
            if not is_whole_cells(k) or round(k) < 1:
                raise ValueError(
                    f"tile_size {size!r} is not a whole number of cells of size {res!r} "
                    f"along {axis} ({k:.6f} cells)"
                )
            cells.append(int(round(k)))
        return cls(grid, xres, yres, cells[0], cells[1])

    @property
    def output(self) -> Grid:
        """The output grid the tiles cut."""
        return Grid(self.grid, self.xres, self.yres)

    @property
    def nrows(self) -> int:
        """Rows of cells of the output grid."""
        return int(round((self.grid.top - self.grid.bottom) / self.yres))

    @property
    def ncols(self) -> int:
        """Columns of cells of the output grid."""
        return int(round((self.grid.right - self.grid.left) / self.xres))

    @property
    def shape(self) -> tuple[int, int]:
        """``(tile rows, tile columns)``: how many tiles along each axis."""
        return (-(-self.nrows // self.tile_rows), -(-self.ncols // self.tile_cols))

    def windows(self) -> Iterator[tuple[str, Window]]:
        """``(key, core window)`` of every tile, row by row from the top left."""
        for i, r0 in enumerate(range(0, self.nrows, self.tile_rows)):
            for j, c0 in enumerate(range(0, self.ncols, self.tile_cols)):
                rows, cols = (
                    min(self.tile_rows, self.nrows - r0),
                    min(self.tile_cols, self.ncols - c0),
                )
                yield f"r{i}c{j}", Window(r0, c0, rows, cols)

    def bounds_of(self, window: tuple[int, int, int, int]) -> BoundingBox:
        """The rectangle (CRS units) covered by the cells of ``window``."""
        return self.output.bounds_of(window)

    def ring(self, window: tuple[int, int, int, int]) -> Window:
        """``window`` and a ring of one cell around it, clipped to the grid."""
        return self.output.ring(window)

    def local(self, frame: LocalFrame) -> tuple[float, float, float, float]:
        """``(left, top, xres, yres)`` of the grid in the local coordinates of ``frame``."""
        return self.output.local(frame)

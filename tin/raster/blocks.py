"""Reading one raster band window by window, with memory bounded by the window size.

A 60000 x 60000 float32 GeoTIFF is 13.4 GiB in memory, even when it is a 100 kB file
with a single block of data. :func:`band_blocks` walks the band in windows aligned to
its blocks (a few million cells each) and skips, without reading them, the windows
whose blocks were never written (sparse GeoTIFF blocks, which GDAL would fill with the
nodata value).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["BandBlock", "band_blocks", "MAX_WINDOW_CELLS"]

MAX_WINDOW_CELLS = 4_000_000  # cells per window read: 16 MB of float32, 32 MB as float64


@dataclass(frozen=True)
class BandBlock:
    """One window of a band: its first row and column, and (unless the window holds no
    data at all) the values as float64 and which of them are valid (not nodata, not
    masked, finite). ``values`` and ``valid`` are ``None`` for an unwritten window."""

    row0: int
    col0: int
    rows: int
    cols: int
    values: np.ndarray | None
    valid: np.ndarray | None

    @property
    def cells(self) -> int:
        return self.rows * self.cols

    @property
    def n_valid(self) -> int:
        return 0 if self.valid is None else int(np.count_nonzero(self.valid))


def band_blocks(
    src: Any, band_index: int, *, max_cells: int = MAX_WINDOW_CELLS
) -> Iterator[BandBlock]:
    """Every window of band ``band_index`` (1-based) of the open rasterio dataset ``src``,
    in row-major order; together they cover the band exactly once."""
    from rasterio.windows import Window

    height, width = src.height, src.width
    block_rows, block_cols = src.block_shapes[band_index - 1]
    block_rows, block_cols = max(1, min(block_rows, height)), max(1, min(block_cols, width))
    if block_rows * width <= max_cells:  # whole rows of blocks per window
        step_rows = max(block_rows, (max_cells // width) // block_rows * block_rows)
        step_cols = width
    else:
        step_rows = block_rows
        step_cols = max(block_cols, (max_cells // block_rows) // block_cols * block_cols)
    unwritten = _unwritten_test(src, band_index, block_rows, block_cols)
    for row0 in range(0, height, step_rows):
        rows = min(step_rows, height - row0)
        for col0 in range(0, width, step_cols):
            cols = min(step_cols, width - col0)
            if unwritten is not None and unwritten(row0, col0, rows, cols):
                yield BandBlock(row0, col0, rows, cols, None, None)
                continue
            data = src.read(band_index, window=Window(col0, row0, cols, rows), masked=True)
            values = np.ma.getdata(data).astype(np.float64, copy=False)
            valid = ~np.ma.getmaskarray(data) & np.isfinite(values)
            yield BandBlock(row0, col0, rows, cols, values, valid)


def _unwritten_test(
    src: Any, band_index: int, block_rows: int, block_cols: int
) -> Callable[[int, int, int, int], bool] | None:
    """A test ``(row0, col0, rows, cols) -> True`` when no block under the window was
    ever written, or ``None`` when that cannot be told (not a GeoTIFF) or does not mean
    "no data" (no nodata value: GDAL reads unwritten blocks as 0; a mask band)."""
    from rasterio.enums import MaskFlags

    if src.driver != "GTiff" or src.nodata is None:
        return None
    if list(src.mask_flag_enums[band_index - 1]) != [MaskFlags.nodata]:
        return None

    def written(block_row: int, block_col: int) -> bool:
        key = f"BLOCK_OFFSET_{block_col}_{block_row}"
        return src.get_tag_item(key, "TIFF", bidx=band_index) is not None

    def unwritten(row0: int, col0: int, rows: int, cols: int) -> bool:
        block_rows_in = range(row0 // block_rows, (row0 + rows - 1) // block_rows + 1)
        block_cols_in = range(col0 // block_cols, (col0 + cols - 1) // block_cols + 1)
        return not any(written(r, c) for r in block_rows_in for c in block_cols_in)

    return unwritten

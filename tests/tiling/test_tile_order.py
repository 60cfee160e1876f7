"""largest_first: tiles start by the points their first region holds, most first (issue
19: no big tile left for the end while the other workers wait)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from tin.raster.raster import BoundingBox
from tin.tiling.certify import BinGrid
from tin.tiling.grid import TileGrid
from tin.tiling.run import TileJob, largest_first


def test_largest_first_counts_the_bins_of_the_first_region() -> None:
    # a 40 x 40 grid of 1 m cells in 2 x 2 tiles of 20 m; bins of 10 m from (0, 0)
    tiles = TileGrid.checked(BoundingBox(0.0, 0.0, 40.0, 40.0), 1.0, 1.0, 20.0)
    counts = {(0, 0): 5, (3, 3): 50, (2, 0): 7, (1, 3): 3, (0, 3): 4}
    bins = BinGrid.of(0.0, 0.0, 10.0, [(c, r, n) for (c, r), n in counts.items()])
    ctx = SimpleNamespace(tiles=tiles, bins=bins)
    jobs = [
        TileJob(key, window, ctx, None, 0.5, Path("."), ())  # type: ignore[arg-type]
        for key, window in tiles.windows()
    ]
    # r0c0 is the top left (y 20-40): bins (0, 3) and (1, 3) = 7, and with the 0.5 m
    # buffer the row of bins (*, 1) and the column (2, *), which are empty;
    # r0c1: (3, 3) and (1, 3) = 53; r1c0: (0, 0) = 5 and (2, 0) = 7 through the buffer: 12;
    # r1c1: (2, 0) = 7.
    order = [job.key for job in largest_first(jobs)]
    assert order == ["r0c1", "r1c0", "r0c0", "r1c1"]
    # ties keep the grid order
    flat = SimpleNamespace(tiles=tiles, bins=BinGrid.of(0.0, 0.0, 10.0, []))
    same = [TileJob(j.key, j.window, flat, None, 0.5, Path("."), ()) for j in jobs]  # type: ignore[arg-type]
    assert [j.key for j in largest_first(same)] == [j.key for j in jobs]

"""Cells far from every point are certified nodata (issue 19): tiles beside an empty area
inside the data's hull need not grow to far-away points, and stay byte-identical to one
global run. The reference for far_from_points is a brute-force distance to every point."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tin.raster.raster import BoundingBox
from tin.surface import TIN
from tin.tiling import rasterize_tiled
from tin.tiling.certify import BinGrid, Region, nodata_cells

UTM = np.array([500_000.0, 5_000_000.0])


def terrain(xy):  # type: ignore[no-untyped-def]
    x, y = xy[:, 0] - xy[:, 0].min(), xy[:, 1] - xy[:, 1].min()
    return 3.0 * np.sin(x / 9.0) + 0.02 * y + 0.5 * np.cos(x * y / 50.0)


def lake(seed: int = 21, n: int = 9000):  # type: ignore[no-untyped-def]
    """Points around an empty disk (a lake) and an empty corner (an L), inside the hull."""
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 200.0
    corner = (xy[:, 0] > 120) & (xy[:, 1] > 120)
    pond = np.hypot(xy[:, 0] - 60.0, xy[:, 1] - 70.0) < 35.0
    xy = np.round((xy[~(corner | pond)]) * 100.0) / 100.0 + UTM
    return np.column_stack([xy, terrain(xy)])


def single_and_tiled(xyz, tile_size, **kw):  # type: ignore[no-untyped-def]
    single = TIN.from_points(xyz).rasterize(2.0, **kw).data
    tiled, report = rasterize_tiled(xyz, 2.0, tile_size=tile_size, **kw)
    return single, tiled.data, report


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"band": "slope", "slope_method": "horn"},
        {"band": "aspect"},
        {"method": "natural"},
    ],
)
def test_tiles_beside_empty_areas_are_seamless_and_stay_small(options):  # type: ignore[no-untyped-def]
    xyz = lake()
    single, tiled, report = single_and_tiled(xyz, 40.0, max_edge=8.0, **options)
    assert np.isnan(single).sum() > 1000  # the lake and the corner are nodata
    assert tiled.tobytes() == single.tobytes()
    assert np.array_equal(np.isnan(tiled), np.isnan(single))
    if options.get("method") != "natural":  # a natural value rests on more triangles
        # Without the rule (main before issue 19): 68 attempts for these 25 tiles, to
        # certify the long triangles across the lake; with it, a few growth steps.
        assert report.attempts <= report.tiles + 12, report


def test_without_max_edge_the_rule_does_not_apply() -> None:
    xyz = lake()
    single, tiled, report = single_and_tiled(xyz, 40.0)
    assert tiled.tobytes() == single.tobytes()
    assert not np.isnan(single[30:40, 25:35]).any()  # the lake is triangulated across


# ---------------------------------------------------------------- nodata_cells
def region(box, size, counts, extra=()):  # type: ignore[no-untyped-def]
    grid = BinGrid.of(0.0, 0.0, size, [(c, r, n) for (c, r), n in counts.items()])
    reg = Region.rectangle(BoundingBox(*box), grid)
    for c, r in extra:
        reg.extra[c - grid.col0, r - grid.row0] = True
    return reg


def test_nodata_cells_easy_cases() -> None:
    xy = np.array([[10.0, 10.0], [12.0, 10.0]])
    # every point held: whatever the distance, the disk of max_edge is held
    reg = region((0, 0, 20, 20), 20.0, {(0, 0): 2})
    assert nodata_cells(reg, xy, np.array([10.0, 5.0]), np.array([11.0, 15.0]), 3.0).all()
    # a bin beyond the held box (-1, -1, 21, 21) with points
    reg = region((-1, -1, 21, 21), 20.0, {(0, 0): 2, (1, 0): 5})
    need = np.zeros(reg.grid.counts.shape, dtype=bool)
    cx, cy = np.array([18.0, 18.0, 14.0]), np.array([15.0, 10.0, 10.0])
    # its part beyond x = 21 is 3 from the first two, 7 from the third: all clear of
    # the disk of max_edge 2.5, so the region holds every point that near
    np.testing.assert_array_equal(nodata_cells(reg, xy, cx, cy, 2.5, need), [True] * 3)
    assert not need.any()
    # 2 from it: the disk of 2.5 meets the bin, but every point is farther than
    # 2.5 / sqrt(3) = 1.44 (the bin at 2, the held points at 7)
    assert nodata_cells(reg, xy, np.array([19.0]), np.array([15.0]), 2.5, need).all()
    # 1 from it (x = 20): neither rule decides; the bin is needed
    got = nodata_cells(reg, xy, np.array([20.0]), np.array([15.0]), 2.5, need)
    assert not got.any() and need[1, 0]
    reg = region((-1, -1, 21, 21), 20.0, {(0, 0): 2, (1, 0): 5}, extra=[(1, 0)])
    assert nodata_cells(reg, xy, np.array([20.0]), np.array([15.0]), 2.5).all()
    # a held point within max_edge / sqrt(3), an unheld bin within max_edge: undecided
    reg = region((-1, -1, 21, 21), 20.0, {(0, 0): 2, (1, 0): 5})
    assert not nodata_cells(reg, xy, np.array([12.0]), np.array([11.0]), 9.0).any()
    assert not nodata_cells(reg, xy, np.array([12.0]), np.array([11.0]), math.nan).any()


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(1, 80),
    st.floats(0.05, 30.0),
    st.sampled_from([0.0, 5e5]),
)
def test_nodata_cells_is_sound(seed: int, n: int, max_edge: float, offset: float) -> None:
    """Brute force over every point of the run: a centre it answers True for has every
    point within max_edge held, or no point within max_edge / sqrt(3); with every point
    held it answers True."""
    rng = np.random.default_rng(seed)
    size = 10.0
    pts = rng.random((n, 2)) * 60.0 + offset
    if seed % 4 == 0:  # points on a coarse lattice: distances equal to the radii
        pts = np.round(pts)
    col = np.floor((pts[:, 0] - offset) / size).astype(int)
    row = np.floor((pts[:, 1] - offset) / size).astype(int)
    counts: dict[tuple[int, int], int] = {}
    for c, r in zip(col, row, strict=True):
        counts[(c, r)] = counts.get((c, r), 0) + 1
    grid = BinGrid.of(offset, offset, size, [(c, r, k) for (c, r), k in counts.items()])
    box = BoundingBox(offset + 15.0, offset + 15.0, offset + 45.0, offset + 45.0)
    reg = Region.rectangle(box, grid)
    extra = rng.random(reg.extra.shape) < 0.2
    reg.extra[...] = extra
    in_extra = extra[col - grid.col0, row - grid.row0]
    inside = (
        (pts[:, 0] >= box.left) & (pts[:, 0] <= box.right)
        & (pts[:, 1] >= box.bottom) & (pts[:, 1] <= box.top)
    ) | in_extra  # fmt: skip
    c = rng.random((200, 2)) * 70.0 - 5.0 + offset
    if seed % 3 == 0:
        c = np.round(c)
    got = nodata_cells(reg, pts[inside], c[:, 0], c[:, 1], max_edge)
    dist = np.hypot(c[:, None, 0] - pts[None, :, 0], c[:, None, 1] - pts[None, :, 1])
    far = dist.min(axis=1) > max_edge / math.sqrt(3.0)
    near_held = ~((dist <= max_edge) & ~inside[None, :]).any(axis=1)
    assert (far | near_held)[got].all()
    every = Region.rectangle(
        BoundingBox(offset - 1e3, offset - 1e3, offset + 1e3, offset + 1e3), grid
    )
    assert nodata_cells(every, pts, c[:, 0], c[:, 1], max_edge).all()

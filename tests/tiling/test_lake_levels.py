"""A lake's level from the points along its shoreline only (tin.tiling.lakes): the same
float as the in-memory level from all the points, on a lattice whose shoreline runs
through points and along the TIN's edges (ties), in many small chunks that grow."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tin.io.vectors import read_polygons
from tin.surface import TIN
from tin.tiling import lakes
from tin.tiling.lakes import LakeLevels
from tin.tiling.memory import ArraySource, hull_in_frame

X0, Y0 = 500_000.0, 4_100_000.0


def lattice(rng=None):
    """A 1 m lattice of 41 x 31 points, heights to 1 cm (cocircular everywhere)."""
    x, y = np.meshgrid(np.arange(41.0), np.arange(31.0))
    x, y = X0 + x.ravel(), Y0 + y.ravel()
    z = np.round(20 + 3 * np.sin(x / 7.0) * np.cos(y / 5.0) + 0.01 * (x - X0), 2)
    xyz = np.column_stack([x, y, z])
    return xyz if rng is None else xyz[rng.permutation(len(xyz))]


# through lattice points, along a lattice line (y = 4) and a diagonal, and a vertex on
# an edge's midpoint
RING = np.array([[3.0, 4.0], [21.0, 4.0], [33.0, 16.0], [30.5, 26.0], [12.0, 25.5],
                 [5.0, 14.0]]) + [X0, Y0]  # fmt: skip


def levels_of(xyz, bin_size, chunk_bins, monkeypatch):
    monkeypatch.setattr(lakes, "_CHUNK_BINS", chunk_bins)
    frame = TIN.from_points(xyz).frame  # the in-memory points' TIN's frame
    source = ArraySource(xyz, math.floor(X0), math.floor(Y0), bin_size)
    hull = hull_in_frame(xyz[:, :2], frame)
    finder = LakeLevels(source, source.grid, frame, hull, "first", xyz.shape[0])
    (lake,) = read_polygons([RING])
    return finder(0, lake), finder


@pytest.mark.parametrize(("bin_size", "chunk_bins"), [(0.5, 9), (5.0, 256)])
def test_level_from_the_shoreline_equals_the_in_memory_level(monkeypatch, bin_size, chunk_bins):
    """Half-metre bins (every other one empty): the first band of bins is too thin for
    the circumdisks, so the chunks grow; 5 m bins: one chunk, no growth."""
    xyz = lattice()
    expected = TIN.from_points(xyz, lakes=[RING]).lake_levels[0]
    level, finder = levels_of(xyz, bin_size, chunk_bins, monkeypatch)
    assert level == expected  # the same float
    if bin_size < 1:
        assert finder.chunks > 3  # many chunks ...
        assert finder.attempts > finder.chunks  # ... that grew
    else:
        assert finder.chunks == 1


def test_level_does_not_depend_on_the_order_of_the_points(monkeypatch):
    """Ties: a shoreline vertex on a TIN edge or vertex takes the lowest of the
    triangles around it, whichever the walk finds, so any order gives the same bits."""
    expected = TIN.from_points(lattice(), lakes=[RING]).lake_levels[0]
    rng = np.random.default_rng(3)
    for _ in range(3):
        xyz = lattice(rng)
        assert TIN.from_points(xyz, lakes=[RING]).lake_levels[0] == expected
        assert levels_of(xyz, 3.0, 12, monkeypatch)[0] == expected

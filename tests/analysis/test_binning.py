"""Per-cell point statistics (count, density, min, max, mean) against NumPy references."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tin.analysis.binning import BANDS, bin_points


def _grid(left, top, xres, yres, nrows, ncols):
    return dict(left=left, top=top, xres=xres, yres=yres, nrows=nrows, ncols=ncols)


def _histogram(x, y, g):
    """numpy.histogram2d on (x, -y) with the grid's edges, as (nrows, ncols)."""
    xe = g["left"] + g["xres"] * np.arange(g["ncols"] + 1)
    ye = -(g["top"] - g["yres"] * np.arange(g["nrows"] + 1))
    h, _, _ = np.histogram2d(x, -y, bins=[xe, ye])
    return h.T


def _reference(x, y, z, g, band):
    """Direct NumPy per-cell statistics from the histogram2d cell of each point."""
    xe = g["left"] + g["xres"] * np.arange(g["ncols"] + 1)
    ye = -(g["top"] - g["yres"] * np.arange(g["nrows"] + 1))
    col = np.searchsorted(xe, x, side="right") - 1
    row = np.searchsorted(ye, -y, side="right") - 1
    col[x == xe[-1]] = g["ncols"] - 1
    row[-y == ye[-1]] = g["nrows"] - 1
    inside = (x >= xe[0]) & (x <= xe[-1]) & (-y >= ye[0]) & (-y <= ye[-1])
    flat = row[inside] * g["ncols"] + col[inside]
    shape = (g["nrows"], g["ncols"])
    if band == "min":
        out = np.full(shape, np.inf)
        np.minimum.at(out.ravel(), flat, z[inside])
    elif band == "max":
        out = np.full(shape, -np.inf)
        np.maximum.at(out.ravel(), flat, z[inside])
    else:
        size = g["nrows"] * g["ncols"]
        count = np.bincount(flat, minlength=size).reshape(shape)
        order = np.argsort(z[inside], kind="stable")  # summed by increasing z
        total = np.bincount(flat[order], weights=z[inside][order], minlength=size).reshape(shape)
        with np.errstate(invalid="ignore"):
            out = total / count
    out[~np.isfinite(out)] = np.nan
    return out


def _edge_points(g, rng, n):
    """Random points, plus points exactly on every interior and outer grid edge."""
    xe = g["left"] + g["xres"] * np.arange(g["ncols"] + 1)
    ye = g["top"] - g["yres"] * np.arange(g["nrows"] + 1)
    width, height = g["ncols"] * g["xres"], g["nrows"] * g["yres"]
    x = g["left"] - 0.1 * width + rng.random(n) * 1.2 * width
    y = g["top"] - 1.1 * height + rng.random(n) * 1.2 * height
    ex, ey = np.meshgrid(xe, ye)  # every grid corner
    mx, my = np.meshgrid(xe, ye[:-1] - 0.5 * g["yres"])  # on vertical edges
    nx, ny = np.meshgrid(xe[:-1] + 0.5 * g["xres"], ye)  # on horizontal edges
    x = np.concatenate([x, ex.ravel(), mx.ravel(), nx.ravel()])
    y = np.concatenate([y, ey.ravel(), my.ravel(), ny.ravel()])
    return x, y


GRIDS = [
    _grid(0.0, 10.0, 1.0, 1.0, 10, 10),
    _grid(-3.7, 2.9, 0.3, 0.7, 9, 23),
    _grid(500_000.0, 4_100_000.0, 0.5, 0.5, 40, 30),  # UTM-sized
    _grid(512_345.678, 4_987_654.321, 0.1, 0.3, 17, 13),
]


@pytest.mark.parametrize("g", GRIDS)
def test_count_and_density_equal_histogram2d(g):
    rng = np.random.default_rng(0)
    x, y = _edge_points(g, rng, 20_000)
    expected = _histogram(x, y, g)
    count = bin_points(x, y, band="count", **g)
    assert count.dtype == np.float64 and count.shape == (g["nrows"], g["ncols"])
    assert (count == expected).all()
    assert count.sum() > 0 and count.sum() < x.size  # some outside, ignored
    density = bin_points(x, y, band="density", **g)
    assert (density == expected / (g["xres"] * g["yres"])).all()


def test_outer_edges_close_the_last_row_and_column():
    g = _grid(0.0, 3.0, 1.0, 1.0, 3, 3)
    x = np.array([0.0, 3.0, 3.0, 0.0, 1.0, 3.0000001, -1e-12])
    y = np.array([3.0, 3.0, 0.0, 0.0, 2.0, 1.0, 1.0])
    count = bin_points(x, y, band="count", **g)
    expected = np.zeros((3, 3))
    expected[0, 0] = 1  # (0, 3): top-left corner
    expected[0, 2] = 1  # (3, 3): right edge -> last column
    expected[2, 2] = 1  # (3, 0): bottom-right corner
    expected[2, 0] = 1  # (0, 0): bottom edge -> last row
    expected[1, 1] = 1  # (1, 2): rows hold their top edge, columns their left edge
    assert (count == expected).all()  # the last two points are outside
    assert (count == _histogram(x, y, g)).all()


@pytest.mark.parametrize("g", GRIDS)
@pytest.mark.parametrize("band", ["min", "max", "mean"])
def test_z_statistics_equal_numpy(g, band):
    rng = np.random.default_rng(1)
    x, y = _edge_points(g, rng, 5_000)
    keep = (x < g["left"] + g["xres"]) | (x >= g["left"] + 2 * g["xres"])
    x, y = x[keep], y[keep]  # column 1 is empty
    z = rng.normal(100.0, 20.0, x.size)
    got = bin_points(x, y, z, band=band, **g)
    expected = _reference(x, y, z, g, band)
    assert (np.isnan(got) == np.isnan(expected)).all()
    assert np.isnan(got[:, 1]).all() and not np.isnan(got).all()
    ok = ~np.isnan(got)
    assert (got[ok] == expected[ok]).all()  # mean: one sum by increasing z, as bincount


def test_the_mean_does_not_depend_on_the_points_order():
    """The same points shuffled (as a tile reads them) give the same bits of mean; in
    point order the sums of many z would differ in their last bits."""
    g = _grid(0.0, 4.0, 1.0, 1.0, 4, 4)
    rng = np.random.default_rng(3)
    x, y = 4.0 * rng.random(20_000), 4.0 * rng.random(20_000)
    z = rng.normal(100.0, 20.0, x.size)
    mean = bin_points(x, y, z, band="mean", **g)
    shuffled = rng.permutation(x.size)
    again = bin_points(x[shuffled], y[shuffled], z[shuffled], band="mean", **g)
    assert mean.tobytes() == again.tobytes()
    in_order = np.bincount(
        np.floor(4.0 - y).astype(int) * 4 + np.floor(x).astype(int), weights=z, minlength=16
    )
    in_shuffled = np.bincount(
        (np.floor(4.0 - y).astype(int) * 4 + np.floor(x).astype(int))[shuffled],
        weights=z[shuffled], minlength=16,
    )  # fmt: skip
    assert in_order.tobytes() != in_shuffled.tobytes()  # the order does matter to a sum


def test_empty_cells():
    g = _grid(0.0, 2.0, 1.0, 1.0, 2, 2)
    x, y, z = np.array([0.5]), np.array([1.5]), np.array([7.0])
    assert (bin_points(x, y, band="count", **g) == [[1, 0], [0, 0]]).all()
    assert (bin_points(x, y, band="density", **g) == [[1, 0], [0, 0]]).all()
    for band in ("min", "max", "mean"):
        got = bin_points(x, y, z, band=band, **g)
        assert got[0, 0] == 7.0 and np.isnan(got.ravel()[1:]).all()
    none = bin_points(x[:0], y[:0], z[:0], band="mean", **g)
    assert np.isnan(none).all()


@pytest.mark.parametrize("g", GRIDS)
@pytest.mark.parametrize("band", BANDS)
def test_windows_equal_the_whole_grid(g, band):
    rng = np.random.default_rng(2)
    x, y = _edge_points(g, rng, 5_000)
    z = rng.random(x.size)
    whole = bin_points(x, y, z, band=band, **g)
    nrows, ncols = g["nrows"], g["ncols"]
    blocks = np.full_like(whole, -1.0)
    for r0 in range(0, nrows, 4):
        for c0 in range(0, ncols, 7):
            window = (r0, c0, min(4, nrows - r0), min(7, ncols - c0))
            part = bin_points(x, y, z, band=band, window=window, **g)
            blocks[r0 : r0 + window[2], c0 : c0 + window[3]] = part
    np.testing.assert_array_equal(blocks, whole)  # NaN where NaN, bit for bit elsewhere


def test_bad_input_is_named():
    g = _grid(0.0, 2.0, 1.0, 1.0, 2, 2)
    x = np.array([0.5, 1.5])
    with pytest.raises(ValueError, match="one shape"):
        bin_points(x, x[:1], band="count", **g)
    with pytest.raises(ValueError, match="x has 1 non-finite"):
        bin_points(np.array([0.5, np.nan]), x, band="count", **g)
    with pytest.raises(ValueError, match="y has 1 non-finite"):
        bin_points(x, np.array([np.inf, 0.5]), band="count", **g)
    with pytest.raises(ValueError, match="z has 1 non-finite"):
        bin_points(x, x, np.array([1.0, np.nan]), band="min", **g)
    with pytest.raises(ValueError, match="needs z"):
        bin_points(x, x, band="mean", **g)
    with pytest.raises(ValueError, match="one value per point"):
        bin_points(x, x, x[:1], band="max", **g)
    with pytest.raises(ValueError, match="band must be one of"):
        bin_points(x, x, band="median", **g)
    with pytest.raises(ValueError, match="xres must be a positive"):
        bin_points(x, x, band="count", **{**g, "xres": 0.0})
    with pytest.raises(ValueError, match="nrows must be a positive integer"):
        bin_points(x, x, band="count", **{**g, "nrows": 2.0})
    with pytest.raises(ValueError, match="reaches outside"):
        bin_points(x, x, band="count", window=(1, 0, 2, 2), **g)
    with pytest.raises(ValueError, match="row_off"):
        bin_points(x, x, band="count", window=(-1, 0, 1, 1), **g)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    left=st.floats(-1e6, 1e6),
    top=st.floats(-1e6, 5e6),
    xres=st.floats(1e-3, 1e3),
    yres=st.floats(1e-3, 1e3),
    nrows=st.integers(1, 12),
    ncols=st.integers(1, 12),
    n=st.integers(0, 400),
)
def test_property_equals_histogram2d(seed, left, top, xres, yres, nrows, ncols, n):
    g = _grid(left, top, xres, yres, nrows, ncols)
    rng = np.random.default_rng(seed)
    x, y = _edge_points(g, rng, n)
    # snap some random points to edges: the hardest cases for the rule
    x[: n // 3] = left + xres * rng.integers(-1, ncols + 2, n // 3)
    y[: n // 4] = top - yres * rng.integers(-1, nrows + 2, n // 4)
    z = rng.random(x.size)
    assert (bin_points(x, y, band="count", **g) == _histogram(x, y, g)).all()
    got = bin_points(x, y, z, band="min", **g)
    np.testing.assert_array_equal(got, _reference(x, y, z, g, "min"))

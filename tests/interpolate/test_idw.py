"""Inverse distance weighting against a direct NumPy formula over all the points."""

from __future__ import annotations

import numpy as np
import pytest
from _bits import numba_threads
from hypothesis import given, settings
from hypothesis import strategies as st

from tin.interpolate.idw import InverseDistance, idw


def _direct(xy, z, q, *, power=2.0, radius=None, k=None, min_points=1):
    """Brute-force IDW: all distances, ranked by (distance, index), then the formula."""
    d = np.hypot(q[:, None, 0] - xy[None, :, 0], q[:, None, 1] - xy[None, :, 1])
    out = np.full(q.shape[0], np.nan)
    for i, row in enumerate(d):
        chosen = np.lexsort((np.arange(row.size), row))
        if radius is not None:
            chosen = chosen[row[chosen] <= radius]
        if k is not None:
            chosen = chosen[:k]
        if chosen.size < min_points:
            continue
        if row[chosen[0]] == 0:
            out[i] = z[chosen[row[chosen] == 0]].mean()
            continue
        w = 1.0 / row[chosen] ** power
        out[i] = (w * z[chosen]).sum() / w.sum()
    return out


def _sample(seed, n=400, nq=300, origin=(0.0, 0.0)):
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 20 + origin
    z = 50 + 5 * np.sin(xy[:, 0] - origin[0]) + rng.normal(0, 1, n)
    q = rng.random((nq, 2)) * 24 - 2 + origin  # some beyond the data
    return xy, z, q


def _assert_close(got, expected, rtol=1e-12):
    assert (np.isnan(got) == np.isnan(expected)).all()
    ok = ~np.isnan(got)
    if ok.any():
        assert np.abs(got[ok] - expected[ok]).max() <= rtol * np.abs(expected[ok]).max()


SEARCHES = [
    dict(k=1),
    dict(k=8),
    dict(k=12, power=1.5),
    dict(radius=2.5),
    dict(radius=1.0, power=3.0),
    dict(k=6, radius=1.5),
    dict(k=10, radius=2.0, min_points=4),
    dict(radius=1.2, min_points=3),
    dict(),  # every point
    dict(k=5, power=0.0),  # the plain mean of the 5 nearest
]


@pytest.mark.parametrize(
    "search", SEARCHES, ids=lambda s: ",".join(f"{k}={v}" for k, v in s.items())
)
def test_equals_direct_formula(search):
    xy, z, q = _sample(0)
    got = idw(xy, z, q[:, 0], q[:, 1], **search)
    expected = _direct(xy, z, q, **search)
    _assert_close(got, expected)
    if "radius" in search:
        assert np.isnan(got).any() and not np.isnan(got).all()


@pytest.mark.parametrize("origin", [(500_000.0, 4_000_000.0), (-712_345.25, 6_543_210.5)])
def test_utm_offsets(origin):
    xy, z, q = _sample(1, origin=origin)
    for search in (dict(k=8), dict(radius=2.0), dict(k=6, radius=1.5)):
        got = idw(xy, z, q[:, 0], q[:, 1], **search)
        _assert_close(got, _direct(xy, z, q, **search))  # raw coordinates: no precision lost


def test_exact_hits_and_coincident_points():
    xy, z, _ = _sample(2, n=200)
    xy = np.concatenate([xy, xy[:3], xy[:1]])  # point 0 three times, 1 and 2 twice
    z = np.concatenate([z, z[:3] + 10.0, [z[0] - 3.0]])
    for search in (dict(k=8), dict(radius=1.0), dict(k=4, radius=3.0), dict()):
        got = idw(xy, z, xy[:5, 0], xy[:5, 1], **search)
        assert got[0] == pytest.approx((z[0] + z[0] + 10.0 + z[0] - 3.0) / 3, rel=1e-15)
        assert got[1] == pytest.approx(z[1] + 5.0, rel=1e-15)
        assert got[2] == pytest.approx(z[2] + 5.0, rel=1e-15)
        assert (got[3:] == z[3:5]).all()  # a single point: its own z, bit for bit
    # with k smaller than the coincident points, the first k of them (by input order)
    assert idw(xy, z, xy[:1, 0], xy[:1, 1], k=2)[0] == pytest.approx(z[0] + 5.0, rel=1e-15)


def test_too_few_neighbours_is_nan():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]])
    z = np.array([1.0, 2.0, 3.0])
    got = idw(xy, z, [0.5, 5.0, 20.0], [0.0, 5.5, 20.0], radius=1.0, min_points=2)
    assert got[0] == pytest.approx(1.5) and np.isnan(got[1:]).all()
    got = idw(xy, z, [0.5, 5.0, 20.0], [0.0, 5.5, 20.0], k=3, radius=1.0)
    assert got[0] == pytest.approx(1.5) and got[1] == 3.0 and np.isnan(got[2])
    assert np.isnan(idw(xy[:0], z[:0], [0.0], [0.0], k=3)).all()


def test_raster_order_grid_and_reuse():
    """A raster of cell centres (the kernel's warm start from the previous cell) and a
    tree queried twice give the direct values; the queries keep their shape."""
    rng = np.random.default_rng(3)
    xy = rng.random((3000, 2)) * 30
    z = np.cos(xy[:, 0] / 4) * np.sin(xy[:, 1] / 3)
    gx, gy = np.meshgrid(np.arange(30) + 0.5, 30 - np.arange(30) - 0.5)
    tree = InverseDistance(xy, z)
    for search in (dict(k=8), dict(k=12, radius=1.5), dict(radius=1.5, min_points=2)):
        got = tree(gx, gy, **search)
        assert got.shape == (30, 30)
        q = np.column_stack([gx.ravel(), gy.ravel()])
        _assert_close(got.ravel(), _direct(xy, z, q, **search))


def test_ties_rank_by_input_order():
    g = np.mgrid[0:5, 0:5].reshape(2, -1).T.astype(np.float64)  # a grid: many equal distances
    z = np.arange(25, dtype=np.float64) ** 1.5
    q = np.mgrid[0:9, 0:9].reshape(2, -1).T * 0.5  # on points, edge midpoints, centres
    for search in (dict(k=1), dict(k=3), dict(k=5, radius=1.0)):
        _assert_close(idw(g, z, q[:, 0], q[:, 1], **search), _direct(g, z, q, **search))


def test_bad_input_is_named():
    xy, z = np.zeros((3, 2)), np.zeros(3)
    with pytest.raises(ValueError, match="points_xy must be an"):
        idw(np.zeros(3), z, [0.0], [0.0])
    with pytest.raises(ValueError, match="one value per point"):
        idw(xy, z[:2], [0.0], [0.0])
    with pytest.raises(ValueError, match="points_xy has 1 non-finite"):
        idw(np.array([[0.0, np.nan], [1.0, 1.0], [2.0, 0.0]]), z, [0.0], [0.0])
    with pytest.raises(ValueError, match="z has 1 non-finite"):
        idw(xy, np.array([0.0, np.inf, 0.0]), [0.0], [0.0])
    with pytest.raises(ValueError, match="qx has 1 non-finite"):
        idw(xy, z, [np.nan], [0.0])
    with pytest.raises(ValueError, match="one shape"):
        idw(xy, z, [0.0, 1.0], [0.0])
    with pytest.raises(ValueError, match="k must be an integer"):
        idw(xy, z, [0.0], [0.0], k=0)
    with pytest.raises(ValueError, match="radius must be a positive"):
        idw(xy, z, [0.0], [0.0], radius=-1.0)
    with pytest.raises(ValueError, match="power must be at least 0"):
        idw(xy, z, [0.0], [0.0], power=-2.0)
    with pytest.raises(ValueError, match="cannot exceed k"):
        idw(xy, z, [0.0], [0.0], k=2, min_points=3)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 120),
    k=st.one_of(st.none(), st.integers(1, 15)),
    radius=st.one_of(st.none(), st.floats(0.05, 5.0)),
    power=st.floats(0.5, 4.0),
    grid=st.booleans(),
    offset=st.sampled_from([0.0, 3.0e5, 6.0e6]),
)
def test_property_equals_direct(seed, n, k, radius, power, grid, offset):
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 10
    if grid:  # snapped to a coarse lattice: coincident points and equal distances
        xy = np.round(xy)
    xy += offset
    z = rng.normal(0, 10, n)
    q = rng.random((50, 2)) * 12 - 1 + offset
    q[:5] = xy[rng.integers(0, n, 5)]  # some exact hits
    search = dict(k=k, radius=radius, power=power)
    _assert_close(idw(xy, z, q[:, 0], q[:, 1], **search), _direct(xy, z, q, **search), 1e-11)


def test_blocks_fall_back_and_stay_exact():
    """Dense clusters in a sparse field (the k-th distance jumps from block to block, so
    that some queries need the tree), queries in raster order and shuffled."""
    rng = np.random.default_rng(4)
    sparse = rng.random((300, 2)) * 60
    dense = np.concatenate([rng.normal(c, 0.3, (700, 2)) for c in ([15, 15], [40, 30], [20, 50])])
    xy = np.concatenate([sparse, dense]) + (600_000.0, 5_200_000.0)
    z = rng.normal(0, 3, xy.shape[0])
    gx, gy = np.meshgrid(np.arange(0.5, 60), 60 - np.arange(0.5, 60))
    q = np.column_stack([gx.ravel(), gy.ravel()]) + (600_000.0, 5_200_000.0)
    tree = InverseDistance(xy, z)
    shuffled = rng.permutation(q.shape[0])
    for search in (dict(k=10), dict(k=4, radius=3.0), dict(radius=0.8)):
        expected = _direct(xy, z, q, **search)
        _assert_close(tree(q[:, 0], q[:, 1], **search), expected)
        got = tree(q[shuffled, 0], q[shuffled, 1], **search)
        _assert_close(got, expected[shuffled])


def test_points_exactly_at_the_radius_count():
    xy = np.array([[0.0, 0.0], [2.5, 0.0], [0.0, -2.5], [-1.5, 2.0], [2.6, 0.0]]) + 512_000.0
    z = np.array([1.0, 2.0, 3.0, 4.0, 100.0])
    q = np.full((1, 2), 512_000.0)
    for search in (dict(radius=2.5), dict(radius=2.5, k=4)):
        assert idw(xy, z, q[:, 0], q[:, 1], **search)[0] == 1.0  # the hit at the centre
        far = idw(xy[1:], z[1:], q[:, 0], q[:, 1], **search)  # three at exactly 2.5
        assert far[0] == pytest.approx(3.0, rel=1e-15)  # the 2.6 one left out


def test_parallel_chunks_equal_one_chunk():
    """Enough queries for several parallel runs: the same values, bit for bit, as small
    calls of one run each (the rank order and the sums do not depend on the path)."""
    rng = np.random.default_rng(5)
    xy = rng.random((20_000, 2)) * 200 + (350_000.0, 6_100_000.0)
    z = rng.normal(0, 1, xy.shape[0])
    gx, gy = np.meshgrid(np.arange(200) + 0.5, 200 - np.arange(200) - 0.5)
    qx, qy = gx.ravel() + 350_000.0, gy.ravel() + 6_100_000.0
    tree = InverseDistance(xy, z)
    for search in (dict(k=8), dict(k=5, radius=1.0), dict(radius=1.5)):
        whole = tree(qx, qy, **search)
        parts = np.concatenate(
            [tree(qx[i : i + 4000], qy[i : i + 4000], **search) for i in range(0, qx.size, 4000)]
        )
        np.testing.assert_array_equal(whole, parts)
        some = rng.choice(qx.size, 200, replace=False)
        q = np.column_stack([qx[some], qy[some]])
        _assert_close(whole[some], _direct(xy, z, q, **search))


@pytest.mark.parametrize("search", [dict(radius=2.0), dict(radius=3.5, power=1.5), dict(k=12)])
def test_same_bits_whatever_the_split(search):
    """A query's value does not depend on the other queries of the call, on where a call
    starts, or on the threads: the same bits for a raster of queries in one call and in
    pieces that start mid-row. (Radius-only sums used to run in the order of columns
    placed from each block's first query, which moved with the slices: last-bit
    differences from run to run.)"""
    rng = np.random.default_rng(8)
    xy = np.round(rng.uniform(0.0, 120.0, (12_000, 2)) + (500_000.0, 5_000_000.0), 2)
    z = 80.0 + np.sin(xy[:, 0] / 9.0) + rng.normal(0.0, 0.05, xy.shape[0])
    tree = InverseDistance(xy, z)
    gx, gy = np.meshgrid(500_000.0 + np.arange(130) * 0.93, 5_000_119.0 - np.arange(70) * 1.7)
    qx, qy = gx.ravel(), gy.ravel()
    with numba_threads(0):  # every thread there is
        whole = tree(qx, qy, **search)
    cuts = [0, 1, 777, 778, 3001, 5003, qx.size]
    parts = [tree(qx[a:b], qy[a:b], **search) for a, b in zip(cuts, cuts[1:], strict=False)]
    pieces = np.concatenate(parts)
    with numba_threads(1):
        one_thread = tree(qx, qy, **search)
    ok = ~np.isnan(whole)
    assert ok.sum() > 8000
    for other in (pieces, one_thread):
        assert (np.isnan(other) == ~ok).all()
        assert (other[ok].view(np.int64) == whole[ok].view(np.int64)).all()

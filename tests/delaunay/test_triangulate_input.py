"""Input checks of triangulate() and insert() (issue 8): seeds and complex points."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import tin

XY = np.random.default_rng(0).random((50, 2))


# ------------------------------------------------------------------ seed
@pytest.mark.parametrize("mode", ["walk", "dag"])
@pytest.mark.parametrize("seed", [0, 7, 2**32, 2**63 - 1, np.int64(5), np.uint64(2**63 - 1)])
def test_seeds_in_range_work_and_are_deterministic(seed, mode):
    a = tin.triangulate(XY, seed=seed, locate=mode)
    b = tin.triangulate(XY, seed=int(seed), locate=mode)
    np.testing.assert_array_equal(a.triangles, b.triangles)
    assert a.seed == int(seed) and type(a.seed) is int


@pytest.mark.parametrize(
    "seed, why",
    [
        (2**70, r"\[0, 2\*\*63\)"),  # before: OverflowError from the BRIO hash
        (2**63, r"\[0, 2\*\*63\)"),
        (-1, r"\[0, 2\*\*63\)"),
        (1.5, "integer"),
        (2.0, "integer"),
        (True, "integer"),
        ("3", "integer"),
        (np.float64(3), "integer"),
    ],
)
def test_bad_seeds_raise_a_value_error_naming_seed(seed, why):
    with pytest.raises(ValueError, match="seed") as info:
        tin.triangulate(XY, seed=seed)
    assert info.match(why)


def test_a_triangulation_seeded_at_the_limit_can_insert():
    tri = tin.triangulate(XY, seed=2**63 - 1)
    tri.insert(np.random.default_rng(1).random((40, 2)) * 0.8)
    assert tri.n_points == 90


# ------------------------------------------------------------------ complex points
@pytest.mark.parametrize(
    "points",
    [
        XY.astype(np.complex128),
        XY + 1j,
        [[1 + 0j, 2], [3, 4], [5, 7]],
        XY.astype(np.complex64),
    ],
)
def test_complex_points_are_refused(points):
    """Before: the imaginary part was dropped with a ComplexWarning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="points must be real numbers"):
            tin.triangulate(points)
        tri = tin.triangulate(XY)
        with pytest.raises(ValueError, match="points must be real numbers"):
            tri.insert(points)
    assert tri.n_points == 50


def test_real_numeric_dtypes_are_still_taken():
    for dtype in (np.float32, np.int64, np.uint8, np.float16):
        pts = (XY * 100).astype(dtype)
        assert tin.triangulate(pts).n_points == 50

"""orient2d_filter: when it is certain, its value is orient2d's (same bits) and has the
exact sign (fractions); it is never certain on collinear input."""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from tin.predicates import orient2d, orient2d_filter


def _sign(ax, ay, bx, by, cx, cy):  # type: ignore[no-untyped-def]
    ax, ay, bx, by, cx, cy = map(Fraction, (ax, ay, bx, by, cx, cy))
    det = (ax - cx) * (by - cy) - (ay - cy) * (bx - cx)
    return (det > 0) - (det < 0)


def test_filter_agrees_with_orient2d_and_fractions() -> None:
    rng = np.random.default_rng(4)
    certain = uncertain = 0
    for k in range(3000):
        a = rng.uniform(-1, 1, 2) * 10.0 ** rng.integers(-3, 7)
        b = a + rng.uniform(-1, 1, 2) * 10.0 ** rng.integers(-3, 3)
        if k % 3 == 0:  # on the line a-b, or a few ulps off it
            c = a + rng.uniform(-2, 3) * (b - a)
            c = c + rng.integers(-2, 3, 2) * np.spacing(c)
        elif k % 3 == 1:  # collinear lattice points: exactly zero
            a, b = np.round(a), np.round(a) + rng.integers(-4, 5, 2)
            c = a + rng.integers(-3, 4) * (b - a)
        else:
            c = a + rng.uniform(-1, 1, 2) * 10.0 ** rng.integers(-3, 3)
        p = (*map(float, a), *map(float, b), *map(float, c))
        det, sure = orient2d_filter(*p)
        exact = _sign(*p)
        if sure:
            certain += 1
            assert det == orient2d(*p)
            assert (det > 0) - (det < 0) == exact != 0
        else:
            uncertain += 1
    assert certain > 1500 and uncertain > 500

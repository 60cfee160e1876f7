"""Exactness tests for tin.predicates: every sign is checked against exact rational
arithmetic (fractions.Fraction on the float64 inputs, or Python ints for integer data)."""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
import textwrap
from fractions import Fraction

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tin.predicates import incircle, incircle_exact, orient2d, orient2d_exact
from tin.predicates._bigint import _NC, _big_from_double, _incircle_big, _orient2d_big
from tin.predicates._stack import _make_stack_buffer, _ptr_add

SETTINGS = settings(max_examples=300, deadline=None)
SMALL = settings(max_examples=100, deadline=None)


# ----------------------------------------------------------------------------- references
def sgn(x) -> int:
    return (x > 0) - (x < 0)


def orient_ref(ax, ay, bx, by, cx, cy) -> int:
    F = Fraction
    acx, acy = F(ax) - F(cx), F(ay) - F(cy)
    bcx, bcy = F(bx) - F(cx), F(by) - F(cy)
    return sgn(acx * bcy - acy * bcx)


def incircle_ref(ax, ay, bx, by, cx, cy, dx, dy) -> int:
    F = Fraction
    adx, ady = F(ax) - F(dx), F(ay) - F(dy)
    bdx, bdy = F(bx) - F(dx), F(by) - F(dy)
    cdx, cdy = F(cx) - F(dx), F(cy) - F(dy)
    det = (
        (adx * adx + ady * ady) * (bdx * cdy - cdx * bdy)
        + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
        + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady)
    )
    return sgn(det)


def orient_naive(ax, ay, bx, by, cx, cy) -> int:
    return sgn((ax - cx) * (by - cy) - (ay - cy) * (bx - cx))


def incircle_naive(ax, ay, bx, by, cx, cy, dx, dy) -> int:
    adx, ady, bdx, bdy, cdx, cdy = ax - dx, ay - dy, bx - dx, by - dy, cx - dx, cy - dy
    return sgn(
        (adx * adx + ady * ady) * (bdx * cdy - cdx * bdy)
        + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
        + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady)
    )


def _check_signs(filtered, exact, reference, p) -> int:
    """Assert that the ``filtered`` predicate and its ``exact`` version both give the sign
    of ``reference`` (fractions) at the float coordinates ``p``, and exactly 0.0 where
    it is 0; return that sign."""
    p = tuple(float(v) for v in p)
    want = reference(*p)
    got, got_exact = filtered(*p), exact(*p)
    assert isinstance(got, float)
    assert sgn(got) == want, (p, got, want)
    assert sgn(got_exact) == want, (p, got_exact, want)
    if want == 0:
        assert got == 0.0 and got_exact == 0.0
    return want


def check_orient(*p) -> int:
    """Assert both orient2d and orient2d_exact agree with the exact sign; return it."""
    return _check_signs(orient2d, orient2d_exact, orient_ref, p)


def check_incircle(*p) -> int:
    """Assert both incircle and incircle_exact agree with the exact sign; return it."""
    return _check_signs(incircle, incircle_exact, incircle_ref, p)


def ulp_neighbours(v):
    return (np.nextafter(v, -np.inf), np.nextafter(v, np.inf))


def circle_points(r2: int):
    """All integer points (x, y) with x^2 + y^2 == r2."""
    r = math.isqrt(r2)
    pts = []
    for x in range(-r, r + 1):
        y2 = r2 - x * x
        y = math.isqrt(y2)
        if y * y == y2:
            pts.append((x, y))
            if y:
                pts.append((x, -y))
    return pts


CIRCLE_25 = circle_points(25)  # 12 points
CIRCLE_4225 = circle_points(65**2)  # 36 points
OFFSETS = [
    (0.0, 0.0),
    (5e5, 5e6),
    (-5e5, 5e6),
    (500000.0, 0.0),
    (0.0, 5e6),
    (123456.0, -7654321.0),
    (2.0**40, -(2.0**45)),
]

coord = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
wide = st.floats(min_value=-1e120, max_value=1e120, allow_nan=False, allow_infinity=False)
small_int = st.integers(min_value=-1000, max_value=1000)
finite = st.floats(allow_nan=False, allow_infinity=False)  # includes subnormals, +-max
any_coord = st.one_of(finite, coord, st.sampled_from([0.0, 1.0, -1.0, 5e-324, 1.5]))


# ----------------------------------------------------------------------------- basics
def test_conventions():
    assert orient2d(0.0, 0.0, 1.0, 0.0, 0.0, 1.0) > 0  # CCW positive
    assert orient2d(0.0, 0.0, 0.0, 1.0, 1.0, 0.0) < 0  # CW negative
    assert orient2d(0.0, 0.0, 1.0, 1.0, 2.0, 2.0) == 0.0  # collinear exactly zero
    # unit circle through (1,0), (0,1), (-1,0) (CCW)
    assert incircle(1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0) > 0  # inside
    assert incircle(1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -2.0) < 0  # outside
    assert incircle(1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0) == 0.0  # on it
    assert incircle(-1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0) < 0  # CW: reversed
    # ints are converted to float64 (explicit signatures)
    assert orient2d(0, 0, 1, 0, 0, 1) > 0


def test_classic_near_collinear():
    # the famous example that breaks the naive formula: (0.5+k*ulp, 0.5+j*ulp), 12, 24
    ulp = 2.0**-53
    naive_wrong = 0
    for i in range(64):
        for j in range(64):
            p = (0.5 + i * ulp, 0.5 + j * ulp, 12.0, 12.0, 24.0, 24.0)
            want = check_orient(*p)
            naive_wrong += orient_naive(*p) != want
    assert naive_wrong > 0  # the data really is hard for plain floats


# ----------------------------------------------------------------------------- random
@SETTINGS
@given(st.tuples(*[coord] * 6))
def test_orient_random(p):
    check_orient(*p)


@SETTINGS
@given(st.tuples(*[coord] * 8))
def test_incircle_random(p):
    check_incircle(*p)


@SMALL
@given(st.tuples(*[wide] * 6))
def test_orient_random_wide(p):
    check_orient(*p)


@SMALL
@given(st.tuples(*[st.floats(min_value=-1e60, max_value=1e60, allow_nan=False)] * 8))
def test_incircle_random_wide(p):
    check_incircle(*p)


@SMALL
@given(st.tuples(*[coord] * 6))
def test_orient_symmetries(p):
    a, b, c = p[0:2], p[2:4], p[4:6]
    s = sgn(orient2d(*a, *b, *c))
    assert sgn(orient2d(*b, *c, *a)) == s
    assert sgn(orient2d(*c, *a, *b)) == s
    assert sgn(orient2d(*b, *a, *c)) == -s


@SMALL
@given(st.tuples(*[coord] * 8))
def test_incircle_symmetries(p):
    a, b, c, d = p[0:2], p[2:4], p[4:6], p[6:8]
    s = sgn(incircle(*a, *b, *c, *d))
    assert sgn(incircle(*b, *c, *a, *d)) == s
    assert sgn(incircle(*b, *a, *c, *d)) == -s
    assert sgn(incircle(*a, *b, *d, *c)) == -s


# ----------------------------------------------------------------------------- collinear
@SETTINGS
@given(
    small_int,
    small_int,
    small_int,
    small_int,
    st.integers(-50, 50),
    st.sampled_from(OFFSETS),
    st.integers(0, 12),
)
def test_orient_exactly_collinear(ax, ay, bx, by, k, off, m):
    # c = a + (k / 2^m) (b - a): dyadic, so exactly representable (checked below) and
    # exactly collinear with a and b, also after adding the offset
    t = Fraction(k, 2**m)
    pts = [
        (Fraction(ax), Fraction(ay)),
        (Fraction(bx), Fraction(by)),
        (ax + t * (bx - ax), ay + t * (by - ay)),
    ]
    exact = [(Fraction(off[0]) + x, Fraction(off[1]) + y) for x, y in pts]
    p = [float(v) for xy in exact for v in xy]
    if all(Fraction(f) == v for f, v in zip(p, (v for xy in exact for v in xy), strict=False)):
        assert check_orient(*p) == 0
        assert check_orient(*p[2:4], *p[4:6], *p[0:2]) == 0
    else:  # offset too large for this 2^-m: just check the sign
        check_orient(*p)
    # one-ulp perturbations of each coordinate of c are decided exactly
    for i in (4, 5):
        for v in ulp_neighbours(p[i]):
            q = list(p)
            q[i] = v
            check_orient(*q)


@SETTINGS
@given(st.tuples(*[coord] * 4), st.floats(min_value=-2.0, max_value=3.0))
def test_orient_near_collinear(p, t):
    ax, ay, bx, by = p
    cx, cy = ax + t * (bx - ax), ay + t * (by - ay)  # rounded: nearly collinear
    check_orient(ax, ay, bx, by, cx, cy)
    for vx in ulp_neighbours(cx):
        check_orient(ax, ay, bx, by, vx, cy)
    for vy in ulp_neighbours(cy):
        check_orient(ax, ay, bx, by, cx, vy)


def test_orient_integer_grid_all_triples():
    # every ordered triple of a 4x4 grid at a UTM-like offset, vs Python-int arithmetic
    g = [(x, y) for x in range(4) for y in range(4)]
    ox, oy = 512345.0, 5123456.0
    zeros = 0
    for a, b, c in itertools.product(g, repeat=3):
        want = sgn((a[0] - c[0]) * (b[1] - c[1]) - (a[1] - c[1]) * (b[0] - c[0]))
        got = orient2d(ox + a[0], oy + a[1], ox + b[0], oy + b[1], ox + c[0], oy + c[1])
        assert sgn(got) == want
        if want == 0:
            assert got == 0.0
            zeros += 1
    assert zeros > 0


def test_orient_utm_centimetres():
    # points quantised to 0.01 m at x~5e5, y~5e6; c nearly on segment ab
    rng = np.random.default_rng(1)
    for _ in range(400):
        ax, ay = round(5e5 + rng.uniform(0, 1000), 2), round(5e6 + rng.uniform(0, 1000), 2)
        bx, by = round(ax + rng.uniform(-300, 300), 2), round(ay + rng.uniform(-300, 300), 2)
        t = rng.uniform(-1, 2)
        ux, uy = ax + t * (bx - ax), ay + t * (by - ay)  # unquantised, rounded
        check_orient(ax, ay, bx, by, round(ux, 2), round(uy, 2))
        check_orient(ax, ay, bx, by, ux, uy)


# ----------------------------------------------------------------------------- cocircular
def _cocircular_quads(points, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        idx = rng.choice(len(points), 4, replace=False)
        out.append([points[i] for i in idx])
    return out


@pytest.mark.parametrize("off", OFFSETS)
@pytest.mark.parametrize("circle", [CIRCLE_25, CIRCLE_4225], ids=["r5", "r65"])
def test_incircle_cocircular_integer_points(circle, off):
    for quad in _cocircular_quads(circle, 25, seed=len(circle)):
        p = []
        for x, y in quad:
            p += [off[0] + x, off[1] + y]
        assert incircle(*p) == 0.0 and incircle_exact(*p) == 0.0, p
        # perturb d (and a) by one ulp in each coordinate: nonzero, exact sign
        for i in (0, 1, 6, 7):
            for v in ulp_neighbours(p[i]):
                q = list(p)
                q[i] = v
                assert check_incircle(*q) != 0


@SETTINGS
@given(
    st.sampled_from(CIRCLE_4225),
    st.sampled_from(CIRCLE_4225),
    st.sampled_from(CIRCLE_4225),
    st.sampled_from(CIRCLE_4225),
    st.integers(-2000, 2000),
    st.integers(-2000, 2000),
    st.integers(0, 8),
    st.sampled_from(OFFSETS),
)
def test_incircle_cocircular_dyadic(a, b, c, d, cx, cy, m, off):
    # circle of radius 65 * 2^-m around an integer centre: dyadic (e.g. ~cm) quantisation
    s = Fraction(1, 2**m)
    exact = [
        Fraction(off[i % 2]) + (cx, cy)[i % 2] + v * s
        for i, v in enumerate(v for xy in (a, b, c, d) for v in xy)
    ]
    p = [float(v) for v in exact]
    if all(Fraction(f) == v for f, v in zip(p, exact, strict=False)):
        assert check_incircle(*p) == 0
    else:  # offset too large for this 2^-m: just check the sign
        check_incircle(*p)
    for i in range(8):
        for v in ulp_neighbours(p[i]):
            q = list(p)
            q[i] = v
            check_incircle(*q)


def test_incircle_integer_grid_quads():
    # random quadruples of a 6x6 integer grid at a large offset (many cocircular: squares,
    # rectangles, repeated points), vs Python-int arithmetic
    rng = np.random.default_rng(2)
    ox, oy = 500000.0, 5000000.0
    q = rng.integers(0, 6, size=(3000, 8))
    zeros = 0
    for row in q:
        ax, ay, bx, by, cx, cy, dx, dy = (int(v) for v in row)
        adx, ady, bdx, bdy, cdx, cdy = ax - dx, ay - dy, bx - dx, by - dy, cx - dx, cy - dy
        want = sgn(
            (adx * adx + ady * ady) * (bdx * cdy - cdx * bdy)
            + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
            + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady)
        )
        got = incircle(ox + ax, oy + ay, ox + bx, oy + by, ox + cx, oy + cy, ox + dx, oy + dy)
        assert sgn(got) == want
        zeros += want == 0
    assert zeros > 100
    # the unit squares themselves
    for i in range(5):
        for j in range(5):
            x, y = ox + i, oy + j
            assert incircle(x, y, x + 1, y, x + 1, y + 1, x, y + 1) == 0.0


def test_incircle_near_cocircular_float():
    # d placed on the circumcircle of a, b, c with rounded trigonometry: nearly cocircular
    rng = np.random.default_rng(3)
    naive_wrong = 0
    for _ in range(300):
        ccx, ccy = rng.uniform(-10, 10, 2)
        r = rng.uniform(0.1, 10)
        th = rng.uniform(0, 2 * np.pi, 4)
        pts = [(ccx + r * np.cos(t), ccy + r * np.sin(t)) for t in th]
        p = [float(v) for xy in pts for v in xy]
        want = check_incircle(*p)
        naive_wrong += incircle_naive(*p) != want
    assert naive_wrong > 0  # the data really is hard for plain floats


def test_incircle_utm_centimetres():
    # circles of integer-centimetre points at x~5e5, y~5e6; 0.01 is not dyadic, so the
    # stored doubles are only nearly cocircular and the exact path must decide
    rng = np.random.default_rng(4)
    cm = [(x, y) for x, y in CIRCLE_4225]
    for _ in range(150):
        c0x = round(5e5 + rng.uniform(0, 1000), 2)
        c0y = round(5e6 + rng.uniform(0, 1000), 2)
        quad = [cm[i] for i in rng.choice(len(cm), 4, replace=False)]
        p = []
        for x, y in quad:
            p += [round(c0x + x * 0.01, 2), round(c0y + y * 0.01, 2)]
        check_incircle(*p)
        check_incircle(*p[2:], *p[:2])


# ----------------------------------------------------------------------------- magnitudes
# 1e-158 / 1e-79: orient2d / incircle products land in the subnormal range (float filter
# must allow for underflow); 1e150 / 1e80: products overflow (exact path must rescale).
SCALES = [
    2.0**-1070,
    2.0**-1000,
    2.0**-600,
    1e-300,
    1e-158,
    1e-150,
    1e-79,
    1e-30,
    1.0,
    1e30,
    1e80,
    1e150,
    2.0**600,
    1e300,
]


@pytest.mark.parametrize("scale", SCALES)
def test_orient_extreme_magnitudes(scale):
    rng = np.random.default_rng(5)
    for _ in range(40):
        a = rng.integers(-100, 100, 2)
        b = rng.integers(-100, 100, 2)
        k = int(rng.integers(-3, 4))
        c = a + k * (b - a)
        # exactly collinear, scaled (power of two: exact; decimal: rounded, so whatever
        # the exact sign is, it must be reproduced)
        p = [float(v) * scale for v in (*a, *b, *c)]
        if math.log2(scale).is_integer() and max(abs(v) for v in (*a, *b, *c)) * scale < 1e307:
            assert check_orient(*p) == 0
        else:
            check_orient(*p)
        for v in ulp_neighbours(p[4]):
            check_orient(*p[:4], v, p[5])
        # random mantissas at this magnitude
        r = rng.uniform(-1, 1, 6) * scale
        check_orient(*r)
        t = rng.uniform(-1, 2)
        check_orient(r[0], r[1], r[2], r[3], r[0] + t * (r[2] - r[0]), r[1] + t * (r[3] - r[1]))


@pytest.mark.parametrize("scale", SCALES)
def test_incircle_extreme_magnitudes(scale):
    rng = np.random.default_rng(6)
    for quad in _cocircular_quads(CIRCLE_4225, 15, seed=7):
        p = [float(v) * scale for xy in quad for v in xy]
        if math.log2(scale).is_integer():
            assert check_incircle(*p) == 0
        else:
            check_incircle(*p)
        for i in (6, 7):
            for v in ulp_neighbours(p[i]):
                q = list(p)
                q[i] = v
                assert check_incircle(*q) != 0 or not math.log2(scale).is_integer()
        # nearly cocircular random mantissas at this magnitude
        for _ in range(4):
            th = rng.uniform(0, 2 * np.pi, 4)
            q = [float(v) * scale for t in th for v in (0.3 + np.cos(t), -0.2 + np.sin(t))]
            check_incircle(*q)


def test_mixed_magnitudes():
    # magnitudes differing by ~1e100 (orient2d) / ~1e60 (incircle) in one call
    rng = np.random.default_rng(8)
    for _ in range(200):
        big, tiny = rng.uniform(-1, 1, 2) * 1e50, rng.uniform(-1, 1, 2) * 1e-50
        check_orient(big[0], tiny[0], tiny[1], big[1], big[0] * 0.5, tiny[0] * 0.5)
        check_orient(tiny[0], tiny[1], big[0], big[1], -big[0], -big[1])
        check_orient(tiny[0], tiny[1], np.nextafter(big[0], 0), big[1], -big[0], -big[1])
        b, t = rng.uniform(-1, 1, 4) * 1e30, rng.uniform(-1, 1, 4) * 1e-30
        check_incircle(b[0], t[0], t[1], b[1], -b[0], t[2], t[3], -b[1])
        check_incircle(t[0], t[1], t[2], t[3], b[0], b[1], 0.0, 0.0)


@SETTINGS
@given(st.tuples(*[any_coord] * 6))
def test_orient_any_finite(p):
    check_orient(*p)


@SETTINGS
@given(st.tuples(*[any_coord] * 8))
def test_incircle_any_finite(p):
    check_incircle(*p)


def test_mixed_magnitudes_beyond_float_expansions():
    # 5.0 next to +-5e-324: the exact value needs ~2**-2148 resolution (big-int path)
    for quad in _cocircular_quads(CIRCLE_25, 30, seed=10):
        p = [float(v) for xy in quad for v in xy]
        for i in range(8):
            if p[i] == 0.0:
                for v in (5e-324, -5e-324, 2.0**-1022):
                    q = list(p)
                    q[i] = v
                    assert check_incircle(*q) != 0
    for a in CIRCLE_25:
        p = (0.0, 0.0, float(a[0]), float(a[1]), float(-a[0]), float(-a[1]))
        assert check_orient(*p) == 0
        for v in (5e-324, -5e-324, 1e-300):
            check_orient(v, 0.0, *p[2:])
            check_orient(0.0, v, *p[2:])


def test_coordinates_near_float_max():
    # differences overflow float64 here; the result must still be exact
    m = 1.7e308
    assert check_orient(m, -m, -m, m, 0.0, 0.0) == 0
    assert check_orient(m, m, -m, -m, 0.0, 0.0) == 0
    for v in ulp_neighbours(0.0):
        check_orient(m, -m, -m, m, v, 0.0)
    s = 2.0**1016  # 65 * 2**1016 < max
    for quad in _cocircular_quads(CIRCLE_4225, 20, seed=11):
        p = [float(v) * s for xy in quad for v in xy]
        assert check_incircle(*p) == 0
        q = list(p)
        q[6] = np.nextafter(q[6], np.inf)
        check_incircle(*q)
    rng = np.random.default_rng(12)
    for _ in range(100):
        check_orient(*(rng.uniform(-1.0, 1.0, 6) * m))
        check_incircle(*(rng.uniform(-1.0, 1.0, 8) * m))


@SMALL
@given(st.tuples(*[coord] * 8), st.integers(-1074, 900))
def test_big_integer_path_direct(p, e):
    # the last-resort big-integer evaluation on ordinary (scaled) inputs
    s = 2.0**e
    q = [v * s for v in p]
    assert sgn(_orient2d_big(*q[:6])) == orient_ref(*q[:6])
    assert sgn(_incircle_big(*q)) == incircle_ref(*q)


@pytest.mark.parametrize("off", OFFSETS[:3])
def test_big_integer_path_degenerate(off):
    for quad in _cocircular_quads(CIRCLE_4225, 20, seed=13):
        p = [off[i % 2] + float(v) for i, v in enumerate(v for xy in quad for v in xy)]
        assert _incircle_big(*p) == 0.0
        q = list(p)
        q[7] = np.nextafter(q[7], -np.inf)
        assert sgn(_incircle_big(*q)) == incircle_ref(*q) != 0
        a, b = quad[0], quad[1]
        o = [
            off[0] + a[0],
            off[1] + a[1],
            off[0] + b[0],
            off[1] + b[1],
            off[0] + 3 * b[0] - 2 * a[0],
            off[1] + 3 * b[1] - 2 * a[1],
        ]
        assert _orient2d_big(*o) == 0.0
        i = 5 if a[0] != b[0] else 4  # move c off the line (non-vertical: in y)
        o[i] = np.nextafter(o[i], np.inf)
        assert sgn(_orient2d_big(*o)) == orient_ref(*o) != 0


_limb_buffer = _make_stack_buffer(_NC + 8, numba.types.int64)


@numba.njit
def _limbs_of(x, lmin):
    """_big_from_double into the middle of a sentinel-filled stack buffer: (sign, the
    limbs, number of sentinels overwritten outside the result's limbs)."""
    buf = _limb_buffer()
    for i in range(_NC + 8):
        buf[i] = -7
    s, n = _big_from_double(x, lmin, _ptr_add(buf, 4))
    limbs = np.empty(n, np.int64)
    for i in range(n):
        limbs[i] = buf[4 + i]
    clobbered = 0
    for i in range(4):
        clobbered += buf[i] != -7
    for i in range(4 + n + 1, _NC + 8):  # (one limb past n may hold a zero carry)
        clobbered += buf[i] != -7
    return s, limbs, clobbered


@pytest.mark.parametrize(
    ("x", "lmin"),
    [(1.0, 0), (-1.0, -3), (1.5, -1), (2.0**60, 0), (5e-324, -1074), (1.0, -1074), (3.0, -40)],
)
def test_big_from_double_stays_inside_its_row(x, lmin):
    # a value whose lowest set bit lies above 2**lmin used to write zero limbs below
    # out[0], clobbering whatever preceded the row on the stack
    s, limbs, clobbered = _limbs_of(x, lmin)
    assert clobbered == 0
    assert s == (1 if x > 0 else -1)
    assert sum(int(v) << (30 * i) for i, v in enumerate(limbs)) == Fraction(abs(x)) * 2**-lmin


# ----------------------------------------------------------------------------- from njit
@numba.njit
def _signs_in_loop(p6, p8):
    o = np.empty(p6.shape[0], np.int64)
    c = np.empty(p8.shape[0], np.int64)
    for i in range(p6.shape[0]):
        r = orient2d(p6[i, 0], p6[i, 1], p6[i, 2], p6[i, 3], p6[i, 4], p6[i, 5])
        o[i] = (r > 0) - (r < 0)
    for i in range(p8.shape[0]):
        r = incircle(p8[i, 0], p8[i, 1], p8[i, 2], p8[i, 3], p8[i, 4], p8[i, 5], p8[i, 6], p8[i, 7])
        c[i] = (r > 0) - (r < 0)
    return o, c


def test_callable_from_njit():
    rng = np.random.default_rng(9)
    p6 = rng.integers(0, 4, size=(500, 6)).astype(np.float64) + 5e5
    p8 = rng.integers(0, 4, size=(500, 8)).astype(np.float64) + 5e6
    o, c = _signs_in_loop(p6, p8)
    assert [orient_ref(*r) for r in p6] == list(o)
    assert [incircle_ref(*r) for r in p8] == list(c)


def test_no_heap_allocation():
    # NRT allocation counters (need NUMBA_NRT_STATS=1 at import, hence a subprocess):
    # fast, exact and big-integer paths must not allocate.
    code = textwrap.dedent("""
        import numba, numpy as np
        from numba.core.runtime import rtsys
        from tin.predicates import orient2d, incircle

        @numba.njit
        def run(p6, p8):
            s = 0.0
            for i in range(p6.shape[0]):
                s += orient2d(p6[i, 0], p6[i, 1], p6[i, 2], p6[i, 3], p6[i, 4], p6[i, 5])
            for i in range(p8.shape[0]):
                s += incircle(p8[i, 0], p8[i, 1], p8[i, 2], p8[i, 3],
                              p8[i, 4], p8[i, 5], p8[i, 6], p8[i, 7])
            return s

        @numba.njit
        def run0(p6, p8):
            return p6[0, 0] + p8[0, 0]

        p6 = np.array([[0, 0, 1, 1, 2, 2], [0.1, 0.1, 0.2, 0.2, 0.30000000000000004, 0.3],
                       [5.0, 0, 5e-324, 5, 0, 0], [0.3, 0.1, 0.7, 0.2, 0.5, 0.9]])
        p8 = np.array([[-4, -3, 4, -3, 5, 0, 5e-324, 5], [0, 0, 1, 0, 1, 1, 0, 1],
                       [1e-300, 0, 0, 1e-300, -1e-300, 0, 0, -1e-300],
                       [0.1, 0.2, 0.7, 0.3, 0.5, 0.9, 0.3, 0.31]])
        p6 = np.repeat(p6, 100, axis=0)
        p8 = np.repeat(p8, 100, axis=0)
        run(p6, p8)
        run0(p6, p8)
        a = rtsys.get_allocation_stats().alloc
        run0(p6, p8)
        b = rtsys.get_allocation_stats().alloc
        run(p6, p8)
        c = rtsys.get_allocation_stats().alloc
        print(b - a, c - b)
    """)
    env = dict(os.environ, NUMBA_NRT_STATS="1")
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    baseline, with_predicates = map(int, out.stdout.split())
    assert with_predicates == baseline  # only the argument arrays' wrappers


# Integer shortcut: small integer differences are decided by the float determinant itself.
int_span_ic = st.integers(-4096, 4096)
int_offsets = st.sampled_from([0, 5_000_000, -3_000_000, 2**52, 2**60])


@SETTINGS
@given(st.tuples(*[int_span_ic] * 8), int_offsets)
def test_incircle_small_integers_at_the_span_limit(p, off):
    """Coordinates up to the 2**12 span around d, shifted by large integers; many of these
    are cocircular or nearly so, which is where the float filter fails."""
    q = [float(v + off) if i % 2 == 0 else float(v - off) for i, v in enumerate(p)]
    assert all(math.isfinite(v) for v in q)
    check_incircle(*q)


@SETTINGS
@given(st.tuples(*[st.integers(-(2**26), 2**26)] * 6), int_offsets)
def test_orient_integers_at_the_span_limit(p, off):
    q = [float(v + off) for v in p]
    check_orient(*q)


def test_integer_grid_circle_quads_exact_zero():
    """All 4-subsets of integer points on x^2+y^2 = 4225, offset to UTM size: exact 0."""
    pts = [(x + 500_000, y + 5_000_000) for x, y in circle_points(65**2)][:12]
    for a, b, c, d in itertools.combinations(pts, 4):
        assert incircle(*a, *b, *c, *d) == 0.0


def test_near_cocircular_large_integer_circles():
    """Lattice points of the circle of radius 1105 (over 100 of them), the fourth point nudged
    by up to 1 in x and y, at a UTM-size offset: the exact zeros and the tiny nonzero
    determinants are where the float filter gives way to the integer shortcut."""
    pts = circle_points(1105**2)
    assert len(pts) >= 100
    rng = np.random.default_rng(0)
    signs = []
    off = 5_000_000
    for _ in range(600):
        a, b, c, d = (pts[i] for i in rng.choice(len(pts), 4, replace=False))
        dx, dy = d[0] + int(rng.integers(-1, 2)), d[1] + int(rng.integers(-1, 2))
        q = (
            a[0] + off,
            a[1] - off,
            b[0] + off,
            b[1] - off,
            c[0] + off,
            c[1] - off,
            dx + off,
            dy - off,
        )
        signs.append(check_incircle(*q))
    assert {-1, 0, 1} <= set(signs)

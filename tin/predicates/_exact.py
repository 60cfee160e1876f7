"""The exact paths: ``orient2d_exact`` and ``incircle_exact``, without any float filter.

Both compute the differences to the last point exactly (two_diff pairs), rescale them by
a power of two 2**k so that every two_product of the determinant stays exactly
representable (no underflow, no overflow), evaluate the determinant with float64
expansions on stack buffers (:mod:`tin.predicates._expansion`) and scale the result
back by 2**(-2k) (orient2d, degree 2) or 2**(-4k) (incircle, degree 4). If no single
power of two fits -- the magnitudes in one call span more than about 2**1036 (orient2d)
or 2**512 (incircle), or a difference overflows -- they fall back to big integers
(:mod:`tin.predicates._bigint`).

Sign conventions as :func:`tin.predicates.orient2d` (> 0 when a, b, c are
counter-clockwise) and :func:`tin.predicates.incircle` (> 0 when d is inside the circle
through counter-clockwise a, b, c); the sign is exact for every finite input and the
result is exactly 0.0 iff the determinant is zero.
"""

from __future__ import annotations

import numba
from numba import types

from tin.predicates._bigint import _incircle_big, _orient2d_big
from tin.predicates._expansion import (
    _expansion_product,
    _expansion_sum,
    _expansion_value,
    _fit_exponent,
    _rows_as_expansions,
    _two_diff,
    _unscale,
)
from tin.predicates._stack import (
    _F8,
    _FP,
    _IC_SIG,
    _IP,
    _O2_SIG,
    _external_call,
    _make_stack_buffer,
    _ptr_add,
)

# Exact-path ranges for difference components. If every nonzero component c of every
# difference has its lowest set bit >= 2**LOWBIT and |c| < 2**EMAX, all two_product /
# two_sum results of the degree-2 (orient2d) or degree-4 (incircle) expansion
# computation are exactly representable: everything stays on the 2**-1074 grid (so
# gradual underflow is exact) and below ~2**1004 (no overflow).
_O2_EMAX = 500
_O2_LOWBIT = -536  # 2 * -536 = -1072 >= -1074
_O2_HUGE = 2.0**_O2_EMAX
_O2_TINY = 2.0 ** (_O2_LOWBIT + 52)  # |c| >= this  implies  lowbit(c) >= _O2_LOWBIT
_IC_EMAX = 245
_IC_LOWBIT = -267  # 4 * -267 = -1068 >= -1074
_IC_HUGE = 2.0**_IC_EMAX
_IC_TINY = 2.0 ** (_IC_LOWBIT + 52)

_buf4 = _make_stack_buffer(4)
_buf8 = _make_stack_buffer(8)
_buf16 = _make_stack_buffer(16)
_buf32 = _make_stack_buffer(32)
_buf512 = _make_stack_buffer(512)
_buf1536 = _make_stack_buffer(1536)
_ibuf8 = _make_stack_buffer(8, types.int64)


def _orient2d_exact(ax, ay, bx, by, cx, cy):
    """The body of :func:`orient2d_exact`, compiled once as a C function (see below)."""
    # the differences as rows of one buffer: 0 acx, 1 acy, 2 bcx, 3 bcy (row r at 2r)
    dif = _buf8()
    dif[0], dif[1] = _two_diff(ax, cx)
    dif[2], dif[3] = _two_diff(ay, cy)
    dif[4], dif[5] = _two_diff(bx, cx)
    dif[6], dif[7] = _two_diff(by, cy)
    k, ok = _fit_exponent(dif, 8, _O2_TINY, _O2_HUGE, _O2_EMAX, _O2_LOWBIT)
    if not ok:
        return _orient2d_big(ax, ay, bx, by, cx, cy)
    dlen = _ibuf8()
    _rows_as_expansions(dif, 4, k, dlen)

    # det = acx * bcy - acy * bcx
    left = _buf8()
    right = _buf8()
    work = _buf8()
    tmp = _buf4()
    det = _buf16()
    acx = _ptr_add(dif, 0)
    acy = _ptr_add(dif, 2)
    bcx = _ptr_add(dif, 4)
    bcy = _ptr_add(dif, 6)
    n_left = _expansion_product(acx, dlen[0], bcy, dlen[3], left, work, tmp)
    n_right = _expansion_product(acy, dlen[1], bcx, dlen[2], right, work, tmp)
    for i in range(n_right):
        right[i] = -right[i]
    n_det = _expansion_sum(left, n_left, right, n_right, det)
    return _unscale(_expansion_value(det, n_det), -2 * k)


@numba.njit(_F8(_FP, _IP), cache=True)
def _lifted_determinant(dif, dlen):
    """incircle's determinant from the six difference expansions of incircle_exact.

    det = alift * (bdx*cdy - cdx*bdy) + blift * (cdx*ady - adx*cdy)
        + clift * (adx*bdy - bdx*ady),   with  xlift = xdx^2 + xdy^2
    Returns a float with its exact sign (see ``_expansion_value``).
    """
    s1 = _buf8()
    s2 = _buf8()
    w8 = _buf8()
    t4 = _buf4()
    lift = _buf16()
    cross = _buf16()
    term = _buf512()
    w512 = _buf512()
    t32 = _buf32()
    acc = _buf1536()
    nxt = _buf1536()
    n_acc = 0
    for t in range(3):
        # term_t = lift_t * (ux * vy - vx * uy), (t; u, v) = (a; b, c), (b; c, a), (c; a, b)
        x = 2 * t
        u = 2 * ((t + 1) % 3)
        v = 2 * ((t + 2) % 3)
        tx = _ptr_add(dif, 2 * x)
        ty = _ptr_add(dif, 2 * (x + 1))
        ux = _ptr_add(dif, 2 * u)
        uy = _ptr_add(dif, 2 * (u + 1))
        vx = _ptr_add(dif, 2 * v)
        vy = _ptr_add(dif, 2 * (v + 1))
        n1 = _expansion_product(tx, dlen[x], tx, dlen[x], s1, w8, t4)
        n2 = _expansion_product(ty, dlen[x + 1], ty, dlen[x + 1], s2, w8, t4)
        n_l = _expansion_sum(s1, n1, s2, n2, lift)
        if n_l == 0:
            continue
        n1 = _expansion_product(ux, dlen[u], vy, dlen[v + 1], s1, w8, t4)
        n2 = _expansion_product(vx, dlen[v], uy, dlen[u + 1], s2, w8, t4)
        for i in range(n2):
            s2[i] = -s2[i]
        n_c = _expansion_sum(s1, n1, s2, n2, cross)
        if n_c == 0:
            continue
        n_t = _expansion_product(lift, n_l, cross, n_c, term, w512, t32)
        n_acc = _expansion_sum(acc, n_acc, term, n_t, nxt)
        acc, nxt = nxt, acc
    return _expansion_value(acc, n_acc)


def _incircle_exact(ax, ay, bx, by, cx, cy, dx, dy):
    """The body of :func:`incircle_exact`, compiled once as a C function (see below)."""
    # the differences as rows of one buffer: 0 adx, 1 ady, 2 bdx, 3 bdy, 4 cdx, 5 cdy
    # (row r at 2r)
    dif = _buf16()
    dif[0], dif[1] = _two_diff(ax, dx)
    dif[2], dif[3] = _two_diff(ay, dy)
    dif[4], dif[5] = _two_diff(bx, dx)
    dif[6], dif[7] = _two_diff(by, dy)
    dif[8], dif[9] = _two_diff(cx, dx)
    dif[10], dif[11] = _two_diff(cy, dy)
    k, ok = _fit_exponent(dif, 12, _IC_TINY, _IC_HUGE, _IC_EMAX, _IC_LOWBIT)
    if not ok:
        return _incircle_big(ax, ay, bx, by, cx, cy, dx, dy)
    dlen = _ibuf8()
    _rows_as_expansions(dif, 6, k, dlen)
    return _unscale(_lifted_determinant(dif, dlen), -4 * k)


# The exact paths are compiled once each, as C functions reached by name (see
# _stack._external_call), and orient2d_exact / incircle_exact call them. As njit
# functions called by the filters' C functions, the whole expansion and big-integer code
# was optimized by LLVM twice, once in each (about 1 s of a cold compile, measured); the
# code and its results are the same.
_orient2d_exact_call = _external_call("tin_orient2d_exact", _O2_SIG, _orient2d_exact)
_incircle_exact_call = _external_call("tin_incircle_exact", _IC_SIG, _incircle_exact)


@numba.njit(_O2_SIG, cache=True)
def orient2d_exact(ax, ay, bx, by, cx, cy):
    """Exact orient2d, without the float filter.

    > 0 if a, b, c are counter-clockwise, < 0 if clockwise, exactly 0.0 if collinear;
    the sign is exact for all finite inputs (see :mod:`tin.predicates`).
    """
    return _orient2d_exact_call(ax, ay, bx, by, cx, cy)


@numba.njit(_IC_SIG, cache=True)
def incircle_exact(ax, ay, bx, by, cx, cy, dx, dy):
    """Exact incircle, without the float filter.

    For a, b, c counter-clockwise: > 0 if d is strictly inside their circumcircle, < 0 if
    outside, exactly 0.0 if cocircular (the sign flips if a, b, c are clockwise); the
    sign is exact for all finite inputs (see :mod:`tin.predicates`).
    """
    return _incircle_exact_call(ax, ay, bx, by, cx, cy, dx, dy)

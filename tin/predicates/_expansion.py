"""Floating-point expansion arithmetic (Shewchuk 1997), and the rescaling into its exact range.

An *expansion* is a float64 buffer and a length: components in increasing magnitude,
nonoverlapping, none of them zero (the value zero has length 0); its value is the exact
sum of its components. The routines here read and write expansions through raw pointers
into stack buffers (see :mod:`tin.predicates._stack`) and preserve those properties:

* error-free operations: ``_two_sum``, ``_fast_two_sum``, ``_two_diff`` and Dekker's
  ``_two_product_presplit`` (split with ``SPLITTER`` = 2**27 + 1);
* ``_scale_expansion``, ``_expansion_sum`` (Shewchuk's fast expansion sum) and
  ``_expansion_product``, all zero-eliminating; ``_expansion_value`` reads back a float
  with the exact sign;
* rescaling: an expansion computation is exact only while no two_product underflows or
  overflows. ``_fit_exponent`` finds a power of two 2**k that moves every component of
  the input differences into the range the caller names (or reports that none exists,
  and the caller takes the big-integer path); ``_unscale`` maps the result back.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types

from tin.predicates._stack import _F8, _FP, _I8, _IP, _jit, _ptr_add

SPLITTER = 2.0**27 + 1.0  # Dekker split for 53-bit mantissas


# --------------------------------------------------------------------------- error-free ops
@_jit
def _fast_two_sum(a, b):
    """x + y == a + b exactly, x = fl(a + b); requires |a| >= |b| (or a == 0)."""
    x = a + b
    bv = x - a
    return x, b - bv


@_jit
def _two_sum(a, b):
    """x + y == a + b exactly, x = fl(a + b)."""
    x = a + b
    bv = x - a
    av = x - bv
    return x, (a - av) + (b - bv)


@_jit
def _two_diff(a, b):
    """x + y == a - b exactly, x = fl(a - b)."""
    x = a - b
    bv = a - x
    av = x + bv
    return x, (a - av) + (bv - b)


@_jit
def _split(a):
    """a == hi + lo with hi, lo of at most 26 significant bits each (Dekker)."""
    c = SPLITTER * a
    abig = c - a
    hi = c - abig
    return hi, a - hi


@_jit
def _two_product_presplit(a, b, bhi, blo):
    """x + y == a * b exactly, x = fl(a * b); (bhi, blo) = _split(b)."""
    x = a * b
    ahi, alo = _split(a)
    err1 = x - ahi * bhi
    err2 = err1 - alo * bhi
    err3 = err2 - ahi * blo
    return x, alo * blo - err3


# --------------------------------------------------------------------------- expansions
# An expansion is (pointer, length): components in increasing magnitude, nonoverlapping,
# no zero components (the value zero has length 0). All routines preserve that.
@numba.njit(_I8(_FP, _I8, _F8, _FP), cache=True)
def _scale_expansion(e, elen, b, h):
    """h = e * b (zero-eliminated); returns len(h) <= 2 * elen. h must not alias e."""
    if elen == 0 or b == 0.0:
        return 0
    bhi, blo = _split(b)
    q, hh = _two_product_presplit(e[0], b, bhi, blo)
    n = 0
    if hh != 0.0:
        h[n] = hh
        n += 1
    for i in range(1, elen):
        p1, p0 = _two_product_presplit(e[i], b, bhi, blo)
        s, hh = _two_sum(q, p0)
        if hh != 0.0:
            h[n] = hh
            n += 1
        q, hh = _fast_two_sum(p1, s)
        if hh != 0.0:
            h[n] = hh
            n += 1
    if q != 0.0:
        h[n] = q
        n += 1
    return n


@numba.njit(_I8(_FP, _I8, _FP, _I8, _FP), cache=True)
def _expansion_sum(e, elen, f, flen, h):
    """h = e + f (Shewchuk's fast expansion sum, zero-eliminated); returns len(h).

    h must not alias e or f; len(h) <= elen + flen.
    """
    if elen == 0:
        for i in range(flen):
            h[i] = f[i]
        return flen
    if flen == 0:
        for i in range(elen):
            h[i] = e[i]
        return elen
    ei = 0
    fi = 0
    enow = e[0]
    fnow = f[0]
    if abs(fnow) > abs(enow):
        q = enow
        ei = 1
    else:
        q = fnow
        fi = 1
    n = 0
    # Shewchuk takes the first merge step with fast_two_sum (its precondition holds
    # there); two_sum gives the same (exact) pair, so one loop does every step.
    while ei < elen and fi < flen:
        enow = e[ei]
        fnow = f[fi]
        if abs(fnow) > abs(enow):
            q, hh = _two_sum(q, enow)
            ei += 1
        else:
            q, hh = _two_sum(q, fnow)
            fi += 1
        if hh != 0.0:
            h[n] = hh
            n += 1
    while ei < elen:
        q, hh = _two_sum(q, e[ei])
        ei += 1
        if hh != 0.0:
            h[n] = hh
            n += 1
    while fi < flen:
        q, hh = _two_sum(q, f[fi])
        fi += 1
        if hh != 0.0:
            h[n] = hh
            n += 1
    if q != 0.0:
        h[n] = q
        n += 1
    return n


@numba.njit(_I8(_FP, _I8, _FP, _I8, _FP, _FP, _FP), cache=True)
def _expansion_product(e, elen, f, flen, out, work, tmp):
    """out = e * f; returns len(out) <= 2 * elen * flen.

    ``work`` needs the same capacity as ``out``; ``tmp`` needs 2 * max(elen, flen).
    None of the buffers may alias e or f.
    """
    if elen == 0 or flen == 0:
        return 0
    if elen < flen:  # scale the longer expansion by each part of the shorter
        e, f = f, e
        elen, flen = flen, elen
    if flen == 1:
        return _scale_expansion(e, elen, f[0], out)
    # ping-pong between out and work so that the final sum lands in out
    if (flen - 1) % 2 == 0:
        acc = out
        other = work
    else:
        acc = work
        other = out
    n = _scale_expansion(e, elen, f[0], acc)
    for i in range(1, flen):
        m = _scale_expansion(e, elen, f[i], tmp)
        n = _expansion_sum(acc, n, tmp, m, other)
        acc, other = other, acc
    return n


@_jit
def _as_expansion(hi, lo, h):
    """Store the two_diff pair (hi, lo) as a zero-eliminated expansion; returns length."""
    if lo != 0.0:
        h[0] = lo
        h[1] = hi
        return 2
    if hi != 0.0:
        h[0] = hi
        return 1
    return 0


@numba.njit(_F8(_FP, _I8), cache=True)
def _expansion_value(e, elen):
    """A float with the exact sign of the expansion and roughly its magnitude."""
    if elen == 0:
        return 0.0
    top = e[elen - 1]
    s = 0.0
    for i in range(elen):
        s += e[i]
    if (s > 0.0) == (top > 0.0) and s != 0.0:
        return s
    return top


# --------------------------------------------------------------------------- rescaling
@_jit
def _exp_lowbit(c):
    """For finite c != 0: (e, lb) with |c| < 2**e and lowest set bit of c equal to 2**lb."""
    m, e = math.frexp(c)
    mi = np.int64(abs(m) * 9007199254740992.0)  # 53-bit integer mantissa, exact
    low = mi & (-mi)
    _, le = math.frexp(float(low))  # low == 2**(le - 1)
    return e, e - 54 + le


@_jit
def _in_range(c, tiny, huge):
    a = abs(c)
    return c == 0.0 or (a >= tiny and a < huge)


@numba.njit(types.Tuple((_I8, types.boolean))(_FP, _I8, _I8, _I8), cache=True)
def _scale_exponent(comps, n, emax_allowed, lowbit_allowed):
    """Power-of-two exponent k that moves all nonzero comps[:n] into the exact range.

    Returns (k, True), or (0, False) if some component is not finite or the components
    span too wide a range for any single k (the caller then uses big integers).
    """
    emax = -100000
    lowmin = 100000
    for i in range(n):
        c = comps[i]
        if not abs(c) < math.inf:
            return 0, False
        if c != 0.0:
            e, lb = _exp_lowbit(c)
            if e > emax:
                emax = e
            if lb < lowmin:
                lowmin = lb
    if emax == -100000:
        return 0, True
    k_lo = lowbit_allowed - lowmin
    k_hi = emax_allowed - emax
    if k_lo > k_hi:
        return 0, False
    if k_lo > 0:
        return k_lo, True
    if k_hi < 0:
        return k_hi, True
    return 0, True


@_jit
def _unscale(v, k):
    """v * 2**k, but never rounding a nonzero v to zero (the sign is what matters)."""
    if k == 0 or v == 0.0:
        return v
    r = math.ldexp(v, k)
    if r == 0.0:
        return math.copysign(5e-324, v)
    return r


# _fit_exponent and _rows_as_expansions are inlined (numba IR) into the exact predicates:
# there the loops have constant trip counts and LLVM unrolls them. Called out of line,
# orient2d_exact on nearly collinear input took ~6 % longer (59.5 vs 56.1 ns a call).
@numba.njit(
    types.Tuple((_I8, types.boolean))(_FP, _I8, _F8, _F8, _I8, _I8), cache=True, inline="always"
)
def _fit_exponent(comps, n, tiny, huge, emax_allowed, lowbit_allowed):
    """Power-of-two exponent k that moves all nonzero comps[:n] into the exact range.

    ``tiny <= |c| < huge`` is a quick sufficient test for a component c to be in range
    already; if every component passes it (or is zero), the answer is (0, True) without
    looking at exponents. Otherwise as :func:`_scale_exponent`.
    """
    for i in range(n):
        if not _in_range(comps[i], tiny, huge):
            return _scale_exponent(comps, n, emax_allowed, lowbit_allowed)
    return 0, True


@numba.njit(types.void(_FP, _I8, _I8, _IP), cache=True, inline="always")
def _rows_as_expansions(dif, nrows, k, dlen):
    """Turn two_diff pairs into expansions, in place, scaled by 2**k.

    On entry row r holds a difference as its two_diff pair (hi, lo) = (dif[2r],
    dif[2r + 1]); on exit dif[2r : 2r + dlen[r]] is the zero-eliminated expansion of
    (hi + lo) * 2**k (exact: k comes from :func:`_fit_exponent`).
    """
    for r in range(nrows):
        hi = dif[2 * r]
        lo = dif[2 * r + 1]
        if k != 0:
            hi = math.ldexp(hi, k)
            lo = math.ldexp(lo, k)
        dlen[r] = _as_expansion(hi, lo, _ptr_add(dif, 2 * r))

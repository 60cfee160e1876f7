"""Big-integer last resort of the exact predicates.

Used for inputs whose magnitudes are too spread out for float64 expansions (e.g. 5.0 and
5e-324 in one call: no single power of two moves every difference into the expansions'
exact range) or whose differences overflow (|coordinates| near 1.8e308). Every finite
double is an integer multiple of 2**-1074, so after scaling by 2**-L (L the lowest set
bit over all coordinates) the coordinates are integers below 2**2098, and the
determinant is evaluated exactly with sign-magnitude big integers: 30-bit limbs in int64
(so limb products plus carries never overflow), on stack buffers (14-21 KB, no heap).
Slow (~5-25 microseconds a call) but only reachable with such extreme inputs.

``_orient2d_big`` and ``_incircle_big`` have the signatures and sign conventions of
:func:`tin.predicates.orient2d` and :func:`tin.predicates.incircle`; they return NaN if
a coordinate is not finite.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types

from tin.predicates._expansion import _exp_lowbit
from tin.predicates._stack import (
    _F8,
    _FP,
    _I8,
    _IC_SIG,
    _IP,
    _O2_SIG,
    _external_call,
    _make_stack_buffer,
    _ptr_add,
)

_LIMB = 30
_LMASK = (1 << _LIMB) - 1
_NC = 72  # limbs for a coordinate or a difference (< 2**2100)
_NP = 146  # a product of two differences, or a sum of two such products
_NT = 300  # a product of two _NP numbers, or a sum of three such products

_ibuf8 = _make_stack_buffer(8, types.int64)
_ibuf_rows = _make_stack_buffer(8 * _NC, types.int64)
_ibuf_p = _make_stack_buffer(_NP, types.int64)
_ibuf_t = _make_stack_buffer(_NT, types.int64)
_buf8 = _make_stack_buffer(8)  # float64: the coordinates of one call


@numba.njit(types.UniTuple(_I8, 2)(_F8, _I8, _IP), cache=True)
def _big_from_double(x, lmin, out):
    """out = |x| * 2**-lmin as limbs (an integer since lmin <= lowbit(x)).

    Returns (sign, length).
    """
    if x == 0.0:
        return 0, 0
    m, e = math.frexp(x)
    v = np.int64(abs(m) * 9007199254740992.0)  # |x| = v * 2**(e - 53)
    sh = e - 53 - lmin
    if sh < 0:
        # v has at least -sh trailing zero bits (lmin <= lowbit(x)): drop them, so that
        # no limb is written below out[0]
        v >>= -sh
        sh = 0
    idx = sh // _LIMB
    off = sh % _LIMB
    for i in range(idx):
        out[i] = 0
    n = idx
    out[n] = (v & ((np.int64(1) << (_LIMB - off)) - 1)) << off
    v >>= _LIMB - off
    n += 1
    while v != 0:
        out[n] = v & _LMASK
        v >>= _LIMB
        n += 1
    while n > 0 and out[n - 1] == 0:
        n -= 1
    return (1 if x > 0.0 else -1), n


@numba.njit(_I8(_IP, _I8, _IP, _I8), cache=True)
def _mag_cmp(a, na, b, nb):
    if na != nb:
        return 1 if na > nb else -1
    for i in range(na - 1, -1, -1):
        if a[i] != b[i]:
            return 1 if a[i] > b[i] else -1
    return 0


@numba.njit(_I8(_IP, _I8, _IP, _I8, _IP), cache=True)
def _mag_add(a, na, b, nb, out):
    if na < nb:
        a, b = b, a
        na, nb = nb, na
    carry = 0
    for i in range(na):
        t = a[i] + carry
        if i < nb:
            t += b[i]
        out[i] = t & _LMASK
        carry = t >> _LIMB
    n = na
    if carry:
        out[n] = carry
        n += 1
    return n


@numba.njit(_I8(_IP, _I8, _IP, _I8, _IP), cache=True)
def _mag_sub(a, na, b, nb, out):
    """out = a - b for magnitudes a >= b."""
    borrow = 0
    for i in range(na):
        t = a[i] - borrow
        if i < nb:
            t -= b[i]
        if t < 0:
            t += 1 << _LIMB
            borrow = 1
        else:
            borrow = 0
        out[i] = t
    n = na
    while n > 0 and out[n - 1] == 0:
        n -= 1
    return n


@numba.njit(_I8(_IP, _I8, _IP, _I8, _IP), cache=True)
def _mag_mul(a, na, b, nb, out):
    if na == 0 or nb == 0:
        return 0
    for i in range(na + nb):
        out[i] = 0
    for i in range(na):
        ai = a[i]
        carry = 0
        if ai != 0:
            for j in range(nb):
                t = out[i + j] + ai * b[j] + carry
                out[i + j] = t & _LMASK
                carry = t >> _LIMB
        out[i + nb] = carry
    n = na + nb
    while n > 0 and out[n - 1] == 0:
        n -= 1
    return n


@numba.njit(types.UniTuple(_I8, 2)(_I8, _IP, _I8, _I8, _IP, _I8, _IP), cache=True)
def _big_add(sa, a, na, sb, b, nb, out):
    """out = sa*|a| + sb*|b| (sa, sb in {-1, 0, 1}); returns (sign, length).

    out must not alias a or b.
    """
    if na == 0 or sa == 0:
        for i in range(nb):
            out[i] = b[i]
        return (sb if nb else 0), nb
    if nb == 0 or sb == 0:
        for i in range(na):
            out[i] = a[i]
        return sa, na
    if sa == sb:
        return sa, _mag_add(a, na, b, nb, out)
    c = _mag_cmp(a, na, b, nb)
    if c == 0:
        return 0, 0
    if c > 0:
        return sa, _mag_sub(a, na, b, nb, out)
    return sb, _mag_sub(b, nb, a, na, out)


@numba.njit(_F8(_I8, _IP, _I8, _I8), cache=True)
def _big_value(s, a, n, scale_exp):
    """A float with sign s approximating |a| * 2**scale_exp, kept nonzero (0.0 if s == 0)."""
    if s == 0 or n == 0:
        return 0.0
    top = 0.0
    lo = max(0, n - 3)
    for i in range(n - 1, lo - 1, -1):
        top = top * 1073741824.0 + a[i]
    e = min(max(lo * _LIMB + scale_exp, -1200), 1100)
    r = math.ldexp(top, e)
    if r == 0.0:
        r = 5e-324
    return r if s > 0 else -r


_NOT_FINITE = 1 << 40  # what _big_coords returns for a NaN or inf value


@numba.njit(_I8(_FP, _I8, _IP, _IP, _IP), cache=True)
def _big_coords(vals, n, rows, sg, ln):
    """Convert vals[:n] to big integers in rows[i*_NC:...] scaled by 2**-L (L the lowest
    set bit over all nonzero values); sign/length into sg/ln. Returns L, or _NOT_FINITE
    if some value is not finite."""
    lmin = 100000
    for i in range(n):
        c = vals[i]
        if not abs(c) < math.inf:
            return _NOT_FINITE
        if c != 0.0:
            _, lb = _exp_lowbit(c)
            if lb < lmin:
                lmin = lb
    if lmin == 100000:
        lmin = 0
    for i in range(n):
        s, m = _big_from_double(vals[i], lmin, _ptr_add(rows, i * _NC))
        sg[i] = s
        ln[i] = m
    return lmin


@numba.njit(_I8(_F8, _F8, _F8, _F8, _F8, _F8, _F8, _F8, _IP, _IP, _IP), cache=True)
def _big_differences(ax, ay, bx, by, cx, cy, dx, dy, drows, dsg, dln):
    """The differences a - d, b - d, c - d as big integers scaled by 2**-L.

    Row r of ``drows`` (at offset r * _NC; sign dsg[r], length dln[r]) receives
    0 adx, 1 ady, 2 bdx, 3 bdy, 4 cdx, 5 cdy. Returns L as :func:`_big_coords` (or
    _NOT_FINITE).
    """
    vals = _buf8()
    vals[0] = ax
    vals[1] = ay
    vals[2] = bx
    vals[3] = by
    vals[4] = cx
    vals[5] = cy
    vals[6] = dx
    vals[7] = dy
    rows = _ibuf_rows()
    sg = _ibuf8()
    ln = _ibuf8()
    lmin = _big_coords(vals, 8, rows, sg, ln)
    if lmin == _NOT_FINITE:
        return lmin
    for r in range(6):
        j = 6 + r % 2
        row_r = _ptr_add(rows, r * _NC)
        row_j = _ptr_add(rows, j * _NC)
        dsg[r], dln[r] = _big_add(
            sg[r], row_r, ln[r], -sg[j], row_j, ln[j], _ptr_add(drows, r * _NC)
        )
    return lmin


def _orient2d_big_body(ax, ay, bx, by, cx, cy):
    """orient2d evaluated with big integers (see the module docstring)."""
    # d = c: rows 0 acx, 1 acy, 2 bcx, 3 bcy (4, 5 are zero);  det = acx*bcy - acy*bcx
    drows = _ibuf_rows()
    dsg = _ibuf8()
    dln = _ibuf8()
    lmin = _big_differences(ax, ay, bx, by, cx, cy, cx, cy, drows, dsg, dln)
    if lmin == _NOT_FINITE:
        return math.nan
    p1 = _ibuf_p()
    p2 = _ibuf_p()
    det = _ibuf_t()
    acx = _ptr_add(drows, 0)
    acy = _ptr_add(drows, _NC)
    bcx = _ptr_add(drows, 2 * _NC)
    bcy = _ptr_add(drows, 3 * _NC)
    n1 = _mag_mul(acx, dln[0], bcy, dln[3], p1)
    n2 = _mag_mul(acy, dln[1], bcx, dln[2], p2)
    s, m = _big_add(dsg[0] * dsg[3], p1, n1, -dsg[1] * dsg[2], p2, n2, det)
    return _big_value(s, det, m, 2 * lmin)


def _incircle_big_body(ax, ay, bx, by, cx, cy, dx, dy):
    """incircle evaluated with big integers (see the module docstring)."""
    # rows 0 adx, 1 ady, 2 bdx, 3 bdy, 4 cdx, 5 cdy
    drows = _ibuf_rows()
    dsg = _ibuf8()
    dln = _ibuf8()
    lmin = _big_differences(ax, ay, bx, by, cx, cy, dx, dy, drows, dsg, dln)
    if lmin == _NOT_FINITE:
        return math.nan
    p1 = _ibuf_p()
    p2 = _ibuf_p()
    lift = _ibuf_p()
    cross = _ibuf_p()
    term = _ibuf_t()
    acc = _ibuf_t()
    nxt = _ibuf_t()
    s_acc = 0
    n_acc = 0
    for t in range(3):
        # term_t = lift_t * (ux * vy - vx * uy), (t; u, v) = (a; b, c), (b; c, a), (c; a, b)
        x = 2 * t
        u = 2 * ((t + 1) % 3)
        v = 2 * ((t + 2) % 3)
        tx = _ptr_add(drows, x * _NC)
        ty = _ptr_add(drows, (x + 1) * _NC)
        ux = _ptr_add(drows, u * _NC)
        uy = _ptr_add(drows, (u + 1) * _NC)
        vx = _ptr_add(drows, v * _NC)
        vy = _ptr_add(drows, (v + 1) * _NC)
        n1 = _mag_mul(tx, dln[x], tx, dln[x], p1)
        n2 = _mag_mul(ty, dln[x + 1], ty, dln[x + 1], p2)
        sl, nl = _big_add(1, p1, n1, 1, p2, n2, lift)
        n1 = _mag_mul(ux, dln[u], vy, dln[v + 1], p1)
        n2 = _mag_mul(vx, dln[v], uy, dln[u + 1], p2)
        sc, nc = _big_add(dsg[u] * dsg[v + 1], p1, n1, -dsg[v] * dsg[u + 1], p2, n2, cross)
        if sl == 0 or sc == 0:
            continue
        nt = _mag_mul(lift, nl, cross, nc, term)
        s_acc, n_acc = _big_add(s_acc, acc, n_acc, sl * sc, term, nt, nxt)
        acc, nxt = nxt, acc
    return _big_value(s_acc, acc, n_acc, 4 * lmin)


# Compiled once each as C functions reached by name (see _stack._external_call), which
# the exact paths and the njit entry points below call: linked into the exact paths, the
# big-integer code was optimized by LLVM again in each of them.
_orient2d_big_call = _external_call("tin_orient2d_big", _O2_SIG, _orient2d_big_body)
_incircle_big_call = _external_call("tin_incircle_big", _IC_SIG, _incircle_big_body)


@numba.njit(_O2_SIG, cache=True)
def _orient2d_big(ax, ay, bx, by, cx, cy):
    """orient2d evaluated with big integers (see the module docstring)."""
    return _orient2d_big_call(ax, ay, bx, by, cx, cy)


@numba.njit(_IC_SIG, cache=True)
def _incircle_big(ax, ay, bx, by, cx, cy, dx, dy):
    """incircle evaluated with big integers (see the module docstring)."""
    return _incircle_big_call(ax, ay, bx, by, cx, cy, dx, dy)

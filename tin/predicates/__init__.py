"""Exact adaptive geometric predicates (orient2d, incircle), compiled with numba.

Method: J. R. Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast Robust
Geometric Predicates" (Discrete Comput. Geom. 18, 1997). Each predicate first evaluates
the determinant in plain float64 on translated differences and accepts the result when it
clears Shewchuk's forward error bound (``ccwerrboundA`` / ``iccerrboundA``, plus a tiny
absolute term for gradual underflow); otherwise it falls back to an exact evaluation with
floating-point expansion arithmetic (two_sum, two_diff, Dekker two_product with splitter
2**27 + 1, zero-eliminating fast expansion sum and scale expansion).

Public functions (all ``numba.njit`` with explicit float64 signatures, so they can be
called from Python or from other njit code; ints are converted to float64):

``orient2d(ax, ay, bx, by, cx, cy) -> float``
    ``> 0`` if a, b, c are in counter-clockwise (CCW) order, ``< 0`` if clockwise,
    exactly ``0.0`` if collinear. The value approximates twice the signed area,
    ``(ax-cx)*(by-cy) - (ay-cy)*(bx-cx)``.
``incircle(ax, ay, bx, by, cx, cy, dx, dy) -> float``
    For a, b, c in CCW order: ``> 0`` if d lies strictly inside their circumcircle,
    ``< 0`` if strictly outside, exactly ``0.0`` if the four points are cocircular.
    If a, b, c are clockwise the sign is reversed. The value approximates the lifted
    determinant ``det[[adx, ady, adx**2+ady**2], [bdx, ...], [cdx, ...]]`` with
    ``adx = ax - dx`` etc.
``orient2d_exact``, ``incircle_exact``
    Same signatures and conventions, but always take the exact path (no float filter).
    They are the fallbacks of the two above and are used by the tests.

Guarantees
----------
* The SIGN is exact for every finite float64 input (including subnormals, huge values
  and inputs mixing both); the magnitude is only approximate (the filtered float value,
  or the leading part of the exact result, clamped to stay nonzero and of the right sign
  when the true value under/overflows the float64 range -- so it may be +-inf or
  +-5e-324). The result is exactly ``0.0`` iff the exact determinant of the given float64
  values is zero. NaN/inf inputs give unspecified results (not an exception).
* How: the float filters keep an absolute allowance for products that underflow and
  never accept an overflowed (inf/NaN) evaluation. The exact path computes the
  differences exactly (two_diff), rescales them by a power of two so that every
  two_product stays exactly representable (no underflow, no overflow) and evaluates the
  determinant with float64 expansions. If no single power of two fits -- the magnitudes
  in one call span more than about 2**1036 (orient2d) / 2**512 (incircle), e.g.
  ``5.0`` next to ``5e-324``, or a difference overflows (|coords| near 1.8e308) -- it
  falls back to exact big-integer arithmetic (slow, ~5-25 microseconds, but only
  reachable with such extreme inputs).

Performance
-----------
The fast path is straight-line float code with no allocation (~20 flops for orient2d,
~55 for incircle; LLVM inlines ``orient2d`` into njit callers, ``incircle`` stays a
cheap call). The exact paths never touch the heap either (verified with numba's NRT
allocation counters in the tests): their scratch buffers are fixed-size stack slots (an
``alloca`` intrinsic; ~34 KB for incircle_exact, 14-21 KB for the big-integer fallbacks)
handed to the expansion routines as raw pointers. With zero elimination the expansions
stay a few components long when differences and products are exact (integer grids,
nearby UTM coordinates where Sterbenz makes the differences exact). Measured in an njit
loop (2-core shared machine): orient2d ~13 ns on random input; incircle ~22 ns on random
input, ~120-180 ns on cocircular integer-grid quadruples (exact path); orient2d ~28 ns on
collinear integer-grid triples.

All functions are pure (no global state) and thread-safe.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["orient2d", "incircle", "orient2d_exact", "incircle_exact"]

# --------------------------------------------------------------------------- constants
EPS = 2.0**-53  # half an ulp of 1.0 (unit roundoff)
SPLITTER = 2.0**27 + 1.0  # Dekker split for 53-bit mantissas
CCW_ERRBOUND_A = (3.0 + 16.0 * EPS) * EPS
ICC_ERRBOUND_A = (10.0 + 96.0 * EPS) * EPS
# Extra absolute error allowance for gradual underflow in the float filters: a product
# that lands in the subnormal range may be off by up to 2**-1075 (absolute). 2**-1070 is
# 32 such units, several times what can accumulate (see the filters).
_UF = 2.0**-1070
# The filters add a larger allowance, 2**-1000, instead: still a sound (more generous)
# bound, and a normal number. With 2**-1070 itself every call computed with subnormals,
# which x86 runs through microcode assists (about 10x slower predicates). Determinants
# below ~2**-1000 simply take the exact path.
_UF_FILTER = 2.0**-1000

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

_jit = numba.njit(cache=True)
_F8 = types.float64
_I8 = types.int64
_FP = types.CPointer(types.float64)
_IP = types.CPointer(types.int64)
_O2_SIG = _F8(_F8, _F8, _F8, _F8, _F8, _F8)
_IC_SIG = _F8(_F8, _F8, _F8, _F8, _F8, _F8, _F8, _F8)


# --------------------------------------------------------------------------- stack buffers
def _make_stack_buffer(n, dtype=types.float64):
    """An intrinsic returning a pointer to ``n`` elements of ``dtype`` on the stack.

    The alloca is emitted in the entry block of the function being compiled, so it is a
    static stack slot (no per-call cost, no heap). The pointer is only valid inside that
    function (and the functions it calls); it must never be returned or stored.
    """

    @intrinsic
    def _stack_buffer(typingctx):
        sig = types.CPointer(dtype)()

        def codegen(context, builder, signature, args):
            return cgutils.alloca_once(builder, context.get_data_type(dtype), size=n)

        return sig, codegen

    return _stack_buffer


@intrinsic
def _ptr_add(typingctx, ptr, offset):
    """ptr + offset (in elements) for a CPointer."""
    if not isinstance(ptr, types.CPointer) or not isinstance(offset, types.Integer):
        return None
    sig = ptr(ptr, types.intp)

    def codegen(context, builder, signature, args):
        return builder.gep(args[0], [args[1]])

    return sig, codegen


_buf2 = _make_stack_buffer(2)
_buf4 = _make_stack_buffer(4)
_buf8 = _make_stack_buffer(8)
_buf16 = _make_stack_buffer(16)
_buf32 = _make_stack_buffer(32)
_buf512 = _make_stack_buffer(512)
_buf1536 = _make_stack_buffer(1536)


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
    if ei < elen and fi < flen:
        enow = e[ei]
        fnow = f[fi]
        if abs(fnow) > abs(enow):
            q, hh = _fast_two_sum(enow, q)
            ei += 1
        else:
            q, hh = _fast_two_sum(fnow, q)
            fi += 1
        if hh != 0.0:
            h[n] = hh
            n += 1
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


# --------------------------------------------------------------------------- big integers
# Last-resort exact path for inputs whose magnitudes are too spread out for float64
# expansions (e.g. 5.0 and 5e-324 in one call) or whose differences overflow. Every
# finite double is an integer multiple of 2**-1074, so after scaling by 2**-L (L the
# lowest set bit over all coordinates) the coordinates are integers below 2**2098 and
# the determinant is evaluated exactly with sign-magnitude big integers (30-bit limbs in
# int64, so limb products plus carries never overflow).
_LIMB = 30
_LMASK = (1 << _LIMB) - 1
_NC = 72  # limbs for a coordinate or a difference (< 2**2100)
_NP = 146  # a product of two differences, or a sum of two such products
_NT = 300  # a product of two _NP numbers, or a sum of three such products

_ibuf8 = _make_stack_buffer(8, types.int64)
_ibuf_rows = _make_stack_buffer(8 * _NC, types.int64)
_ibuf_p = _make_stack_buffer(_NP, types.int64)
_ibuf_t = _make_stack_buffer(_NT, types.int64)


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


@numba.njit(_I8(_FP, _I8, _IP, _IP, _IP), cache=True)
def _big_coords(vals, n, rows, sg, ln):
    """Convert vals[:n] to big integers in rows[i*_NC:...] scaled by 2**-L (L the lowest
    set bit over all nonzero values); sign/length into sg/ln. Returns L, or a huge
    sentinel if some value is not finite."""
    lmin = 100000
    for i in range(n):
        c = vals[i]
        if not abs(c) < math.inf:
            return 1 << 40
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


@numba.njit(_O2_SIG, cache=True)
def _orient2d_big(ax, ay, bx, by, cx, cy):
    vals = _buf8()
    vals[0] = ax
    vals[1] = ay
    vals[2] = bx
    vals[3] = by
    vals[4] = cx
    vals[5] = cy
    rows = _ibuf_rows()
    sg = _ibuf8()
    ln = _ibuf8()
    lmin = _big_coords(vals, 6, rows, sg, ln)
    if lmin == 1 << 40:
        return math.nan
    # differences 0 acx, 1 acy, 2 bcx, 3 bcy  (coordinate rows 0 ax, 1 ay, ... 5 cy)
    drows = _ibuf_rows()
    dsg = _ibuf8()
    dln = _ibuf8()
    for k in range(4):
        j = 4 + (k % 2)
        s, m = _big_add(
            sg[k],
            _ptr_add(rows, k * _NC),
            ln[k],
            -sg[j],
            _ptr_add(rows, j * _NC),
            ln[j],
            _ptr_add(drows, k * _NC),
        )
        dsg[k] = s
        dln[k] = m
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


@numba.njit(_IC_SIG, cache=True)
def _incircle_big(ax, ay, bx, by, cx, cy, dx, dy):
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
    if lmin == 1 << 40:
        return math.nan
    # differences 0 adx, 1 ady, 2 bdx, 3 bdy, 4 cdx, 5 cdy
    drows = _ibuf_rows()
    dsg = _ibuf8()
    dln = _ibuf8()
    for k in range(6):
        j = 6 + (k % 2)
        s, m = _big_add(
            sg[k],
            _ptr_add(rows, k * _NC),
            ln[k],
            -sg[j],
            _ptr_add(rows, j * _NC),
            ln[j],
            _ptr_add(drows, k * _NC),
        )
        dsg[k] = s
        dln[k] = m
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


# --------------------------------------------------------------------------- orient2d
# Integer shortcut of the slow paths. If every coordinate is an integer and every
# difference to the last point is at most SPAN in magnitude, the differences are exact
# (integers, or Sterbenz) and so is every product and sum of the float determinant:
# orient2d's terms stay below 2 * SPAN**2 = 2**53 for SPAN = 2**26, incircle's below
# 3 * (2 * SPAN**2) * (2 * SPAN**2) < 2**53 for SPAN = 2**12. The float ``det`` is then
# the exact determinant, and its sign (or its zero) can be returned at once. Regular
# integer grids - cocircular everywhere - take this path instead of expansions.
_O2_INT_SPAN = 2.0**26
_IC_INT_SPAN = 2.0**12


@numba.njit(cache=True, inline="always")
def _small_integer_differences(ax, ay, bx, by, cx, cy, dx, dy, span):
    if not (
        abs(ax - dx) <= span
        and abs(ay - dy) <= span
        and abs(bx - dx) <= span
        and abs(by - dy) <= span
        and abs(cx - dx) <= span
        and abs(cy - dy) <= span
    ):
        return False
    return (
        ax == math.floor(ax)
        and ay == math.floor(ay)
        and bx == math.floor(bx)
        and by == math.floor(by)
        and cx == math.floor(cx)
        and cy == math.floor(cy)
        and dx == math.floor(dx)
        and dy == math.floor(dy)
    )


@numba.njit(_O2_SIG, cache=True)
def orient2d_exact(ax, ay, bx, by, cx, cy):
    """Exact orient2d, without the float filter.

    > 0 if a, b, c are counter-clockwise, < 0 if clockwise, exactly 0.0 if collinear;
    the sign is exact for all finite inputs (see the module docstring).
    """
    k = 0
    acx, acxt = _two_diff(ax, cx)
    bcx, bcxt = _two_diff(bx, cx)
    acy, acyt = _two_diff(ay, cy)
    bcy, bcyt = _two_diff(by, cy)
    if not (
        _in_range(acx, _O2_TINY, _O2_HUGE)
        and _in_range(acxt, _O2_TINY, _O2_HUGE)
        and _in_range(bcx, _O2_TINY, _O2_HUGE)
        and _in_range(bcxt, _O2_TINY, _O2_HUGE)
        and _in_range(acy, _O2_TINY, _O2_HUGE)
        and _in_range(acyt, _O2_TINY, _O2_HUGE)
        and _in_range(bcy, _O2_TINY, _O2_HUGE)
        and _in_range(bcyt, _O2_TINY, _O2_HUGE)
    ):
        comps = _buf8()
        comps[0] = acx
        comps[1] = acxt
        comps[2] = bcx
        comps[3] = bcxt
        comps[4] = acy
        comps[5] = acyt
        comps[6] = bcy
        comps[7] = bcyt
        k, ok = _scale_exponent(comps, 8, _O2_EMAX, _O2_LOWBIT)
        if not ok:
            return _orient2d_big(ax, ay, bx, by, cx, cy)
        if k != 0:
            acx = math.ldexp(acx, k)
            acxt = math.ldexp(acxt, k)
            bcx = math.ldexp(bcx, k)
            bcxt = math.ldexp(bcxt, k)
            acy = math.ldexp(acy, k)
            acyt = math.ldexp(acyt, k)
            bcy = math.ldexp(bcy, k)
            bcyt = math.ldexp(bcyt, k)

    e_acx = _buf2()
    e_bcx = _buf2()
    e_acy = _buf2()
    e_bcy = _buf2()
    n_acx = _as_expansion(acx, acxt, e_acx)
    n_bcx = _as_expansion(bcx, bcxt, e_bcx)
    n_acy = _as_expansion(acy, acyt, e_acy)
    n_bcy = _as_expansion(bcy, bcyt, e_bcy)

    left = _buf8()
    right = _buf8()
    work = _buf8()
    tmp = _buf4()
    det = _buf16()
    n_left = _expansion_product(e_acx, n_acx, e_bcy, n_bcy, left, work, tmp)
    n_right = _expansion_product(e_acy, n_acy, e_bcx, n_bcx, right, work, tmp)
    for i in range(n_right):
        right[i] = -right[i]
    n_det = _expansion_sum(left, n_left, right, n_right, det)
    return _unscale(_expansion_value(det, n_det), -2 * k)


@numba.njit(cache=True)
def _orient2d_slow(ax, ay, bx, by, cx, cy, det):
    """orient2d once the filter could not decide (kept out of line: callers inline only
    the filter). ``det`` is the filter's float determinant."""
    acx = ax - cx
    bcx = bx - cx
    acy = ay - cy
    bcy = by - cy
    if (acx == 0.0 or bcy == 0.0) and (acy == 0.0 or bcx == 0.0):
        return 0.0  # both products exactly zero (e.g. axis-aligned collinear)
    if _small_integer_differences(ax, ay, bx, by, cx, cy, cx, cy, _O2_INT_SPAN):
        return det  # integer arithmetic below 2**53: det above is exact
    return orient2d_exact(ax, ay, bx, by, cx, cy)


@numba.njit(_O2_SIG, cache=True, inline="always")
def orient2d(ax, ay, bx, by, cx, cy):
    """Orientation of the triangle (a, b, c), with exact sign.

    Returns a float that is > 0 if a, b, c are in counter-clockwise order, < 0 if
    clockwise and exactly 0.0 if they are collinear. The value approximates
    ``(ax - cx) * (by - cy) - (ay - cy) * (bx - cx)`` (twice the signed area); only the
    sign is guaranteed (exact for all finite inputs). Float filter (Shewchuk's
    ccwerrboundA) with an exact fallback (:func:`orient2d_exact`).
    """
    acx = ax - cx
    bcx = bx - cx
    acy = ay - cy
    bcy = by - cy
    detleft = acx * bcy
    detright = acy * bcx
    det = detleft - detright
    # Shewchuk's bound on |det|'s rounding error, plus the underflow allowance (a product
    # that rounded to 0 may have underflowed). Branch-free: Shewchuk's early exit for
    # products of opposite signs is covered by the bound too (then |det| ~ detsum), and
    # its sign tests are coin tosses in a point-location walk. '>' (not '>=') so that an
    # overflowed bound of inf never accepts.
    detsum = abs(detleft) + abs(detright)
    errbound = CCW_ERRBOUND_A * detsum + _UF_FILTER
    if abs(det) > errbound:
        return det
    return _orient2d_slow(ax, ay, bx, by, cx, cy, det)


# --------------------------------------------------------------------------- incircle
@numba.njit(_IC_SIG, cache=True)
def incircle_exact(ax, ay, bx, by, cx, cy, dx, dy):
    """Exact incircle, without the float filter.

    For a, b, c counter-clockwise: > 0 if d is strictly inside their circumcircle, < 0 if
    outside, exactly 0.0 if cocircular (the sign flips if a, b, c are clockwise); the
    sign is exact for all finite inputs (see the module docstring).
    """
    k = 0
    adx, adxt = _two_diff(ax, dx)
    bdx, bdxt = _two_diff(bx, dx)
    cdx, cdxt = _two_diff(cx, dx)
    ady, adyt = _two_diff(ay, dy)
    bdy, bdyt = _two_diff(by, dy)
    cdy, cdyt = _two_diff(cy, dy)
    if not (
        _in_range(adx, _IC_TINY, _IC_HUGE)
        and _in_range(adxt, _IC_TINY, _IC_HUGE)
        and _in_range(bdx, _IC_TINY, _IC_HUGE)
        and _in_range(bdxt, _IC_TINY, _IC_HUGE)
        and _in_range(cdx, _IC_TINY, _IC_HUGE)
        and _in_range(cdxt, _IC_TINY, _IC_HUGE)
        and _in_range(ady, _IC_TINY, _IC_HUGE)
        and _in_range(adyt, _IC_TINY, _IC_HUGE)
        and _in_range(bdy, _IC_TINY, _IC_HUGE)
        and _in_range(bdyt, _IC_TINY, _IC_HUGE)
        and _in_range(cdy, _IC_TINY, _IC_HUGE)
        and _in_range(cdyt, _IC_TINY, _IC_HUGE)
    ):
        comps = _buf16()
        comps[0] = adx
        comps[1] = adxt
        comps[2] = bdx
        comps[3] = bdxt
        comps[4] = cdx
        comps[5] = cdxt
        comps[6] = ady
        comps[7] = adyt
        comps[8] = bdy
        comps[9] = bdyt
        comps[10] = cdy
        comps[11] = cdyt
        k, ok = _scale_exponent(comps, 12, _IC_EMAX, _IC_LOWBIT)
        if not ok:
            return _incircle_big(ax, ay, bx, by, cx, cy, dx, dy)
        if k != 0:
            adx = math.ldexp(adx, k)
            adxt = math.ldexp(adxt, k)
            bdx = math.ldexp(bdx, k)
            bdxt = math.ldexp(bdxt, k)
            cdx = math.ldexp(cdx, k)
            cdxt = math.ldexp(cdxt, k)
            ady = math.ldexp(ady, k)
            adyt = math.ldexp(adyt, k)
            bdy = math.ldexp(bdy, k)
            bdyt = math.ldexp(bdyt, k)
            cdy = math.ldexp(cdy, k)
            cdyt = math.ldexp(cdyt, k)

    # the six differences as expansions of <= 2 components, rows of one buffer:
    # 0 adx, 1 ady, 2 bdx, 3 bdy, 4 cdx, 5 cdy (row r at offset 2r)
    dif = _buf16()
    dlen = _ibuf8()
    dlen[0] = _as_expansion(adx, adxt, _ptr_add(dif, 0))
    dlen[1] = _as_expansion(ady, adyt, _ptr_add(dif, 2))
    dlen[2] = _as_expansion(bdx, bdxt, _ptr_add(dif, 4))
    dlen[3] = _as_expansion(bdy, bdyt, _ptr_add(dif, 6))
    dlen[4] = _as_expansion(cdx, cdxt, _ptr_add(dif, 8))
    dlen[5] = _as_expansion(cdy, cdyt, _ptr_add(dif, 10))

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

    # det = alift * (bdx*cdy - cdx*bdy) + blift * (cdx*ady - adx*cdy)
    #     + clift * (adx*bdy - bdx*ady),   with  xlift = xdx^2 + xdy^2
    n_acc = 0
    for t in range(3):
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
    return _unscale(_expansion_value(acc, n_acc), -4 * k)


@numba.njit(cache=True)
def _incircle_slow(ax, ay, bx, by, cx, cy, dx, dy, det):
    """incircle once the filter could not decide (kept out of line, see orient2d)."""
    if _small_integer_differences(ax, ay, bx, by, cx, cy, dx, dy, _IC_INT_SPAN):
        return det  # integer arithmetic below 2**53: det above is exact
    return incircle_exact(ax, ay, bx, by, cx, cy, dx, dy)


@numba.njit(_IC_SIG, cache=True, inline="always")
def incircle(ax, ay, bx, by, cx, cy, dx, dy):
    """In-circle test with exact sign.

    For a, b, c in counter-clockwise order, returns a float that is > 0 if d lies
    strictly inside the circle through a, b, c, < 0 if strictly outside and exactly 0.0
    if the four points are cocircular. If a, b, c are clockwise the sign is reversed
    (the value is the lifted 3x3 determinant on the differences a-d, b-d, c-d; only its
    sign is guaranteed, exact for all finite inputs). Float filter (Shewchuk's
    iccerrboundA, plus an underflow term) with an exact fallback (:func:`incircle_exact`).
    """
    adx = ax - dx
    bdx = bx - dx
    cdx = cx - dx
    ady = ay - dy
    bdy = by - dy
    cdy = cy - dy

    bdxcdy = bdx * cdy
    cdxbdy = cdx * bdy
    alift = adx * adx + ady * ady

    cdxady = cdx * ady
    adxcdy = adx * cdy
    blift = bdx * bdx + bdy * bdy

    adxbdy = adx * bdy
    bdxady = bdx * ady
    clift = cdx * cdx + cdy * cdy

    det = alift * (bdxcdy - cdxbdy) + blift * (cdxady - adxcdy) + clift * (adxbdy - bdxady)

    pa = abs(bdxcdy) + abs(cdxbdy)
    pb = abs(cdxady) + abs(adxcdy)
    pc = abs(adxbdy) + abs(bdxady)
    permanent = pa * alift + pb * blift + pc * clift
    # Shewchuk's bound, plus an absolute allowance for products that underflowed: each
    # such product is off by <= 2**-1075 and is multiplied by at most a lift or one of
    # pa, pb, pc afterwards, so the extra error is < 2**-1073 * (sum of lifts + pa + pb
    # + pc) + 2**-1073. Any overflow (even of a difference) makes errbound inf or NaN,
    # and then neither comparison accepts.
    # (with the normal-range allowance _UF_FILTER >= that, see its comment)
    errbound = ICC_ERRBOUND_A * permanent + _UF_FILTER * (
        ((alift + blift) + clift) + ((pa + pb) + pc) + 1.0
    )
    if abs(det) > errbound:
        return det
    return _incircle_slow(ax, ay, bx, by, cx, cy, dx, dy, det)

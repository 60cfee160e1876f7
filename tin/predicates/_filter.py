"""The public predicates: Shewchuk's float filters in front of the exact paths.

Each predicate first evaluates its determinant in plain float64 on translated
differences and returns it when it clears Shewchuk's forward error bound
(``ccwerrboundA`` / ``iccerrboundA``) plus an absolute allowance for gradual underflow.
The filter is straight-line code, inlined into njit callers (``inline="always"``);
what it cannot decide goes to an out-of-line slow path: an integer shortcut (below),
then :func:`tin.predicates._exact.orient2d_exact` / ``incircle_exact``.

Conventions: ``orient2d > 0`` when a, b, c are counter-clockwise; ``incircle > 0`` when
d lies inside the circle through counter-clockwise a, b, c (see :mod:`tin.predicates`).
"""

from __future__ import annotations

import math

import numba

from tin.predicates._exact import incircle_exact, orient2d_exact
from tin.predicates._stack import _F8, _IC_SIG, _O2_SIG, _external_call

EPS = 2.0**-53  # half an ulp of 1.0 (unit roundoff)
CCW_ERRBOUND_A = (3.0 + 16.0 * EPS) * EPS
ICC_ERRBOUND_A = (10.0 + 96.0 * EPS) * EPS
# Absolute error allowance for gradual underflow: a product that lands in the subnormal
# range may be off by up to 2**-1075, a few such errors can accumulate (see the filters).
# 2**-1000 is far more than that -- still a sound bound -- and a normal number: an
# allowance in the subnormal range would make every call compute with subnormals, which
# x86 runs through microcode assists (about 10x slower predicates). Determinants below
# ~2**-1000 simply take the exact path.
_UF_FILTER = 2.0**-1000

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
    """True if all coordinates are integers and all differences to d are <= span."""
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


# The slow paths are C functions that callers reach by name (see _stack._external_call):
# a kernel calling orient2d or incircle then compiles only the filter, not its own copy
# of the whole exact path (which would be linked into it and compiled again).
_orient2d_slow_call = _external_call("tin_orient2d_slow", _F8(*[_F8] * 7), _orient2d_slow)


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
    return _orient2d_slow_call(ax, ay, bx, by, cx, cy, det)


def _incircle_slow(ax, ay, bx, by, cx, cy, dx, dy, det):
    """incircle once the filter could not decide (kept out of line, see orient2d)."""
    if _small_integer_differences(ax, ay, bx, by, cx, cy, dx, dy, _IC_INT_SPAN):
        return det  # integer arithmetic below 2**53: det above is exact
    return incircle_exact(ax, ay, bx, by, cx, cy, dx, dy)


_incircle_slow_call = _external_call("tin_incircle_slow", _F8(*[_F8] * 9), _incircle_slow)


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
    # + pc) + 2**-1073; the bound below uses _UF_FILTER (2**-1000, see its comment) in
    # place of 2**-1073. Any overflow (even of a difference) makes errbound inf or NaN
    # (or det NaN), and then the comparison does not accept.
    errbound = ICC_ERRBOUND_A * permanent + _UF_FILTER * (
        ((alift + blift) + clift) + ((pa + pb) + pc) + 1.0
    )
    if abs(det) > errbound:
        return det
    return _incircle_slow_call(ax, ay, bx, by, cx, cy, dx, dy, det)

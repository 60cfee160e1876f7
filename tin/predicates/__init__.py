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

Modules
-------
``_filter``
    ``orient2d``, ``incircle``: the float filters (error bounds, underflow allowance),
    the integer shortcut of their slow paths.
``_exact``
    ``orient2d_exact``, ``incircle_exact``: rescaled expansion arithmetic.
``_expansion``
    Error-free operations, expansion sum/scale/product, the rescaling exponent.
``_bigint``
    The big-integer last resort.
``_stack``
    numba plumbing: stack-buffer and pointer intrinsics, the float64 signatures, and
    ``_external_call``: the slow paths of the filters are C functions (numba cfuncs)
    that njit callers reach by symbol name, so a kernel using a predicate compiles the
    filter only, not a copy of the exact arithmetic (a much shorter cold compile).
"""

from __future__ import annotations

from tin.predicates._exact import incircle_exact, orient2d_exact
from tin.predicates._filter import incircle, orient2d

__all__ = ["orient2d", "incircle", "orient2d_exact", "incircle_exact"]

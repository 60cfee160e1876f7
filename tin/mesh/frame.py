"""The arithmetic frame of a lifted mesh: a local origin and power-of-two scales.

Every computation on a TIN runs on ``((x - origin_x) * xy_scale, (y - origin_y) *
xy_scale, z * z_scale)``. For projected coordinates such as UTM, subtracting an integer
origin is exact, so interpolation and slopes keep full float64 precision; coordinates
and z whose magnitudes leave [2**-64, 2**64] are also scaled by a power of two (exact).
Two meshes with one frame evaluate a triangle they share to the same bits: a tiled run
gives every tile the run's frame.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from tin._checks import real_number

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["LocalFrame", "check_frame", "local_frame"]


# Coordinates whose magnitude lies outside [2**-64, 2**64] are scaled by a power of two
# (exact) into that range for computing: products of two such numbers, as in a gradient,
# then neither overflow nor lose bits to subnormals. Inside it nothing is scaled, so usual
# data (UTM, degrees, millimetres) computes exactly as given.
_SAFE_EXPONENT = 64


def _safe_scale(magnitude: float) -> float:
    """A power of two that brings ``magnitude`` near 1 if it is extreme, else 1.0."""
    if magnitude == 0.0 or not math.isfinite(magnitude):
        return 1.0
    exponent = math.frexp(magnitude)[1]
    if abs(exponent) <= _SAFE_EXPONENT:
        return 1.0
    # 2**1023 is the largest power of two: a subnormal magnitude (down to 2**-1074) is
    # brought to 2**-51 or more, well inside the safe range.
    return math.ldexp(1.0, min(-exponent, 1023))


class LocalFrame(NamedTuple):
    """The arithmetic frame of a TIN: every computation runs on
    ``((x - origin_x) * xy_scale, (y - origin_y) * xy_scale, z * z_scale)``.

    ``origin_*`` are in CRS units; the scales are powers of two (1.0 for usual data), so
    going into and out of the frame is exact. Two TINs with the same frame evaluate a
    triangle they share to the same bits: a tiled run gives every tile the run's frame
    (:func:`local_frame` of all its points).
    """

    origin_x: float
    origin_y: float
    xy_scale: float
    z_scale: float


def _is_power_of_two(value: float) -> bool:
    return math.isfinite(value) and value > 0.0 and math.frexp(value)[0] == 0.5


def local_frame(
    xy: ArrayLike, z: ArrayLike, origin: tuple[float, float] | None = None
) -> LocalFrame:
    """The frame a TIN of these points computes in (see :class:`LocalFrame`).

    ``xy`` (n, 2) and ``z`` (n,) are all the points of a run, in CRS units. ``origin``
    defaults to the floor of the minimum x and y; the XY scale is decided from the largest
    local coordinate, the z scale from the largest ``|z|`` (:func:`_safe_scale`). The
    decision depends on the whole point set, never on one tile's extent.
    """
    xy = np.asarray(xy, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if origin is None:
        x0, y0 = float(np.floor(xy[:, 0].min())), float(np.floor(xy[:, 1].min()))
    else:
        x0, y0 = (real_number("origin", v) for v in origin)
    reach = max(float(np.abs(xy[:, 0] - x0).max()), float(np.abs(xy[:, 1] - y0).max()))
    return LocalFrame(x0, y0, _safe_scale(reach), _safe_scale(float(np.abs(z).max())))


def check_frame(frame: Any) -> LocalFrame:
    """``frame`` (a :class:`LocalFrame` or a 4-tuple) checked: finite numbers, scales
    powers of two (``ValueError`` otherwise)."""
    try:
        frame = LocalFrame(*(real_number("frame", v) for v in frame))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"frame must be (origin_x, origin_y, xy_scale, z_scale): {exc}") from None
    if not (_is_power_of_two(frame.xy_scale) and _is_power_of_two(frame.z_scale)):
        raise ValueError(f"the scales of a frame must be powers of two, got {frame!r}")
    return frame

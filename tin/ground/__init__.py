"""Ground classification of LiDAR points: which points lie on the bare earth.

    >>> ground = tin.classify_ground(cloud)            # (n,) bool, defaults from the data
    >>> result = tin.ground.classify(xyz, max_angle=20.0)   # the mask and what was used

The method is progressive TIN densification (Axelsson 2000) on tin's own incremental,
exact triangulation (:mod:`tin.ground.ptd` describes each step). Lengths are in metres and
converted to the points' unit (a :class:`~tin.io.PointCloud` in feet: its
``units.horizontal_factor``); a plain (n, 3) array is taken to be in metres unless
``metres_per_unit`` says otherwise. Parameters not given are derived from the data.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from tin._checks import real_number
from tin.errors import DegenerateInputError
from tin.ground.metrics import Agreement, agreement
from tin.ground.ptd import GroundParameters, GroundResult, estimate_spacing, progressive_tin
from tin.progress import ProgressCallback
from tin.suggest import did_you_mean

if TYPE_CHECKING:
    from tin.io.points import PointCloud

__all__ = [
    "DEFAULTS",
    "METHODS",
    "Agreement",
    "GroundParameters",
    "GroundResult",
    "agreement",
    "check_parameters",
    "classify",
    "classify_ground",
]

METHODS = ("auto", "ptd")
"""``"auto"`` is progressive TIN densification with every parameter not given derived
from the data; ``"ptd"`` the same method by name."""

DEFAULTS: dict[str, float | None] = {
    "cell": 40.0,  # m: seed cells, larger than the largest building
    "max_distance": 1.2,  # m: distance to the TIN's plane while densifying
    "max_angle": None,  # degrees: 10 + the seed TIN's 90th-percentile slope, at most 40
    "tolerance": 0.15,  # m: height above the final TIN that is still ground
    "outlier_height": 2.0,  # m: the Z reach of the isolated-point test
    "spacing": None,  # m: mean point spacing (from the data)
    "max_iterations": 200,
}
"""Every parameter and its default (``None``: derived from the data)."""


def classify_ground(
    points: PointCloud | Any,
    *,
    method: str = "auto",
    exclude: Any = None,
    metres_per_unit: float | None = None,
    progress: ProgressCallback | None = None,
    **params: Any,
) -> np.ndarray:
    """Ground (True) or not for every point: an ``(n,)`` bool array.

    ``points`` is an (n, 3) array of x, y, z or a :class:`~tin.io.PointCloud`.
    ``exclude`` (an (n,) bool mask) marks points that are never ground and take no part
    (noise, water). ``params`` are those of :data:`DEFAULTS`, lengths in metres, the angle
    in degrees. Raises ``ValueError`` for an unknown or out-of-range parameter (the message
    names it) and :class:`~tin.DegenerateInputError` (a ``ValueError``) for fewer than 3
    points, NaN or infinite coordinates, or all points at one height.
    """
    return classify(
        points,
        method=method,
        exclude=exclude,
        metres_per_unit=metres_per_unit,
        progress=progress,
        **params,
    ).ground


def classify(
    points: PointCloud | Any,
    *,
    method: str = "auto",
    exclude: Any = None,
    metres_per_unit: float | None = None,
    progress: ProgressCallback | None = None,
    **params: Any,
) -> GroundResult:
    """:func:`classify_ground`, returning the :class:`GroundResult` (the mask, the
    isolated outliers, the parameters used in the points' unit, seeds, rounds, time)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    xyz, unit = _points(points, metres_per_unit)
    usable = _usable(exclude, xyz.shape[0])
    checked = check_parameters(params)
    spacing = checked["spacing"]
    if spacing is None:
        spacing = estimate_spacing(xyz[usable, 0], xyz[usable, 1])
    else:
        spacing = spacing / unit
    if not spacing > 0.0:
        raise DegenerateInputError("ground: the points have no extent in x or y")

    def length(name: str) -> float:
        return float(checked[name]) / unit  # type: ignore[arg-type]

    return progressive_tin(
        xyz,
        usable,
        spacing=spacing,
        cell=max(length("cell"), 4.0 * spacing),
        max_distance=length("max_distance"),
        max_angle=checked["max_angle"],
        tolerance=length("tolerance"),
        outlier_height=length("outlier_height"),
        max_iterations=int(checked["max_iterations"]),  # type: ignore[arg-type]
        progress=progress,
    )


def _points(points: Any, metres_per_unit: float | None) -> tuple[np.ndarray, float]:
    """The (n, 3) float64 coordinates, checked, and the metres per coordinate unit."""
    unit = 1.0
    if hasattr(points, "xyz") and hasattr(points, "units"):
        factor = points.units.horizontal_factor
        unit = float(factor) if factor else 1.0
        points = points.xyz
    if metres_per_unit is not None:
        unit = real_number("metres_per_unit", metres_per_unit, positive=True)
    try:
        xyz = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"points must be an (n, 3) array of numbers: {exc}") from None
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ValueError(f"points must be an (n, 3) array of x, y, z, got shape {xyz.shape}")
    if xyz.shape[0] < 3:
        raise DegenerateInputError(
            f"ground classification needs at least 3 points, got {xyz.shape[0]}"
        )
    # a sum of finite values is finite unless it overflows: then look row by row
    bad = np.empty(0, np.int64)
    if not math.isfinite(float(xyz.sum())):
        bad = np.flatnonzero(~np.isfinite(xyz).all(axis=1))
    if bad.size:
        row = int(bad[0])
        raise DegenerateInputError(
            f"points row {row} = {xyz[row].tolist()} is not finite "
            f"({bad.size:,} rows hold NaN or inf)"
        )
    if float(np.ptp(xyz[:, 2])) == 0.0:
        raise DegenerateInputError(
            f"all {xyz.shape[0]:,} points are at one height (z = {xyz[0, 2]:g}): "
            "nothing to tell ground from"
        )
    return np.ascontiguousarray(xyz), unit


def _usable(exclude: Any, n: int) -> np.ndarray:
    if exclude is None:
        return np.ones(n, np.bool_)
    mask = np.asarray(exclude)
    if mask.shape != (n,) or mask.dtype != np.bool_:
        raise ValueError(f"exclude must be an ({n},) bool array, got {mask.dtype} {mask.shape}")
    usable = ~mask
    if np.count_nonzero(usable) < 3:
        raise DegenerateInputError(
            f"ground classification needs at least 3 points, {int(np.count_nonzero(usable))} "
            "are left after exclude"
        )
    return usable


def check_parameters(params: dict[str, Any]) -> dict[str, float | None]:
    """The parameters with defaults filled in, each checked (``ValueError`` naming it)."""
    for name in params:
        if name not in DEFAULTS:
            raise ValueError(f"unknown ground parameter {name!r}{did_you_mean(name, DEFAULTS)}")
    out = dict(DEFAULTS)
    for name, value in params.items():
        if value is None:
            continue
        if name == "max_angle":
            angle = real_number(name, value, positive=True)
            if angle >= 90.0:
                raise ValueError(f"max_angle must be below 90 degrees, got {value!r}")
            out[name] = angle
        elif name == "max_iterations":
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"max_iterations must be a positive integer, got {value!r}")
            out[name] = int(value)
        else:
            out[name] = real_number(name, value, positive=True)
    if out["tolerance"] is not None and not math.isfinite(float(out["tolerance"])):
        raise ValueError("tolerance must be finite")
    return out

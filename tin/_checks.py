"""Argument checks shared by the public API: each error names the argument and the value.

Numbers must be real numbers (``int``/``float``/numpy scalars; not ``bool``, strings or
complex), so a ``"5"`` from a hand-written config is refused with a clear message instead
of failing deep inside numpy.
"""

from __future__ import annotations

import math
import numbers
import os

__all__ = ["available_memory", "real_number", "format_bytes"]


def real_number(
    name: str,
    value: object,
    *,
    positive: bool = False,
    allow_nan: bool = False,
    low: float | None = None,
    high: float | None = None,
) -> float:
    """``value`` as a float, or ``ValueError`` naming ``name``.

    The value must be finite (NaN too, if ``allow_nan``), ``> 0`` if ``positive``, and
    within ``[low, high]`` where those are given.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    number = float(value)
    if math.isnan(number):
        if allow_nan:
            return number
        raise ValueError(f"{name} must be a finite number, got nan")
    if math.isinf(number):
        raise ValueError(f"{name} must be a finite number, got {number}")
    if positive and number <= 0:
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    if (low is not None and number < low) or (high is not None and number > high):
        raise ValueError(f"{name} must be {_range_text(low, high)}, got {value!r}")
    return number


def _range_text(low: float | None, high: float | None) -> str:
    """``between 0 and 90``, ``at least 0`` or ``at most 1``: a closed range, or one open
    at one end, in words."""
    if low is not None and high is not None:
        return f"between {low} and {high}"
    return f"at least {low}" if low is not None else f"at most {high}"


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), or ``None``
    where the system does not say."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def format_bytes(n: float) -> str:
    """``n`` bytes in binary units: ``"1.5 GiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError("unreachable")

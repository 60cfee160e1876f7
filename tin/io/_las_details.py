"""What ``lasinfo`` shows beyond tin's summary: header fields, VLRs, dimensions, the ranges
of the point attributes, and oddities (return number 0; points outside the header bounds
are refused by the reader itself, as corrupt data or a stale header).

:func:`header_details` reads the header only; :class:`AttributeRanges` accumulates the
ranges chunk by chunk as :func:`tin.io.las.las_info` reads the points.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["AttributeRanges", "header_details"]

# Attribute -> the laspy dimension names that hold it (formats 0-5 and 6-10 differ).
_RANGED = {
    "intensity": ("intensity",),
    "gps_time": ("gps_time",),
    "scan_angle": ("scan_angle", "scan_angle_rank"),
    "point_source_id": ("point_source_id",),
    "red": ("red",),
    "green": ("green",),
    "blue": ("blue",),
}


def header_details(header: Any) -> dict[str, Any]:
    """The header fields ``lasinfo`` prints, the VLRs and the point dimensions."""
    encoding = header.global_encoding
    date = header.creation_date
    vlrs = [
        {
            "user_id": str(v.user_id).strip("\x00 "),
            "record_id": int(v.record_id),
            "description": str(v.description).strip("\x00 "),
        }
        for v in list(header.vlrs) + list(getattr(header, "evlrs", None) or [])
    ]
    return {
        "creation_date": date.isoformat() if date is not None else None,
        "system_identifier": str(header.system_identifier).strip("\x00 "),
        "generating_software": str(header.generating_software).strip("\x00 "),
        "global_encoding": {
            "value": int(encoding.value),
            "gps_time": "adjusted standard" if encoding.gps_time_type else "GPS week time",
            "wkt": bool(getattr(encoding, "wkt", False)),
        },
        "vlrs": vlrs,
        "dimensions": list(header.point_format.dimension_names),
    }


@dataclass
class AttributeRanges:
    """Ranges of intensity, GPS time, scan angle, point source ID and RGB (those the
    point format has) and the count of points with return number 0."""

    ranges: dict[str, list[float]] = field(default_factory=dict)
    return_number_zero: int = 0

    def add(self, chunk: Any) -> None:
        """Widen the ranges by the points of one laspy chunk."""
        names = set(chunk.point_format.dimension_names)
        for key, candidates in _RANGED.items():
            name = next((n for n in candidates if n in names), None)
            if name is None or len(chunk) == 0:
                continue
            values = np.asarray(chunk[name])
            lo, hi = float(values.min()), float(values.max())
            seen = self.ranges.setdefault(key, [lo, hi])
            seen[0], seen[1] = min(seen[0], lo), max(seen[1], hi)
        self.return_number_zero += int(np.count_nonzero(np.asarray(chunk.return_number) == 0))

    def facts(self) -> dict[str, Any]:
        """``{"ranges": {...}, "oddities": {"return_number_zero": n}}``."""
        return {"ranges": self.ranges, "oddities": {"return_number_zero": self.return_number_zero}}

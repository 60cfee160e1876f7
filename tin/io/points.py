"""The point set every reader returns: :class:`PointCloud`, plus :func:`from_array`.

A ``PointCloud`` is deliberately plain: an ``(n, 3)`` float64 ``xyz`` array, the CRS
(a :class:`pyproj.CRS` or ``None``), the units of the coordinates, and what the reader
did (``stats``). Clouds read from LAS/LAZ also keep the raw point records, so that the
filtered points can be written back as LAS/LAZ with every attribute intact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tin._files import input_file_problem
from tin.crs import as_crs
from tin.errors import ReadError, TinWarning
from tin.raster import BoundingBox
from tin.units import Units, units_of

if TYPE_CHECKING:
    import pyproj

__all__ = [
    "PointCloud",
    "ReadStats",
    "SourceGrid",
    "ReadError",
    "TinWarning",
    "from_array",
    "as_crs",
    "reproject_xy",
    "require_input_file",
]


def require_input_file(path: Path) -> None:
    """Raise :class:`ReadError` unless ``path`` is a readable, non-empty file."""
    problem = input_file_problem(path, may_be_empty=False)
    if problem is not None:
        raise ReadError(path, problem)


@dataclass
class ReadStats:
    """What a reader did: points in the file and points removed by each reader filter.

    ``removed`` is ordered in the order the reader's filters are applied; each count is
    of points that were still present when that filter ran.
    """

    points_in_file: int
    removed: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    ground_class: bool | None = None  # classes="auto": whether the file had ground points

    @property
    def points_kept(self) -> int:
        return self.points_in_file - sum(self.removed.values())


@dataclass(frozen=True)
class SourceGrid:
    """The north-up grid whose cell centres a raster reader turned into points.

    ``left`` and ``top`` are the outer edges of the top-left cell, ``xres`` and ``yres``
    the (positive) cell sizes, all in CRS units; ``width`` and ``height`` count cells.
    """

    left: float
    top: float
    xres: float
    yres: float
    width: int
    height: int

    @property
    def bounds(self) -> BoundingBox:
        """Outer edges ``(left, bottom, right, top)`` of the grid (CRS units)."""
        return self.aligned_bounds(self.xres, self.yres)

    def aligned_bounds(self, xres: float, yres: float) -> BoundingBox:
        """BoundingBox of an output grid of ``xres`` x ``yres`` cells anchored at this grid's
        top-left corner and covering it (the last column and row may stick out, as
        ``gdalwarp -tr`` does). At this grid's resolution it is this grid, cell for cell."""
        cols = max(1, math.ceil(self.width * self.xres / xres - 1e-9))
        rows = max(1, math.ceil(self.height * self.yres / yres - 1e-9))
        return BoundingBox(self.left, self.top - rows * yres, self.left + cols * xres, self.top)


@dataclass
class PointCloud:
    """Points as an ``(n, 3)`` float64 array with their CRS, units and provenance.

    Attributes
    ----------
    xyz : (n, 3) float64
        Coordinates; ``z`` is already multiplied by the reader's ``z_factor``.
    crs : pyproj.CRS or None
    units : Units
        Horizontal and vertical units (see :class:`tin.io.units.Units`).
    source : str
        The file read, or ``"<array>"``.
    stats : ReadStats
    records : numpy structured array or None
        Raw LAS point records aligned with ``xyz`` (LAS/LAZ input only).
    las_header : laspy.LasHeader or None
        Header of the LAS/LAZ file the records came from.
    grid : SourceGrid or None
        The raster grid the points are the cell centres of (raster input read without
        reprojection); the pipeline's rasters default to it, so that a DEM read and
        written back at its resolution keeps its shape and transform.
    """

    xyz: np.ndarray
    crs: Any = None
    units: Units = field(default_factory=Units)
    source: str = "<array>"
    stats: ReadStats = field(default_factory=lambda: ReadStats(points_in_file=-1))
    records: np.ndarray | None = None
    las_header: Any = None
    grid: SourceGrid | None = None

    def __post_init__(self) -> None:
        if self.stats is None or self.stats.points_in_file < 0:  # not given: all points
            self.stats = ReadStats(points_in_file=len(self.xyz))

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    @property
    def x(self) -> np.ndarray:
        return self.xyz[:, 0]

    @property
    def y(self) -> np.ndarray:
        return self.xyz[:, 1]

    @property
    def z(self) -> np.ndarray:
        return self.xyz[:, 2]

    @property
    def bounds(self) -> BoundingBox:
        """XY extent ``(left, bottom, right, top)`` as a :class:`tin.BoundingBox` (see
        :attr:`z_range` for z); raises ``ValueError`` if empty."""
        if len(self) == 0:
            raise ValueError("an empty point cloud has no bounds")
        lo = self.xyz.min(axis=0)
        hi = self.xyz.max(axis=0)
        return BoundingBox(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    @property
    def z_range(self) -> tuple[float, float]:
        """``(zmin, zmax)``; raises ``ValueError`` if empty."""
        if len(self) == 0:
            raise ValueError("an empty point cloud has no z range")
        return float(self.xyz[:, 2].min()), float(self.xyz[:, 2].max())

    def field(self, name: str) -> np.ndarray:
        """A LAS dimension of each point (``"classification"``, ``"intensity"``, ...).

        Only clouds read from LAS/LAZ have them; others raise ``KeyError``.
        """
        if self.records is None or self.las_header is None:
            raise KeyError(f"{name!r}: points from {self.source} have no LAS attributes")
        import laspy

        record = laspy.PackedPointRecord(self.records, self.las_header.point_format)
        try:
            return np.asarray(record[name])
        except ValueError:
            raise KeyError(
                f"{name!r} is not a dimension of point format {self.las_header.point_format.id}"
            ) from None

    def take(self, index: Any, xyz: np.ndarray | None = None) -> PointCloud:
        """A new cloud of the rows in ``index`` (records follow); ``xyz`` replaces coordinates."""
        index = np.asarray(index)
        new_xyz = self.xyz[index] if xyz is None else np.ascontiguousarray(xyz, dtype=np.float64)
        if new_xyz.shape[0] != (index.sum() if index.dtype == bool else index.shape[0]):
            raise ValueError("replacement xyz must have one row per selected point")
        records = None if self.records is None else self.records[index]
        return replace(self, xyz=new_xyz, records=records)

    def __repr__(self) -> str:
        crs = "None" if self.crs is None else repr(self.crs.name)
        return f"PointCloud(points={len(self)}, crs={crs}, source={self.source!r})"


def check_window(
    bbox: tuple[float, float, float, float] | None, z_range: tuple[float, float] | None
) -> None:
    """Raise ``ValueError`` for a ``bbox`` that is not four finite numbers with
    xmin <= xmax and ymin <= ymax, or a ``z_range`` not two with zmin <= zmax: an inverted
    window removed every point without a word (a read.* stage refuses it too)."""
    if bbox is not None:
        box = _finite_numbers("bbox", bbox, 4, "(xmin, ymin, xmax, ymax)")
        if not (box[0] <= box[2] and box[1] <= box[3]):
            raise ValueError(
                f"bbox must be (xmin, ymin, xmax, ymax) with xmin <= xmax and ymin <= ymax, "
                f"got {tuple(bbox)!r}"
            )
    if z_range is not None:
        span = _finite_numbers("z_range", z_range, 2, "(zmin, zmax)")
        if not span[0] <= span[1]:
            raise ValueError(
                f"z_range must be (zmin, zmax) with zmin <= zmax, got {tuple(z_range)!r}"
            )


def _finite_numbers(name: str, values: Any, count: int, what: str) -> list[float]:
    try:
        numbers = [float(v) for v in values]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {count} numbers {what}, got {values!r}") from None
    if len(numbers) != count or not all(np.isfinite(numbers)):
        raise ValueError(f"{name} must be {count} finite numbers {what}, got {values!r}")
    return numbers


def crop_and_scale(
    xyz: np.ndarray,
    stats: ReadStats,
    *,
    bbox: tuple[float, float, float, float] | None = None,
    z_range: tuple[float, float] | None = None,
    z_factor: float = 1.0,
    path: object,
) -> np.ndarray:
    """The rows of ``xyz`` inside ``bbox`` (xmin, ymin, xmax, ymax) and ``z_range``
    (zmin, zmax), both inclusive and in the file's units, with Z then multiplied by
    ``z_factor``. The rows removed are counted in ``stats.removed``; a z that the factor
    made infinite is a :class:`ReadError` naming ``path`` (:func:`check_scaled_z`)."""
    keep = np.ones(xyz.shape[0], dtype=bool)
    if bbox is not None:
        inside = (
            (xyz[:, 0] >= bbox[0])
            & (xyz[:, 0] <= bbox[2])
            & (xyz[:, 1] >= bbox[1])
            & (xyz[:, 1] <= bbox[3])
        )
        stats.removed["outside bbox"] = int(np.count_nonzero(~inside))
        keep &= inside
    if z_range is not None:
        inside = (xyz[:, 2] >= z_range[0]) & (xyz[:, 2] <= z_range[1])
        stats.removed["outside z_range"] = int(np.count_nonzero(keep & ~inside))
        keep &= inside
    xyz = np.ascontiguousarray(xyz[keep])
    xyz[:, 2] *= z_factor
    check_scaled_z(xyz, z_factor, path)
    return xyz


def check_scaled_z(xyz: np.ndarray, z_factor: float, path: object) -> None:
    """Raise :class:`ReadError` if ``z_factor`` turned a finite z of ``path``'s points
    (``xyz``, z already multiplied) into infinity: a factor meant for units, too large."""
    if z_factor != 1.0 and xyz.shape[0] and not np.isfinite(xyz[:, 2]).all():
        raise ReadError(
            path,
            f"z times z_factor {z_factor:g} is beyond the largest float; z_factor turns "
            "the Z unit into the XY unit (0.3048 for feet to metres)",
        )


def from_array(xyz: Any, *, crs: Any = None, z_factor: float = 1.0) -> PointCloud:
    """Wrap an ``(n, 3)`` array (x, y, z) as a :class:`PointCloud`.

    Rows must be finite real numbers. ``z`` is multiplied by ``z_factor``. The array is
    copied.
    """
    given = np.asarray(xyz)
    if np.iscomplexobj(given):  # float64 would drop the imaginary part with a warning
        raise ValueError(f"points must be real numbers, got {given.dtype} values")
    arr = np.array(given, dtype=np.float64, copy=True)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3); got {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(f"points row {row} is not finite: {arr[row].tolist()}")
    arr[:, 2] *= z_factor
    crs = as_crs(crs)
    return PointCloud(xyz=arr, crs=crs, units=units_of(crs, z_factor=z_factor), source="<array>")


def _horizontal(crs: pyproj.CRS) -> pyproj.CRS:
    """The horizontal part of a compound CRS (the CRS itself otherwise)."""
    if crs.is_compound:
        return next((c for c in crs.sub_crs_list if not c.is_vertical), crs)
    return crs


def reproject_xy(
    xyz: np.ndarray,
    crs: pyproj.CRS | None,
    crs_out: Any,
    path: object,
    stats: ReadStats,
    vertical: tuple[str, float | None, str] | None = None,
) -> tuple[np.ndarray, pyproj.CRS | None, tuple[str, float | None, str] | None]:
    """``(xyz, crs, vertical)`` after reprojecting XY from ``crs`` to ``crs_out``.

    XY go through pyproj's ``Transformer`` (``always_xy=True``: x is easting or
    longitude); Z is kept as it is, in its unit. ``vertical`` is the file's
    ``(name, metres per unit, source)`` of Z, and the result keeps it (from a compound
    CRS's vertical part, or the XY unit of ``crs`` that Z was assumed to share, when the
    file gave none), so that the Z unit survives a reprojection: Z in feet under a feet
    CRS is still feet after reprojecting to UTM, and the units mismatch check says so.
    ``crs_out=None`` changes nothing. Raises :class:`ReadError` when the file has no CRS
    or points do not transform.
    """
    if crs_out is None:
        return xyz, crs, vertical
    target = as_crs(crs_out)
    if crs is None:
        raise ReadError(path, "crs_out needs the CRS of the points; set crs to say what it is")
    if vertical is None:  # Z keeps the unit it had: say so, as the new CRS cannot
        known = units_of(crs)
        if known.vertical is not None and known.vertical_source == "vertical CRS":
            vertical = (known.vertical, known.vertical_factor, known.vertical_source)
        elif known.vertical is not None and known.vertical_source == "assumed same as XY":
            vertical = (known.vertical, known.vertical_factor, f"XY unit of {crs.name}")
    if target is None or _horizontal(crs).equals(_horizontal(target), ignore_axis_order=True):
        return xyz, crs if target is None else target, vertical
    from pyproj import Transformer

    transformer = Transformer.from_crs(_horizontal(crs), _horizontal(target), always_xy=True)
    x, y = transformer.transform(xyz[:, 0], xyz[:, 1])
    out = np.ascontiguousarray(np.column_stack([x, y, xyz[:, 2]]), dtype=np.float64)
    bad = ~np.isfinite(out[:, :2]).all(axis=1)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ReadError(
            path,
            f"{int(bad.sum()):,} point(s) cannot be reprojected from {crs.name} to "
            f"{target.name}, the first ({xyz[row, 0]!r}, {xyz[row, 1]!r}); is the CRS right?",
        )
    stats.notes.append(f"XY reprojected from {crs.name} to {target.name} (Z kept)")
    return out, target, vertical

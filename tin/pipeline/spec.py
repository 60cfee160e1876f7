"""The stage types a pipeline may use, their options, and how option values are checked.

This module is data: :data:`STAGES` maps each stage ``type`` to a :class:`StageSpec`
listing its options and naming the function that runs it. Validation
(:mod:`tin.pipeline.validate`) and the documentation (``tin stages``) are both generated
from it, so they cannot disagree.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import import_module
from typing import TYPE_CHECKING, Any

from tin.filters import THIN_MODES
from tin.io.las import DEFAULT_CHUNK, GROUND_CLASS, LAS_SUFFIXES, NOISE_CLASSES, RETURNS
from tin.io.raster_points import RASTER_SUFFIXES
from tin.io.text import DELIMITERS
from tin.raster.geotiff import GEOTIFF_DTYPES, GEOTIFF_SUFFIXES
from tin.raster.terrain import HILLSHADE_ALTITUDE, HILLSHADE_AZIMUTH
from tin.surface.bands import (
    BANDS,
    DUPLICATE_POLICIES,
    IDW_DEFAULTS,
    INTERPOLATION_METHODS,
    SLOPE_METHODS,
    SLOPE_UNITS,
)
from tin.surface.export import EXPORT_FORMATS

if TYPE_CHECKING:
    from tin.pipeline.model import Stage
    from tin.pipeline.stages import RunState

__all__ = [
    "Option",
    "StageSpec",
    "STAGES",
    "PIPELINE_OPTIONS",
    "REQUIRED",
    "INHERITED",
    "CATEGORY_ORDER",
    "SIMPLIFY_APPLY_TO",
    "VectorSource",
]


class _Marker:
    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return self.name


REQUIRED = _Marker("REQUIRED")
INHERITED = _Marker("INHERITED")  # taken from the [pipeline] table when not set on the stage

Checker = Callable[[Any], tuple[Any, str | None]]  # value -> (normalised value, problem)


# ---------------------------------------------------------------------------- checkers
def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def string(value: Any) -> tuple[Any, str | None]:
    """string"""
    if not isinstance(value, str):
        return value, f"must be a string, got {_type_name(value)} {value!r}"
    return value, None


def boolean(value: Any) -> tuple[Any, str | None]:
    """true | false"""
    if not isinstance(value, bool):
        return value, f"must be true or false, got {_type_name(value)} {value!r}"
    return value, None


def integer(minimum: int | None = None) -> Checker:
    def check(value: Any) -> tuple[Any, str | None]:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                return value, f"must be an integer, got {_type_name(value)} {value!r}"
        if minimum is not None and value < minimum:
            return value, f"must be at least {minimum}, got {value}"
        return value, None

    check.__doc__ = "integer" + (f" >= {minimum}" if minimum is not None else "")
    return check


def number(
    positive: bool = False,
    allow_nan: bool = False,
    minimum: float | None = None,
    maximum: float | None = None,
) -> Checker:
    def check(value: Any) -> tuple[Any, str | None]:
        if allow_nan and isinstance(value, str) and value.strip().lower() == "nan":
            return math.nan, None
        if not _is_number(value):
            return value, f"must be a number, got {_type_name(value)} {value!r}"
        value = float(value)
        if math.isnan(value) and not allow_nan:
            return value, "must be a number, not nan"
        if math.isinf(value):
            return value, "must be finite"
        if positive and not value > 0:
            return value, f"must be greater than 0, got {value:g}"
        if minimum is not None and value < minimum:
            return value, f"must be at least {minimum:g}, got {value:g}"
        if maximum is not None and value > maximum:
            return value, f"must be at most {maximum:g}, got {value:g}"
        return value, None

    check.__doc__ = (
        "number"
        + (" > 0" if positive else "")
        + (f" >= {minimum:g}" if minimum is not None and maximum is None else "")
        + (f" <= {maximum:g}" if maximum is not None and minimum is None else "")
        + (f" in [{minimum:g}, {maximum:g}]" if None not in (minimum, maximum) else "")
        + (" or nan" if allow_nan else "")
    )
    return check


def choice(*choices: str) -> Checker:
    def check(value: Any) -> tuple[Any, str | None]:
        if value not in choices:
            from tin.suggest import did_you_mean

            hint = did_you_mean(str(value), choices) if isinstance(value, str) else ""
            return value, (
                f"must be one of {', '.join(repr(c) for c in choices)}, got {value!r}{hint}"
            )
        return value, None

    check.__doc__ = " | ".join(repr(c) for c in choices)
    return check


def angle(value: Any) -> tuple[Any, str | None]:
    value, problem = number(positive=True)(value)
    if problem is None and value >= 90.0:
        problem = f"must be below 90 degrees, got {value:g}"
    return value, problem


angle.__doc__ = "degrees, 0 < angle < 90"


def numbers(count: int, what: str, ordered: tuple[tuple[int, int], ...] = ()) -> Checker:
    def check(value: Any) -> tuple[Any, str | None]:
        if (
            not isinstance(value, list)
            or len(value) != count
            or not all(_is_number(v) for v in value)
        ):
            return value, f"must be a list of {count} numbers {what}, got {value!r}"
        value = [float(v) for v in value]
        if not all(math.isfinite(v) for v in value):
            return value, "must hold finite numbers"
        for lo, hi in ordered:
            if not value[lo] < value[hi]:
                return (
                    value,
                    f"must be {what} with {_NAMES[what][lo]} < {_NAMES[what][hi]}, got {value!r}",
                )
        return tuple(value), None

    check.__doc__ = f"[{', '.join(_NAMES[what])}]"
    return check


_NAMES = {
    "[xmin, ymin, xmax, ymax]": ("xmin", "ymin", "xmax", "ymax"),
    "[zmin, zmax]": ("zmin", "zmax"),
    "[left, bottom, right, top]": ("left", "bottom", "right", "top"),
}


def z_range(value: Any) -> tuple[Any, str | None]:
    checked, problem = numbers(2, "[zmin, zmax]")(value)
    if problem is None and not checked[0] <= checked[1]:
        problem = f"must be [zmin, zmax] with zmin <= zmax, got {value!r}"
    return checked, problem


z_range.__doc__ = "[zmin, zmax]"


def classes(value: Any) -> tuple[Any, str | None]:
    if value in ("auto", "all"):
        return value, None
    if (
        isinstance(value, list)
        and value
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        bad = [v for v in value if not 0 <= v <= 255]
        if bad:
            return value, f"class codes are 0-255, got {bad}"
        return tuple(value), None
    return value, f'must be "auto", "all" or a list of class codes like [2, 9], got {value!r}'


classes.__doc__ = '"auto" | "all" | [codes]'


def columns(value: Any) -> tuple[Any, str | None]:
    if not isinstance(value, dict):
        return value, f'must be a table like {{x = 0, y = 1, z = "elev"}}, got {value!r}'
    from tin.suggest import did_you_mean

    for key, ref in value.items():
        if key not in ("x", "y", "z"):
            return (
                value,
                f"has key {key!r}; only x, y and z can be mapped{did_you_mean(key, 'xyz')}",
            )
        if isinstance(ref, bool) or not isinstance(ref, (int, str)):
            return value, f"{key} must be a 0-based field index or a header name, got {ref!r}"
        if isinstance(ref, int) and ref < 0:
            return value, f"{key} must be a 0-based field index (>= 0), got {ref}"
    return dict(value), None


columns.__doc__ = "{x = index|name, y = ..., z = ...}"


def header(value: Any) -> tuple[Any, str | None]:
    if value == "auto" or isinstance(value, bool):
        return value, None
    return value, f'must be "auto", true or false, got {value!r}'


header.__doc__ = '"auto" | true | false'


def crs(value: Any) -> tuple[Any, str | None]:
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        return value, f'must be a CRS string such as "EPSG:2994", got {_type_name(value)} {value!r}'
    import pyproj

    try:
        pyproj.CRS.from_user_input(value)
    except pyproj.exceptions.CRSError:
        return value, f'{value!r} is not a CRS that pyproj understands (try "EPSG:<code>")'
    return value, None


crs.__doc__ = '"EPSG:<code>" | WKT | PROJ string'


def offset(value: Any) -> tuple[Any, str | None]:
    if value in ("none", "origin"):
        return value, None
    if isinstance(value, list) and len(value) == 3 and all(_is_number(v) for v in value):
        return tuple(float(v) for v in value), None
    return value, f'must be "none", "origin" or [ox, oy, oz], got {value!r}'


offset.__doc__ = '"none" | "origin" | [ox, oy, oz]'


def paths(value: Any) -> tuple[Any, str | None]:
    """path | glob | folder | [paths]"""
    if isinstance(value, str):
        return value, None
    if isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        return list(value), None
    return value, (
        f"must be a path, a glob, a folder or a list of paths, got {_type_name(value)} {value!r}"
    )


def length_or_auto(value: Any) -> tuple[Any, str | None]:
    """number > 0 | 'auto'"""
    if value == "auto":
        return value, None
    checked, problem = number(positive=True)(value)
    if problem is not None:
        return value, f'must be "auto" or a length > 0 in CRS units, got {value!r}'
    return checked, None


def max_edge(value: Any) -> tuple[Any, str | None]:
    """number > 0 | 'auto' | 'none'"""
    if value == "auto":
        return value, None
    if value == "none":
        return None, None  # no limit: every triangle is rasterized
    checked, problem = number(positive=True)(value)
    if problem is not None:
        return value, (
            f'must be "auto" (10 x the mean point spacing), "none" or a length > 0 in CRS '
            f"units, got {value!r}"
        )
    return checked, None


SCHEDULER_SCHEMES = ("tcp", "tls", "inproc")


def scheduler_address(value: Any) -> tuple[Any, str | None]:
    """ "tcp://host:port" | "tls://host:port" | "inproc://..." """
    if not isinstance(value, str):
        return value, f"must be a string, got {_type_name(value)} {value!r}"
    scheme, sep, rest = value.partition("://")
    wanted = (
        'must be a Dask scheduler address: "tcp://host:port" (e.g. "tcp://127.0.0.1:8786"), '
        f'"tls://host:port" or "inproc://...", got {value!r}'
    )
    if not sep or scheme not in SCHEDULER_SCHEMES or not rest:
        return value, wanted
    if scheme == "inproc":
        return value, None
    host, colon, port = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host  # IPv6
    if not colon or not host or not port.isdigit() or not 0 < int(port) < 65536:
        return value, wanted
    return value, None


@dataclass(frozen=True)
class VectorSource:
    """One vector file of a constraint key (``breaklines``, ``boundary``, ``holes``,
    ``lakes``): its path (absolute once validated) and the layer to read (None: every
    layer with geometries)."""

    path: Any  # str as written, a pathlib.Path once validated
    layer: str | int | None = None

    def __str__(self) -> str:
        return str(self.path) if self.layer is None else f"{self.path} (layer {self.layer!r})"


def vector_sources(value: Any) -> tuple[Any, str | None]:
    """path | {path, layer} | [paths or tables]"""
    items = value if isinstance(value, list) else [value]
    wanted = (
        'must be a vector file path ("roads.gpkg"), a table {path = "...", layer = "..."} '
        f"or a list of them, got {_type_name(value)} {value!r}"
    )
    if not items:
        return value, wanted
    sources = []
    for i, item in enumerate(items):
        at = f"item {i}: " if isinstance(value, list) else ""
        if isinstance(item, str):
            if not item:
                return value, f"{at}the path is empty"
            sources.append(VectorSource(item))
            continue
        if not isinstance(item, dict):
            return value, (at + wanted) if at else wanted
        from tin.suggest import did_you_mean

        for key in item:
            if key not in ("path", "layer"):
                hint = did_you_mean(str(key), ("path", "layer"))
                return value, f"{at}unknown key {key!r} (a table has path and layer){hint}"
        path, layer = item.get("path"), item.get("layer")
        if not isinstance(path, str) or not path:
            return value, f'{at}the table needs path = "file.gpkg", got {path!r}'
        if layer is not None and (
            isinstance(layer, bool) or not isinstance(layer, (str, int)) or layer == ""
        ):
            return value, f"{at}layer must be a layer name or a 0-based index, got {layer!r}"
        sources.append(VectorSource(path, layer))
    return tuple(sources), None


def or_none(checker: Checker) -> Checker:
    """``checker``, or the string "none" for no limit (read as None)."""

    def check(value: Any) -> tuple[Any, str | None]:
        if value == "none":
            return None, None
        checked, problem = checker(value)
        return checked, None if problem is None else f'{problem} (or "none")'

    check.__doc__ = f"{checker.__doc__} | 'none'"
    return check


# ---------------------------------------------------------------------------- specs
@dataclass(frozen=True)
class Option:
    """One stage option: how to check it, its default, and what it is for."""

    check: Checker
    default: Any = None
    help: str = ""
    path: str | None = None  # "input", "output" or "vectors" (VectorSource items) for paths
    suffixes: tuple[str, ...] = ()  # allowed file suffixes of a path

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def describe_type(self) -> str:
        return (self.check.__doc__ or "").strip() or "value"


@dataclass(frozen=True)
class StageSpec:
    """A stage type: its category (``read``, ``filter``, ``triangulate``, ``write``), its
    options, and the function that runs it.

    ``runner`` is ``"module:function"``; the module is imported when a stage of this type
    first runs, so listing and validating stages loads none of the readers' dependencies.
    The function takes ``(stage, state)`` (a :class:`~tin.pipeline.model.Stage` and the
    :class:`~tin.pipeline.stages.RunState`) and returns a one-line summary.
    """

    type: str
    category: str
    help: str
    options: dict[str, Option] = field(default_factory=dict)
    needs: str | None = None  # "points" or "tin": what must exist before the stage runs
    requires: str | None = None  # an optional package the stage imports ("open3d")
    runner: str = ""

    def __post_init__(self) -> None:
        module, _, function = self.runner.partition(":")
        if not module or not function:
            raise ValueError(f"{self.type}: runner must be 'module:function', got {self.runner!r}")

    def run(self, stage: Stage, state: RunState) -> str:
        """Run ``stage`` (of this type) on ``state``; returns the stage's summary line."""
        return self.resolve_runner()(stage, state)

    def resolve_runner(self) -> Callable[[Stage, RunState], str]:
        """The runner function (looked up on every call, so tests can replace it)."""
        module, _, function = self.runner.partition(":")
        runner: Callable[[Stage, RunState], str] = getattr(import_module(module), function)
        return runner


def _opts(**options: Option) -> dict[str, Option]:
    base = {"name": Option(string, None, "name used in messages, the summary and --set")}
    base.update(options)
    return base


_Z_FACTOR = Option(
    number(positive=True), 1.0, "multiply z by this after reading (Z unit -> XY unit)"
)
_BBOX = Option(
    numbers(4, "[xmin, ymin, xmax, ymax]", ((0, 2), (1, 3))),
    None,
    "keep points inside [xmin, ymin, xmax, ymax] (file units)",
)
_Z_RANGE = Option(z_range, None, "keep points with zmin <= z <= zmax (file units)")
_CRS = Option(crs, None, "assign or replace the CRS")
_CRS_OUT = Option(
    crs,
    None,
    'reproject XY to this CRS (e.g. "EPSG:32632"), Z kept; needed for slope of lon/lat points',
)
# the options read.text and read.raster share, in the order they list them
_POINT_READ = {
    "crs": _CRS,
    "crs_out": _CRS_OUT,
    "z_factor": _Z_FACTOR,
    "bbox": _BBOX,
    "z_range": _Z_RANGE,
}
_RESOLUTION = Option(number(positive=True), INHERITED, "cell size in CRS units")
_GRID_BOUNDS = numbers(4, "[left, bottom, right, top]", ((0, 2), (1, 3)))
_MAX_EDGE = Option(
    max_edge,
    INHERITED,
    "cells inside triangles with an edge longer than this are nodata; "
    '"auto": 10 x the mean point spacing sqrt(hull area / points); "none": no limit',
)

# vector outputs (tin.analysis.vector.VECTOR_SUFFIXES; a Shapefile's sidecars are staged
# and committed with its .shp by tin.pipeline.outputs)
_VECTOR_SUFFIXES = (".gpkg", ".geojson", ".json", ".shp", ".fgb")
_VECTOR_PATH = Option(
    string,
    REQUIRED,
    "output .gpkg/.geojson/.shp/.fgb (in output_dir; .geojson needs no pyogrio)",
    path="output",
    suffixes=_VECTOR_SUFFIXES,
)
SIMPLIFY_APPLY_TO = ("mesh", "all")

STAGES: dict[str, StageSpec] = {
    spec.type: spec
    for spec in (
        StageSpec(
            "read.las",
            "read",
            "LAS/LAZ points (laspy, lazrs), filtered chunk by chunk",
            _opts(
                path=Option(
                    paths,
                    REQUIRED,
                    "the .las/.laz file, or several: a list, a glob or a folder (a tiled run)",
                    path="input",
                    suffixes=LAS_SUFFIXES,
                ),
                classes=Option(
                    classes,
                    "auto",
                    f"classes to keep; auto = ground ({GROUND_CLASS}) if present, else the "
                    "ground found by tin.classify_ground (tiled runs: all)",
                ),
                returns=Option(choice(*RETURNS), "all", "which returns to keep"),
                exclude_noise=Option(
                    boolean, True, f"drop classes {' and '.join(map(str, NOISE_CLASSES))}"
                ),
                exclude_withheld=Option(boolean, True, "drop points flagged withheld"),
                bbox=_BBOX,
                z_range=_Z_RANGE,
                z_factor=_Z_FACTOR,
                crs=_CRS,
                crs_out=_CRS_OUT,
                chunk_size=Option(integer(1), DEFAULT_CHUNK, "points per chunk read"),
                check_bounds=Option(
                    boolean,
                    True,
                    "points outside the header bounds are an error "
                    "(corrupt data); false accepts files with stale bounds",
                ),
            ),
            runner="tin.pipeline.stages:read_las_stage",
        ),
        StageSpec(
            "read.text",
            "read",
            "XYZ/CSV/TXT points with delimiter and header detection",
            _opts(
                path=Option(string, REQUIRED, "the text file", path="input"),
                delimiter=Option(
                    choice("auto", *(" " if d is None else d for d in DELIMITERS)),
                    "auto",
                    'field separator; " " means any whitespace',
                ),
                header=Option(header, "auto", "whether the first line holds column names"),
                columns=Option(
                    columns, None, "map x, y, z to 0-based field indices or header names"
                ),
                comment=Option(string, "#", "lines starting with this are skipped"),
                **_POINT_READ,
            ),
            runner="tin.pipeline.stages:read_text_stage",
        ),
        StageSpec(
            "read.raster",
            "read",
            "a GeoTIFF DEM as points at cell centres (nodata skipped)",
            _opts(
                path=Option(
                    string,
                    REQUIRED,
                    "the raster file",
                    path="input",
                    suffixes=RASTER_SUFFIXES,
                ),
                band_index=Option(integer(1), 1, "band number (1-based)"),
                **_POINT_READ,
            ),
            runner="tin.pipeline.stages:read_raster_stage",
        ),
        StageSpec(
            "filter.thin",
            "filter",
            "one point per square grid cell",
            _opts(
                cell_size=Option(number(positive=True), REQUIRED, "cell size in XY units"),
                mode=Option(choice(*THIN_MODES), "lowest", "which point a cell keeps"),
                seed=Option(integer(0), 0, 'random seed for mode = "random"'),
            ),
            needs="points",
            runner="tin.pipeline.stages:thin_stage",
        ),
        StageSpec(
            "filter.statistical",
            "filter",
            "statistical outlier removal (open3d)",
            _opts(
                neighbors=Option(integer(1), 20, "neighbours used for the mean distance"),
                std_ratio=Option(
                    number(positive=True),
                    2.0,
                    "standard deviations above the mean that count as outliers",
                ),
            ),
            needs="points",
            requires="open3d",
            runner="tin.pipeline.stages:statistical_stage",
        ),
        StageSpec(
            "filter.radius",
            "filter",
            "radius outlier removal (open3d)",
            _opts(
                radius=Option(number(positive=True), REQUIRED, "search radius (3D, XY units)"),
                min_points=Option(
                    integer(1), 2, "other points needed within radius to keep a point"
                ),
            ),
            needs="points",
            requires="open3d",
            runner="tin.pipeline.stages:radius_stage",
        ),
        StageSpec(
            "filter.voxel",
            "filter",
            "voxel downsampling to voxel centroids (open3d)",
            _opts(
                voxel_size=Option(number(positive=True), REQUIRED, "voxel edge length"),
            ),
            needs="points",
            requires="open3d",
            runner="tin.pipeline.stages:voxel_stage",
        ),
        StageSpec(
            "filter.ground",
            "filter",
            "keep the ground points: progressive TIN densification (tin.classify_ground)",
            _opts(
                cell=Option(number(positive=True), None, "seed cell in metres (default 40)"),
                max_angle=Option(
                    angle, None, "degrees, below 90 (default: 10 + the seed TIN's slope)"
                ),
                max_distance=Option(
                    number(positive=True), None, "metres to the TIN while densifying (1.2)"
                ),
                tolerance=Option(
                    number(positive=True), None, "metres above the final TIN that are ground (0.15)"
                ),
            ),
            needs="points",
            runner="tin.pipeline.stages:ground_stage",
        ),
        StageSpec(
            "triangulate",
            "triangulate",
            "exact Delaunay TIN of the points (tin.TIN), constrained by breaklines, a "
            "boundary, holes and lakes (vector files: .gpkg, .shp, .geojson, .fgb)",
            _opts(
                duplicate_policy=Option(
                    choice(*DUPLICATE_POLICIES),
                    "first",
                    "z kept for points with the same XY",
                ),
                breaklines=Option(
                    vector_sources,
                    None,
                    "line files whose edges become TIN edges: 3D lines keep their z (hard), "
                    "2D lines take z from the TIN (soft); reprojected to the points' CRS",
                    path="vectors",
                ),
                boundary=Option(
                    vector_sources,
                    None,
                    "polygon file: the TIN is clipped to it, rasters are nodata outside",
                    path="vectors",
                ),
                holes=Option(
                    vector_sources,
                    None,
                    "polygon file: triangles inside are removed",
                    path="vectors",
                ),
                lakes=Option(
                    vector_sources,
                    None,
                    "polygon file: points inside are dropped, the lake is flat at its z "
                    "attribute (else the lowest TIN height on its shore)",
                    path="vectors",
                ),
            ),
            needs="points",
            runner="tin.pipeline.stages:triangulate_stage",
        ),
        StageSpec(
            "simplify",
            "simplify",
            "a smaller TIN within max_error of every vertex (TIN.simplify: greedy insertion, "
            "certified; a read.raster input uses the grid kernel of TIN.from_raster; a "
            "constrained TIN keeps every constrained vertex and edge and its clip); after "
            "triangulate, before the writers",
            _opts(
                max_error=Option(
                    number(positive=True),
                    None,
                    "largest vertical distance (z units) from any vertex of the full TIN; "
                    "default: none (only the count limits stop it)",
                ),
                max_triangles=Option(
                    integer(1), None, "stop at this many triangles (at least the hull's)"
                ),
                max_vertices=Option(
                    integer(3), None, "stop at this many vertices (at least the hull's corners)"
                ),
                apply_to=Option(
                    choice(*SIMPLIFY_APPLY_TO),
                    "mesh",
                    'which writers see the simplified TIN: "mesh" (write.mesh only; rasters, '
                    'contours and Voronoi cells keep the full TIN) or "all"',
                ),
            ),
            needs="tin",
            runner="tin.pipeline.stages:simplify_stage",
        ),
        StageSpec(
            "write.raster",
            "write",
            "a GeoTIFF of elevation, slope, aspect, hillshade; or the count, density, min, "
            "max or mean of the points per cell",
            _opts(
                path=Option(
                    string,
                    REQUIRED,
                    'output .tif (relative to output_dir); .vrt with layout = "tiles"',
                    path="output",
                    suffixes=(*GEOTIFF_SUFFIXES, ".vrt"),
                ),
                layout=Option(
                    choice("mosaic", "tiles"),
                    "mosaic",
                    "tiled runs: one GeoTIFF, or a GeoTIFF per tile (in a folder named after "
                    "the .vrt) and a VRT of them",
                ),
                band=Option(
                    choice(*BANDS),
                    "elevation",
                    "what to rasterize",
                ),
                method=Option(
                    choice(*INTERPOLATION_METHODS),
                    "linear",
                    "elevation between the points: the TIN's facets, the nearest point, "
                    "Sibson's natural neighbours, Laplace's, or inverse distance weighting",
                ),
                idw_power=Option(
                    number(minimum=0.0),
                    IDW_DEFAULTS[0],
                    "method = idw: weights 1 / distance**power",
                ),
                idw_radius=Option(
                    or_none(number(positive=True)),
                    None,
                    "method = idw: only points this close (CRS units), or none",
                ),
                idw_k=Option(
                    or_none(integer(1)),
                    IDW_DEFAULTS[2],
                    "method = idw: the k nearest points, or none (all within idw_radius)",
                ),
                resolution=_RESOLUTION,
                bounds=Option(
                    _GRID_BOUNDS,
                    None,
                    "outer edges of the grid; default: the hull aligned to the resolution, or "
                    "the grid of a read.raster input (the same cells at its resolution)",
                ),
                max_edge=_MAX_EDGE,
                nodata=Option(number(allow_nan=True), math.nan, "value of empty cells"),
                dtype=Option(choice(*GEOTIFF_DTYPES), "float32", "sample type of the file"),
                slope_method=Option(
                    choice(*SLOPE_METHODS),
                    "tin",
                    "gradient of slope/aspect/hillshade: the facet, or Horn's method on the DEM",
                ),
                units=Option(choice(*SLOPE_UNITS), "degrees", "units of the slope band"),
                azimuth=Option(
                    number(),
                    HILLSHADE_AZIMUTH,
                    "hillshade sun azimuth (degrees clockwise from north)",
                ),
                altitude=Option(
                    number(minimum=0.0, maximum=90.0),
                    HILLSHADE_ALTITUDE,
                    "hillshade sun altitude (degrees above the horizon)",
                ),
                cog=Option(
                    boolean,
                    True,
                    "Cloud Optimized GeoTIFF (tiles, overviews); false: a plain tiled GeoTIFF",
                ),
            ),
            needs="tin",
            runner="tin.pipeline.stages:write_raster_stage",
        ),
        StageSpec(
            "write.mesh",
            "write",
            "the TIN as a PLY, OBJ or GLB mesh",
            _opts(
                path=Option(
                    string,
                    REQUIRED,
                    "output .ply/.obj/.glb (relative to output_dir)",
                    path="output",
                    suffixes=EXPORT_FORMATS,
                ),
                offset=Option(
                    offset,
                    "none",
                    'subtract from coordinates: "none" (full precision), '
                    '"origin" (the TIN\'s local origin) or [ox, oy, oz]; recorded in the file',
                ),
            ),
            needs="tin",
            runner="tin.pipeline.stages:write_mesh_stage",
        ),
        StageSpec(
            "write.las",
            "write",
            "the points as they are at this stage, as LAS/LAZ",
            _opts(
                path=Option(
                    string,
                    REQUIRED,
                    "output .las/.laz (relative to output_dir)",
                    path="output",
                    suffixes=LAS_SUFFIXES,
                ),
            ),
            needs="points",
            runner="tin.pipeline.stages:write_las_stage",
        ),
        StageSpec(
            "write.png",
            "write",
            "quicklook: hillshade with slope colours and a colour bar",
            _opts(
                path=Option(
                    string,
                    REQUIRED,
                    "output .png (relative to output_dir)",
                    path="output",
                    suffixes=(".png",),
                ),
                resolution=_RESOLUTION,
                max_edge=_MAX_EDGE,
                slope_max=Option(
                    number(positive=True),
                    None,
                    "slope (degrees) at the top of the colour scale; default: 98th percentile",
                ),
                cmap=Option(string, "magma_r", "matplotlib colour map for slope"),
                dpi=Option(integer(20), 150, "image resolution"),
                title=Option(string, None, "title; default: the input file name"),
            ),
            needs="tin",
            runner="tin.pipeline.stages:write_png_stage",
        ),
        StageSpec(
            "write.voronoi",
            "write",
            "the Voronoi cells of the TIN's vertices (site, z, area): .gpkg, .geojson, .shp, .fgb",
            _opts(
                path=_VECTOR_PATH,
                bounds=Option(
                    _GRID_BOUNDS,
                    None,
                    "clip box of the cells; default: the points' box grown by 10 %",
                ),
            ),
            needs="tin",
            runner="tin.pipeline.stages:write_voronoi_stage",
        ),
        StageSpec(
            "write.contours",
            "write",
            "contour lines of the TIN (elevation, closed, length): .gpkg, .geojson, .shp, .fgb",
            _opts(
                path=_VECTOR_PATH,
                interval=Option(number(positive=True), REQUIRED, "vertical spacing, z units"),
                base=Option(number(), 0.0, "a level every interval from this one"),
                max_edge=_MAX_EDGE,
            ),
            needs="tin",
            runner="tin.pipeline.stages:write_contours_stage",
        ),
    )
}

CATEGORY_ORDER = ("read", "filter", "triangulate", "simplify", "write")

PIPELINE_OPTIONS: dict[str, Option] = {
    "name": Option(string, None, "a name for the pipeline"),
    "description": Option(string, None, "what the pipeline does"),
    "output_dir": Option(string, ".", "folder for outputs with relative paths", path="output_dir"),
    "resolution": Option(
        number(positive=True), None, "default resolution of write.raster/write.png"
    ),
    "max_edge": Option(
        max_edge,
        "auto",
        'default max_edge of write.raster/write.png/write.contours ("auto", "none" or a length)',
    ),
    "overwrite": Option(
        boolean, False, "replace outputs that exist and are read-only (--overwrite)"
    ),
    # A tiled run (tin.tiling): set by tile_size, or by a read.las of several files.
    "tile_size": Option(
        length_or_auto, None, 'tile side in CRS units, or "auto"; setting it makes a tiled run'
    ),
    "buffer": Option(length_or_auto, "auto", "first buffer around each tile (tiled runs)"),
    "workers": Option(integer(1), None, "processes of a tiled run (default: every core)"),
    "executor": Option(choice("local", "dask"), "local", "where tiles run: a local pool or Dask"),
    "scheduler": Option(
        scheduler_address,
        None,
        'Dask scheduler address "tcp://host:port" (executor = "dask"; default: a LocalCluster)',
    ),
    "on_error": Option(
        choice("fail", "skip"), "fail", "a failed tile stops the run, or is skipped"
    ),
    "work_dir": Option(
        string, None, "folder for a tiled run's store and resume state (default: beside the output)"
    ),
}

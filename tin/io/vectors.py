"""Lines and polygons from the user's inputs: breaklines, boundaries, holes and lakes.

A constrained TIN is built on more than points: breaklines (polylines whose edges must be
TIN edges), a boundary that clips it, holes, and lakes flattened to one level. This module
reads them, checks them and hands them over in one form::

    >>> from tin.io import read_lines, read_polygons
    >>> roads = read_lines("roads.gpkg", crs="EPSG:2994")          # every line layer
    >>> lakes = read_polygons("hydro.gpkg", layer="lakes", crs=cloud.crs)
    >>> lines = read_lines([np.array([[0, 0, 10], [5, 5, 12]])])  # NumPy, no CRS

``source`` is any of:

* a path to a vector file: GeoPackage (``.gpkg``), Shapefile (``.shp``), GeoJSON
  (``.geojson``, ``.json``) or FlatGeobuf (``.fgb``), read with pyogrio (every layer, or
  ``layer=``). Needs the ``vector`` extra (``pip install 'tin[vector]'``);
* an (n, 2) or (n, 3) NumPy array: one polyline, or one ring (no holes);
* a shapely geometry: ``LineString``, ``LinearRing``, ``MultiLineString`` for lines,
  ``Polygon``, ``MultiPolygon`` for polygons, 2D or 3D (shapely is imported only then);
* a list (or tuple) of any of these.

Conventions
-----------
* Coordinates are float64. A :class:`Polyline` is (n, 2) or (n, 3): a 3D line keeps its
  z (a *hard* breakline, its vertices enter the TIN with their heights), a 2D line has
  none (a *soft* breakline, its vertices take their z from the TIN).
* A :class:`Polygon`'s rings are *open* (a closing vertex that repeats the first is
  dropped), the exterior counter-clockwise and the holes clockwise, seen from above. A
  3D polygon keeps the z of its rings; ``Polygon.z`` is the flat level of a lake, from
  the feature's ``z_field`` attribute (``"z"`` by default, used when the layer has it).
* Multi-part features become one :class:`Polyline` / :class:`Polygon` per part, in file
  order; ``where`` says which file, layer, feature and part each came from.
* CRS: a file carries its own; ``crs`` is the CRS wanted (the points' CRS). XY are
  reprojected with pyproj when the two differ (z is kept as it is: no vertical
  transformation). A file with a CRS and ``crs=None``, or a file without one and a
  ``crs``, is refused: one side cannot be placed on the other. Arrays and shapely
  geometries carry no CRS: they are taken to be in ``crs`` already.
* Bad input is refused with the file, layer and feature (or the list index) in the
  message: :class:`~tin.errors.ReadError` for a file (an ``OSError``), ``ValueError``
  for an array or geometry. Nothing checks that rings are simple or holes inside their
  exterior; segments that cross are the triangulation's to resolve.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NoReturn

import numpy as np

from tin.crs import as_crs
from tin.errors import ReadError
from tin.suggest import did_you_mean

__all__ = [
    "VECTOR_SUFFIXES",
    "Polygon",
    "Polyline",
    "VectorLayer",
    "read_lines",
    "read_polygons",
    "vector_layers",
]

VECTOR_SUFFIXES = {
    ".gpkg": "GPKG",
    ".shp": "ESRI Shapefile",
    ".geojson": "GeoJSON",
    ".json": "GeoJSON",
    ".fgb": "FlatGeobuf",
}
"""Vector file suffix -> GDAL driver, for the readers here and ``tin info``."""

_Kind = Literal["line", "polygon"]
_LINE_TYPES = ("LineString", "LinearRing", "MultiLineString")
_POLYGON_TYPES = ("Polygon", "MultiPolygon")


@dataclass(frozen=True, eq=False)
class Polyline:
    """One line: ``coords`` (n, 2) or (n, 3) float64 (read-only), n >= 2 with at least two
    distinct XY. ``where`` names its origin (file, layer, feature, part) for messages."""

    coords: np.ndarray
    where: str = ""

    @property
    def has_z(self) -> bool:
        """True for a 3D (hard) breakline: its vertices carry their own heights."""
        return bool(self.coords.shape[1] == 3)

    def __len__(self) -> int:
        return int(self.coords.shape[0])


@dataclass(frozen=True, eq=False)
class Polygon:
    """One polygon: an open ``exterior`` ring, counter-clockwise, and open ``holes``,
    clockwise; each (n, 2) or (n, 3) float64 (read-only) with n >= 3 and a non-zero area.
    ``z`` is the polygon's flat level (a lake's) from its attribute, or ``None``."""

    exterior: np.ndarray
    holes: tuple[np.ndarray, ...] = ()
    z: float | None = None
    where: str = ""

    @property
    def has_z(self) -> bool:
        """True when the rings carry heights of their own (a 3D polygon)."""
        return bool(self.exterior.shape[1] == 3)

    @property
    def rings(self) -> tuple[np.ndarray, ...]:
        """The exterior, then the holes."""
        return (self.exterior, *self.holes)


@dataclass(frozen=True)
class VectorLayer:
    """What ``tin info`` says about one layer of a vector file."""

    name: str
    geometry_type: str | None
    features: int
    crs: Any  # pyproj.CRS or None
    fields: tuple[str, ...]
    bounds: tuple[float, float, float, float] | None


# ---------------------------------------------------------------------------- public
def read_lines(
    source: Any,
    *,
    crs: Any = None,
    layer: str | int | None = None,
    z_field: str | None = None,
    name: str = "lines",
) -> list[Polyline]:
    """The polylines of ``source`` (see the module docstring), in ``crs``.

    ``z_field``: a numeric attribute that gives each line one height (contour lines):
    the lines become 3D at that level, whatever z their geometry had. ``name`` is what
    messages call an in-memory source (``lines[2]``). Points and polygons are refused.
    """
    return [
        line
        for feature in _features(source, "line", as_crs(crs), layer, z_field, name)
        for line in _lines_of(feature)
    ]


def read_polygons(
    source: Any,
    *,
    crs: Any = None,
    layer: str | int | None = None,
    z_field: str | None = "z",
    name: str = "polygons",
) -> list[Polygon]:
    """The polygons of ``source`` (see the module docstring), in ``crs``.

    ``z_field``: the numeric attribute holding each polygon's flat level (a lake's
    ``z``). The default ``"z"`` is used when a layer has it; another name must exist;
    ``None`` reads no level. An empty (null) value gives ``z=None``. An array is one
    exterior ring without holes; use shapely or a file for holes. Points and lines are
    refused.
    """
    return [
        polygon
        for feature in _features(source, "polygon", as_crs(crs), layer, z_field, name)
        for polygon in _polygons_of(feature)
    ]


def vector_layers(path: str | os.PathLike[str]) -> list[VectorLayer]:
    """Name, geometry type, feature count, CRS, fields and bounds of each layer of a
    vector file (pyogrio's ``list_layers`` and ``read_info``)."""
    pyogrio = _pyogrio(path)
    _check_file(path)
    layers = []
    for layer_name, geometry_type in _list_layers(pyogrio, path):
        info = _guard(
            path,
            pyogrio.read_info,
            path,
            layer=layer_name,
            force_feature_count=True,
            force_total_bounds=True,
        )
        bounds = info.get("total_bounds")
        layers.append(
            VectorLayer(
                name=str(layer_name),
                geometry_type=None if geometry_type is None else str(geometry_type),
                features=int(info["features"]),
                crs=as_crs(info["crs"]) if info.get("crs") else None,
                fields=tuple(str(f) for f in info["fields"]),
                bounds=None if bounds is None else _bounds(bounds),
            )
        )
    return layers


def _bounds(b: Any) -> tuple[float, float, float, float]:
    return (float(b[0]), float(b[1]), float(b[2]), float(b[3]))


# ---------------------------------------------------------------------------- features
@dataclass
class _Feature:
    """One geometry to turn into lines or polygons, with where it came from."""

    geometry: Any  # an ndarray or a shapely geometry (or None: a null geometry)
    where: str
    path: str | None  # the file, or None for an in-memory source
    value: float | None = None  # the z_field value
    transform: Any = None  # a pyproj Transformer, XY only

    def fail(self, problem: str) -> NoReturn:
        if self.path is not None:
            raise ReadError(self.path, f"{self.where}: {problem}")
        raise ValueError(f"{self.where}: {problem}")


def _features(
    source: Any, kind: _Kind, crs: Any, layer: str | int | None, z_field: str | None, name: str
) -> Iterator[_Feature]:
    if isinstance(source, (str, os.PathLike)):
        yield from _file_features(source, kind, crs, layer, z_field)
        return
    items = source if isinstance(source, (list, tuple)) else [source]
    single = not isinstance(source, (list, tuple))
    for i, item in enumerate(items):
        where = name if single else f"{name}[{i}]"
        if isinstance(item, (str, os.PathLike)):
            yield from _file_features(item, kind, crs, layer, z_field)
        elif kind == "line" and z_field is not None:
            raise ValueError(
                f"{where}: z_field={z_field!r} reads an attribute of a vector file; give "
                "this line as an (n, 3) array (or a 3D geometry) instead"
            )
        else:
            yield _Feature(item, where, None)


def _file_features(
    path: str | os.PathLike[str],
    kind: _Kind,
    crs: Any,
    layer: str | int | None,
    z_field: str | None,
) -> Iterator[_Feature]:
    pyogrio = _pyogrio(path)
    import shapely

    _check_file(path)
    names = _layer_names(pyogrio, path, layer)
    count = 0
    for layer_name in names:
        meta, fids, wkb, fields = _read_layer(pyogrio, path, layer_name, kind, z_field)
        transform = _transformer(path, layer_name, meta.get("crs"), crs)
        values = _field_values(path, layer_name, fields, z_field, kind, len(wkb))
        with warnings.catch_warnings():  # NaN coordinates: refused below, one line
            warnings.simplefilter("ignore", RuntimeWarning)
            geometries = shapely.from_wkb(wkb)
        if transform is not None:
            geometries, transform = _reprojected(geometries, transform)
        for i, geometry in enumerate(geometries):
            fid = "" if fids is None else f" (FID {int(fids[i])})"
            where = f"layer {layer_name!r}, feature {i}{fid}"
            yield _Feature(geometry, where, str(path), values[i], transform)
        count += len(wkb)
    if count == 0:
        which = f"layer {names[0]!r}" if layer is not None else "the file"
        raise ReadError(path, f"{which} holds no features")


def _pyogrio(path: object) -> Any:
    try:
        import pyogrio
        import shapely  # noqa: F401
    except ImportError:
        raise ReadError(
            path, "reading vector files needs pyogrio and shapely: pip install 'tin[vector]'"
        ) from None
    return pyogrio


def _check_file(path: str | os.PathLike[str]) -> None:
    from tin.io.points import require_input_file

    suffix = Path(path).suffix.lower()
    if suffix not in VECTOR_SUFFIXES:
        known = ", ".join(VECTOR_SUFFIXES)
        raise ReadError(path, f"unknown vector file type {suffix!r} (known: {known})")
    require_input_file(Path(path))


def _guard(path: object, func: Any, *args: Any, **kwargs: Any) -> Any:
    """``func(*args, **kwargs)``, a GDAL failure turned into a one-line ReadError."""
    try:
        return func(*args, **kwargs)
    except Exception as exc:
        if type(exc).__module__.startswith("pyogrio") or isinstance(exc, OSError):
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ReadError(path, f"not a readable vector file ({first})") from None
        raise


def _list_layers(pyogrio: Any, path: str | os.PathLike[str]) -> list[tuple[str, str | None]]:
    rows = _guard(path, pyogrio.list_layers, path)
    return [(str(row[0]), None if row[1] is None else str(row[1])) for row in rows]


def _layer_names(pyogrio: Any, path: str | os.PathLike[str], layer: str | int | None) -> list[str]:
    """The layers to read: ``layer``, or every layer with geometries."""
    layers = _list_layers(pyogrio, path)
    names = [n for n, _ in layers]
    if layer is None:
        spatial = [n for n, geometry_type in layers if geometry_type is not None]
        if not spatial:
            raise ReadError(path, "has no layer with geometries")
        return spatial
    if isinstance(layer, int) and not isinstance(layer, bool):
        if not 0 <= layer < len(names):
            raise ReadError(path, f"no layer {layer} (it has {len(names)}: {', '.join(names)})")
        return [names[layer]]
    if layer not in names:
        hint = did_you_mean(str(layer), names)
        raise ReadError(path, f"no layer {layer!r} (layers: {', '.join(names)}){hint}")
    if dict(layers)[layer] is None:
        raise ReadError(path, f"layer {layer!r} has no geometries (a table of attributes)")
    return [layer]


def _read_layer(
    pyogrio: Any, path: str | os.PathLike[str], layer: str, kind: _Kind, z_field: str | None
) -> tuple[dict[str, Any], Any, np.ndarray, list[np.ndarray]]:
    info = _guard(path, pyogrio.read_info, path, layer=layer)
    fields = [str(f) for f in info["fields"]]
    column = _z_column(path, layer, fields, kind, z_field)
    meta, fids, wkb, data = _guard(
        path,
        pyogrio.raw.read,
        path,
        layer=layer,
        columns=[column] if column else [],
        return_fids=True,
    )
    return meta, fids, wkb, list(data)


def _z_column(
    path: object, layer: str, fields: list[str], kind: _Kind, z_field: str | None
) -> str | None:
    """The attribute to read for the level, or None; refuses a missing one that was asked."""
    if z_field is None:
        return None
    if z_field in fields:
        return z_field
    if kind == "polygon" and z_field == "z":  # the default: used only where present
        return None
    hint = did_you_mean(z_field, fields)
    have = ", ".join(fields) if fields else "none"
    raise ReadError(path, f"layer {layer!r} has no field {z_field!r} (fields: {have}){hint}")


def _field_values(
    path: object, layer: str, data: list[np.ndarray], z_field: str | None, kind: _Kind, n: int
) -> list[float | None]:
    """The z_field value of each feature: None where the layer has no such field, or (for
    polygons) where the value is empty; refuses text, infinities and empty line levels."""
    if not data:
        return [None] * n
    values = data[0]
    if values.dtype == bool or not np.issubdtype(values.dtype, np.number):
        kind_of = "text" if values.dtype == object else str(values.dtype)
        raise ReadError(path, f"layer {layer!r}: field {z_field!r} is not numeric ({kind_of})")
    values = values.astype(np.float64)
    for i in np.flatnonzero(~np.isfinite(values)):
        if np.isnan(values[i]) and kind == "polygon":
            continue
        what = "empty" if np.isnan(values[i]) else str(values[i])
        raise ReadError(path, f"layer {layer!r}, feature {i}: field {z_field!r} is {what}")
    return [None if np.isnan(v) else float(v) for v in values]


def _transformer(path: object, layer: str, file_crs: Any, crs: Any) -> Any:
    """A pyproj Transformer from the file's CRS to ``crs``, None when they agree."""
    source = as_crs(file_crs) if file_crs else None
    if source is None and crs is None:
        return None
    if source is None:
        raise ReadError(
            path,
            f"layer {layer!r} has no CRS but crs={crs.to_string()!r} was asked: give the "
            "file a CRS (for example: ogr2ogr -a_srs EPSG:<code>), or pass crs=None for "
            "both",
        )
    if crs is None:
        raise ReadError(
            path,
            f"layer {layer!r} is in {source.to_string()!r} but crs=None was asked: pass the "
            "points' CRS as crs= (the lines are then reprojected), or remove the file's CRS "
            "so that both have none",
        )
    if source.equals(crs, ignore_axis_order=True):
        return None
    import pyproj

    return pyproj.Transformer.from_crs(source, crs, always_xy=True)


def _reprojected(geometries: np.ndarray, transform: Any) -> tuple[np.ndarray, Any]:
    """The layer's geometries reprojected (XY) in one call to pyproj: ``(geometries,
    None)``. When a finite vertex fails to reproject, ``(geometries, transform)``
    unchanged, so that each feature is reprojected on its own and the failure named."""
    import shapely

    failed = []

    def xy_only(coords: np.ndarray) -> np.ndarray:
        out = coords.copy()
        out[:, 0], out[:, 1] = transform.transform(coords[:, 0], coords[:, 1])
        failed.append(bool((np.isfinite(coords).all(1) & ~np.isfinite(out).all(1)).any()))
        return out

    present = geometries[~shapely.is_missing(geometries)]
    has_z = shapely.has_z(present)
    # one call for the layer when every geometry has the same dimension (None: per geometry)
    include_z = bool(has_z[0]) if has_z.size and (has_z == has_z[0]).all() else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        moved = shapely.transform(geometries, xy_only, include_z=include_z)
    return (geometries, transform) if any(failed) else (moved, None)


# ---------------------------------------------------------------------------- parts
def _parts(feature: _Feature, kind: _Kind) -> list[list[np.ndarray]]:
    """The parts of a feature: for lines ``[[coords]]`` each, for polygons ``[[exterior,
    *holes]]`` each, as raw float64 arrays."""
    g = feature.geometry
    if isinstance(g, np.ndarray):
        return [[_array(feature, g)]]
    module = type(g).__module__
    if g is None or not module.startswith("shapely"):
        if g is None and feature.path is not None:
            feature.fail("empty geometry (null)")
        feature.fail(
            f"expected an (n, 2) or (n, 3) NumPy array or a shapely geometry, not "
            f"{type(g).__name__}"
        )
    if g.is_empty:
        feature.fail(f"empty geometry ({g.geom_type})")
    wanted = _LINE_TYPES if kind == "line" else _POLYGON_TYPES
    if g.geom_type not in wanted:
        feature.fail(_wrong_type(g.geom_type, kind))
    parts = list(g.geoms) if g.geom_type.startswith("Multi") else [g]
    if kind == "line":
        return [[_shapely_coords(feature, p)] for p in parts]
    return [
        [_shapely_coords(feature, p.exterior)] + [_shapely_coords(feature, r) for r in p.interiors]
        for p in parts
    ]


def _wrong_type(geom_type: str, kind: _Kind) -> str:
    if kind == "line":
        return f"a {geom_type}, not a line (breaklines are LineString or MultiLineString)"
    return f"a {geom_type}, not a polygon (boundaries, holes and lakes are Polygon or MultiPolygon)"


def _array(feature: _Feature, a: np.ndarray) -> np.ndarray:
    if not (np.issubdtype(a.dtype, np.number) and a.dtype != bool):
        feature.fail(f"coordinates must be numbers, not {a.dtype}")
    if a.ndim != 2 or a.shape[1] not in (2, 3):
        feature.fail(f"expected an (n, 2) or (n, 3) array of coordinates, got shape {a.shape}")
    if a.shape[0] == 0:
        feature.fail("empty geometry (no vertices)")
    return np.array(a, dtype=np.float64)


def _shapely_coords(feature: _Feature, g: Any) -> np.ndarray:
    import shapely

    if g.is_empty:
        feature.fail(f"empty geometry (an empty {g.geom_type} part)")
    return np.asarray(shapely.get_coordinates(g, include_z=g.has_z), dtype=np.float64)


def _placed(feature: _Feature, coords: np.ndarray, part: str) -> np.ndarray:
    """``coords`` checked for NaN/inf, reprojected (XY) and checked again."""
    if not np.isfinite(coords).all():
        bad = np.flatnonzero(~np.isfinite(coords).all(axis=1))[0]
        feature.fail(f"{part}NaN or infinite coordinate at vertex {int(bad)}")
    if feature.transform is None:
        return coords
    x, y = feature.transform.transform(coords[:, 0], coords[:, 1])
    out = coords.copy()
    out[:, 0], out[:, 1] = x, y
    bad = ~np.isfinite(out[:, :2]).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        problem = f"{part}vertex {k} cannot be reprojected to the CRS asked"
        feature.fail(problem + _not_degrees(feature.transform.source_crs, coords[k]))
    return out


def _not_degrees(source: Any, vertex: np.ndarray) -> str:
    """Why a vertex of a geographic layer failed, when it is plainly not lon/lat."""
    x, y = float(vertex[0]), float(vertex[1])
    if source is None or not source.is_geographic or (abs(x) <= 360 and abs(y) <= 90):
        return ""
    name = source.name.removesuffix(" (with axis order normalized for visualization)")
    return (
        f": ({x:.10g}, {y:.10g}) are not degrees, yet the layer says {name!r} (a "
        'GeoJSON file without a "crs" member is taken as WGS 84); give the file its real CRS'
    )


def _distinct(coords: np.ndarray) -> int:
    return int(np.unique(coords[:, :2], axis=0).shape[0])


def _label(feature: _Feature, k: int, n: int) -> str:
    return feature.where if n == 1 else f"{feature.where} part {k}"


def _lines_of(feature: _Feature) -> list[Polyline]:
    parts = _parts(feature, "line")
    out = []
    for k, (raw,) in enumerate(parts):
        where = _label(feature, k, len(parts))
        coords = _placed(feature, raw, "" if len(parts) == 1 else f"part {k}: ")
        if not (coords[1:, :2] != coords[0, :2]).any():  # every vertex at one XY
            _at(feature, where).fail("a line needs at least 2 distinct vertices (XY), it has 1")
        if feature.value is not None:
            coords = np.column_stack([coords[:, :2], np.full(len(coords), feature.value)])
        out.append(Polyline(_frozen(coords), where))
    return out


def _at(feature: _Feature, where: str) -> _Feature:
    return dataclasses.replace(feature, where=where)


def _polygons_of(feature: _Feature) -> list[Polygon]:
    parts = _parts(feature, "polygon")
    out = []
    for k, rings in enumerate(parts):
        where = _label(feature, k, len(parts))
        placed = []
        for r, raw in enumerate(rings):
            role = "exterior" if r == 0 else f"hole {r - 1}"
            prefix = f"part {k} " if len(parts) > 1 else ""
            ring = _ring(_at(feature, where), _placed(feature, raw, f"{prefix}{role}: "), role)
            placed.append(ring if (r == 0) == (_area(ring) > 0) else ring[::-1].copy())
        exterior, *holes = (_frozen(r) for r in placed)
        out.append(Polygon(exterior, tuple(holes), feature.value, where))
    return out


def _ring(feature: _Feature, coords: np.ndarray, role: str) -> np.ndarray:
    """``coords`` as an open ring; refuses fewer than 3 distinct vertices or no area."""
    if len(coords) > 1 and np.array_equal(coords[0, :2], coords[-1, :2]):
        coords = coords[:-1]
    if _area(coords) == 0.0:  # a ring with an area has 3 distinct vertices or more
        n = _distinct(coords)
        if n < 3:
            feature.fail(f"{role}: a ring needs at least 3 distinct vertices (XY), it has {n}")
        feature.fail(f"{role}: the ring has no area (its vertices are collinear)")
    return coords


def _area(ring: np.ndarray) -> float:
    """Signed XY area of an open ring, positive when counter-clockwise (shoelace, about
    the first vertex to keep large coordinates exact enough)."""
    x = ring[:, 0] - ring[0, 0]
    y = ring[:, 1] - ring[0, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a

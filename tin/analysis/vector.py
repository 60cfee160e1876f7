"""Vector files of Voronoi cells and contour lines: GeoPackage, GeoJSON, Shapefile,
FlatGeobuf.

The format follows the suffix: ``.gpkg`` (GeoPackage), ``.geojson`` / ``.json``
(GeoJSON), ``.shp`` (ESRI Shapefile: ``.shp``, ``.shx``, ``.dbf``, ``.prj`` and ``.cpg``
files, renamed into place together), ``.fgb`` (FlatGeobuf). The layer is named after
the file (its name without the suffix; in a GeoPackage, whose layer names may not begin
with punctuation or "gpkg", with such a start replaced by ``layer_``), also when a
pipeline writes it under a temporary name first (``layer=``).

Why pyogrio: it hands GDAL whole columns (geometries as WKB, attributes as NumPy arrays)
in one call, so a million Voronoi cells cost one pass of GDAL, not a million Python
feature dicts as with fiona; and it needs no shapely - the WKB is encoded here. pyogrio is
the optional ``vector`` extra (``pip install tin[vector]``). GeoJSON needs nothing: without
pyogrio it is written by :func:`write_geojson` (the CRS as the legacy ``crs`` member, which
GDAL and QGIS read; RFC 7946 readers assume WGS 84), and so it is, pyogrio or not, when the
CRS has no authority code: GDAL's driver would drop it.

Layers
------
* Voronoi: one polygon per cell (ring closed, CCW), fields ``site`` (the input row of the
  site), ``z`` (the site's elevation, when known) and ``area`` (squared CRS units).
  Cells outside the clip box are not written.
* Contours: one line string per line, fields ``elevation``, ``closed`` (0/1) and
  ``length`` (CRS units).
"""

from __future__ import annotations

import json
import os
import string
import struct
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tin._arrays import empty
from tin._files import atomic_output, output_target
from tin.analysis._wkb import pack_polygons
from tin.crs import as_crs

if TYPE_CHECKING:
    from tin.analysis.contours import Contours
    from tin.delaunay.voronoi import VoronoiDiagram
    from tin.surface.model import TIN

__all__ = [
    "VECTOR_SUFFIXES",
    "layer_name",
    "linestring_wkb",
    "polygon_wkb",
    "read_wkb",
    "vector_driver",
    "write_contours",
    "write_geojson",
    "write_tin_contours",
    "write_tin_voronoi",
    "write_voronoi",
]

VECTOR_SUFFIXES = {
    ".gpkg": "GPKG",
    ".geojson": "GeoJSON",
    ".json": "GeoJSON",
    ".shp": "ESRI Shapefile",
    ".fgb": "FlatGeobuf",
}
"""Output suffix -> GDAL driver."""

_POLYGON, _LINESTRING = 3, 2


def vector_driver(path: str | os.PathLike[str]) -> str:
    """The GDAL driver for ``path``'s suffix, or ValueError naming the known ones."""
    suffix = Path(path).suffix.lower()
    if suffix not in VECTOR_SUFFIXES:
        known = ", ".join(VECTOR_SUFFIXES)
        raise ValueError(f"{str(path)!r}: unknown vector format {suffix!r} (use one of {known})")
    return VECTOR_SUFFIXES[suffix]


def _wkb(coords: np.ndarray, offsets: np.ndarray, kind: int) -> np.ndarray:
    """Little-endian 2D WKB of each part ``coords[offsets[i]:offsets[i+1]]``: a polygon
    with one ring (``kind`` 3) or a line string (2). Object array of bytes."""
    counts = np.diff(offsets).astype("<u4")
    head = [np.full(counts.size, 1, np.uint8), np.full(counts.size, kind, "<u4")]
    if kind == _POLYGON:
        head.append(np.ones(counts.size, "<u4"))
    head.append(counts)
    size = 1 + 4 * (len(head) - 1)
    header = np.empty((counts.size, size), np.uint8)
    header[:, 0] = head[0]
    for k, column in enumerate(head[1:]):
        header[:, 1 + 4 * k : 5 + 4 * k] = column.view(np.uint8).reshape(-1, 4)
    heads = header.tobytes()
    body = np.ascontiguousarray(coords, dtype="<f8").tobytes()
    out = np.empty(counts.size, dtype=object)
    starts = offsets * 16
    for i in range(counts.size):
        out[i] = heads[i * size : (i + 1) * size] + body[starts[i] : starts[i + 1]]
    return out


def polygon_wkb(vertices: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """WKB polygons of rings given open (first vertex not repeated); they are closed here.

    Every ring needs at least one vertex. One numba pass writes all of them into one
    buffer, which is then cut into the bytes objects GDAL takes (no per-ring NumPy call:
    about 0.3 s for 10^6 cells)."""
    offsets = np.ascontiguousarray(offsets, dtype=np.int64)
    sizes = 13 + 16 * (np.diff(offsets) + 1)
    starts = np.zeros(sizes.size + 1, dtype=np.int64)
    np.cumsum(sizes, out=starts[1:])
    buffer = empty(int(starts[-1]), np.uint8)  # not np.empty: see tin._arrays
    coords = np.ascontiguousarray(vertices, dtype="<f8").reshape(-1).view(np.uint8)
    pack_polygons(coords, offsets, starts, buffer)
    blob = buffer.tobytes()
    del buffer
    bounds = starts.tolist()
    out = np.empty(sizes.size, dtype=object)
    out[:] = [blob[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    return out


def linestring_wkb(xy: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """WKB line strings of the polylines ``xy[offsets[i]:offsets[i+1]]``."""
    return _wkb(xy, offsets, _LINESTRING)


def layer_name(path: str | os.PathLike[str], driver: str | None = None) -> str:
    """The layer name of the vector file ``path``: its stem; for a GeoPackage
    (``driver`` "GPKG", default from the suffix) a stem GDAL refuses as a table name
    (starting with punctuation, or with "gpkg" or "sqlite_") is prefixed with ``layer_``,
    its leading punctuation dropped."""
    name = Path(path).stem
    if (driver or VECTOR_SUFFIXES.get(Path(path).suffix.lower())) != "GPKG":
        return name
    if name[:1].isalnum() and not name.lower().startswith(("gpkg", "sqlite_")):
        return name
    return "layer_" + name.lstrip(string.punctuation)


def _crs_wkt(crs: Any) -> str | None:
    resolved = as_crs(crs)
    return None if resolved is None else resolved.to_wkt()


def _write_layer(
    path: str | os.PathLike[str],
    kind: str,
    parts: tuple[np.ndarray, np.ndarray],
    fields: dict[str, np.ndarray],
    crs: Any,
    overwrite: bool,
    layer: str | None,
) -> Path:
    driver = vector_driver(path)
    layer = layer_name(path, driver) if layer is None else layer
    if driver == "GeoJSON" and _needs_wkt_member(crs):
        return write_geojson(path, kind, parts, fields, crs, overwrite=overwrite, layer=layer)
    try:
        from pyogrio.raw import write
    except ImportError:
        if driver != "GeoJSON":
            raise ImportError(
                f"writing {driver} needs pyogrio (pip install 'tin[vector]'); "
                "GeoJSON (.geojson) works without it"
            ) from None
        return write_geojson(path, kind, parts, fields, crs, overwrite=overwrite, layer=layer)
    encode = polygon_wkb if kind == "Polygon" else linestring_wkb
    geometry = encode(*parts)
    names, values = list(fields), [np.ascontiguousarray(v) for v in fields.values()]
    wkt = _crs_wkt(crs)
    # a Shapefile's layer is its file name: the renamed files carry the final one
    with atomic_output(path, overwrite=overwrite) as tmp:
        write(str(tmp), geometry, values, names, driver=driver, geometry_type=kind, crs=wkt,
              layer=layer, **_creation_options(driver))  # fmt: skip
    return output_target(path, overwrite=True)


def _needs_wkt_member(crs: Any) -> bool:
    """Whether a CRS has no authority code (a LAS file's own WKT, as the Autzen sample's):
    GDAL's GeoJSON driver then writes no ``crs`` member at all, and every reader takes the
    projected coordinates for WGS 84 degrees, so :func:`write_geojson` writes its WKT."""
    resolved = as_crs(crs)
    return resolved is not None and resolved.to_authority() is None


def _creation_options(driver: str) -> dict[str, str]:
    """GDAL options per driver: a Shapefile's text in UTF-8 (the .cpg file says so)."""
    return {"encoding": "UTF-8"} if driver == "ESRI Shapefile" else {}


def write_geojson(
    path: str | os.PathLike[str],
    kind: str,
    parts: tuple[np.ndarray, np.ndarray],
    fields: dict[str, np.ndarray],
    crs: Any = None,
    *,
    overwrite: bool = False,
    layer: str | None = None,
) -> Path:
    """A GeoJSON FeatureCollection of ``kind`` ("Polygon" with open rings, or
    "LineString") without GDAL; the CRS goes into the legacy ``crs`` member, the layer
    name (default: the file's stem) into ``name``, as GDAL writes them."""
    coords, offsets = parts
    names = list(fields)
    columns = [np.asarray(v).tolist() for v in fields.values()]
    features = []
    for i in range(offsets.size - 1):
        part = coords[offsets[i] : offsets[i + 1]].tolist()
        geometry = (
            {"type": "Polygon", "coordinates": [[*part, part[0]]]}
            if kind == "Polygon"
            else {"type": "LineString", "coordinates": part}
        )
        properties = {name: column[i] for name, column in zip(names, columns, strict=True)}
        features.append({"type": "Feature", "properties": properties, "geometry": geometry})
    name = Path(path).stem if layer is None else layer
    document: dict[str, Any] = {"type": "FeatureCollection", "name": name, "features": features}
    resolved = as_crs(crs)
    if resolved is not None:
        authority = resolved.to_authority()
        urn = f"urn:ogc:def:crs:{authority[0]}::{authority[1]}" if authority else resolved.to_wkt()
        document["crs"] = {"type": "name", "properties": {"name": urn}}
    with atomic_output(path, overwrite=overwrite) as tmp:
        tmp.write_text(json.dumps(document, allow_nan=False))
    return output_target(path, overwrite=True)


def write_voronoi(
    diagram: VoronoiDiagram,
    path: str | os.PathLike[str],
    *,
    z: np.ndarray | None = None,
    site_ids: np.ndarray | None = None,
    crs: Any = None,
    overwrite: bool = False,
    layer: str | None = None,
) -> Path:
    """Write the non-empty cells of ``diagram`` as polygons (see the module docstring).

    ``z`` (c,) is each cell's site elevation (the field is left out without it);
    ``site_ids`` (c,) the ``site`` field (default ``diagram.sites``); ``layer`` the layer
    name (default :func:`layer_name` of ``path``).
    """
    counts = np.diff(diagram.offsets)
    full = counts > 0
    offsets = np.zeros(int(full.sum()) + 1, dtype=np.int64)
    np.cumsum(counts[full], out=offsets[1:])
    ids = diagram.sites if site_ids is None else np.asarray(site_ids)
    fields: dict[str, np.ndarray] = {"site": ids[full].astype(np.int64)}
    if z is not None:
        fields["z"] = np.asarray(z, dtype=np.float64)[full]
    fields["area"] = diagram.areas()[full]
    parts = (diagram.vertices, offsets)
    return _write_layer(path, "Polygon", parts, fields, crs, overwrite, layer)


def write_contours(
    contours: Contours,
    path: str | os.PathLike[str],
    *,
    crs: Any = None,
    overwrite: bool = False,
    layer: str | None = None,
) -> Path:
    """Write ``contours`` as line strings with ``elevation``, ``closed`` and ``length``
    (``layer``: as :func:`write_voronoi`)."""
    fields: dict[str, np.ndarray] = {
        "elevation": contours.elevation.astype(np.float64),
        "closed": contours.closed.astype(np.int32),
        "length": contours.lengths(),
    }
    parts = (contours.xy, contours.offsets)
    return _write_layer(path, "LineString", parts, fields, crs, overwrite, layer)


def write_tin_voronoi(
    tin: TIN,
    path: str | os.PathLike[str],
    *,
    bounds: tuple[float, float, float, float] | None = None,
    overwrite: bool = False,
    layer: str | None = None,
) -> tuple[Path, VoronoiDiagram]:
    """The Voronoi cells of ``tin``'s vertices with their z and the input row of each site,
    in ``tin.crs``; returns the path written and the diagram. ``layer``: as
    :func:`write_voronoi` (a pipeline writing a temporary file passes the final name's)."""
    diagram = tin.voronoi(bounds)
    written = write_voronoi(
        diagram,
        path,
        z=tin.vertices[diagram.sites, 2],
        site_ids=tin.vertex_rows[diagram.sites],
        crs=tin.crs,
        overwrite=overwrite,
        layer=layer,
    )
    return written, diagram


def write_tin_contours(
    tin: TIN,
    path: str | os.PathLike[str],
    *,
    interval: float | None = None,
    base: float = 0.0,
    levels: Any = None,
    max_edge: float | None = None,
    overwrite: bool = False,
    layer: str | None = None,
) -> tuple[Path, Contours]:
    """``tin.contours(...)`` written in ``tin.crs``; returns the path and the lines
    (``layer``: as :func:`write_voronoi`)."""
    contours = tin.contours(interval, base, levels, max_edge=max_edge)
    written = write_contours(contours, path, crs=tin.crs, overwrite=overwrite, layer=layer)
    return written, contours


def read_wkb(blob: bytes) -> np.ndarray:
    """The (k, 2) coordinates of a 2D WKB polygon (its one ring) or line string."""
    order = "<" if blob[0] == 1 else ">"
    kind = struct.unpack_from(order + "I", blob, 1)[0]
    at = 5 + (4 if kind == _POLYGON else 0)
    count = struct.unpack_from(order + "I", blob, at)[0]
    return np.frombuffer(blob, dtype=order + "f8", count=2 * count, offset=at + 4).reshape(-1, 2)

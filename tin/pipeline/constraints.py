"""The constraints of a ``triangulate`` stage: breaklines, boundary, holes and lakes.

Each of the four keys names vector files (:class:`~tin.pipeline.spec.VectorSource`: a
path and an optional layer). :func:`check_sources` reads them during validation, before
any point is read, and returns one message per problem (the file, then the layer and
feature, as :mod:`tin.io.vectors` words them): a missing or unreadable file, a file
that is not a vector file, a feature of the wrong geometry type, a layer without a CRS
while the points have one (or the reverse), a vertex that cannot be reprojected.
:func:`read_constraints` reads them again when the stage runs, in the CRS of the points
as they were read, and gives the keyword arguments of :meth:`tin.TIN.from_points`.

The CRS of the points is known before reading from the read stage: ``crs_out`` when
set, else ``crs``, else the LAS header or the raster's CRS; a text file has none.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from tin._files import input_file_problem
from tin.crs import as_crs
from tin.errors import ReadError

__all__ = ["CONSTRAINT_KEYS", "LINE_KEYS", "check_sources", "points_crs", "read_constraints"]

CONSTRAINT_KEYS = ("breaklines", "boundary", "holes", "lakes")
"""The constraint keys of the ``triangulate`` stage (and flags of ``tin dem``)."""
LINE_KEYS = ("breaklines",)
"""The keys that hold lines; the others hold polygons."""

_UNKNOWN = object()  # the points' CRS cannot be known before reading


def points_crs(reader: Any) -> Any:
    """The CRS the read stage ``reader`` will give its points (a pyproj CRS or None), or
    ``_UNKNOWN`` when its file cannot say (unreadable: the reader reports that itself)."""
    options = reader.options
    for key in ("crs_out", "crs"):
        if options.get(key) is not None:
            return as_crs(options[key])
    path = options.get("path")
    if reader.type == "read.text":
        return None
    if not isinstance(path, Path):
        return _UNKNOWN  # several files: a tiled run (refused with constraints)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if reader.type == "read.las":
                from tin.io.las import header_crs, open_las

                with open_las(path) as las:
                    return header_crs(las.header, path)
            import rasterio

            with rasterio.open(path) as src:
                return as_crs(src.crs.to_wkt()) if src.crs is not None else _UNKNOWN
    except Exception:  # the run says what is wrong with the input, as it always has
        return _UNKNOWN


def _crs_name(crs: Any) -> str:
    epsg = crs.to_epsg()
    return f"EPSG:{epsg}" if epsg else crs.name


def check_sources(key: str, sources: tuple[Any, ...], crs: Any) -> list[str]:
    """Problems of the files of constraint ``key`` (see the module docstring), each one
    line naming the file (and the layer and feature where one is at fault)."""
    from tin.io.vectors import VECTOR_SUFFIXES, vector_layers

    problems = []
    for source in sources:
        path = Path(source.path)
        missing = input_file_problem(path)
        if missing:
            problems.append(f"{path}: {missing}")
            continue
        if path.suffix.lower() not in VECTOR_SUFFIXES:
            known = ", ".join(VECTOR_SUFFIXES)
            problems.append(
                f"{path}: not a vector file (suffix {path.suffix or 'none'!r}; {key} are "
                f"read from {known})"
            )
            continue
        names: list[str] = []
        try:
            layers = {layer.name: layer for layer in vector_layers(path)}
            names = _layers_read(path, source.layer, layers)
            for name in names:
                problem = _crs_problem(path, name, layers[name].crs, crs)
                if key == "lakes" and source.layer is not None:
                    problem = problem or _lake_level_problem(path, name, layers[name].fields)
                if problem:
                    problems.append(problem + _choose_layer_hint(source.layer, names))
                    continue
                target = layers[name].crs if crs is _UNKNOWN else crs
                _read(key, path, name, target)
        except ReadError as exc:
            problems.append(str(exc) + _choose_layer_hint(source.layer, names))
        except ValueError as exc:  # pyproj: no transformation between the two CRS
            problems.append(f"{path}: {exc}")
    return problems


def _layers_read(path: Path, layer: str | int | None, layers: dict[str, Any]) -> list[str]:
    """The names of the layers ``layer`` selects (every layer with geometries for None)."""
    names = list(layers)
    if layer is None:
        return [n for n, info in layers.items() if info.geometry_type is not None]
    if isinstance(layer, int):
        if not 0 <= layer < len(names):
            raise ReadError(path, f"no layer {layer} (it has {len(names)}: {', '.join(names)})")
        return [names[layer]]
    if layer not in layers:
        from tin.suggest import did_you_mean

        hint = did_you_mean(layer, names)
        raise ReadError(path, f"no layer {layer!r} (layers: {', '.join(names)}){hint}")
    return [layer]


def _choose_layer_hint(layer: str | int | None, names: list[str]) -> str:
    """For a problem in a file of several layers read whole (no layer chosen): how to
    read one of them only."""
    if layer is not None or len(names) < 2:
        return ""
    return (
        f"; every layer of the file is read ({', '.join(names)}): choose one with "
        'layer = "NAME" in a pipeline, FILE|layername=NAME on the command line'
    )


def _crs_problem(path: Path, layer: str, layer_crs: Any, crs: Any) -> str | None:
    if crs is _UNKNOWN:
        return None
    if layer_crs is None and crs is not None:
        return (
            f"{path}: layer {layer!r} has no CRS, but the points are in {_crs_name(crs)}: "
            "give the file its CRS (e.g. ogr2ogr -a_srs EPSG:<code>)"
        )
    if layer_crs is not None and crs is None:
        return (
            f"{path}: layer {layer!r} is in {_crs_name(layer_crs)}, but the points have no "
            "CRS: set crs on the read stage (--crs on the command line)"
        )
    return None


def _read(key: str, path: Path, layer: str | int | None, crs: Any) -> list[Any]:
    from tin.io.vectors import read_lines, read_polygons

    if key in LINE_KEYS:
        return read_lines(path, crs=crs, layer=layer)
    return read_polygons(path, crs=crs, layer=layer)


def read_constraints(options: dict[str, Any], crs: Any) -> dict[str, Any]:
    """The constraint keyword arguments of :meth:`tin.TIN.from_points` for a validated
    ``triangulate`` stage's ``options``; keys not set are left out.

    A file without a layer is handed over as its path (the TIN reads every layer in the
    points' CRS, a lake's level from its ``z`` field). A ``{path, layer}`` is read here
    in ``crs``: lines as (n, 2) / (n, 3) arrays, polygons as shapely polygons (a lake
    layer with a ``z`` field is refused during validation: a shapely polygon has no
    attribute to carry the level)."""
    out: dict[str, Any] = {}
    for key in CONSTRAINT_KEYS:
        sources = options.get(key)
        if not sources:
            continue
        items: list[Any] = []
        for source in sources:
            if source.layer is None:
                items.append(str(source.path))
                continue
            read = _read(key, Path(source.path), source.layer, crs)
            items.extend(_as_geometry(key, item) for item in read)
        out[key] = items
    return out


def _as_geometry(key: str, item: Any) -> Any:
    if key in LINE_KEYS:
        return np.array(item.coords)
    import shapely

    return shapely.Polygon(item.exterior, item.holes)


def _lake_level_problem(path: Path, layer: str, fields: tuple[str, ...]) -> str | None:
    if "z" not in fields:
        return None
    return (
        f"{path}: layer {layer!r} has a z field (the lake levels), which a chosen layer "
        "cannot pass on yet; give the lakes in a file of their own, without layer"
    )

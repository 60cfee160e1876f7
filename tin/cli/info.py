"""``tin info FILE``: the facts of a LAS/LAZ, GeoTIFF or text point file, or of a vector
file's layers (GeoPackage, Shapefile, GeoJSON, FlatGeobuf); as text or JSON."""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tin.cli import console
from tin.cli.exits import EXIT_CONFIG, EXIT_OK, Failure

if TYPE_CHECKING:
    from tin.units import Units

__all__ = ["cmd_info"]


def cmd_info(args: argparse.Namespace) -> int:
    """``tin info FILE [--json]``: print what the file holds."""
    from tin.io import format_of
    from tin.io.points import require_input_file
    from tin.io.vectors import VECTOR_SUFFIXES

    # A folder (or a file that cannot be read) is the same problem whatever its name
    # ends in; a name that is not there at all is judged by its suffix first.
    if os.path.lexists(args.file):
        require_input_file(Path(args.file))
    kind = format_of(args.file)
    known = kind is not None or Path(args.file).suffix.lower() in VECTOR_SUFFIXES
    if known and not os.path.lexists(args.file):  # a wrong name: an argument error, as dem's
        raise Failure(EXIT_CONFIG, f"{args.file}: no such file")
    if Path(args.file).suffix.lower() in VECTOR_SUFFIXES:
        facts = _vector_facts(args.file)
        if not args.json:
            _print_vector_facts(facts)
            return EXIT_OK
    elif kind == "las":
        facts = _las_facts(args.file)
    elif kind == "raster":
        facts = _raster_facts(args.file)
    elif kind == "text":
        facts = _text_facts(args.file)
    else:
        raise Failure(EXIT_CONFIG, f"{args.file}: unknown file type {Path(args.file).suffix!r}")
    if args.json:
        print(json.dumps(facts, indent=2))
    else:
        _print_facts(facts)
    return EXIT_OK


def _crs_facts(crs: Any) -> dict[str, Any]:
    if crs is None:
        return {"name": None, "epsg": None}
    return {"name": crs.name, "epsg": crs.to_epsg()}


def _units_facts(units: Units) -> dict[str, Any]:
    return {
        "horizontal": units.horizontal,
        "vertical": units.vertical,
        "vertical_source": units.vertical_source,
        "mismatch": units.mismatch(),
    }


def _las_facts(path: str) -> dict[str, Any]:
    from tin.io import las_info
    from tin.progress import Progress

    with Progress() as progress:
        info = las_info(path, progress=progress.callback("reading"))
    xmin, ymin, zmin, xmax, ymax, zmax = info.bounds
    return {
        "file": info.path,
        "format": "LAZ" if info.compressed else "LAS",
        "version": info.version,
        "point_format": info.point_format,
        "size": info.file_size,
        "software": info.software,
        "points": info.points,
        # an empty file's header holds 0 .. 0 (laspy, PDAL) or garbage: no bounds at all
        "bounds": {"x": [xmin, xmax], "y": [ymin, ymax], "z": [zmin, zmax]}
        if info.points
        else None,
        "scales": list(info.scales),
        "offsets": list(info.offsets),
        "crs": _crs_facts(info.crs),
        "units": _units_facts(info.units),
        "classes": {str(k): v for k, v in info.classes.items()},
        "returns": {str(k): v for k, v in info.returns.items()},
        "withheld": info.withheld,
        "area": info.area,
        "density": _nan_none(info.density()),
        "ground_density": _nan_none(info.density(2)) if 2 in info.classes else None,
        "vertical_crs": _vertical_crs_name(info.crs),
        **info.details,
    }


def _vertical_crs_name(crs: Any) -> str | None:
    """The name of the vertical part of a compound CRS, else ``None``."""
    if crs is None or not getattr(crs, "is_compound", False):
        return None
    return next((c.name for c in crs.sub_crs_list if c.is_vertical), None)


def _nan_none(value: float | None) -> float | None:
    return None if value is None or math.isnan(value) else value


def _raster_facts(path: str) -> dict[str, Any]:
    import rasterio

    from tin.io import ReadError, as_crs, units_of

    try:
        src = rasterio.open(path)
    except rasterio.errors.RasterioIOError as exc:
        raise ReadError(path, f"not a readable raster ({str(exc).splitlines()[0]})") from None
    with src:
        try:
            valid_cells, z_range = _band_stats(src)
        except rasterio.errors.RasterioError as exc:
            raise ReadError(path, f"corrupt raster data ({str(exc).splitlines()[0]})") from None
        crs = as_crs(src.crs.to_wkt()) if src.crs is not None else None
        left, bottom, right, top = src.bounds
        return {
            "file": str(path),
            "format": src.driver,
            "size": Path(path).stat().st_size,
            "width": src.width,
            "height": src.height,
            "bands": src.count,
            "resolution": list(src.res),
            "dtype": src.dtypes[0],
            "nodata": "nan" if src.nodata is not None and math.isnan(src.nodata) else src.nodata,
            "bounds": {
                "x": [left, right],
                "y": [bottom, top],
                "z": list(z_range) if z_range is not None else None,
            },
            "crs": _crs_facts(crs),
            "units": _units_facts(units_of(crs)),
            "valid_cells": valid_cells,
            "points": valid_cells,
        }


def _band_stats(src: Any) -> tuple[int, tuple[float, float] | None]:
    """Valid cells of band 1 and their (min, max), read window by window (bounded memory)."""
    from tin.raster.blocks import band_blocks

    count, lo, hi = 0, math.inf, -math.inf
    for block in band_blocks(src, 1):
        if block.values is None or block.valid is None or not block.valid.any():
            continue
        values = block.values[block.valid]
        count += values.size
        lo, hi = min(lo, float(values.min())), max(hi, float(values.max()))
    return count, ((lo, hi) if count else None)


def _text_facts(path: str) -> dict[str, Any]:
    import warnings

    from tin.io import read_text

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cloud = read_text(path)
    (xmin, ymin, xmax, ymax), (zmin, zmax) = cloud.bounds, cloud.z_range
    area = (xmax - xmin) * (ymax - ymin)
    return {
        "file": str(path),
        "format": "text",
        "size": Path(path).stat().st_size,
        "layout": cloud.stats.notes[0].removeprefix("layout: ") if cloud.stats.notes else None,
        "points": len(cloud),
        "bounds": {"x": [xmin, xmax], "y": [ymin, ymax], "z": [zmin, zmax]},
        "crs": {"name": None, "epsg": None},
        "area": area,
        "density": len(cloud) / area if area > 0 else None,
    }


def _vector_facts(path: str) -> dict[str, Any]:
    from tin.io.vectors import VECTOR_SUFFIXES, vector_layers

    layers = [
        {
            "name": layer.name,
            "geometry_type": layer.geometry_type,
            "features": layer.features,
            "crs": _crs_facts(layer.crs),
            "fields": list(layer.fields),
            "bounds": None
            if layer.bounds is None
            else {"x": [layer.bounds[0], layer.bounds[2]], "y": [layer.bounds[1], layer.bounds[3]]},
        }
        for layer in vector_layers(path)
    ]
    return {
        "file": str(path),
        "format": VECTOR_SUFFIXES[Path(path).suffix.lower()],
        "size": Path(path).stat().st_size,
        "layers": layers,
    }


def _print_vector_facts(f: dict[str, Any]) -> None:
    """A heading, then one block of ``key  value`` lines per layer."""
    out = console.stdout()
    count = len(f["layers"])
    head = f"{Path(f['file']).name}  ({f['format']}, {console.human_size(f['size'])}, "
    out.print(console.escape(head + f"{count} layer{'s' if count != 1 else ''})"))
    for layer in f["layers"]:
        crs = layer["crs"]
        if crs["name"]:
            crs_text = crs["name"] + (
                f" (EPSG:{crs['epsg']})" if crs["epsg"] else " (no EPSG code)"
            )
        else:
            crs_text = "none recorded"
        rows = [
            ("layer", layer["name"]),
            ("geometry", layer["geometry_type"] or "none (a table of attributes)"),
            ("features", f"{layer['features']:,}"),
            ("CRS", crs_text),
            ("fields", ", ".join(layer["fields"]) or "none"),
        ]
        b = layer["bounds"]
        if b is not None:
            rows.append(
                (
                    "bounds",
                    f"x {b['x'][0]:,.2f} .. {b['x'][1]:,.2f}   y {b['y'][0]:,.2f} .. "
                    f"{b['y'][1]:,.2f}",
                )
            )
        out.print("")
        for key, value in rows:
            out.print(f"  {key:<8}  {console.escape(value)}")


def _print_facts(f: dict[str, Any]) -> None:
    """The facts as aligned ``key  value`` lines under a one-line heading."""
    out = console.stdout()
    head = f"{Path(f['file']).name}  ({f['format']}"
    if "version" in f:
        head += f" {f['version']}, point format {f['point_format']}"
    head += f", {console.human_size(f['size'])}"
    if f.get("software"):
        head += f", {f['software']}"
    out.print(console.escape(head + ")"))
    rows = _size_rows(f) + _place_rows(f) + _content_rows(f) + _lasinfo_rows(f)
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        out.print(f"{key:<{width}}  {console.escape(value)}")


def _size_rows(f: dict[str, Any]) -> list[tuple[str, str]]:
    """Grid and valid cells of a raster, or the point count; the text layout."""
    rows = []
    if "width" in f:
        rows.append(
            (
                "grid",
                f"{f['width']} x {f['height']} cells of {f['resolution'][0]:g} x "
                f"{f['resolution'][1]:g}, {f['bands']} band(s), {f['dtype']}, "
                f"nodata {f['nodata']}",
            )
        )
        rows.append(("valid cells", f"{f['valid_cells']:,}"))
    else:
        rows.append(("points", f"{f['points']:,}"))
    if f.get("layout"):
        rows.append(("layout", f["layout"]))
    return rows


def _place_rows(f: dict[str, Any]) -> list[tuple[str, str]]:
    """BoundingBox, CRS and units (with the unit mismatch warning, if any)."""
    b = f["bounds"]
    if b is None:
        bounds = "none: the file holds no points"
    else:
        bounds = f"x {b['x'][0]:,.2f} .. {b['x'][1]:,.2f}   y {b['y'][0]:,.2f} .. {b['y'][1]:,.2f}"
        if b.get("z"):
            bounds += f"   z {b['z'][0]:,.2f} .. {b['z'][1]:,.2f}"
    rows = [("bounds", bounds)]
    crs = f["crs"]
    if crs["name"]:
        epsg = f" (EPSG:{crs['epsg']})" if crs["epsg"] else " (no EPSG code)"
        rows.append(("CRS", crs["name"] + epsg))
    else:
        rows.append(("CRS", "none recorded"))
    units = f.get("units")
    if units:
        text = f"XY {units['horizontal'] or 'unknown'}, Z {units['vertical'] or 'unknown'}"
        if units["vertical_source"] != "unknown":
            text += f" ({units['vertical_source']})"
        rows.append(("units", text))
        if units["mismatch"]:
            rows.append(("warning", units["mismatch"]))
    return rows


def _content_rows(f: dict[str, Any]) -> list[tuple[str, str]]:
    """LAS class and return histograms, withheld points, and densities."""
    from tin.io.las import class_name
    from tin.units import area_unit

    rows = []
    if f.get("classes"):
        total = f["points"] or 1
        shares = (
            f"{k} {class_name(int(k))}: {v:,} ({100 * v / total:.1f}%)"
            for k, v in f["classes"].items()
        )
        rows.append(("classes", "; ".join(shares)))
    if f.get("returns"):
        rows.append(("returns", "; ".join(f"return {k}: {v:,}" for k, v in f["returns"].items())))
    if "withheld" in f:
        rows.append(("withheld", f"{f['withheld']:,}"))
    if f.get("density"):
        unit = area_unit((f.get("units") or {}).get("horizontal"))
        text = f"{f['density']:.4g} points / {unit}"
        if f.get("ground_density"):
            text += f"; ground {f['ground_density']:.4g} / {unit}"
        rows.append(("density", text + " (XY bounding box)"))
    return rows


_RANGE_LABELS = {
    "intensity": "intensity",
    "gps_time": "GPS time",
    "scan_angle": "scan angle",
    "point_source_id": "point source ID",
}


def _lasinfo_rows(f: dict[str, Any]) -> list[tuple[str, str]]:
    """The rest of what ``lasinfo`` shows for a LAS/LAZ file (nothing for other files):
    header fields, VLRs, dimensions, attribute ranges, RGB, and oddities as warnings."""
    if "dimensions" not in f:
        return []
    enc = f["global_encoding"]
    rows = [
        ("created", f["creation_date"] or "not recorded"),
        ("system", f["system_identifier"] or "not recorded"),
        ("encoding", f"{enc['value']} (GPS time: {enc['gps_time']}; WKT CRS: {enc['wkt']})"),
        ("scale", " ".join(f"{v:g}" for v in f["scales"])),
        ("offset", " ".join(f"{v:,.10g}" for v in f["offsets"])),
        ("vertical CRS", f["vertical_crs"] or "none"),
        ("dimensions", ", ".join(f["dimensions"])),
    ]
    for v in f["vlrs"]:
        rows.append(("VLR", f"{v['user_id']} {v['record_id']}: {v['description']}"))
    ranges = f["ranges"]
    for key, label in _RANGE_LABELS.items():
        if key in ranges:
            rows.append((label, f"{ranges[key][0]:,.10g} .. {ranges[key][1]:,.10g}"))
    if "red" in ranges:
        rgb = "   ".join(
            f"{c} {ranges[c][0]:g} .. {ranges[c][1]:g}" for c in ("red", "green", "blue")
        )
        rows.append(("RGB", rgb))
    odd = f["oddities"]
    if odd["return_number_zero"]:
        rows.append(("warning", f"{odd['return_number_zero']:,} points have return number 0"))
    return rows

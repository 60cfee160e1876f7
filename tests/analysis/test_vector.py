"""Vector outputs of Voronoi cells and contours: WKB, GeoJSON, GeoPackage, stages, CLI."""

from __future__ import annotations

import csv
import io as stdio
import json
import shutil
import struct
import subprocess

import numpy as np
import pytest

import tin
from tin.analysis import vector
from tin.cli import main
from tin.pipeline import pipeline_from_dict, run_pipeline

UTM = np.array([500_000.0, 4_000_000.0])


@pytest.fixture(scope="module")
def surface():
    rng = np.random.default_rng(0)
    xy = rng.random((1500, 2)) * 100 + UTM
    z = np.hypot(*(xy - UTM - 50).T)
    return tin.TIN.from_points(np.column_stack([xy, z]), crs="EPSG:32633")


def _decode(blob):
    """An independent reading of little-endian WKB (byte order, type, counts, doubles)."""
    assert blob[0] == 1
    (kind,) = struct.unpack_from("<I", blob, 1)
    at = 5
    if kind == 3:
        (rings,) = struct.unpack_from("<I", blob, at)
        assert rings == 1
        at += 4
    (count,) = struct.unpack_from("<I", blob, at)
    values = struct.unpack_from(f"<{2 * count}d", blob, at + 4)
    assert len(blob) == at + 4 + 16 * count
    return kind, np.array(values).reshape(-1, 2)


def test_wkb_encodings():
    v = np.array([[0, 0], [1, 0], [1, 1], [5, 5], [6, 5], [6, 6], [5, 6]], dtype=float)
    offsets = np.array([0, 3, 7])
    polygons = vector.polygon_wkb(v, offsets)
    kind, ring = _decode(polygons[1])
    assert kind == 3 and ring.tolist() == [[5, 5], [6, 5], [6, 6], [5, 6], [5, 5]]
    assert _decode(polygons[0])[1].tolist() == [[0, 0], [1, 0], [1, 1], [0, 0]]
    lines = vector.linestring_wkb(v, offsets)
    kind, line = _decode(lines[0])
    assert kind == 2 and line.tolist() == [[0, 0], [1, 0], [1, 1]]
    assert (vector.read_wkb(lines[1]) == v[3:]).all()


def test_polygon_wkb_equals_shapely():
    shapely = pytest.importorskip("shapely")
    rng = np.random.default_rng(5)
    diagram = tin.triangulate(rng.random((3000, 2)) * 1e3 + [5e5, 5e6]).voronoi()
    ours = vector.polygon_wkb(diagram.vertices, diagram.offsets)
    theirs = shapely.to_wkb(diagram.to_shapely(), byte_order=1)
    assert list(ours) == list(theirs)


def test_driver_from_suffix():
    assert vector.vector_driver("a/b.GPKG") == "GPKG"
    assert vector.vector_driver("x.geojson") == "GeoJSON"
    assert vector.vector_driver("x.shp") == "ESRI Shapefile"
    with pytest.raises(ValueError, match="unknown vector format"):
        vector.vector_driver("x.kml")


def _ogr_rows(path):
    """Attributes and WKT of every feature, as GDAL reads them (ogr2ogr to CSV)."""
    text = subprocess.run(
        ["ogr2ogr", "-f", "CSV", "/vsistdout/", str(path), "-lco", "GEOMETRY=AS_WKT"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return list(csv.DictReader(stdio.StringIO(text)))


def _ogr_srs(path):
    return subprocess.run(
        ["ogrinfo", "-so", "-al", str(path)], check=True, capture_output=True, text=True
    ).stdout


needs_gdal = pytest.mark.skipif(shutil.which("ogr2ogr") is None, reason="needs GDAL's ogr2ogr")


def test_geojson_voronoi_round_trip(surface, tmp_path):
    path, diagram = vector.write_tin_voronoi(surface, tmp_path / "cells.geojson")
    doc = json.loads(path.read_text())
    assert doc["crs"]["properties"]["name"] == "urn:ogc:def:crs:EPSG::32633"
    features = doc["features"]
    assert len(features) == len(diagram) == surface.n_vertices
    areas = diagram.areas()
    for i in (0, 7, len(features) - 1):
        f = features[i]
        ring = np.array(f["geometry"]["coordinates"][0])
        assert (ring[0] == ring[-1]).all() and (ring[:-1] == diagram.cell(i)).all()
        site = f["properties"]["site"]
        assert f["properties"]["z"] == surface.vertices[diagram.sites[i], 2]
        assert site == surface.vertex_rows[diagram.sites[i]]
        assert f["properties"]["area"] == areas[i]
    assert sum(f["properties"]["area"] for f in features) == pytest.approx(
        (diagram.bounds.right - diagram.bounds.left) * (diagram.bounds.top - diagram.bounds.bottom)
    )


@needs_gdal
def test_geojson_contours_read_by_gdal(surface, tmp_path):
    path, contours = vector.write_tin_contours(surface, tmp_path / "c.geojson", interval=10.0)
    assert 'ID["EPSG",32633]' in _ogr_srs(path)
    rows = _ogr_rows(path)
    assert len(rows) == len(contours) > 3
    assert [float(r["elevation"]) for r in rows] == contours.elevation.tolist()
    assert [int(r["closed"]) for r in rows] == contours.closed.astype(int).tolist()
    assert all(r["WKT"].startswith("LINESTRING") for r in rows)


def test_gpkg_round_trip_with_pyogrio(surface, tmp_path):
    pyogrio = pytest.importorskip("pyogrio")
    path, diagram = vector.write_tin_voronoi(surface, tmp_path / "cells.gpkg")
    info = pyogrio.read_info(path)
    assert info["features"] == len(diagram)
    assert "32633" in info["crs"]
    path, contours = vector.write_tin_contours(surface, tmp_path / "c.gpkg", interval=5.0)
    meta, _, geometry, fields = pyogrio.raw.read(path)
    assert list(meta["fields"]) == ["elevation", "closed", "length"]
    assert np.allclose(fields[0], contours.elevation)
    assert (vector.read_wkb(geometry[0]) == contours.line(0)).all()


def test_gpkg_without_pyogrio_says_what_to_install(surface, tmp_path):
    try:
        import pyogrio  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match=r"tin\[vector\]"):
            vector.write_tin_voronoi(surface, tmp_path / "cells.gpkg")
        assert not (tmp_path / "cells.gpkg").exists()
    else:
        pytest.skip("pyogrio is installed")


def test_pipeline_stages(surface, tmp_path):
    xyz = tmp_path / "pts.xyz"
    np.savetxt(xyz, np.column_stack([surface.vertices]), fmt="%.6f")
    data = {
        "pipeline": {"output_dir": str(tmp_path / "out")},
        "stages": [
            {"type": "read.text", "path": str(xyz), "crs": "EPSG:32633"},
            {"type": "triangulate"},
            {"type": "write.voronoi", "path": "cells.geojson"},
            {"type": "write.contours", "path": "lines.geojson", "interval": 10},
        ],
    }
    result = run_pipeline(pipeline_from_dict(data, base_dir=tmp_path, source="test"))
    assert sorted(o.path.name for o in result.outputs) == ["cells.geojson", "lines.geojson"]
    cells = json.loads((tmp_path / "out" / "cells.geojson").read_text())
    assert len(cells["features"]) == surface.n_vertices
    lines = json.loads((tmp_path / "out" / "lines.geojson").read_text())
    top = surface.vertices[:, 2].max()
    expected = {10.0 * k for k in range(1, 8) if 10.0 * k <= top}
    assert {f["properties"]["elevation"] for f in lines["features"]} == expected


def test_stage_options_are_checked(tmp_path):
    data = {
        "stages": [
            {"type": "read.text", "path": str(tmp_path / "x.xyz")},
            {"type": "triangulate"},
            {"type": "write.contours", "path": "lines.kml"},
        ]
    }
    with pytest.raises(tin.ConfigError) as info:
        pipeline_from_dict(data, base_dir=tmp_path, source="test")
    text = str(info.value)
    assert "interval" in text and ".kml" in text


def test_cli_contours_and_voronoi(surface, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    np.savetxt("pts.xyz", surface.vertices, fmt="%.6f")
    assert main(["contours", "pts.xyz", "c.geojson", "--interval", "5", "-q"]) == 0
    doc = json.loads((tmp_path / "c.geojson").read_text())
    top = surface.vertices[:, 2].max()
    expected = {5.0 * k for k in range(1, 15) if 5.0 * k <= top}
    assert {f["properties"]["elevation"] for f in doc["features"]} == expected
    code = main(["voronoi", "pts.xyz", "v.geojson", "--crs", "EPSG:32633", "-q",
                 "--bounds", "500000", "4000000", "500100", "4000100"])  # fmt: skip
    assert code == 0
    doc = json.loads((tmp_path / "v.geojson").read_text())
    assert sum(f["properties"]["area"] for f in doc["features"]) == pytest.approx(1e4)
    assert main(["contours", "pts.xyz", "c.geojson", "-q"]) == 2  # --interval is required
    assert main(["voronoi", "nothing.xyz", "v2.geojson", "-q"]) == 2
    assert "nothing.xyz" in capsys.readouterr().err


# ---------------------------------------------------------------------------- issue 16.1
VECTOR_FORMATS = [".gpkg", ".geojson", ".shp", ".fgb"]
_SIDE = {".shp": [".cpg", ".dbf", ".prj", ".shp", ".shx"]}


def _files_of(name, suffix):
    """The file names one vector output ``name + suffix`` consists of."""
    return sorted(name + part for part in _SIDE.get(suffix, [suffix]))


@pytest.mark.parametrize("suffix", VECTOR_FORMATS)
def test_cli_vector_outputs_read_back_by_pyogrio(surface, tmp_path, monkeypatch, suffix):
    """``tin contours``/``tin voronoi`` and a pipeline of write.contours/write.voronoi to
    every format: GDAL reads one layer named after the final file (not the staged
    ``.c.tin-<hex>``), in the CRS, with every feature; nothing else is left behind."""
    pyogrio = pytest.importorskip("pyogrio")
    monkeypatch.chdir(tmp_path)
    np.savetxt("pts.xyz", surface.vertices, fmt="%.6f")
    crs = ["--crs", "EPSG:32633", "-q"]
    assert main(["contours", "pts.xyz", f"c{suffix}", "--interval", "5", *crs]) == 0
    assert main(["voronoi", "pts.xyz", f"v{suffix}", *crs]) == 0
    (tmp_path / "run.toml").write_text(
        '[[stages]]\ntype = "read.text"\npath = "pts.xyz"\ncrs = "EPSG:32633"\n'
        '[[stages]]\ntype = "triangulate"\n'
        f'[[stages]]\ntype = "write.contours"\npath = "pc{suffix}"\ninterval = 5\n'
        f'[[stages]]\ntype = "write.voronoi"\npath = "pv{suffix}"\n'
    )
    assert main(["run", "run.toml", "-q"]) == 0
    contours = surface.contours(5.0, max_edge=surface.auto_max_edge())
    for name, count in (("c", len(contours)), ("pc", len(contours)),
                        ("v", surface.n_vertices), ("pv", surface.n_vertices)):  # fmt: skip
        path = tmp_path / f"{name}{suffix}"
        layers = pyogrio.list_layers(path)
        assert [str(n) for n in layers[:, 0]] == [name], path
        info = pyogrio.read_info(path)
        assert info["features"] == count > 3
        assert info["crs"] == "EPSG:32633"
    expected = ["pts.xyz", "run.toml"]
    for name in ("c", "pc", "v", "pv"):
        expected += _files_of(name, suffix)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(expected)


def test_geojson_name_member_is_the_final_file(surface, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    np.savetxt("pts.xyz", surface.vertices, fmt="%.6f")
    assert main(["voronoi", "pts.xyz", "cells.geojson", "-q"]) == 0
    assert json.loads((tmp_path / "cells.geojson").read_text())["name"] == "cells"


def test_gpkg_staging_keeps_the_extension_and_odd_stems_get_a_layer(surface, tmp_path):
    """No GDAL warning about the temporary name's extension; a stem GeoPackage refuses
    as a layer name (a leading dot or dash, "gpkg...") still gives a file."""
    pyogrio = pytest.importorskip("pyogrio")
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        vector.write_tin_voronoi(surface, tmp_path / "cells.gpkg")
    assert not [w for w in caught if "extension" in str(w.message)], [
        str(w.message) for w in caught
    ]
    odd = {".hidden": "layer_hidden", "-x": "layer_x", "gpkg_out": "layer_gpkg_out"}
    for stem, layer in odd.items():
        path, _ = vector.write_tin_contours(surface, tmp_path / f"{stem}.gpkg", interval=10.0)
        assert [str(n) for n in pyogrio.list_layers(path)[:, 0]] == [layer]


def test_shapefile_parts_replace_together_and_fail_together(surface, tmp_path, monkeypatch):
    """A new Shapefile without a CRS drops the earlier .prj; a write that fails after
    GDAL made its files leaves the earlier Shapefile as it was and no sidecar."""
    pyogrio = pytest.importorskip("pyogrio")
    path = tmp_path / "c.shp"
    vector.write_tin_contours(surface, path, interval=10.0)
    assert (tmp_path / "c.prj").exists()
    contours = surface.contours(20.0)
    vector.write_contours(contours, path, overwrite=True)  # no crs
    assert _files_of("c", ".shp") == sorted([*(p.name for p in tmp_path.iterdir()), "c.prj"])
    assert pyogrio.read_info(path)["features"] == len(contours)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    real = pyogrio.raw.write

    def write_then_fail(*args, **kwargs):
        real(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(pyogrio.raw, "write", write_then_fail)
    with pytest.raises(KeyboardInterrupt):
        vector.write_tin_contours(surface, path, interval=5.0, overwrite=True)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


# ------------------------------------------------------- a CRS without an authority code
@pytest.mark.parametrize("command", ["contours", "voronoi"])
def test_geojson_keeps_a_crs_without_epsg_code(sample_laz, tmp_path, monkeypatch, command):
    """The Autzen LAS holds its own WKT (no EPSG code): GDAL's GeoJSON driver wrote no
    ``crs`` member for it, so GDAL, QGIS and ``tin --breaklines`` read the feet as WGS 84
    degrees. The member now holds the WKT; GDAL reads back the LAS file's CRS."""
    pyogrio = pytest.importorskip("pyogrio")
    import laspy
    import pyproj

    monkeypatch.chdir(tmp_path)
    extra = ["--interval", "5"] if command == "contours" else []
    assert main([command, str(sample_laz), "out.geojson", *extra, "-q"]) == 0
    las_crs = laspy.read(sample_laz).header.parse_crs()
    assert las_crs.to_authority() is None  # what makes the case
    info = pyogrio.read_info(tmp_path / "out.geojson")
    assert info["features"] > 20
    written = pyproj.CRS(info["crs"])
    assert not written.is_geographic
    assert written.equals(las_crs, ignore_axis_order=True)
    assert json.loads((tmp_path / "out.geojson").read_text())["name"] == "out"

"""Lines and polygons (breaklines, boundaries, holes, lakes) read from vector files,
NumPy arrays and shapely geometries (tin.io.vectors), and ``tin info`` on vector files.

Files are written here with pyogrio and shapely, independently of the reader."""

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pyogrio
import pyogrio.raw
import pyproj
import pytest
import shapely

from tin.cli import main
from tin.errors import ReadError
from tin.io import Polygon, Polyline, read_las, read_lines, read_polygons, vector_layers

DRIVERS = {".gpkg": "GPKG", ".shp": "ESRI Shapefile", ".geojson": "GeoJSON", ".fgb": "FlatGeobuf"}


def write(path, geoms, fields=None, crs="EPSG:32610", layer=None, geometry_type=None):
    """Write shapely ``geoms`` (None: a null geometry) with ``fields`` {name: values}."""
    fields = fields or {}
    warnings.simplefilter("ignore")  # no CRS, NaN coordinates, Z hints: on purpose here
    if geometry_type is None:
        first = next(g for g in geoms if g is not None)
        geometry_type = first.geom_type + (" Z" if first.has_z else "")
    pyogrio.raw.write(
        str(path),
        shapely.to_wkb(np.array(geoms, dtype=object)),
        [np.asarray(v) for v in fields.values()],
        list(fields),
        layer=layer,
        driver=DRIVERS[Path(path).suffix],
        geometry_type=geometry_type,
        crs=crs,
        append=layer is not None and Path(path).exists(),
    )
    return path


def signed_area(ring):
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


L3 = np.array([[500000.0, 4100000.0, 10.0], [500010.0, 4100005.0, 12.5], [500020.0, 4100000, 11]])
L2 = np.array([[0.0, 0.0], [3.0, 4.0], [6.0, 0.0], [9.0, 4.0]])


# ---------------------------------------------------------------------------- lines
@pytest.mark.parametrize("suffix", [".gpkg", ".shp", ".geojson", ".fgb"])
def test_3d_lines_round_trip_through_each_format(tmp_path, suffix):
    second = L3 + [5.0, 50.0, 1.0]
    path = write(tmp_path / f"b{suffix}", [shapely.LineString(L3), shapely.LineString(second)])
    lines = read_lines(path, crs="EPSG:32610")
    assert [type(line) for line in lines] == [Polyline, Polyline]
    if suffix == ".fgb":  # FlatGeobuf's spatial index stores the features in Hilbert order
        lines.sort(key=lambda line: line.coords[0, 1])
    np.testing.assert_array_equal(lines[0].coords, L3)
    np.testing.assert_array_equal(lines[1].coords, second)
    assert all(line.has_z and line.coords.dtype == np.float64 for line in lines)
    assert not lines[0].coords.flags.writeable
    assert {line.where.split(" (FID")[0] for line in lines} == {
        "layer 'b', feature 0",
        "layer 'b', feature 1",
    }


def test_2d_lines_are_soft_and_3d_lines_hard(tmp_path):
    soft = read_lines(write(tmp_path / "soft.gpkg", [shapely.LineString(L2)]), crs="EPSG:32610")
    hard = read_lines(write(tmp_path / "hard.gpkg", [shapely.LineString(L3)]), crs="EPSG:32610")
    assert soft[0].coords.shape == (4, 2) and not soft[0].has_z
    assert hard[0].coords.shape == (3, 3) and hard[0].has_z
    # the same from arrays and shapely geometries
    assert read_lines(L2)[0].coords.shape == (4, 2)
    assert read_lines([L3, L2])[0].has_z and not read_lines([L3, L2])[1].has_z
    assert read_lines(shapely.LineString(L3))[0].has_z
    np.testing.assert_array_equal(read_lines(shapely.LineString(L2))[0].coords, L2)


def test_multilinestrings_give_one_line_per_part(tmp_path):
    multi = shapely.MultiLineString([L2, L2 + 10])
    path = write(tmp_path / "m.gpkg", [multi, shapely.MultiLineString([L2 - 5])])
    lines = read_lines(path, crs="EPSG:32610")
    assert len(lines) == 3
    np.testing.assert_array_equal(lines[1].coords, L2 + 10)
    assert lines[1].where.endswith("feature 0 (FID 1) part 1")
    assert lines[2].where.endswith("feature 1 (FID 2)")


def test_z_field_puts_each_line_at_its_level(tmp_path):
    geoms = [shapely.LineString(L2), shapely.LineString(L2 + 1)]
    path = write(tmp_path / "c.gpkg", geoms, {"elev": [420.0, 425.0], "name": ["a", "b"]})
    lines = read_lines(path, crs="EPSG:32610", z_field="elev")
    assert [line.coords.shape for line in lines] == [(4, 3), (4, 3)]
    np.testing.assert_array_equal(lines[1].coords[:, 2], 425.0)
    np.testing.assert_array_equal(lines[1].coords[:, :2], L2 + 1)
    missing = r"c\.gpkg: layer 'c' has no field 'Elevation' \(fields: elev, name\); did you"
    with pytest.raises(ReadError, match=missing):
        read_lines(path, crs="EPSG:32610", z_field="Elevation")
    with pytest.raises(ReadError, match=r"c\.gpkg: layer 'c': field 'name' is not numeric"):
        read_lines(path, crs="EPSG:32610", z_field="name")
    nulls = write(tmp_path / "n.gpkg", geoms, {"elev": [420.0, np.nan]})
    with pytest.raises(ReadError, match=r"n\.gpkg: layer 'n', feature 1: field 'elev' is empty"):
        read_lines(nulls, crs="EPSG:32610", z_field="elev")
    with pytest.raises(ValueError, match=r"lines\[0\]: z_field='elev' reads an attribute"):
        read_lines([L2], z_field="elev")


def test_all_layers_or_one_layer(tmp_path):
    path = tmp_path / "two.gpkg"
    write(path, [shapely.LineString(L2)], layer="roads")
    write(path, [shapely.LineString(L2 + 1), shapely.LineString(L2 + 2)], layer="streams")
    assert len(read_lines(path, crs="EPSG:32610")) == 3
    streams = read_lines(path, crs="EPSG:32610", layer="streams")
    assert len(streams) == 2 and "layer 'streams'" in streams[0].where
    assert len(read_lines(path, crs="EPSG:32610", layer=0)) == 1
    with pytest.raises(ReadError, match=r"no layer 'stream' \(layers: roads, streams\); did you"):
        read_lines(path, crs="EPSG:32610", layer="stream")
    with pytest.raises(ReadError, match=r"no layer 2 \(it has 2: roads, streams\)"):
        read_lines(path, crs="EPSG:32610", layer=2)


# ---------------------------------------------------------------------------- CRS
def test_reprojection_agrees_with_pyproj(tmp_path):
    lonlat = np.array([[-122.45, 37.75, 3.5], [-122.44, 37.76, 4.0], [-122.43, 37.74, 9.0]])
    path = write(tmp_path / "ll.geojson", [shapely.LineString(lonlat)], crs="EPSG:4326")
    (line,) = read_lines(path, crs="EPSG:32610")
    x, y = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32610", always_xy=True).transform(
        lonlat[:, 0], lonlat[:, 1]
    )
    np.testing.assert_allclose(line.coords[:, 0], x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(line.coords[:, 1], y, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(line.coords[:, 2], lonlat[:, 2])  # z is kept
    assert 540_000 < x[0] < 560_000  # really metres of UTM 10N, not degrees
    ring = shapely.Polygon(lonlat[:, :2])
    (poly,) = read_polygons(write(tmp_path / "p.gpkg", [ring], crs="EPSG:4326"), crs=32610)
    np.testing.assert_allclose(np.sort(poly.exterior[:, 0]), np.sort(x), rtol=0, atol=1e-6)
    # the same CRS: no transformation at all, bit for bit
    (same,) = read_lines(path, crs="EPSG:4326")
    np.testing.assert_array_equal(same.coords, lonlat)


def test_a_crs_on_one_side_only_is_refused(tmp_path):
    none = write(tmp_path / "none.gpkg", [shapely.LineString(L2)], crs=None)
    no_crs = (
        r"none\.gpkg: layer 'none' has no CRS but crs='EPSG:2994' was asked: "
        r"give the file a CRS \(for example: ogr2ogr -a_srs EPSG:<code>\), or pass crs=None"
    )
    with pytest.raises(ReadError, match=no_crs):
        read_lines(none, crs="EPSG:2994")
    assert len(read_lines(none)) == 1  # neither has one: fine
    utm = write(tmp_path / "utm.shp", [shapely.LineString(L2)], crs="EPSG:32610")
    with_crs = r"utm\.shp: layer 'utm' is in 'EPSG:32610' but crs=None was asked: pass the"
    with pytest.raises(ReadError, match=with_crs):
        read_polygons(utm)


def test_the_points_crs_of_the_autzen_sample_is_the_breaklines_crs(sample_laz):
    """The LAZ file's CRS is a WKT without an EPSG code; the bundled breaklines are in
    EPSG:2994: the same CRS, so nothing is reprojected."""
    path = sample_laz.parent / "autzen_breaklines.gpkg"
    cloud = read_las(sample_laz)
    lines = read_lines(path, crs=cloud.crs)
    _, _, _, fields = pyogrio.raw.read(path)
    geoms = shapely.from_wkb(pyogrio.raw.read(path)[2])
    assert len(lines) == len(geoms) == 8 and path.stat().st_size < 200_000
    for line, geom, level in zip(lines, geoms, fields[0], strict=True):
        assert line.has_z and len(line) >= 100
        np.testing.assert_array_equal(line.coords, shapely.get_coordinates(geom, include_z=True))
        np.testing.assert_array_equal(line.coords[:, 2], level)
    (xmin, ymin, xmax, ymax), lo, hi = cloud.bounds, *cloud.z_range
    for line in lines:
        assert (xmin <= line.coords[:, 0]).all() and (line.coords[:, 0] <= xmax).all()
        assert (ymin <= line.coords[:, 1]).all() and (line.coords[:, 1] <= ymax).all()
        assert lo <= line.coords[0, 2] <= hi


# ---------------------------------------------------------------------------- polygons
def test_rings_are_open_exterior_ccw_holes_cw(tmp_path):
    cw_exterior = [(0, 0), (0, 10), (10, 10), (10, 0), (0, 0)]
    ccw_hole = [(2, 2), (4, 2), (4, 4), (2, 4), (2, 2)]
    geom = shapely.Polygon(cw_exterior, [ccw_hole])
    assert not geom.exterior.is_ccw and geom.interiors[0].is_ccw  # written the wrong way
    (poly,) = read_polygons(write(tmp_path / "lake.gpkg", [geom]), crs="EPSG:32610")
    assert isinstance(poly, Polygon) and len(poly.holes) == 1
    assert poly.exterior.shape == (4, 2) and poly.holes[0].shape == (4, 2)  # open
    assert signed_area(poly.exterior) == 100.0 and signed_area(poly.holes[0]) == -4.0
    assert {tuple(p) for p in poly.exterior} == set(cw_exterior)
    assert {tuple(p) for p in poly.holes[0]} == set(ccw_hole)
    # arrays: closed or open, either way round, give the same ring
    for ring in (np.array(cw_exterior), np.array(cw_exterior[:-1]), np.array(cw_exterior[::-1])):
        (p,) = read_polygons(ring)
        assert len(p.exterior) == 4 and signed_area(p.exterior) == 100.0 and p.holes == ()


def test_multipolygons_and_3d_rings(tmp_path):
    a = shapely.Polygon([(0, 0, 5), (1, 0, 5), (1, 1, 6)])
    b = shapely.Polygon([(5, 5, 1), (6, 5, 1), (6, 6, 1), (5, 6, 1)])
    path = write(tmp_path / "m.gpkg", [shapely.MultiPolygon([a, b])], {"z": [7.5]})
    polys = read_polygons(path, crs="EPSG:32610")
    assert len(polys) == 2 and polys[1].where.endswith("part 1")
    assert polys[0].has_z and polys[0].exterior.shape == (3, 3) and polys[0].z == 7.5
    np.testing.assert_array_equal(polys[1].exterior[:, 2], 1.0)


def test_the_z_attribute_is_each_polygons_level(tmp_path):
    squares = [shapely.box(i * 10, 0, i * 10 + 5, 5) for i in range(3)]
    path = write(tmp_path / "lakes.shp", squares, {"z": [401.5, np.nan, 399.0]})
    assert [p.z for p in read_polygons(path, crs="EPSG:32610")] == [401.5, None, 399.0]
    assert [p.z for p in read_polygons(path, crs="EPSG:32610", z_field=None)] == [None] * 3
    plain = write(tmp_path / "plain.gpkg", squares, {"level": [1.0, 2.0, 3.0]})
    assert [p.z for p in read_polygons(plain, crs="EPSG:32610")] == [None] * 3  # no "z"
    assert [p.z for p in read_polygons(plain, crs=32610, z_field="level")] == [1.0, 2.0, 3.0]
    with pytest.raises(ReadError, match=r"plain\.gpkg: layer 'plain' has no field 'lvl'"):
        read_polygons(plain, crs="EPSG:32610", z_field="lvl")
    text = write(tmp_path / "text.gpkg", squares, {"z": ["high", "low", "mid"]})
    with pytest.raises(ReadError, match=r"text\.gpkg: layer 'text': field 'z' is not numeric"):
        read_polygons(text, crs="EPSG:32610")
    inf = write(tmp_path / "inf.gpkg", squares, {"z": [1.0, np.inf, 2.0]})
    with pytest.raises(ReadError, match=r"inf\.gpkg: layer 'inf', feature 1: field 'z' is inf"):
        read_polygons(inf, crs="EPSG:32610")


# ---------------------------------------------------------------------------- bad input
BAD_FEATURES = [
    (lambda: None, "line", r"empty geometry \(null\)"),
    (lambda: shapely.LineString(), "line", r"empty geometry \(LineString\)"),
    (lambda: shapely.LineString([(0, 0), (np.nan, 1)]), "line", r"NaN or infinite.*vertex 1"),
    (lambda: shapely.LineString([(0, 0), (np.inf, 1)]), "line", r"NaN or infinite.*vertex 1"),
    (
        lambda: shapely.LineString([(1, 1, 0), (1, 1, 5)]),
        "line",
        r"a line needs at least 2 distinct vertices \(XY\), it has 1",
    ),
    (lambda: shapely.Point(1, 2), "line", r"a Point, not a line"),
    (lambda: shapely.box(0, 0, 1, 1), "line", r"a Polygon, not a line"),
    (lambda: shapely.LineString([(0, 0), (1, 1)]), "polygon", r"a LineString, not a polygon"),
    (lambda: shapely.MultiPoint([(0, 0), (1, 1)]), "polygon", r"a MultiPoint, not a polygon"),
    (lambda: shapely.Polygon(), "polygon", r"empty geometry \(Polygon\)"),
    (
        lambda: shapely.Polygon([(0, 0), (1, 0), (1, 0), (0, 0)]),
        "polygon",
        r"exterior: a ring needs at least 3 distinct vertices \(XY\), it has 2",
    ),
    (
        lambda: shapely.Polygon([(0, 0), (1, 1), (2, 2)]),
        "polygon",
        r"exterior: the ring has no area",
    ),
    (
        lambda: shapely.Polygon(shapely.box(0, 0, 9, 9).exterior, [[(1, 1), (2, 2), (1, 1)]]),
        "polygon",
        r"hole 0: a ring needs at least 3 distinct",
    ),
    (
        lambda: shapely.Polygon([(0, 0), (1, 0), (np.nan, 1)]),
        "polygon",
        r"exterior: NaN or infinite coordinate at vertex 2",
    ),
]


@pytest.mark.parametrize(("make", "kind", "message"), BAD_FEATURES)
def test_bad_features_are_refused_naming_file_layer_and_feature(tmp_path, make, kind, message):
    good = shapely.LineString(L2) if kind == "line" else shapely.box(0, 0, 1, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # shapely on NaN coordinates
        bad = make()
    geometry_type = "Unknown" if bad is None or bad.geom_type != good.geom_type else None
    path = write(tmp_path / "in.gpkg", [good, bad], geometry_type=geometry_type)
    read = read_lines if kind == "line" else read_polygons
    with pytest.raises(ReadError, match=r"in\.gpkg: layer 'in', feature 1 \(FID 2\): " + message):
        read(path, crs="EPSG:32610")
    if bad is not None:  # the same geometry in memory: a ValueError naming the list index
        with pytest.raises(ValueError, match=rf"{kind}s\[1\]: " + message):
            read([good, bad])


def test_bad_arrays_are_refused_naming_the_index():
    with pytest.raises(ValueError, match=r"lines\[1\]: expected an \(n, 2\) or \(n, 3\) array"):
        read_lines([L2, np.zeros((3, 4))])
    with pytest.raises(ValueError, match=r"breaklines: expected an \(n, 2\).*shape \(4,\)"):
        read_lines(np.zeros(4), name="breaklines")
    with pytest.raises(ValueError, match=r"lines\[0\]: coordinates must be numbers"):
        read_lines([np.array([["a", "b"], ["c", "d"]])])
    with pytest.raises(ValueError, match=r"lines\[0\]: expected an \(n, 2\).*not list"):
        read_lines([[[0, 0], [1, 1]]])
    with pytest.raises(ValueError, match=r"lines\[0\]: NaN or infinite coordinate at vertex 0"):
        read_lines([np.array([[np.nan, 0], [1, 1]])])
    with pytest.raises(ValueError, match=r"polygons: exterior: a ring needs at least 3"):
        read_polygons(np.array([[0, 0], [1, 1], [0, 0]]))
    with pytest.raises(ValueError, match=r"lines: empty geometry \(no vertices\)"):
        read_lines(np.zeros((0, 2)))


def test_files_that_cannot_be_read(tmp_path):
    with pytest.raises(ReadError, match=r"unknown vector file type '\.kml'"):
        read_lines(tmp_path / "a.kml")
    with pytest.raises(ReadError, match=r"missing\.gpkg"):
        read_lines(tmp_path / "missing.gpkg")
    junk = tmp_path / "junk.gpkg"
    junk.write_bytes(b"not a geopackage at all" * 10)
    with pytest.raises(ReadError, match=r"junk\.gpkg: not a readable vector file"):
        read_lines(junk)
    empty = write(tmp_path / "e.gpkg", [], geometry_type="LineString")
    with pytest.raises(ReadError, match=r"e\.gpkg: the file holds no features"):
        read_lines(empty, crs="EPSG:32610")


def test_without_pyogrio_a_file_asks_for_the_vector_extra(tmp_path, monkeypatch):
    path = write(tmp_path / "a.gpkg", [shapely.LineString(L2)])
    monkeypatch.setitem(sys.modules, "pyogrio", None)
    with pytest.raises(ReadError, match=r"a\.gpkg: .*pip install 'tin\[vector\]'"):
        read_lines(path, crs="EPSG:32610")
    assert len(read_lines(L2)) == 1  # arrays need neither


def test_arrays_import_neither_shapely_nor_pyogrio():
    code = (
        "import sys, numpy as np\n"
        "from tin.io import read_lines, read_polygons\n"
        "read_lines([np.array([[0.0, 0], [1, 1]])]); read_polygons(np.eye(3))\n"
        "print(sorted(m for m in ('shapely', 'pyogrio') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------------------- tin info
def test_tin_info_lists_layers_types_counts_and_crs(tmp_path, capsys):
    path = tmp_path / "hydro.gpkg"
    write(path, [shapely.LineString(L3)] * 3, layer="streams", crs="EPSG:32610")
    write(path, [shapely.box(0, 0, 1, 1)] * 2, {"z": [1.0, 2.0]}, layer="lakes", crs=None)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "hydro.gpkg  (GPKG, " in out and "2 layers)" in out
    for text in ("streams", "LineString Z", "WGS 84 / UTM zone 10N (EPSG:32610)", "lakes"):
        assert text in out
    assert "features  3" in out and "features  2" in out and "none recorded" in out
    assert main(["info", str(path), "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    for layer in facts["layers"]:  # against pyogrio directly
        info = pyogrio.read_info(path, layer=layer["name"])
        assert layer["features"] == info["features"]
        assert layer["geometry_type"] == info["geometry_type"]
        assert layer["fields"] == list(info["fields"])
    assert facts["layers"][0]["crs"]["epsg"] == 32610 and facts["layers"][1]["crs"]["epsg"] is None


@pytest.mark.parametrize("suffix", [".shp", ".geojson", ".fgb"])
def test_tin_info_on_other_vector_formats(tmp_path, capsys, suffix):
    path = write(tmp_path / f"roads{suffix}", [shapely.LineString(L2)] * 4, crs="EPSG:2994")
    assert main(["info", str(path), "--json"]) == 0
    (layer,) = json.loads(capsys.readouterr().out)["layers"]
    assert layer["name"] == "roads" and layer["features"] == 4
    assert layer["geometry_type"] == "LineString" and layer["crs"]["epsg"] == 2994
    assert layer["bounds"] == {"x": [0.0, 9.0], "y": [0.0, 4.0]}


def test_tin_info_on_a_broken_vector_file(tmp_path, capsys):
    junk = tmp_path / "junk.fgb"
    junk.write_bytes(b"\x00" * 64)
    assert main(["info", str(junk)]) == 1
    err = capsys.readouterr().err
    assert "junk.fgb: not a readable vector file" in err and "Traceback" not in err


def test_vector_layers_of_the_bundled_breaklines(sample_laz):
    (layer,) = vector_layers(sample_laz.parent / "autzen_breaklines.gpkg")
    assert (layer.name, layer.geometry_type, layer.features) == ("contours", "LineString Z", 8)
    assert layer.crs.to_epsg() == 2994 and layer.fields == ("elevation",)


def test_reprojection_of_mixed_dimensions_and_a_vertex_that_cannot_be_placed(tmp_path):
    flat = np.array([[-122.45, 37.75], [-122.44, 37.76]])
    high = np.array([[-122.43, 37.74, 9.0], [-122.42, 37.73, 8.0]])
    path = tmp_path / "mixed.geojson"
    two = [shapely.LineString(flat), shapely.LineString(high)]
    write(path, two, geometry_type="Unknown", crs="EPSG:4326")
    a, b = read_lines(path, crs="EPSG:32610")
    to_utm = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32610", always_xy=True)
    assert a.coords.shape == (2, 2) and b.coords.shape == (2, 3)
    np.testing.assert_array_equal(a.coords, np.column_stack(to_utm.transform(*flat.T)))
    np.testing.assert_array_equal(b.coords[:, :2], np.column_stack(to_utm.transform(*high.T[:2])))
    np.testing.assert_array_equal(b.coords[:, 2], high[:, 2])
    beyond = write(
        tmp_path / "pole.gpkg",
        [shapely.LineString(flat), shapely.LineString([(-122.0, 37.0), (-122.0, 95.0)])],
        crs="EPSG:4326",
    )
    cannot = r"pole\.gpkg: layer 'pole', feature 1 \(FID 2\): vertex 1 cannot be reprojected"
    with pytest.raises(ReadError, match=cannot):
        read_lines(beyond, crs="EPSG:32610")


def test_a_geojson_without_crs_in_feet_is_not_taken_for_degrees(tmp_path):
    """GDAL reads a GeoJSON file without a "crs" member as WGS 84 (RFC 7946); projected
    coordinates in it cannot be reprojected, and the message says why."""
    feature = {
        "type": "Feature",
        "properties": {},
        "geometry": {"type": "LineString", "coordinates": [[636100, 849000], [636200, 849100]]},
    }
    path = tmp_path / "feet.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}))
    assert pyogrio.read_info(path)["crs"] == "EPSG:4326"
    message = (
        r"feet\.geojson: layer 'feet', feature 0 \(FID 0\): vertex 0 cannot be reprojected "
        r"to the CRS asked: \(636100, 849000\) are not degrees, yet the layer says 'WGS 84'"
    )
    with pytest.raises(ReadError, match=message):
        read_lines(path, crs="EPSG:2994")


def test_attribute_tables_are_skipped_and_null_integer_levels_are_none(tmp_path, capsys):
    path = tmp_path / "mixed.gpkg"
    squares = shapely.to_wkb(np.array([shapely.box(0, 0, 1, 1), shapely.box(2, 0, 3, 1)]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pyogrio.raw.write(
            path,
            squares,
            [np.array([5, 0])],
            ["z"],
            layer="lakes",
            field_mask=[np.array([False, True])],
            geometry_type="Polygon",
            crs="EPSG:32610",
        )
        pyogrio.raw.write(path, None, [np.array([1.0])], ["v"], layer="notes", append=True)
    assert [p.z for p in read_polygons(path, crs="EPSG:32610")] == [5.0, None]  # not 0
    with pytest.raises(ReadError, match=r"layer 'notes' has no geometries \(a table"):
        read_polygons(path, crs="EPSG:32610", layer="notes")
    assert main(["info", str(path)]) == 0
    assert "geometry  none (a table of attributes)" in capsys.readouterr().out

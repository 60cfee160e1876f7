"""The constraint keys of the triangulate stage (breaklines, boundary, holes, lakes):
their forms, paths relative to the pipeline file, and validation before any point is
read, each problem naming the file, the key and the feature."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from tin.errors import ConfigError
from tin.pipeline import load_pipeline, pipeline_from_dict
from tin.pipeline.spec import VectorSource, vector_sources

pyogrio = pytest.importorskip("pyogrio")
shapely = pytest.importorskip("shapely")

REPO = Path(__file__).resolve().parents[2]
BREAKLINES = REPO / "data_samples" / "autzen_breaklines.gpkg"
BOUNDARY = REPO / "data_samples" / "autzen_boundary.gpkg"


def write_vector(path, geometries, crs="EPSG:2994", layer="features", fields=None):
    """A one-layer vector file of shapely ``geometries`` (crs None: none)."""
    fields = fields or {}
    with warnings.catch_warnings():  # pyogrio warns about a file without a CRS
        warnings.simplefilter("ignore", UserWarning)
        _write(path, geometries, crs, layer, fields)
    return path


def _write(path, geometries, crs, layer, fields):
    pyogrio.raw.write(
        str(path),
        shapely.to_wkb(np.array(geometries, dtype=object)),
        [np.asarray(v) for v in fields.values()],
        list(fields),
        layer=layer,
        driver={".gpkg": "GPKG", ".geojson": "GeoJSON", ".shp": "ESRI Shapefile"}[path.suffix],
        geometry_type=geometries[0].geom_type + (" Z" if any(g.has_z for g in geometries) else ""),
        crs=crs,
    )


def stages(tri, read=None):
    read = read or {"type": "read.text", "path": "pts.csv", "crs": "EPSG:2994"}
    return {
        "stages": [read, {"type": "triangulate", **tri}, {"type": "write.las", "path": "o.las"}]
    }


@pytest.fixture
def project(tmp_path):
    """A folder with points (pts.csv), the sample breaklines and boundary, and a
    sub-folder for pipeline files."""
    (tmp_path / "pts.csv").write_text("x,y,z\n0,0,1\n1,0,2\n0,1,3\n")
    shutil.copy(BREAKLINES, tmp_path / "lines.gpkg")
    shutil.copy(BOUNDARY, tmp_path / "outline.gpkg")
    return tmp_path


def problems_of(data, base):
    with pytest.raises(ConfigError) as info:
        pipeline_from_dict(data, base_dir=base)
    return [str(p) for p in info.value.problems]


# ---------------------------------------------------------------------------- forms
@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ("a.gpkg", (VectorSource("a.gpkg"),)),
        (["a.gpkg", "b.shp"], (VectorSource("a.gpkg"), VectorSource("b.shp"))),
        ({"path": "a.gpkg", "layer": "roads"}, (VectorSource("a.gpkg", "roads"),)),
        (
            ["a.gpkg", {"path": "b.gpkg", "layer": 1}],
            (VectorSource("a.gpkg"), VectorSource("b.gpkg", 1)),
        ),
    ],
)
def test_the_forms_of_a_constraint_key(value, expected):
    assert vector_sources(value) == (expected, None)


@pytest.mark.parametrize(
    ("value", "wanted"),
    [
        (3, "must be a vector file path"),
        ([], "must be a vector file path"),
        ("", "the path is empty"),
        (["a.gpkg", 3], "item 1: must be a vector file path"),
        ({"path": "a.gpkg", "layr": "x"}, "unknown key 'layr'"),
        ({"layer": "x"}, "the table needs path"),
        ({"path": "a.gpkg", "layer": True}, "layer must be a layer name"),
    ],
)
def test_bad_forms_are_refused(value, wanted):
    _, problem = vector_sources(value)
    assert problem is not None and wanted in problem


def test_paths_are_relative_to_the_pipeline_file(project):
    sub = project / "pipelines"
    sub.mkdir()
    (sub / "p.toml").write_text(
        '[[stages]]\ntype = "read.text"\npath = "../pts.csv"\ncrs = "EPSG:2994"\n'
        '[[stages]]\ntype = "triangulate"\n'
        'breaklines = ["../lines.gpkg", {path = "../lines.gpkg", layer = "contours"}]\n'
        'boundary = "../outline.gpkg"\n'
        '[[stages]]\ntype = "write.las"\npath = "o.las"\n'
    )
    pipe = load_pipeline(sub / "p.toml")
    tri = pipe.stages[1].options
    assert tri["breaklines"] == (
        VectorSource(project / "lines.gpkg"),
        VectorSource(project / "lines.gpkg", "contours"),
    )
    assert tri["boundary"] == (VectorSource(project / "outline.gpkg"),)
    assert tri["holes"] is None and tri["lakes"] is None
    assert "breaklines=[" in pipe.describe() and "(layer 'contours')" in pipe.describe()


def test_set_paths_are_relative_to_the_current_folder(project, monkeypatch):
    (project / "sub").mkdir()
    (project / "sub" / "p.toml").write_text(
        '[[stages]]\ntype = "read.text"\npath = "../pts.csv"\ncrs = "EPSG:2994"\n'
        '[[stages]]\ntype = "triangulate"\n[[stages]]\ntype = "write.las"\npath = "o.las"\n'
    )
    monkeypatch.chdir(project)
    pipe = load_pipeline(project / "sub" / "p.toml", overrides=['triangulate.lakes="outline.gpkg"'])
    assert pipe.stages[1].options["lakes"] == (VectorSource(project / "outline.gpkg"),)


# ---------------------------------------------------------------------------- files
def test_every_bad_file_is_named_with_key_and_feature(project):
    write_vector(project / "pts.gpkg", [shapely.Point(0, 0), shapely.Point(1, 1)])
    write_vector(project / "nocrs.gpkg", [shapely.LineString([(0, 0), (1, 1)])], crs=None)
    (project / "junk.gpkg").write_bytes(b"not a geopackage")
    data = stages(
        {
            "breaklines": ["missing.gpkg", "pts.csv", "pts.gpkg", "nocrs.gpkg", "junk.gpkg"],
            "boundary": "lines.gpkg",
            "holes": {"path": "outline.gpkg", "layer": "boundry"},
            "lakes": {"path": "outline.gpkg", "layer": 3},
        }
    )
    found = problems_of(data, project)
    where = "stage 2 (triangulate): "
    expected = [
        f'{where}key "breaklines": {project / "missing.gpkg"}: no such file',
        f'{where}key "breaklines": {project / "pts.csv"}: not a vector file',
        f"{where}key \"breaklines\": {project / 'pts.gpkg'}: layer 'features', feature 0 "
        "(FID 1): a Point, not a line",
        f"{where}key \"breaklines\": {project / 'nocrs.gpkg'}: layer 'features' has no CRS, "
        "but the points are in EPSG:2994",
        f'{where}key "breaklines": {project / "junk.gpkg"}: not a readable vector file',
        f"{where}key \"boundary\": {project / 'lines.gpkg'}: layer 'contours', feature 0 "
        "(FID 1): a LineString, not a polygon",
        f"{where}key \"holes\": {project / 'outline.gpkg'}: no layer 'boundry' (layers: "
        'boundary); did you mean "boundary"?',
        f'{where}key "lakes": {project / "outline.gpkg"}: no layer 3 (it has 1: boundary)',
    ]
    assert len(found) == len(expected), found
    for text, wanted in zip(found, expected, strict=True):
        assert wanted in text and "\n" not in text


def test_a_bad_feature_deep_in_a_file_is_named(project):
    lines = [shapely.LineString([(0, 0, 1), (5, 5, 2)]) for _ in range(4)]
    lines.append(shapely.LineString([(0, 0), (0, 0)]))
    write_vector(project / "roads.gpkg", lines)
    (found,) = problems_of(stages({"breaklines": "roads.gpkg"}), project)
    assert "layer 'features', feature 4 (FID 5)" in found
    assert "at least 2 distinct vertices" in found


def test_points_without_a_crs_and_a_file_with_one(project):
    data = stages({"breaklines": "lines.gpkg"}, {"type": "read.text", "path": "pts.csv"})
    (found,) = problems_of(data, project)
    assert "layer 'contours' is in EPSG:2994, but the points have no CRS" in found
    assert "set crs on the read stage" in found


def test_the_points_crs_comes_from_the_las_header(project, sample_laz):
    """The sample LAZ is in EPSG:2994 (its header): a file without a CRS (a Shapefile
    without .prj; GeoJSON is always WGS 84) is refused, the
    sample breaklines pass; with crs_out, lines are reprojected (and so still pass)."""
    write_vector(project / "nocrs.shp", [shapely.LineString([(0, 0), (1, 1)])], crs=None)
    read = {"type": "read.las", "path": str(sample_laz)}
    (found,) = problems_of(stages({"breaklines": ["lines.gpkg", "nocrs.shp"]}, read), project)
    assert "nocrs.shp: layer 'nocrs' has no CRS, but the points are in " in found
    pipe = pipeline_from_dict(stages({"breaklines": "lines.gpkg"}, read), base_dir=project)
    assert pipe.stages[1].options["breaklines"][0].path == project / "lines.gpkg"
    read["crs_out"] = "EPSG:32610"
    pipeline_from_dict(stages({"breaklines": "lines.gpkg"}, read), base_dir=project)


def test_lines_that_cannot_be_reprojected(project):
    """Degrees that are not degrees: the vertex is named."""
    bad = shapely.LineString([(636000.0, 849000.0), (636100.0, 849100.0)])
    write_vector(project / "wgs.gpkg", [bad], crs="EPSG:4326")
    (found,) = problems_of(stages({"breaklines": "wgs.gpkg"}), project)
    assert "wgs.gpkg: layer 'features', feature 0 (FID 1): vertex 0 cannot be reprojected" in found


def test_a_tiled_run_takes_constraints_a_lake_without_z_and_auto_max_edge(project, sample_laz):
    """Breaklines, a boundary, a lake without a z attribute and max_edge = "auto" (both
    refused before tin.tiling.lakes and tin.tiling.clipped) pass in a tiled run."""
    read = {"type": "read.las", "path": [str(sample_laz), str(sample_laz)]}
    data = stages({"breaklines": "lines.gpkg", "lakes": "outline.gpkg"}, read)
    data["stages"][2] = {"type": "write.raster", "path": "dem.tif", "resolution": 10.0}
    pipe = pipeline_from_dict(data, base_dir=project)
    assert pipe.stages[1].options["lakes"] == (VectorSource(project / "outline.gpkg"),)
    data = stages({"breaklines": "lines.gpkg", "boundary": "outline.gpkg"}, read)
    data["stages"][2] = {"type": "write.raster", "path": "dem.tif", "resolution": 10.0,
                         "max_edge": 60.0}  # fmt: skip
    pipe = pipeline_from_dict(data, base_dir=project)
    assert pipe.stages[1].options["boundary"] == (VectorSource(project / "outline.gpkg"),)


def test_valid_constraints_pass(project):
    pipe = pipeline_from_dict(
        stages({"breaklines": "lines.gpkg", "boundary": "outline.gpkg", "lakes": "outline.gpkg"}),
        base_dir=project,
    )
    assert pipe.stages[1].options["boundary"] == (VectorSource(project / "outline.gpkg"),)


# ---------------------------------------------------------------------------- hand-over
def test_what_the_stage_hands_to_the_tin(project):
    """A file without a layer goes as its path (the TIN reads it in the points' CRS); a
    chosen layer is read here: lines as arrays, polygons as shapely polygons."""
    from tin.io import read_lines, read_polygons
    from tin.pipeline.constraints import read_constraints

    options = {
        "breaklines": (
            VectorSource(project / "lines.gpkg"),
            VectorSource(project / "lines.gpkg", 0),
        ),
        "boundary": (VectorSource(project / "outline.gpkg", "boundary"),),
        "holes": None,
        "lakes": (VectorSource(project / "outline.gpkg"),),
    }
    got = read_constraints(options, "EPSG:2994")
    assert set(got) == {"breaklines", "boundary", "lakes"}
    path, *arrays = got["breaklines"]
    assert path == str(project / "lines.gpkg") and got["lakes"] == [str(project / "outline.gpkg")]
    expected = read_lines(project / "lines.gpkg", crs="EPSG:2994")
    assert len(arrays) == len(expected) == 8
    for a, line in zip(arrays, expected, strict=True):
        np.testing.assert_array_equal(a, line.coords)
    (polygon,) = got["boundary"]
    (ring,) = read_polygons(project / "outline.gpkg", crs="EPSG:2994")
    np.testing.assert_array_equal(shapely.get_coordinates(polygon)[:-1], ring.exterior)


def test_a_lake_layer_with_levels_must_come_whole(project):
    lake = shapely.Polygon([(636500, 849100), (636600, 849100), (636600, 849200)])
    write_vector(project / "hydro.gpkg", [lake], layer="lakes", fields={"z": np.array([410.0])})
    (found,) = problems_of(stages({"lakes": {"path": "hydro.gpkg", "layer": "lakes"}}), project)
    assert "hydro.gpkg: layer 'lakes' has a z field (the lake levels)" in found
    pipeline_from_dict(stages({"lakes": "hydro.gpkg"}), base_dir=project)

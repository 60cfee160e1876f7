"""Pipeline files: format, --set overrides, path resolution and validation before any work."""

import json
import os
import tomllib

import pytest

from tin.pipeline import ConfigError, load_pipeline, pipeline_from_dict

GOOD = """
[pipeline]
output_dir = "out"
resolution = 2.0

[[stages]]
type = "read.las"
path = "data/points.las"

[[stages]]
name = "thin"
type = "filter.thin"
cell_size = 1.0

[[stages]]
type = "triangulate"

[[stages]]
name = "dem"
type = "write.raster"
path = "dem.tif"

[[stages]]
name = "slope"
type = "write.raster"
path = "sub/slope.tif"
band = "slope"
resolution = 4
"""


@pytest.fixture
def project(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "points.las").write_bytes(b"LASF")  # validation only checks it exists
    (tmp_path / "p.toml").write_text(GOOD)
    return tmp_path


def problems_of(excinfo) -> list[str]:
    return [str(p) for p in excinfo.value.problems]


def test_good_pipeline_fills_defaults_and_resolves_paths(project):
    pipe = load_pipeline(project / "p.toml")
    read, thin, tri, dem, slope = pipe.stages
    assert read.options["path"] == project / "data" / "points.las"
    assert read.options["classes"] == "auto" and read.options["exclude_noise"] is True
    assert thin.ref == "thin" and thin.options["mode"] == "lowest"
    assert tri.options["duplicate_policy"] == "first"
    assert dem.options["path"] == project / "out" / "dem.tif"
    assert dem.options["resolution"] == 2.0  # from [pipeline]
    assert slope.options["resolution"] == 4.0 and isinstance(slope.options["resolution"], float)
    assert slope.options["path"] == project / "out" / "sub" / "slope.tif"
    assert [s.number for s in pipe.stages] == [1, 2, 3, 4, 5]
    assert "5. slope (write.raster)" in pipe.describe()
    assert not (project / "out").exists()


def test_every_problem_is_reported_together_and_nothing_is_written(project):
    blocker = project / "blocker"
    blocker.write_text("a file where a folder should be")
    text = GOOD.replace('type = "filter.thin"', 'type = "filter.thinn"')
    text = text.replace('path = "dem.tif"', 'path = "dem.tif"\nresolutoin = 3')
    text = text.replace("resolution = 4", 'resolution = "4"')
    text = text.replace('path = "data/points.las"', 'path = "data/point.las"')
    text = text.replace('output_dir = "out"', 'output_dir = "blocker/out"')
    (project / "bad.toml").write_text(text)
    with pytest.raises(ConfigError) as excinfo:
        load_pipeline(project / "bad.toml")
    found = problems_of(excinfo)
    src = str(project / "bad.toml")
    assert all(p.startswith(src + ": ") for p in found)
    expected = [
        'stage 2 "thin": key "type": unknown stage type \'filter.thinn\'; '
        'did you mean "filter.thin"?',
        'stage 4 "dem" (write.raster): key "resolutoin": not an option of write.raster; '
        'did you mean "resolution"?',
        'stage 5 "slope" (write.raster): key "resolution": must be a number, got a string \'4\'',
    ]
    for text in expected:
        assert any(text in p for p in found), (text, found)
    assert any(
        'stage 1 (read.las): key "path": input file' in p
        and "point.las: no such file" in p
        and "did you mean" in p
        and "points.las" in p
        for p in found
    )
    blocked = [p for p in found if "cannot create output folder" in p and "blocker is a file" in p]
    assert len(blocked) == 2 and len(found) == 6
    assert not (project / "blocker").is_dir()


def test_unwritable_output_folder_is_reported(project):
    (project / "blocker").write_text("")
    with pytest.raises(ConfigError) as excinfo:
        load_pipeline(
            project / "p.toml", overrides=[f"pipeline.output_dir={project / 'blocker' / 'x'}"]
        )
    found = problems_of(excinfo)
    assert len(found) == 2
    assert all("cannot create output folder" in p and "blocker is a file" in p for p in found)
    assert {'stage 4 "dem"' in p for p in found} == {True, False}


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only folders")
def test_read_only_output_folder_is_reported(project):
    out = project / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        with pytest.raises(ConfigError, match="output folder .*ro is not writable"):
            load_pipeline(project / "p.toml", overrides=[f"pipeline.output_dir={out}"])
    finally:
        out.chmod(0o700)


def test_set_overrides_parse_values_and_target_stages(project):
    pipe = load_pipeline(
        project / "p.toml",
        overrides=[
            "thin.cell_size=2.5",
            "thin.mode=random",
            "4.nodata=-9999",
            "triangulate.duplicate_policy=mean",
            "pipeline.resolution=8",
            "read.las.classes=[2, 9]",
            "read.las.exclude_withheld=false",
        ],
    )
    read, thin, tri, dem, slope = pipe.stages
    assert thin.options["cell_size"] == 2.5 and thin.options["mode"] == "random"
    assert dem.options["nodata"] == -9999.0 and dem.options["resolution"] == 8.0
    assert slope.options["resolution"] == 4.0
    assert tri.options["duplicate_policy"] == "mean"
    assert read.options["classes"] == (2, 9) and read.options["exclude_withheld"] is False


def test_set_paths_are_relative_to_the_working_folder(project, monkeypatch, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("cwd")
    (elsewhere / "other.las").write_bytes(b"LASF")
    monkeypatch.chdir(elsewhere)
    pipe = load_pipeline(
        project / "p.toml", overrides=["read.las.path=other.las", "pipeline.output_dir=results"]
    )
    assert pipe.stages[0].options["path"] == elsewhere / "other.las"
    assert pipe.stages[3].options["path"] == elsewhere / "results" / "dem.tif"


@pytest.mark.parametrize(
    "override, message",
    [
        ("dme.resolution=3", "no stage is called 'dme'"),
        ("write.raster.band=slope", "2 stages match 'write.raster'; use the stage name or number"),
        ("9.band=slope", "there is no stage 9"),
        ("thin.cell_size", "expected STAGE.KEY=VALUE"),
        ("cell_size=3", "expected STAGE.KEY=VALUE"),
        (
            "thin.cellsize=3",
            'not an option of filter.thin (set with --set); did you mean "cell_size"?',
        ),
        (
            "dem.band=slop",
            "must be one of 'elevation', 'slope', 'aspect', 'hillshade', 'count', 'density', "
            "'min', 'max', 'mean', got 'slop'; "
            'did you mean "slope"?',
        ),
        ("pipeline.reslution=3", 'unknown setting (set with --set); did you mean "resolution"?'),
    ],
)
def test_bad_set_overrides(project, override, message):
    with pytest.raises(ConfigError) as excinfo:
        load_pipeline(project / "p.toml", overrides=[override])
    assert any(message in p for p in problems_of(excinfo)), problems_of(excinfo)


def test_did_you_mean_for_unknown_ref_lists_names(project):
    with pytest.raises(ConfigError, match=r'did you mean "dem"\?'):
        load_pipeline(project / "p.toml", overrides=["dme.resolution=3"])


def test_json_and_pdal_list_forms_match_toml(project):
    import tomllib

    data = tomllib.loads(GOOD)
    (project / "p.json").write_text(json.dumps(data))
    from_json = load_pipeline(project / "p.json")
    from_toml = load_pipeline(project / "p.toml")
    assert [s.options for s in from_json.stages] == [s.options for s in from_toml.stages]
    stages = [
        dict(s, resolution=2.0) if s["type"] == "write.raster" and "resolution" not in s else s
        for s in data["stages"]
    ]
    (project / "pdal.json").write_text(json.dumps({"pipeline": stages}))
    pdal = load_pipeline(project / "pdal.json")
    assert pdal.stages[3].options["path"] == project / "dem.tif"  # output_dir defaults to "."


def test_syntax_errors_name_the_file_and_line(project):
    (project / "broken.toml").write_text("[pipeline]\noutput_dir = out\n")
    with pytest.raises(ConfigError, match=r"broken.toml: not valid TOML: .*line 2"):
        load_pipeline(project / "broken.toml")
    (project / "broken.json").write_text('{"stages": [}')
    with pytest.raises(ConfigError, match=r"broken.json: not valid JSON: .*line 1, column 13"):
        load_pipeline(project / "broken.json")
    with pytest.raises(ConfigError, match=r"missing.toml: no such file"):
        load_pipeline(project / "missing.toml")


def read_stage(**options):
    return {"type": "read.las", "path": "data/points.las", **options}


@pytest.mark.parametrize(
    "stages, message",
    [
        ([{"type": "triangulate"}, {"type": "write.mesh", "path": "m.ply"}], "no read stage"),
        (
            [read_stage(), {"type": "write.mesh", "path": "m.ply"}, {"type": "triangulate"}],
            "needs a TIN: put a triangulate stage before it",
        ),
        (
            [
                read_stage(),
                {"type": "triangulate"},
                {"type": "filter.voxel", "voxel_size": 1.0},
                {"type": "write.mesh", "path": "m.ply"},
            ],
            "filters must come before triangulate",
        ),
        (
            [read_stage(), read_stage(), {"type": "write.las", "path": "o.las"}],
            "a pipeline reads one input",
        ),
        ([read_stage(), {"type": "triangulate"}], "the pipeline writes nothing"),
        (
            [read_stage(classes=[2, 7]), {"type": "write.las", "path": "o.las"}],
            "keeps noise class [7] but exclude_noise is true",
        ),
        (
            [
                read_stage(),
                {"type": "triangulate"},
                {"type": "write.raster", "path": "a.tif", "resolution": 1, "dtype": "uint8"},
            ],
            "is nan, which uint8 cannot hold",
        ),
        (
            [
                read_stage(),
                {"type": "triangulate"},
                {"type": "write.raster", "path": "a.tif", "resolution": 3, "bounds": [0, 0, 10, 9]},
            ],
            "width 10 is not a whole number of cells of resolution 3",
        ),
        (
            [read_stage(), {"type": "triangulate"}, {"type": "write.png", "path": "q.png"}],
            "missing: set resolution on this stage or in [pipeline]",
        ),
        (
            [read_stage(), {"type": "triangulate"}, {"type": "write.mesh", "path": "m.stl"}],
            "'m.stl' must end in .ply or .obj",
        ),
        (
            [read_stage(), {"type": "write.las", "path": "data/points.las"}],
            "is the input of stage 1 (read.las); it would be overwritten",
        ),
        (
            [
                read_stage(),
                {"type": "write.las", "path": "a.las"},
                {"type": "write.las", "path": "a.las"},
            ],
            "is also written by stage 2",
        ),
        (
            [
                read_stage(),
                {"type": "write.las", "path": "a.las", "name": "x"},
                {"type": "write.las", "path": "b.las", "name": "x"},
            ],
            "are both called 'x'",
        ),
        (
            [read_stage(bbox=[10, 0, 5, 1]), {"type": "write.las", "path": "a.las"}],
            "with xmin < xmax",
        ),
        (
            [read_stage(crs="EPSG:99999999"), {"type": "write.las", "path": "a.las"}],
            "is not a CRS that pyproj understands",
        ),
        (
            [read_stage(color=True), {"type": "write.las", "path": "a.las"}],
            "not an option of read.las (options: name, path, classes",
        ),
        (
            [
                {"type": "read.text", "path": "data/points.las", "classes": [2]},
                {"type": "write.las", "path": "a.las"},
            ],
            "not an option of read.text (it is an option of read.las)",
        ),
        ([{"path": "data/points.las"}], "missing: every stage needs a type"),
        (
            [read_stage(), {"type": "filter.radius"}, {"type": "write.las", "path": "a.las"}],
            "missing: filter.radius needs radius",
        ),
        (
            [
                read_stage(),
                {"type": "filter.thin", "cell_size": -1},
                {"type": "write.las", "path": "a.las"},
            ],
            "must be greater than 0, got -1",
        ),
        (
            [read_stage(chunk_size=True), {"type": "write.las", "path": "a.las"}],
            "must be an integer, got a boolean True",
        ),
        (
            [
                read_stage(),
                {"type": "triangulate"},
                {"type": "write.png", "path": "q.png", "resolution": 1, "cmap": "virdis"},
            ],
            "'virdis' is not a matplotlib colour map; did you mean \"viridis\"?",
        ),
    ],
)
def test_validation_rules(project, stages, message):
    with pytest.raises(ConfigError) as excinfo:
        pipeline_from_dict({"stages": stages}, base_dir=project, source="test.toml")
    assert any(message in p for p in problems_of(excinfo)), problems_of(excinfo)


def test_input_that_is_a_folder(project):
    """read.las of a folder reads its LAS/LAZ files as a tiled run; other readers refuse."""
    with pytest.raises(ConfigError, match="write.las is not available in a tiled run"):
        pipeline_from_dict(
            {"stages": [read_stage(path="data"), {"type": "write.las", "path": "a.las"}]},
            base_dir=project,
        )
    stages = [read_stage(path="data"), {"type": "triangulate"}]
    stages.append({"type": "write.raster", "path": "dem.tif", "resolution": 1.0})
    pipe = pipeline_from_dict({"stages": stages}, base_dir=project)
    assert pipe.tiled and pipe.stages[0].options["path"] == project / "data"
    with pytest.raises(ConfigError, match="data: is a folder, not a file"):
        pipeline_from_dict(
            {"stages": [{"type": "read.text", "path": "data"}, *stages[1:]]}, base_dir=project
        )


def test_unknown_top_level_key(project):
    with pytest.raises(
        ConfigError, match=r'key "stage": unknown top-level key.*did you mean "stages"'
    ):
        pipeline_from_dict(
            {"stage": [], "stages": [read_stage(), {"type": "write.las", "path": "a.las"}]},
            base_dir=project,
        )


OPEN3D_STAGE_TYPES = {"filter.statistical", "filter.radius", "filter.voxel"}


def example_paths(folder):
    """The example pipelines, as (path, whether one of its stages needs open3d)."""
    paths = sorted(folder.glob("*.toml"))
    assert {"lidar_to_dem.toml", "xyz_to_mesh.toml", "dem_to_tin.toml"} <= {p.name for p in paths}
    return [
        (p, any(s["type"] in OPEN3D_STAGE_TYPES for s in tomllib.loads(p.read_text())["stages"]))
        for p in paths
    ]


@pytest.mark.needs_open3d  # lidar_to_dem and xyz_to_mesh use open3d filters
def test_examples_validate(example_pipelines):
    for path, _ in example_paths(example_pipelines):
        pipe = load_pipeline(path)
        assert pipe.outputs() and all(p.is_relative_to(pipe.output_dir) for _, p in pipe.outputs())


def test_examples_without_open3d(example_pipelines, no_open3d):
    """Without open3d, the examples that use its filters are refused for that reason alone;
    the others validate."""
    examples = example_paths(example_pipelines)
    assert {path.name for path, needs in examples if needs} >= {"lidar_to_dem.toml"}
    assert {path.name for path, needs in examples if not needs} >= {"dem_to_tin.toml"}
    for path, needs_open3d in examples:
        if needs_open3d:
            with pytest.raises(ConfigError) as excinfo:
                load_pipeline(path)
            found = problems_of(excinfo)
            assert found and all("needs open3d, which is not installed" in p for p in found)
        else:
            pipe = load_pipeline(path)
            assert pipe.outputs()


def test_open3d_filters_need_open3d_installed(project, no_open3d):
    stages = [
        read_stage(),
        {"type": "filter.voxel", "voxel_size": 1.0},
        {"type": "write.las", "path": "a.las"},
    ]
    with pytest.raises(ConfigError, match=r"filter.voxel needs open3d, which is not installed"):
        pipeline_from_dict({"stages": stages}, base_dir=project)


def test_old_key_names_are_refused(project):
    stages = [
        read_stage(),
        {"type": "triangulate", "duplicates": "lowest"},
        {"type": "write.mesh", "path": "tin.ply"},
    ]
    with pytest.raises(ConfigError, match=r"stage 2 \(triangulate\): key \"duplicates\""):
        pipeline_from_dict({"stages": stages}, base_dir=project, source="test.toml")

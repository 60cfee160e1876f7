"""Running pipelines: every example end to end, and all-or-nothing outputs on failure."""

import signal
from pathlib import Path

import numpy as np
import pyproj
import pytest
import rasterio

from tin import filters, io
from tin.errors import TinWarning
from tin.pipeline import load_pipeline, run_pipeline
from tin.pipeline import stages as stage_impl


def run_example(path, out_dir, *overrides):
    pipe = load_pipeline(path, overrides=[f"pipeline.output_dir={out_dir}", *overrides])
    return run_pipeline(pipe)


def pyproj_crs(rio_crs):
    return pyproj.CRS.from_wkt(rio_crs.to_wkt())


@pytest.fixture(scope="module")
def lidar_run(tmp_path_factory, example_pipelines):
    """pipelines/lidar_to_dem.toml run once into a temporary folder: (folder, RunResult)."""
    out = tmp_path_factory.mktemp("lidar")
    return out, run_example(example_pipelines / "lidar_to_dem.toml", out)


@pytest.mark.needs_open3d  # the example removes outliers with filter.statistical
def test_lidar_to_dem_outputs(lidar_run):
    out, result = lidar_run
    names = sorted(p.name for p in out.iterdir())
    assert names == ["dem.tif", "hillshade.tif", "quicklook.png", "slope.tif", "tin.ply"]
    assert [o.path.name for o in result.outputs] == [
        "dem.tif",
        "slope.tif",
        "hillshade.tif",
        "tin.ply",
        "quicklook.png",
    ]
    assert all(o.size == o.path.stat().st_size > 0 for o in result.outputs)
    c = result.counts
    assert c["points_in"] == 110_000 and c["points_read"] == 26_107
    removed = c["removed:2"]
    assert 0 < removed < 2_000 and c["points_kept"] == 26_107 - removed
    assert c["vertices"] == c["points_kept"] - c["duplicates"]
    assert [s.stage.ref for s in result.stages][:3] == [
        "read.las",
        "filter.statistical",
        "triangulate",
    ]
    assert all(s.seconds >= 0 for s in result.stages)


@pytest.mark.needs_open3d
def test_lidar_dem_is_the_tin_of_the_filtered_ground_points(lidar_run, sample_laz):
    """The pipeline wires reader -> filter -> TIN -> raster exactly as the Python API does."""
    from tin.surface import TIN

    out, _ = lidar_run
    cloud = io.read_las(sample_laz, classes=[2])
    cloud = filters.apply(cloud, filters.statistical_outliers(cloud.xyz, 12, 3.0))
    expected = (
        TIN.from_points(cloud.xyz, crs=cloud.crs, duplicate_policy="lowest")
        .rasterize(5.0, max_edge=60.0)
        .data.astype(np.float32)
    )
    with rasterio.open(out / "dem.tif") as src:
        dem = src.read(1)
        assert src.res == (5.0, 5.0) and src.dtypes[0] == "float32"
        assert pyproj_crs(src.crs).equals(cloud.crs)
    np.testing.assert_array_equal(dem, expected)
    valid = ~np.isnan(dem)
    assert 0.5 < valid.mean() < 0.9
    assert dem[valid].min() >= cloud.z.min() - 1e-3 and dem[valid].max() <= cloud.z.max() + 1e-3


@pytest.mark.needs_open3d
def test_lidar_slope_hillshade_mesh_and_png(lidar_run):
    import matplotlib.image
    import trimesh

    out, result = lidar_run
    with rasterio.open(out / "slope.tif") as src:
        slope = src.read(1)
    valid = ~np.isnan(slope)
    assert slope[valid].min() >= 0 and slope[valid].max() < 90
    with rasterio.open(out / "hillshade.tif") as src:
        assert src.dtypes[0] == "uint8" and src.nodata == 0
        shade = src.read(1)
    np.testing.assert_array_equal(shade > 0, valid)
    mesh = trimesh.load(out / "tin.ply", process=False)
    assert len(mesh.vertices) == result.counts["vertices"]
    assert len(mesh.faces) == result.counts["triangles"]
    image = matplotlib.image.imread(out / "quicklook.png")
    assert image.ndim == 3 and image.shape[2] == 4 and image.shape[1] > 600


@pytest.mark.needs_open3d  # the example drops isolated points with filter.radius
def test_xyz_to_mesh(tmp_path, example_pipelines):
    import trimesh

    result = run_example(example_pipelines / "xyz_to_mesh.toml", tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["autzen_ground.obj", "autzen_ground.ply", "autzen_ground_thinned.laz"]
    points = io.read_las(tmp_path / "autzen_ground_thinned.laz", classes="all")
    assert points.crs.to_epsg() == 2994
    assert len(points) == result.counts["points_kept"] < 9_395
    ply = trimesh.load(tmp_path / "autzen_ground.ply", process=False)
    first_line = (tmp_path / "autzen_ground.obj").read_text().split("\n", 1)[0]
    assert first_line.startswith("# tin_offset ")  # offset = "origin" in the example
    assert len(ply.vertices) == result.counts["vertices"]
    np.testing.assert_allclose(np.sort(ply.vertices[:, 2]), np.sort(points.z), atol=0.005)


def test_dem_to_tin(tmp_path, example_pipelines, sample_dem):
    import trimesh

    result = run_example(example_pipelines / "dem_to_tin.toml", tmp_path)
    with rasterio.open(sample_dem) as src:
        dem = src.read(1)
    assert result.counts["points_read"] == int(np.count_nonzero(~np.isnan(dem)))
    mesh = trimesh.load(tmp_path / "autzen_dem_tin.ply", process=False)
    assert len(mesh.vertices) == result.counts["points_read"]
    np.testing.assert_allclose(
        np.sort(mesh.vertices[:, 2]), np.sort(dem[~np.isnan(dem)]), rtol=0, atol=1e-4
    )
    assert (tmp_path / "slope_horn.tif").stat().st_size > 0
    assert (tmp_path / "quicklook.png").stat().st_size > 0


def test_breaklines_to_dem(tmp_path, example_pipelines):
    """The constrained example: every output written; the DEM is nodata outside the
    bundled boundary and at the breaklines' levels next to them (read back with rasterio,
    the lines and boundary with pyogrio and shapely); contours are written at every 5 ft."""
    pyogrio = pytest.importorskip("pyogrio")
    shapely = pytest.importorskip("shapely")

    result = run_example(example_pipelines / "breaklines_to_dem.toml", tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["contours.gpkg", "dem.tif", "hillshade.tif"]
    samples = example_pipelines.parent / "data_samples"
    _, _, wkb, (levels,) = pyogrio.raw.read(
        samples / "autzen_breaklines.gpkg", columns=["elevation"]
    )
    lines = shapely.from_wkb(wkb)
    (outline,) = shapely.from_wkb(pyogrio.raw.read(samples / "autzen_boundary.gpkg")[2])
    with rasterio.open(tmp_path / "dem.tif") as src:
        dem = src.read(1).astype(np.float64)
        rows, cols = np.indices(dem.shape)
        x, y = (np.asarray(v) for v in src.xy(rows.ravel(), cols.ravel()))
        assert src.res == (5.0, 5.0) and src.crs.to_epsg() == 2994
    centres = shapely.points(x, y)
    inside = shapely.contains_xy(outline, x, y).reshape(dem.shape)
    edge = (shapely.distance(outline.exterior, centres) < 1e-6).reshape(dem.shape)
    assert np.isnan(dem[~inside & ~edge]).all() and (~inside).sum() > 100
    for line, level in zip(lines, levels, strict=True):
        near = (shapely.distance(line, centres) < 0.25).reshape(dem.shape) & inside
        near &= ~np.isnan(dem)
        off = np.abs(dem[near] - level)  # cell centres 0.25 ft off a line on slopes < 1.2
        assert near.sum() >= 3 and np.median(off) < 0.1 and off.max() < 0.3
    assert result.counts["vertices"] > result.counts["points_kept"] - result.counts["duplicates"]
    _, _, _, (elevation,) = pyogrio.raw.read(tmp_path / "contours.gpkg", columns=["elevation"])
    assert set(levels) <= set(elevation)


# ---------------------------------------------------------------------------- failures
def snapshot(folder: Path) -> dict:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(folder.iterdir())}


def test_failure_in_a_late_stage_leaves_nothing(laz_project, monkeypatch):
    def broken(stage, state):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(stage_impl, "write_png_stage", broken)
    with pytest.raises(OSError, match="No space left"):
        run_pipeline(load_pipeline(laz_project / "p.toml"))
    assert not (laz_project / "out").exists()  # folder created for temporary files, then removed
    assert sorted(p.name for p in laz_project.iterdir()) == ["p.toml", "sample.laz"]


def test_interrupt_keeps_earlier_outputs_untouched(laz_project, monkeypatch):
    run_pipeline(load_pipeline(laz_project / "p.toml"))
    before = snapshot(laz_project / "out")
    assert sorted(before) == ["dem.tif", "look.png", "tin.obj"]
    original = stage_impl.write_png_stage

    def interrupted(stage, state):
        original(stage, state)  # every output is staged by now...
        signal.raise_signal(signal.SIGINT)  # ...and a real Ctrl-C arrives before commit

    monkeypatch.setattr(stage_impl, "write_png_stage", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_pipeline(load_pipeline(laz_project / "p.toml", overrides=["pipeline.resolution=5"]))
    assert snapshot(laz_project / "out") == before  # same bytes, not even rewritten


def test_interrupt_while_reading(laz_project, monkeypatch):
    real = io.read_las

    def read_then_interrupt(*args, **kwargs):
        def progress(done, total):
            if done:
                raise KeyboardInterrupt

        kwargs["progress"] = progress
        return real(*args, **kwargs)

    monkeypatch.setattr(io, "read_las", read_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        run_pipeline(load_pipeline(laz_project / "p.toml"))
    assert not (laz_project / "out").exists()


def test_too_few_points_after_filters_is_a_clear_error(laz_project):
    from tin.pipeline import PipelineError

    pipe = load_pipeline(laz_project / "p.toml", overrides=["read.las.bbox=[0, 0, 1, 1]"])
    with pytest.raises(PipelineError, match=r"stage 2 \(triangulate\): only 0 point\(s\) left"):
        run_pipeline(pipe)
    assert not (laz_project / "out").exists()


def test_write_las_writes_the_points_as_they_are_at_that_stage(laz_project, small_pipeline_toml):
    text = small_pipeline_toml.replace(
        '[[stages]]\ntype = "triangulate"',
        '''[[stages]]
type = "filter.thin"
cell_size = 20.0

[[stages]]
name = "thinned"
type = "write.las"
path = "thinned.las"

[[stages]]
type = "triangulate"''',
    )
    (laz_project / "q.toml").write_text(text)
    result = run_pipeline(load_pipeline(laz_project / "q.toml"))
    written = io.read_las(laz_project / "out" / "thinned.las", classes="all")
    assert len(written) == result.counts["points_kept"]
    direct = io.read_las(laz_project / "sample.laz", bbox=(636400, 849000, 636700, 849300))
    kept = filters.thin_grid(direct.xyz, 20.0).index
    np.testing.assert_array_equal(written.records, direct.records[kept])


def test_every_stage_spec_names_a_runner():
    from tin.pipeline.spec import STAGES

    for kind, spec in STAGES.items():
        assert callable(spec.resolve_runner()), kind
        assert spec.runner.startswith("tin.pipeline.stages:"), kind


def test_listing_stages_imports_no_numba():
    import subprocess
    import sys

    code = "import sys; from tin.cli import main; main(['stages']); print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().endswith("False")


# ---------------------------------------------------------------------------- summaries
@pytest.mark.parametrize(
    ("share", "text"),
    [
        (100.0, "100%"),
        (99.83, "99.8%"),  # the review's case: 0.17 % nodata used to say "100%"
        (99.99, "99.9%"),
        (99.4, "99%"),
        (50.0, "50%"),
        (0.6, "1%"),
        (0.02, "0.1%"),
        (0.0, "0%"),
    ],
)
def test_with_data_says_100_and_0_only_when_exact(share, text):
    assert stage_impl._with_data(share) == f"{text} with data"


def test_coverage_of_a_nearly_full_raster_is_not_100(tmp_path):
    """One nodata cell in 600 (0.17 %): neither the in-memory summary (write.png) nor the
    one read back from a written GeoTIFF's statistics (write.raster) says 100 %."""
    from affine import Affine

    from tin.raster import Raster

    data = np.ones((20, 30))
    data[3, 4] = np.nan
    raster = Raster(data, Affine(1.0, 0.0, 0.0, 0.0, -1.0, 20.0))
    assert stage_impl._coverage(raster) == "30 x 20 cells, 99.8% with data"
    path = raster.to_geotiff(tmp_path / "r.tif")
    assert stage_impl._file_coverage(path) == "30 x 20 cells, 99.8% with data"
    full = Raster(np.ones((20, 30)), raster.transform)
    assert stage_impl._coverage(full) == "30 x 20 cells, 100% with data"
    assert stage_impl._file_coverage(full.to_geotiff(tmp_path / "f.tif")) == (
        "30 x 20 cells, 100% with data"
    )


# ---------------------------------------------------------------------------- raster grids
DEM_ROUND_TRIP_TOML = """
[pipeline]
output_dir = "out"
resolution = {resolution}

[[stages]]
type = "read.raster"
path = "dem.tif"

[[stages]]
type = "triangulate"

[[stages]]
type = "write.raster"
path = "back.tif"
cog = false
"""


@pytest.fixture
def vinschgau_like_dem(tmp_path, write_geotiff):
    """A 252 x 194 DEM at 250 m whose edges are odd multiples of 125 m, as
    ``elev_vinschgau``'s are (the review's case), with a nodata corner outside the hull."""
    from affine import Affine

    rows, cols = np.mgrid[0:194, 0:252]
    z = 1000.0 + 3.0 * cols + 2.0 * rows + 0.01 * (rows * cols % 7)
    z[rows + cols < 5] = -9999.0
    transform = Affine(250.0, 0.0, 590125.0, 0.0, -250.0, 5170375.0)
    return write_geotiff(tmp_path / "dem.tif", z, crs="EPSG:32632", transform=transform)


def test_dem_tin_dem_round_trip_keeps_the_grid(tmp_path, vinschgau_like_dem):
    """read.raster -> triangulate -> write.raster at the input's resolution gives the
    input's grid (it gave 251 x 193 cells, shifted by half a cell) and its values."""
    (tmp_path / "p.toml").write_text(DEM_ROUND_TRIP_TOML.format(resolution=250.0))
    run_pipeline(load_pipeline(tmp_path / "p.toml"))
    with rasterio.open(vinschgau_like_dem) as src, rasterio.open(tmp_path / "out/back.tif") as out:
        assert (out.width, out.height) == (src.width, src.height) == (252, 194)
        assert out.transform == src.transform
        dem = src.read(1, masked=True)
        back = out.read(1, masked=True)
    np.testing.assert_array_equal(back.mask, dem.mask)
    np.testing.assert_allclose(back.filled(np.nan), dem.filled(np.nan), rtol=0, atol=1e-3)


def test_dem_written_at_another_resolution_is_anchored_at_the_input_corner(
    tmp_path, vinschgau_like_dem
):
    (tmp_path / "p.toml").write_text(DEM_ROUND_TRIP_TOML.format(resolution=500.0))
    run_pipeline(load_pipeline(tmp_path / "p.toml"))
    with rasterio.open(vinschgau_like_dem) as src, rasterio.open(tmp_path / "out/back.tif") as out:
        assert (out.width, out.height) == (126, 97)
        assert (out.transform.c, out.transform.f) == (src.transform.c, src.transform.f)
        assert out.res == (500.0, 500.0)


def test_source_grid_is_cut_to_the_bbox_and_dropped_when_reprojecting(vinschgau_like_dem):
    full = io.read_raster_points(vinschgau_like_dem)
    assert full.grid == io.SourceGrid(590125.0, 5170375.0, 250.0, 250.0, 252, 194)
    assert full.grid.bounds == (590125.0, 5170375.0 - 194 * 250, 590125.0 + 252 * 250, 5170375.0)
    # cell centres at 590250 + 250 k: the bbox holds columns 2..5 and rows 1..2
    cut = io.read_raster_points(vinschgau_like_dem, bbox=(590700, 5169700, 591500, 5170200))
    assert cut.grid == io.SourceGrid(590625.0, 5170125.0, 250.0, 250.0, 4, 2)
    assert filters.apply(cut, filters.FilterResult("t", len(cut), np.arange(3))).grid == cut.grid
    with pytest.warns(TinWarning, match="degrees"):
        moved = io.read_raster_points(vinschgau_like_dem, crs_out="EPSG:4326")
    assert moved.grid is None


# ---------------------------------------------------------------------------- max_edge
def _dem_run(tmp_path, sample_laz, name, **write):
    from tin.pipeline import pipeline_from_dict

    data = {
        "pipeline": {"output_dir": str(tmp_path), "resolution": 5.0},
        "stages": [
            {"type": "read.las", "path": str(sample_laz), "classes": [2]},
            {"type": "triangulate"},
            {"type": "write.raster", "path": name, "cog": False, **write},
        ],
    }
    result = run_pipeline(pipeline_from_dict(data, base_dir=tmp_path))
    with rasterio.open(tmp_path / name) as src:
        return result, src.read(1)


def test_max_edge_defaults_to_auto_and_none_keeps_every_triangle(tmp_path, sample_laz):
    from tin.surface import TIN

    surface = TIN.from_points(io.read_las(sample_laz, classes=[2]))
    # 26,107 points over 558,239 ft2 of hull: 10 x sqrt(558239 / 26107) = 46.24 ft
    assert surface.auto_max_edge() == 46.2
    result, auto = _dem_run(tmp_path, sample_laz, "auto.tif")
    assert "(max_edge auto: 46.2 ft)" in result.stages[-1].summary
    want = surface.rasterize(5.0, max_edge=46.2).data.astype(np.float32)
    np.testing.assert_array_equal(auto, want)
    _, none = _dem_run(tmp_path, sample_laz, "none.tif", max_edge="none")
    np.testing.assert_array_equal(none, surface.rasterize(5.0).data.astype(np.float32))
    assert np.isnan(auto).sum() > np.isnan(none).sum()  # auto empties the long triangles
    np.testing.assert_array_equal(
        surface.rasterize(5.0, max_edge="auto").data, surface.rasterize(5.0, max_edge=46.2).data
    )


@pytest.mark.parametrize(
    ("value", "checked", "problem"),
    [("auto", "auto", None), ("none", None, None), (20, 20.0, None), (0, 0, "must be"),
     ("big", "big", 'must be "auto"')],
)  # fmt: skip
def test_max_edge_option_values(value, checked, problem):
    from tin.pipeline.spec import max_edge

    got, message = max_edge(value)
    assert got == checked
    assert (message is None) if problem is None else (problem in message)


def test_auto_max_edge_is_ten_mean_spacings_to_three_digits():
    from tin.surface.bands import auto_max_edge

    assert auto_max_edge(100, 100.0) == 10.0
    assert auto_max_edge(3, 2.0) == 8.16  # 10 x sqrt(2 / 3) = 8.1650
    assert auto_max_edge(10**6, 1e12) == 10_000.0
    assert auto_max_edge(0, 1.0) is None and auto_max_edge(5, 0.0) is None


def test_write_raster_progress_counts_rows(laz_project):
    """write.raster's bar counts the rows written (per block of rows), not rasters."""
    from tin.progress import Progress

    class Recording(Progress):
        def __init__(self):
            super().__init__(enabled=False)
            self.calls = {}

        def callback(self, description):
            calls = self.calls.setdefault(description, [])
            return lambda done, total: calls.append((done, total))

    progress = Recording()
    run_pipeline(load_pipeline(laz_project / "p.toml"), progress=progress)
    with rasterio.open(laz_project / "out" / "dem.tif") as src:
        rows = src.height
    calls = progress.calls["rasterizing dem.tif (rows)"]
    assert calls and calls[-1] == (rows, rows)
    assert all(total == rows for _, total in calls)
    assert [done for done, _ in calls] == sorted(done for done, _ in calls)


def test_triangulate_progress_counts_points(laz_project):
    """The triangulate stage's bar counts the points inserted, not a 0/1 spinner."""
    from tin.progress import Progress

    class Recording(Progress):
        def __init__(self):
            super().__init__(enabled=False)
            self.calls = {}

        def callback(self, description):
            calls = self.calls.setdefault(description, [])
            return lambda done, total: calls.append((done, total))

    progress = Recording()
    result = run_pipeline(load_pipeline(laz_project / "p.toml"), progress=progress)
    n = result.counts["points_kept"]
    calls = progress.calls["triangulating"]
    assert calls[0] == (0, n) and calls[-1] == (n, n)
    assert all(total == n for _, total in calls)
    done = [d for d, _ in calls]
    assert len(done) > 10 and all(a < b for a, b in zip(done, done[1:], strict=False))


def test_triangulate_bar_shows_point_counts(laz_project):
    """Rendered by rich: the triangulating bar ends at points/points."""
    import io as stdio

    from rich.console import Console

    from tin.progress import Progress

    out = stdio.StringIO()
    console = Console(file=out, width=160, force_terminal=True, color_system=None)
    with Progress(enabled=True, console=console) as progress:
        result = run_pipeline(load_pipeline(laz_project / "p.toml"), progress=progress)
    n = result.counts["points_kept"]
    lines = [line for line in out.getvalue().splitlines() if "triangulating" in line]
    assert lines and f"{n}/{n}" in lines[-1]

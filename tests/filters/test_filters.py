"""Point filters: grid thinning, open3d outlier removal and voxel downsampling."""

import numpy as np
import pytest

from tin import filters, io
from tin.pipeline import PipelineError, load_pipeline, run_pipeline


def cloud_with_outlier(seed=0):
    """A flat 20 x 20 grid (1 m spacing) plus one point 50 m above its middle."""
    g = np.arange(20.0)
    x, y = np.meshgrid(g, g)
    rng = np.random.default_rng(seed)
    xyz = np.column_stack(
        [x.ravel() + 500_000, y.ravel() + 4_000_000, 100 + 0.01 * rng.standard_normal(x.size)]
    )
    return np.vstack([xyz, [500_010.5, 4_000_010.5, 150.0]])


def test_thin_grid_lowest_highest_random():
    # cells of 10: points 0,1 share cell (0,0); point 2 is alone in (1,0); 3,4 share (0,1)
    xyz = np.array([[1, 1, 5.0], [2, 2, 3.0], [15, 1, 9.0], [1, 15, 7.0], [3, 12, 7.0]])
    lowest = filters.thin_grid(xyz, 10.0, "lowest")
    assert lowest.index.tolist() == [1, 2, 3]  # tie at z=7 keeps the earlier row
    assert lowest.removed == 2 and lowest.kept == 3 and lowest.n_in == 5
    assert filters.thin_grid(xyz, 10.0, "highest").index.tolist() == [0, 2, 3]
    chosen = filters.thin_grid(xyz, 10.0, "random", seed=3).index
    assert len(chosen) == 3 and 2 in chosen
    np.testing.assert_array_equal(chosen, filters.thin_grid(xyz, 10.0, "random", seed=3).index)
    cells = {tuple(np.floor(xyz[i, :2] / 10)) for i in chosen}
    assert len(cells) == 3
    assert str(lowest) == "thin (grid 10 lowest): removed 2 of 5 points (40.0%)"


def test_thin_grid_keeps_the_minimum_of_every_cell_on_real_coordinates():
    rng = np.random.default_rng(1)
    xyz = np.column_stack(
        [636_000 + rng.random(5000) * 200, 848_900 + rng.random(5000) * 200, rng.random(5000) * 50]
    )
    res = filters.thin_grid(xyz, 7.0, "lowest")
    keys = [tuple(k) for k in np.floor(xyz[:, :2] / 7.0).astype(int)]
    best = {}
    for i, k in enumerate(keys):
        if k not in best or xyz[i, 2] < xyz[best[k], 2]:
            best[k] = i
    assert sorted(best.values()) == res.index.tolist()


@pytest.mark.needs_open3d
def test_statistical_outliers_removes_the_spike():
    xyz = cloud_with_outlier()
    res = filters.statistical_outliers(xyz, neighbors=8, std_ratio=3.0)
    assert len(xyz) - 1 not in res.index
    assert res.removed >= 1 and res.removed < 10
    assert "removed" in str(res)


@pytest.mark.needs_open3d
def test_radius_outliers_counts_other_points_only():
    xyz = cloud_with_outlier()
    res = filters.radius_outliers(xyz, radius=1.5, min_points=2)
    assert res.removed == 1 and res.index.tolist() == list(range(400))
    # corners of the grid have exactly 3 others within 1.5 m (two at 1 m, one at 1.41 m)
    corners = filters.radius_outliers(xyz[:400], radius=1.5, min_points=4)
    assert corners.removed == 4


@pytest.mark.needs_open3d
def test_voxel_downsample_gives_centroids_and_first_rows():
    rng = np.random.default_rng(2)
    xyz = rng.random((2000, 3)) * 10 + [300_000, 5_000_000, 0]
    res = filters.voxel_downsample(xyz, 2.5)
    vox = np.floor((xyz - xyz.min(axis=0)) / 2.5).astype(int)
    _, first, inverse = np.unique(vox, axis=0, return_index=True, return_inverse=True)
    assert sorted(first.tolist()) == res.index.tolist()
    for k, row in enumerate(res.index[:20]):
        members = inverse.ravel() == inverse.ravel()[row]
        np.testing.assert_allclose(res.xyz[k], xyz[members].mean(axis=0), rtol=0, atol=1e-6)


@pytest.mark.needs_open3d
def test_apply_keeps_las_attributes_and_moves_points(sample_laz):
    cloud = io.read_las(sample_laz, classes="all", bbox=(636_500, 849_100, 636_600, 849_200))
    res = filters.voxel_downsample(cloud.xyz, 20.0)
    out = filters.apply(cloud, res)
    assert len(out) == res.kept < len(cloud)
    np.testing.assert_array_equal(out.field("intensity"), cloud.field("intensity")[res.index])
    np.testing.assert_array_equal(out.xyz, res.xyz)


def test_filters_take_the_cloud_that_tin_read_returns(sample_laz):
    """``filters.thin_grid(tin.read(...), 5.0)`` failed with "float() argument must be a
    string or a real number, not 'PointCloud'"; a cloud now stands for its ``xyz``."""
    cloud = io.read(sample_laz)
    for run in (
        lambda pts: filters.thin_grid(pts, 5.0),
        lambda pts: filters.statistical_outliers(pts, 12, 3.0),
        lambda pts: filters.radius_outliers(pts, 10.0, 3),
        lambda pts: filters.voxel_downsample(pts, 10.0),
    ):
        from_cloud, from_array = run(cloud), run(cloud.xyz)
        np.testing.assert_array_equal(from_cloud.index, from_array.index)
        assert 0 < from_cloud.kept < len(cloud)
        if from_array.xyz is not None:
            np.testing.assert_array_equal(from_cloud.xyz, from_array.xyz)
        assert len(filters.apply(cloud, from_cloud)) == from_cloud.kept


def test_apply_keeps_the_records_of_the_kept_points(sample_laz):
    cloud = io.read_las(sample_laz, classes="all", bbox=(636_500, 849_100, 636_600, 849_200))
    thinned = filters.apply(cloud, filters.thin_grid(cloud.xyz, 5.0))
    assert 0 < len(thinned) < len(cloud)
    np.testing.assert_array_equal(thinned.records, cloud.records[thinned_index(cloud)])
    with pytest.raises(ValueError, match="ran on"):
        filters.apply(cloud, filters.thin_grid(cloud.xyz[:10], 1.0))


def thinned_index(cloud):
    return filters.thin_grid(cloud.xyz, 5.0).index


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda p: filters.thin_grid(p, 0), "cell_size must be a positive number"),
        (lambda p: filters.thin_grid(p, 1, "median"), "mode must be one of"),
        (lambda p: filters.statistical_outliers(p, 0), "neighbors must be at least 1"),
        (lambda p: filters.radius_outliers(p, -1), "radius must be a positive number"),
        (lambda p: filters.voxel_downsample(p, float("nan")), "voxel_size must be a positive"),
        (lambda p: filters.thin_grid(p[:, :2], 1), r"shape \(n, 3\)"),
    ],
)
def test_bad_arguments(call, message):
    with pytest.raises(ValueError, match=message):
        call(cloud_with_outlier())


# ---------------------------------------------------------------------------- without open3d
@pytest.mark.parametrize(
    "call",
    [
        lambda p: filters.statistical_outliers(p, neighbors=8),
        lambda p: filters.radius_outliers(p, radius=1.5),
        lambda p: filters.voxel_downsample(p, 2.5),
    ],
    ids=["statistical_outliers", "radius_outliers", "voxel_downsample"],
)
def test_open3d_filters_say_what_to_install(no_open3d, call):
    with pytest.raises(ImportError, match=r"needs open3d .*; install tin\[filters\]"):
        call(cloud_with_outlier())
    assert len(filters.thin_grid(cloud_with_outlier(), 5.0).index) == 16  # needs no open3d


def test_pipeline_stage_without_open3d_is_a_clear_error(
    laz_project, small_pipeline_toml, monkeypatch, no_open3d
):
    """open3d found at validation but not importable when the stage runs (as with a
    missing libusb): the stage fails with the install hint and writes nothing."""
    import importlib.util

    found = importlib.util.find_spec("numpy")
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: found if name == "open3d" else real(name, *a)
    )
    text = small_pipeline_toml.replace(
        '[[stages]]\ntype = "triangulate"',
        '[[stages]]\ntype = "filter.voxel"\nvoxel_size = 5.0\n\n[[stages]]\ntype = "triangulate"',
    )
    assert "filter.voxel" in text
    (laz_project / "v.toml").write_text(text)
    pipe = load_pipeline(laz_project / "v.toml")
    with pytest.raises(
        PipelineError, match=r"stage 2 \(filter.voxel\): .*needs open3d.*install tin\[filters\]"
    ):
        run_pipeline(pipe)
    assert not (laz_project / "out").exists()

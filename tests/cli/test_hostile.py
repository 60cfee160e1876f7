"""Regression tests for the defects that adversarial testing found (issue 8)."""

import numpy as np
import pytest

import tin


# ---------------------------------------------------------------- item 4: TIN after insert()
def test_tin_keeps_its_own_mesh_when_the_triangulation_grows():
    """Before the fix this sequence read triangle ids of the grown mesh through the TIN's
    old arrays: wrong heights (off by -3.33 on this plane) or a segfault in numba."""
    rng = np.random.default_rng(0)
    xy = rng.random((2000, 2)) * 100
    tri = tin.triangulate(xy)
    surface = tin.TIN(tri, 3 * xy[:, 0] + xy[:, 1])
    before = surface.rasterize(5.0).data.copy()
    tri.insert(rng.random((3000, 2)) * 100)
    assert tri.n_points == 5000
    q = rng.random((5000, 2)) * 90 + 5
    got = surface.interpolate(q[:, 0], q[:, 1])
    inside = surface.locate(q[:, 0], q[:, 1]) >= 0
    assert inside.sum() > 4000
    np.testing.assert_allclose(got[inside], 3 * q[inside, 0] + q[inside, 1], rtol=0, atol=1e-9)
    assert np.isnan(got[~inside]).all()
    np.testing.assert_array_equal(surface.rasterize(5.0).data, before)
    assert surface.n_vertices == 2000


def test_tin_locate_matches_its_triangles():
    rng = np.random.default_rng(1)
    xyz = np.column_stack([rng.random((500, 2)) * 10, rng.random(500)])
    surface = tin.TIN.from_points(xyz)
    q = rng.random((300, 2)) * 10
    where = surface.locate(q[:, 0], q[:, 1])
    for (qx, qy), t in zip(q, where, strict=True):
        if t < 0:
            continue
        a, b, c = surface.vertices[surface.triangles[t], :2]
        for p0, p1 in ((a, b), (b, c), (c, a)):  # CCW: the point is left of every edge
            cross = (p1[0] - p0[0]) * (qy - p0[1]) - (p1[1] - p0[1]) * (qx - p0[0])
            assert cross >= -1e-12
    with pytest.raises(ValueError, match="same shape"):
        surface.locate([0.0, 1.0], [0.0])


# ---------------------------------------------------------------- item 9: extreme magnitudes
def _plane_points(scale_xy, scale_z, n=400, seed=0):
    xy = np.random.default_rng(seed).random((n, 2))
    return np.column_stack([xy * scale_xy, (2.0 * xy[:, 0] + xy[:, 1]) * scale_z])


@pytest.mark.parametrize("scale", [1e160, 1e200, 1e-160, 1e-200, 1e-300])
def test_slope_interpolation_and_rasters_hold_at_extreme_magnitudes(scale):
    """Before the fix: NaN slope on every face and all-NaN rasters at 1e160 / 1e-200, and
    slopes of 26.45-26.64 degrees instead of one value at 1e-160."""
    reference = tin.TIN.from_points(_plane_points(1.0, 1.0))
    surface = tin.TIN.from_points(_plane_points(scale, scale))
    expected = np.degrees(np.arctan(np.sqrt(5.0)))
    np.testing.assert_allclose(surface.slope(), expected, rtol=1e-12)
    np.testing.assert_allclose(surface.aspect(), reference.aspect(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(surface.face_normals, reference.face_normals, atol=1e-12)
    got = surface.interpolate([0.5 * scale, 0.25 * scale], [0.5 * scale, 0.75 * scale])
    np.testing.assert_allclose(got / scale, [1.5, 1.25], rtol=1e-12)
    for band in ("elevation", "slope"):
        small = reference.rasterize(0.05, band=band)
        big = surface.rasterize(0.05 * scale, band=band)
        assert np.array_equal(np.isnan(small.data), np.isnan(big.data))
        assert np.isfinite(big.data[~np.isnan(big.data)]).all()
        factor = scale if band == "elevation" else 1.0
        np.testing.assert_allclose(big.data / factor, small.data, rtol=1e-11, equal_nan=True)
    edges = surface.edge_lengths() / scale
    np.testing.assert_allclose(edges, reference.edge_lengths(), rtol=1e-12)


@pytest.mark.parametrize("scale_xy, scale_z", [(1e200, 1.0), (1.0, 1e250), (1e-200, 1e-100)])
def test_xy_and_z_of_different_extreme_magnitudes(scale_xy, scale_z):
    surface = tin.TIN.from_points(_plane_points(scale_xy, scale_z))
    gradient = np.hypot(2.0, 1.0) * scale_z / scale_xy
    np.testing.assert_allclose(surface.slope(), np.degrees(np.arctan(gradient)), rtol=1e-12)
    got = surface.interpolate([0.5 * scale_xy], [0.5 * scale_xy])
    np.testing.assert_allclose(got / scale_z, [1.5], rtol=1e-12)


def test_usual_magnitudes_compute_unscaled():
    """UTM coordinates in metres, or in millimetres, are not scaled: results stay bit-exact."""
    for factor in (1.0, 1000.0):
        xyz = _plane_points(1000.0, 10.0) * factor + np.array([5e5, 5e6, 0.0]) * factor
        surface = tin.TIN.from_points(xyz)
        assert surface.frame.xy_scale == 1.0 and surface.frame.z_scale == 1.0


# ---------------------------------------------------------------- item 11: argument checks
@pytest.fixture(scope="module")
def plane_tin():
    return tin.TIN.from_points(_plane_points(100.0, 10.0))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (
            {"bounds": (0, 0, np.inf, 100)},
            r"bounds must be \(left, bottom, right, top\), four finite numbers.*inf",
        ),
        ({"bounds": (0, 0, "x", 100)}, r"bounds must be \(left, bottom, right, top\), four finite"),
        ({"max_edge": "5"}, r"max_edge must be a number, got '5' \(str\)"),
        ({"max_edge": -1.0}, r"max_edge must be a positive number"),
        ({"z_factor": "2"}, r"z_factor must be a number, got '2' \(str\)"),
        ({"z_factor": np.nan}, r"z_factor must be a finite number"),
        ({"nodata": None}, r"nodata must be a number, got None"),
        ({"band": "hillshade", "azimuth": np.nan}, r"azimuth must be a finite number"),
        ({"band": "hillshade", "altitude": 1000}, r"altitude must be between 0.0 and 90.0"),
        ({"max_edge": True}, r"max_edge must be a number, got True \(bool\)"),
    ],
)
def test_rasterize_names_the_bad_argument(plane_tin, kwargs, message):
    with pytest.raises(ValueError, match=message):
        plane_tin.rasterize(1.0, **kwargs)


def test_rasterize_refuses_huge_grids_with_readable_numbers(plane_tin):
    with pytest.raises(ValueError) as info:
        plane_tin.rasterize(1e-300)
    text = str(info.value)
    assert len(text) < 300 and "cells" in text and "B" in text
    assert "use a resolution of" in text
    finest = float(text.split("use a resolution of ")[1].split()[0])
    assert finest > 1e-300
    # a grid larger than the memory available now (but under the int32 cell limit) too
    with pytest.raises(ValueError, match=r"too large to rasterize \(.* (limit|available)"):
        plane_tin.rasterize(0.0025)


def test_bounds_must_be_whole_cells_even_for_wide_grids(plane_tin):
    """600000.5 cells wide was trimmed silently: the tolerance grew with the width."""
    with pytest.raises(ValueError, match=r"not a whole number of cells.*600000.5"):
        plane_tin.rasterize(1e-4, bounds=(0.0, 0.0, 60.00005, 1e-4))
    assert plane_tin.rasterize(1.0, bounds=(0.0, 0.0, 100.0, 100.0)).shape == (100, 100)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"dtype": "float16"}, r"dtype must be one of \('float32'"),
        ({"dtype": "complex64"}, r"dtype must be one of"),
        ({"dtype": "no such type"}, r"dtype must be one of"),
        ({"nodata": "x"}, r"nodata must be a number"),
    ],
)
def test_to_geotiff_names_the_bad_argument(plane_tin, tmp_path, kwargs, message):
    raster = plane_tin.rasterize(10.0)
    with pytest.raises(ValueError, match=message):
        raster.to_geotiff(tmp_path / "dem.tif", **kwargs)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- item 10: silent loss
def test_float32_overflow_is_an_error_not_inf(tmp_path):
    surface = tin.TIN.from_points(_plane_points(100.0, 1e39))
    raster = surface.rasterize(10.0)
    with pytest.raises(ValueError, match=r"beyond the largest float32.*dtype='float64'"):
        raster.to_geotiff(tmp_path / "dem.tif")
    assert list(tmp_path.iterdir()) == []
    import rasterio

    path = raster.to_geotiff(tmp_path / "dem64.tif", dtype="float64")
    with rasterio.open(path) as src:
        data = src.read(1)
    assert np.isfinite(data[~np.isnan(data)]).all() and np.nanmax(data) > 1e39


# ---------------------------------------------------------------- items 12-13: outputs
def test_output_under_a_file_names_the_file(plane_tin, tmp_path):
    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(NotADirectoryError, match=r"file' is a file, not a folder"):
        plane_tin.rasterize(10.0).to_geotiff(tmp_path / "file" / "dem.tif")
    with pytest.raises(FileNotFoundError, match=r"folder .*nowhere' does not exist"):
        plane_tin.rasterize(10.0).to_geotiff(tmp_path / "nowhere" / "dem.tif")


def test_symlinked_output_is_written_through(plane_tin, tmp_path):
    """Before: the link was replaced by a plain file and its target kept the old data."""
    import rasterio

    store = tmp_path / "store"
    store.mkdir()
    target = store / "dem.tif"
    target.write_bytes(b"old")
    link = tmp_path / "dem.tif"
    link.symlink_to(target)
    plane_tin.rasterize(10.0).to_geotiff(link)
    assert link.is_symlink() and link.resolve() == target.resolve()
    with rasterio.open(target) as src:
        assert src.shape == (10, 10)
    assert sorted(p.name for p in store.iterdir()) == ["dem.tif"]  # no temporary left
    mesh_link = tmp_path / "tin.ply"
    mesh_link.symlink_to(store / "tin.ply")  # a dangling link: its target is created
    plane_tin.export(mesh_link)
    assert mesh_link.is_symlink() and (store / "tin.ply").stat().st_size > 0


def test_read_only_output_is_refused_unless_overwrite(plane_tin, tmp_path):
    """Before: replaced silently when running as root."""
    path = tmp_path / "dem.tif"
    path.write_bytes(b"protected")
    path.chmod(0o444)
    raster = plane_tin.rasterize(10.0)
    with pytest.raises(FileExistsError, match=r"exists and is read-only.*overwrite=True"):
        raster.to_geotiff(path)
    assert path.read_bytes() == b"protected"
    ply = tmp_path / "tin.ply"
    ply.write_bytes(b"x")
    ply.chmod(0o400)
    with pytest.raises(FileExistsError, match="read-only"):
        plane_tin.export(ply)
    raster.to_geotiff(path, overwrite=True)
    assert path.read_bytes()[:2] in (b"II", b"MM")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dem.tif", "tin.ply"]


def test_complex_z_is_an_error_not_a_dropped_imaginary_part():
    xy = np.random.default_rng(0).random((10, 2))
    with pytest.raises(ValueError, match="z must be real numbers, got complex"):
        tin.TIN(tin.triangulate(xy), xy[:, 0] + 1j)

"""Python API for GIS users: PointCloud into TIN, one BoundingBox, empty filters, notebooks."""

import warnings

import numpy as np
import pytest
from affine import Affine

import tin
from tin import io
from tin.errors import ReadError

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def plane():
    rng = np.random.default_rng(5)
    xy = rng.uniform(0, 100, (400, 2)) + (600_000.0, 4_000_000.0)
    return np.column_stack([xy, 10 + 0.1 * (xy[:, 0] - 600_000)])


def test_from_points_takes_a_point_cloud_and_its_crs(plane):
    cloud = io.from_array(plane, crs="EPSG:32633")
    surface = tin.TIN.from_points(cloud)
    assert surface.crs.to_epsg() == 32633 and surface.n_vertices == len(plane)
    np.testing.assert_allclose(surface.slope(), np.degrees(np.arctan(0.1)), atol=1e-9)
    assert tin.TIN.from_points(cloud, crs="EPSG:32634").crs.to_epsg() == 32634  # given wins


def test_bounds_is_one_boundingbox_property_everywhere(plane):
    cloud = io.from_array(plane)
    surface = tin.TIN.from_points(cloud)
    raster = surface.rasterize(5.0)
    for box in (cloud.bounds, surface.bounds, raster.bounds):
        assert isinstance(box, tin.BoundingBox)
        assert box.left < box.right and box.bottom < box.top
    lo, hi = plane.min(axis=0), plane.max(axis=0)
    assert tuple(surface.bounds) == tuple(cloud.bounds) == (lo[0], lo[1], hi[0], hi[1])
    assert cloud.z_range == (lo[2], hi[2])
    assert repr(cloud.bounds).startswith("BoundingBox(left=")


def test_a_class_filter_keeping_nothing_lists_the_classes_of_the_file(sample_laz):
    with pytest.raises(ReadError, match=r"classes 1 \(83,893 points\), 2 \(26,107 points\)"):
        io.read_las(sample_laz, classes=[6])


def test_a_return_filter_keeping_nothing_is_an_error(tmp_path):
    import laspy

    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales, header.offsets = np.full(3, 0.01), np.zeros(3)
    las = laspy.LasData(header)
    las.x, las.y, las.z = np.arange(5.0), np.arange(5.0), np.zeros(5)
    las.return_number = np.full(5, 2)
    las.number_of_returns = np.full(5, 3)
    las.classification = np.full(5, 2)
    path = tmp_path / "second.las"
    las.write(str(path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no CRS
        with pytest.raises(ReadError, match=r"first returns.*classes 2 \(5 points\)"):
            io.read_las(path, returns="first")
        assert len(io.read_las(path, returns="all")) == 5


def small_raster():
    data = np.arange(12.0).reshape(3, 4)
    data[0, 0] = -9999.0
    transform = Affine(2.0, 0.0, 100.0, 0.0, -2.0, 50.0)
    return tin.Raster(data, transform, crs="EPSG:32633", nodata=-9999.0, units="metre")


def test_to_xarray_has_centre_coordinates_crs_and_nodata():
    xarray = pytest.importorskip("xarray")
    da = small_raster().to_xarray()
    assert isinstance(da, xarray.DataArray) and da.dims == ("y", "x")
    np.testing.assert_array_equal(da.x, [101.0, 103.0, 105.0, 107.0])
    np.testing.assert_array_equal(da.y, [49.0, 47.0, 45.0])
    assert np.isnan(da.values[0, 0]) and da.values[2, 3] == 11.0
    assert da.attrs["_FillValue"] == -9999.0 and da.attrs["units"] == "metre"
    ref = da.coords["spatial_ref"].attrs
    assert "UTM zone 33N" in ref["crs_wkt"]
    assert ref["GeoTransform"].split() == ["100.0", "2.0", "0.0", "50.0", "0.0", "-2.0"]


def test_to_xarray_without_xarray_says_what_to_install(monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_xarray(name, *args, **kwargs):
        if name == "xarray":
            raise ImportError("no xarray")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_xarray)
    with pytest.raises(ImportError, match=r"tin\[xarray\]"):
        small_raster().to_xarray()


def png_size(png):
    assert png.startswith(PNG_MAGIC)
    return int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")


def test_raster_and_tin_show_a_small_png_in_notebooks(plane):
    surface = tin.TIN.from_points(plane, crs="EPSG:32633")
    width, height = png_size(surface._repr_png_())
    assert 100 < width < 600 and 100 < height < 600
    big = surface.rasterize(0.05)  # 2000 x 2000 cells: sampled down, not drawn whole
    assert max(big.shape) >= 1999
    assert max(png_size(big._repr_png_())) < 600
    slope = surface.rasterize(5.0, band="slope")
    assert png_size(slope._repr_png_())[0] > 100


def odd_las(path, stale=False):
    """5 points, 2 with return number 0; with ``stale`` a header whose max x is too small."""
    import struct

    import laspy

    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales, header.offsets = np.full(3, 0.01), np.zeros(3)
    las = laspy.LasData(header)
    las.x, las.y, las.z = np.arange(5.0), np.arange(5.0), np.arange(5.0)
    las.return_number = np.array([0, 0, 1, 1, 1])
    las.number_of_returns = np.ones(5, dtype=np.uint8)
    las.intensity = np.array([10, 20, 30, 40, 50])
    las.red, las.green, las.blue = np.full(5, 7), np.full(5, 8), np.full(5, 9)
    las.write(str(path))
    if stale:
        with open(path, "r+b") as handle:
            handle.seek(179)  # LAS 1.2 public header: max X (double)
            handle.write(struct.pack("<d", 3.0))
    return path


def test_tin_info_shows_what_lasinfo_shows_and_flags_oddities(tmp_path, capsys):
    import json

    from tin.cli import main

    path = odd_las(tmp_path / "odd.las")
    assert main(["info", str(path), "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["ranges"]["intensity"] == [10, 50] and facts["ranges"]["red"] == [7, 7]
    assert "gps_time" in facts["ranges"] and "intensity" in facts["dimensions"]
    assert facts["oddities"] == {"return_number_zero": 2}
    assert facts["global_encoding"]["value"] == 0 and facts["creation_date"]
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "2 points have return number 0" in out
    assert "RGB" in out and "intensity        10 .. 50" in out and "scale" in out
    assert main(["info", str(odd_las(tmp_path / "stale.las", stale=True))]) == 1
    assert "outside the bounds in the header" in capsys.readouterr().err


def test_tin_info_lists_the_vlrs_of_the_sample(sample_laz, capsys):
    from tin.cli import main

    assert main(["info", str(sample_laz)]) == 0
    out = capsys.readouterr().out
    assert "LASF_Projection 34735: GeoTiff GeoKeyDirectoryTag" in out
    assert "created          2015-09-10" in out and "system           PDAL" in out
    assert "warning" not in out

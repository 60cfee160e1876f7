"""GeoTIFF DEM to points: cell centres, nodata, CRS handling and failures."""

import numpy as np
import pytest
import rasterio

from tin import io


def test_cell_centres_values_and_nodata(tmp_path, write_geotiff):
    data = np.arange(12, dtype=float).reshape(3, 4)
    data[0, 1] = -9999.0
    data[2, 3] = np.nan
    cloud = io.read_raster_points(write_geotiff(tmp_path / "d.tif", data))
    assert len(cloud) == 10
    assert cloud.stats.removed["nodata cells"] == 2
    # row 0, col 0: centre (1000 + 1, 2000 - 1.5)
    np.testing.assert_array_equal(cloud.xyz[0], [1001.0, 1998.5, 0.0])
    # row 2, col 2: centre (1000 + 5, 2000 - 7.5), value 10
    row = np.flatnonzero((cloud.x == 1005.0) & (cloud.y == 1992.5))
    assert cloud.z[row].tolist() == [10.0]
    assert not np.isin(-9999.0, cloud.z) and np.isfinite(cloud.z).all()
    assert cloud.crs.to_epsg() == 32610 and cloud.units.horizontal == "metre"


def test_band_units_give_the_vertical_unit(tmp_path, write_geotiff):
    path = write_geotiff(tmp_path / "ft.tif", np.ones((2, 2)), units="ft")
    with pytest.warns(io.TinWarning, match=r"XY are in metre but Z is in foot.*z_factor = 0\.3048"):
        cloud = io.read_raster_points(path)
    assert cloud.units.vertical == "foot" and cloud.units.vertical_source == "raster band"
    assert cloud.units.suggested_z_factor() == pytest.approx(0.3048)


def test_geotiff_without_crs_is_refused_unless_crs_is_given(tmp_path, write_geotiff):
    path = write_geotiff(tmp_path / "nocrs.tif", np.ones((2, 2)), crs=None)
    with pytest.raises(io.ReadError, match=r"nocrs.tif: has no CRS; set the crs option"):
        io.read_raster_points(path)
    cloud = io.read_raster_points(path, crs="EPSG:2994")
    assert cloud.crs.to_epsg() == 2994 and len(cloud) == 4


def test_raster_without_geotransform_is_refused(tmp_path, write_geotiff):
    path = write_geotiff(
        tmp_path / "pixels.tif", np.ones((2, 2)), crs=None, transform=rasterio.Affine.identity()
    )
    with pytest.raises(io.ReadError, match=r"pixels.tif: has no geotransform"):
        io.read_raster_points(path, crs="EPSG:2994")


def test_missing_band_empty_and_corrupt_files(tmp_path, write_geotiff):
    path = write_geotiff(tmp_path / "d.tif", np.ones((2, 2)))
    with pytest.raises(io.ReadError, match=r"band 2 does not exist \(the file has 1 band"):
        io.read_raster_points(path, band_index=2)
    empty = tmp_path / "empty.tif"
    empty.write_bytes(b"")
    with pytest.raises(io.ReadError, match=r"empty.tif: file is empty"):
        io.read_raster_points(empty)
    junk = tmp_path / "junk.tif"
    junk.write_bytes(b"II*\x00" + b"\xff" * 100)
    with pytest.raises(io.ReadError, match=r"junk.tif: not a readable raster"):
        io.read_raster_points(junk)


def test_bbox_and_z_factor(tmp_path, write_geotiff):
    data = np.arange(12, dtype=float).reshape(3, 4)
    cloud = io.read_raster_points(
        write_geotiff(tmp_path / "d.tif", data), bbox=(1000, 1995, 1004, 2000), z_factor=10.0
    )
    np.testing.assert_array_equal(np.sort(cloud.z), [0.0, 10.0, 40.0, 50.0])


def test_one_unit_table_for_aliases_abbreviations_and_areas():
    from tin.units import abbreviate, area_unit, linear_unit

    assert linear_unit(" Feet ") == ("foot", 0.3048)
    assert linear_unit("us-ft") == ("US survey foot", 1200 / 3937)
    assert linear_unit("furlong") is None
    assert abbreviate("US survey foot") == "US ft" and abbreviate("kilometre") == "kilometre"
    assert abbreviate(None) is None
    assert (
        area_unit("metre") == "m²" and area_unit("degree") == "unit²" and area_unit(None) == "unit²"
    )


def test_read_raster_stage_takes_band_index_not_band(tmp_path, write_geotiff):
    from tin.errors import ConfigError
    from tin.pipeline import pipeline_from_dict, run_pipeline

    write_geotiff(tmp_path / "d.tif", np.arange(16.0).reshape(4, 4))
    stages = [
        {"type": "read.raster", "path": "d.tif", "band": 1},
        {"type": "write.las", "path": "out.las"},
    ]
    with pytest.raises(ConfigError, match='key "band": not an option of read.raster'):
        pipeline_from_dict({"stages": stages}, base_dir=tmp_path)
    stages[0] = {"type": "read.raster", "path": "d.tif", "band_index": 1}
    pipe = pipeline_from_dict({"stages": stages}, base_dir=tmp_path)
    assert pipe.stages[0].options["band_index"] == 1
    run_pipeline(pipe)
    assert len(io.read_las(tmp_path / "out.las", classes="all")) == 16

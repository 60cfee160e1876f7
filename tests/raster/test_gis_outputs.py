"""Rasters GIS tools like (COG by default, gdalinfo facts) and the tin dem options."""

import shutil
import subprocess

import numpy as np
import pytest
import rasterio

from tin.cli import main

GDALINFO = shutil.which("gdalinfo")


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def plane_csv(tmp_path_factory):
    """A tilted plane in EPSG:32632, 600 m square: a 600 x 600 grid at 1 m has overviews."""
    rng = np.random.default_rng(3)
    x = 500_000 + rng.uniform(0, 600, 1500)
    y = 5_200_000 + rng.uniform(0, 600, 1500)
    corners_x = 500_000 + np.array([0.0, 600.0, 0.0, 600.0])
    corners_y = 5_200_000 + np.array([0.0, 0.0, 600.0, 600.0])
    x, y = np.r_[x, corners_x], np.r_[y, corners_y]
    z = 100 + 0.03 * (x - 500_000) + 0.04 * (y - 5_200_000)
    path = tmp_path_factory.mktemp("plane") / "plane.csv"
    np.savetxt(path, np.column_stack([x, y, z]), delimiter=",", header="x,y,z", comments="")
    return path


def gdalinfo(path):
    return subprocess.run([GDALINFO, str(path)], capture_output=True, text=True, check=True).stdout


@pytest.mark.skipif(GDALINFO is None, reason="gdalinfo (gdal-bin) is not installed")
def test_tin_dem_writes_a_cog_that_gdalinfo_describes(plane_csv, tmp_path, capsys):
    out_tif = tmp_path / "slope.tif"
    code, out, err = run_cli(
        capsys, "dem", plane_csv, out_tif, "--crs", "EPSG:32632", "-r", "1", "--band", "slope"
    )
    assert code == 0, err
    info = gdalinfo(out_tif)
    assert "LAYOUT=COG" in info and "Overviews: 300x300" in info
    assert "Description = slope" in info and "Unit Type: degree" in info
    assert "STATISTICS_MEAN=2.86" in info and "Block=256x256" in info


@pytest.mark.skipif(GDALINFO is None, reason="gdalinfo (gdal-bin) is not installed")
def test_no_cog_gives_a_plain_tiled_geotiff(plane_csv, tmp_path, capsys):
    out_tif = tmp_path / "dem.tif"
    code, out, err = run_cli(
        capsys, "dem", plane_csv, out_tif, "--crs", "EPSG:32632", "-r", "1", "--no-cog"
    )
    assert code == 0, err
    info = gdalinfo(out_tif)
    assert "LAYOUT=COG" not in info and "Overviews" not in info
    assert "Block=256x256" in info and "STATISTICS_MEAN" in info


def test_pipeline_cog_option_defaults_to_true_and_is_passed_on(plane_csv, tmp_path, monkeypatch):
    from tin.pipeline import pipeline_from_dict, run_pipeline
    from tin.surface import TIN

    seen = []
    original = TIN.write_raster

    def spy(self, *args, **kwargs):
        seen.append(kwargs["cog"])
        return original(self, *args, **kwargs)

    monkeypatch.setattr(TIN, "write_raster", spy)
    stages = [
        {"type": "read.text", "path": str(plane_csv), "crs": "EPSG:32632"},
        {"type": "triangulate"},
        {"type": "write.raster", "path": "a.tif", "resolution": 10},
        {"type": "write.raster", "path": "b.tif", "resolution": 10, "cog": False},
    ]
    pipe = pipeline_from_dict({"pipeline": {}, "stages": stages}, base_dir=tmp_path)
    run_pipeline(pipe)
    assert seen == [True, False]
    with rasterio.open(tmp_path / "a.tif") as a, rasterio.open(tmp_path / "b.tif") as b:
        assert a.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG"
        assert b.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") != "COG"
        np.testing.assert_array_equal(a.read(1), b.read(1))


def test_tin_dem_passes_bounds_units_and_sun_to_the_stage(plane_csv, tmp_path, capsys):
    code, out, err = run_cli(
        capsys, "dem", plane_csv, tmp_path / "h.tif", "--crs", "EPSG:32632", "-r", "10",
        "--band", "hillshade", "--bounds", "500000", "5200000", "500300", "5200200",
        "--azimuth", "200", "--altitude", "30", "--units", "percent", "--dry-run",
    )  # fmt: skip
    assert code == 0, err
    assert "bounds=[500000, 5.2e+06, 500300, 5.2002e+06]" in out
    assert "azimuth=200" in out and "altitude=30" in out and "units='percent'" in out


def test_tin_dem_slope_in_percent_on_the_given_bounds(plane_csv, tmp_path, capsys):
    out_tif = tmp_path / "s.tif"
    code, out, err = run_cli(
        capsys, "dem", plane_csv, out_tif, "--crs", "EPSG:32632", "-r", "10", "--band", "slope",
        "--units", "percent", "--bounds", "500100", "5200100", "500300", "5200200",
    )  # fmt: skip
    assert code == 0, err
    with rasterio.open(out_tif) as src:
        assert (src.width, src.height) == (20, 10) and src.bounds.left == 500100
        np.testing.assert_allclose(src.read(1), 5.0, rtol=1e-5)  # 100 * hypot(0.03, 0.04)
        assert src.units == ("percent",)


@pytest.mark.parametrize(
    ("typo", "meant"),
    [("--max-egde", "--max-edge"), ("--azimut=3", "--azimuth"), ("--resolutoin", "--resolution")],
)
def test_a_misspelled_dem_option_gets_a_suggestion(plane_csv, tmp_path, capsys, typo, meant):
    code = main(["dem", str(plane_csv), str(tmp_path / "x.tif"), "-r", "1", typo, "3"])
    err = capsys.readouterr().err
    assert code == 2
    assert f'did you mean "{meant}"?' in err and "usage: tin dem" in err


def test_abbreviated_options_are_not_accepted(plane_csv, tmp_path, capsys):
    assert main(["dem", str(plane_csv), str(tmp_path / "x.tif"), "-r", "1", "--alt", "30"]) == 2
    assert 'did you mean "--altitude"?' in capsys.readouterr().err

"""Units and CRS: slope of degrees is refused, crs_out reprojects, the summary names z_factor."""

import numpy as np
import pyproj
import pytest
import rasterio

import tin
from tin import io
from tin.cli import main
from tin.errors import ReadError, UnitsError

TRUE_SLOPE = float(np.degrees(np.arctan(np.hypot(0.03, 0.04))))  # 2.8624 degrees


def utm_plane(n=2000, seed=1):
    """A plane z = 100 + 0.03 (x - x0) + 0.04 (y - y0) sampled in UTM 32N (metres)."""
    rng = np.random.default_rng(seed)
    x = 500_000 + rng.uniform(0, 1000, n)
    y = 5_200_000 + rng.uniform(0, 1000, n)
    return np.column_stack([x, y, 100 + 0.03 * (x - 500_000) + 0.04 * (y - 5_200_000)])


def lonlat(xyz):
    from pyproj import Transformer

    lon, lat = Transformer.from_crs("EPSG:32632", "EPSG:4326", always_xy=True).transform(
        xyz[:, 0], xyz[:, 1]
    )
    return np.column_stack([lon, lat, xyz[:, 2]])


@pytest.fixture
def geo_csv(tmp_path):
    path = tmp_path / "geo.csv"
    np.savetxt(path, lonlat(utm_plane()), delimiter=",", header="lon,lat,z", comments="")
    return path


@pytest.fixture(scope="module")
def geo_tin():
    return tin.TIN.from_points(lonlat(utm_plane(300)), crs="EPSG:4326")


@pytest.mark.parametrize("band", ["slope", "aspect", "hillshade"])
def test_gradient_bands_of_a_geographic_tin_are_an_error_naming_the_utm_zone(geo_tin, band):
    with pytest.raises(UnitsError, match=r'crs_out = "EPSG:32632"') as caught:
        geo_tin.rasterize(0.0001, band=band)
    assert isinstance(caught.value, ValueError) and "geographic" in str(caught.value)
    with pytest.raises(UnitsError, match="--crs-out EPSG:32632"):
        geo_tin.write_raster("never.tif", 0.0001, band=band)


def test_face_slope_and_aspect_of_a_geographic_tin_are_errors_elevation_is_fine(geo_tin):
    with pytest.raises(UnitsError):
        geo_tin.slope()
    with pytest.raises(UnitsError):
        geo_tin.aspect()
    assert np.isfinite(geo_tin.rasterize(0.001).data).any()  # elevation needs no units


def test_southern_hemisphere_suggests_a_327_zone():
    from tin.units import utm_crs_for

    assert utm_crs_for(-70.6, -33.4) == "EPSG:32719"
    assert utm_crs_for(9.0, 46.9) == "EPSG:32632" and utm_crs_for(180.0, 0.0) == "EPSG:32660"
    assert utm_crs_for(500_000.0, 5e6) is None


def test_tiled_rasterize_refuses_geographic_slope():
    from tin.tiling import rasterize_tiled

    with pytest.raises(UnitsError):
        rasterize_tiled(
            lonlat(utm_plane(300)), 0.0001, tile_size=0.001, band="slope", crs="EPSG:4326"
        )


def test_read_text_crs_out_gives_the_true_slope_and_keeps_z(geo_csv):
    cloud = io.read_text(geo_csv, crs="EPSG:4326", crs_out="EPSG:32632")
    assert cloud.crs.to_epsg() == 32632 and cloud.units.horizontal == "metre"
    original = utm_plane()
    np.testing.assert_allclose(cloud.xyz[:, :2], original[:, :2], atol=1e-4)  # CSV digits
    np.testing.assert_array_equal(cloud.z, np.loadtxt(geo_csv, delimiter=",", skiprows=1)[:, 2])
    assert any("reprojected from WGS 84 to WGS 84 / UTM zone 32N" in n for n in cloud.stats.notes)
    slope = tin.TIN.from_points(cloud.xyz, crs=cloud.crs).slope()
    np.testing.assert_allclose(slope, TRUE_SLOPE, atol=1e-3)


def test_crs_out_needs_a_source_crs(geo_csv):
    with pytest.raises(ReadError, match="crs_out needs the CRS"):
        io.read_text(geo_csv, crs_out="EPSG:32632")


def test_read_las_crs_out_keeps_z_in_feet_and_says_so(sample_laz, tmp_path):
    feet = io.read_las(sample_laz)
    with pytest.warns(io.TinWarning, match=r"XY are in metre but Z is in foot.*z_factor = 0\.3048"):
        metres = io.read_las(sample_laz, crs_out="EPSG:32610")
    assert metres.crs.to_epsg() == 32610 and len(metres) == len(feet)
    np.testing.assert_array_equal(metres.z, feet.z)
    from pyproj import Transformer

    t = Transformer.from_crs(feet.crs, "EPSG:32610", always_xy=True)
    np.testing.assert_allclose(np.column_stack(t.transform(feet.x, feet.y)), metres.xyz[:, :2])
    assert "slope needs z_factor = 0.3048" in metres.units.describe()
    fixed = io.read_las(sample_laz, crs_out="EPSG:32610", z_factor=0.3048)
    assert fixed.units.mismatch() is None
    assert "z_factor 0.3048 (foot -> metre)" in fixed.units.describe()
    back = io.read_las(io.write_las(fixed, tmp_path / "m.laz"), classes="all")  # header refitted
    np.testing.assert_allclose(back.xyz, fixed.xyz, atol=1e-3)
    assert back.crs.to_epsg() == 32610


def test_read_raster_crs_out(sample_dem):
    with pytest.warns(io.TinWarning, match="XY are in degrees"):
        cloud = io.read_raster_points(sample_dem, crs_out="EPSG:4326")
    assert cloud.crs.is_geographic and -124 < cloud.x.mean() < -122 and 43 < cloud.y.mean() < 45


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_tin_dem_geographic_slope_fails_before_triangulating(
    geo_csv, tmp_path, capsys, monkeypatch
):
    from tin.pipeline import stages

    def no_triangulation(stage, state):
        raise AssertionError("triangulated")

    monkeypatch.setattr(stages, "triangulate_stage", no_triangulation)
    out_tif = tmp_path / "g.tif"
    code, out, err = run_cli(
        capsys, "dem", geo_csv, out_tif, "--crs", "EPSG:4326", "--band", "slope", "-r", "0.0001"
    )
    assert code == 1 and not out_tif.exists()
    assert "--crs-out EPSG:32632" in err and "write.raster" in err and "Traceback" not in err


def test_tin_dem_crs_out_end_to_end_gives_the_true_slope(geo_csv, tmp_path, capsys):
    out_tif = tmp_path / "g.tif"
    code, out, err = run_cli(
        capsys, "dem", geo_csv, out_tif, "--crs", "EPSG:4326", "--crs-out", "EPSG:32632",
        "--band", "slope", "-r", "10",
    )  # fmt: skip
    assert code == 0, err
    assert "UTM zone 32N" in out
    with rasterio.open(out_tif) as src:
        values = src.read(1)
        assert src.crs.to_epsg() == 32632
    values = values[np.isfinite(values)]
    assert values.size > 9000
    np.testing.assert_allclose(values, TRUE_SLOPE, atol=1e-3)  # not 89.98


def test_a_geographic_mesh_exports_with_nan_slope(geo_tin, tmp_path):
    mesh = geo_tin.to_trimesh()
    assert np.isnan(mesh.face_attributes["slope"]).all()
    assert np.isnan(mesh.face_attributes["aspect"]).all()
    assert geo_tin.export(tmp_path / "geo.ply").stat().st_size > 0


def test_tiled_run_from_files_refuses_geographic_slope_before_reading(tmp_path):
    from _lidar import write_las

    from tin.surface.bands import RasterSpec
    from tin.tiling.run import RasterTarget, TiledRun, run_tiled

    xyz = lonlat(utm_plane(300))
    path = write_las(tmp_path / "geo.las", xyz, crs=pyproj.CRS.from_epsg(4326), scale=1e-7)
    slope = RasterSpec(band="slope")
    with pytest.raises(UnitsError):
        run_tiled(TiledRun([path], 0.0001, tile_size=0.001, executor="serial"),
                  [RasterTarget(tmp_path / "s.tif", slope)])  # fmt: skip
    assert not list(tmp_path.glob(".*.tin-work/store"))

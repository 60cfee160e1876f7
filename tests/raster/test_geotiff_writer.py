"""GeoTiffWriter (windows, dtypes, statistics, BigTIFF, COG, atomicity), write_vrt, and
TIN.write_raster against TIN.rasterize(...).to_geotiff(...): the same cells, bit for bit."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import rasterio
from affine import Affine

from tin import io
from tin.raster import geotiff
from tin.raster.geotiff import BandStatistics, GeoTiffWriter, bigtiff_option, write_vrt
from tin.raster.grid import Grid
from tin.raster.raster import BoundingBox
from tin.surface import TIN
from tin.surface import model as surface_model
from tin.surface.bands import RasterSpec

UTM = (500_000.0, 4_100_000.0)
TRANSFORM = Affine(2.0, 0.0, UTM[0], 0.0, -2.0, UTM[1])


def grid(rows=300, cols=520, seed=0, holes=True):
    """A float64 test grid with NaN holes (a block and scattered cells)."""
    rng = np.random.default_rng(seed)
    values = 200 + 30 * rng.standard_normal((rows, cols))
    if holes:
        values[10:40, 100:180] = np.nan
        values[rng.random((rows, cols)) < 0.05] = np.nan
    return values


def windows(rows, cols, step_r, step_c, seed=0):
    """Every ``step_r`` x ``step_c`` window (partial ones at the edges), shuffled."""
    out = [(r, c) for r in range(0, rows, step_r) for c in range(0, cols, step_c)]
    order = np.random.default_rng(seed).permutation(len(out))
    return [(out[i][0], out[i][1], step_r, step_c) for i in order]


def write_in_windows(path, values, step=(70, 90), **kw):
    rows, cols = values.shape
    with GeoTiffWriter(path, width=cols, height=rows, transform=TRANSFORM, **kw) as w:
        for r, c, nr, nc in windows(rows, cols, *step):
            w.write(r, c, values[r : r + nr, c : c + nc])
    return w


def read(path):
    """The band and what the tests look at of the file (the dataset is closed)."""
    with rasterio.open(path) as src:
        info = SimpleNamespace(
            **{
                name: getattr(src, name)
                for name in (
                    "dtypes",
                    "transform",
                    "crs",
                    "block_shapes",
                    "profile",
                    "compression",
                    "nodata",
                    "descriptions",
                    "units",
                )
            },
            band_tags=src.tags(1),
        )
        return src.read(1), info


# ---------------------------------------------------------------- windows and dtypes
@pytest.mark.parametrize(
    "dtype, nodata", [("float32", math.nan), ("float64", -9999.0), ("float32", -1.0)]
)
def test_windows_in_any_order_read_back(tmp_path, dtype, nodata):
    values = grid()
    path = tmp_path / "out.tif"
    write_in_windows(path, values, dtype=dtype, nodata=nodata, crs="EPSG:32633", block=64)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.tif"]
    data, src = read(path)
    assert src.dtypes == (dtype,) and src.transform == TRANSFORM
    assert src.crs.to_epsg() == 32633 and src.block_shapes == [(64, 64)]
    assert src.profile["tiled"] and src.compression.name == "deflate"
    assert np.isnan(src.nodata) if math.isnan(nodata) else src.nodata == nodata
    expected = np.where(np.isnan(values), nodata, values).astype(dtype)
    np.testing.assert_array_equal(data, expected)


def test_integer_dtypes_round_and_check_ranges(tmp_path):
    values = grid(holes=True) - 200  # about -120..120
    path = tmp_path / "int16.tif"
    write_in_windows(path, values, dtype="int16", nodata=-32768)
    data, src = read(path)
    assert src.dtypes == ("int16",) and src.nodata == -32768
    np.testing.assert_array_equal(data, np.where(np.isnan(values), -32768, np.rint(values)))
    with pytest.raises(ValueError, match=r"values span \[-\d+.*outside the range of uint8"):
        write_in_windows(tmp_path / "u8.tif", values, dtype="uint8", nodata=255)
    with pytest.raises(ValueError, match="nodata is NaN, which uint16 cannot hold"):
        write_in_windows(tmp_path / "u16.tif", values, dtype="uint16")
    with pytest.raises(ValueError, match="nodata 0.5 is not an integer"):
        write_in_windows(tmp_path / "u16.tif", values, dtype="uint16", nodata=0.5)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["int16.tif"]


def test_float32_overflow_names_the_values(tmp_path):
    values = grid(holes=False)
    values[250, 500] = 3e39
    with pytest.raises(ValueError, match=r"values span \[.*3e\+39\], beyond the largest float32"):
        write_in_windows(tmp_path / "big.tif", values)
    with pytest.raises(ValueError, match="nodata -1e\\+40 does not fit in float32"):
        write_in_windows(tmp_path / "big.tif", values, nodata=-1e40)
    assert list(tmp_path.iterdir()) == []
    write_in_windows(tmp_path / "big.tif", values, dtype="float64")
    assert read(tmp_path / "big.tif")[0][250, 500] == 3e39


def test_bad_windows_and_arguments(tmp_path):
    with GeoTiffWriter(tmp_path / "a.tif", width=10, height=5, transform=TRANSFORM) as w:
        with pytest.raises(ValueError, match="outside the 5 x 10 grid"):
            w.write(3, 0, np.zeros((3, 10)))
        with pytest.raises(ValueError, match="outside"):
            w.write(0, -1, np.zeros((1, 1)))
        with pytest.raises(ValueError, match="must be 2-D"):
            w.write(0, 0, np.zeros(3))
        w.write(0, 0, np.ones((5, 10)))
    with pytest.raises(ValueError, match="closed"):
        w.write(0, 0, np.ones((1, 1)))
    for kwargs, message in [
        ({"dtype": "float16"}, "dtype must be one of"),
        ({"block": 100}, "multiple of 16"),
        ({"width": 0}, "at least one cell"),
    ]:
        args = {"width": 10, "height": 5, "transform": TRANSFORM} | kwargs
        with pytest.raises(ValueError, match=message):
            GeoTiffWriter(tmp_path / "b.tif", **args)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.tif"]


def test_unwritten_cells_are_nodata(tmp_path):
    path = tmp_path / "sparse.tif"
    with GeoTiffWriter(path, width=300, height=300, transform=TRANSFORM, block=64) as w:
        w.write(100, 120, np.full((10, 10), 7.0))
    data, src = read(path)
    assert np.nansum(data) == 700 and np.isnan(data).sum() == 300 * 300 - 100
    assert float(src.band_tags["STATISTICS_VALID_PERCENT"]) == pytest.approx(100 * 100 / 90000)


# ---------------------------------------------------------------- statistics
@pytest.mark.parametrize("dtype, nodata", [("float32", math.nan), ("int16", -9999)])
def test_statistics_match_numpy(tmp_path, dtype, nodata):
    values = grid()
    path = tmp_path / "s.tif"
    write_in_windows(path, values, dtype=dtype, nodata=nodata, band="elevation", units="metre")
    data, src = read(path)
    tags = src.band_tags
    valid = data[~np.isnan(data)] if math.isnan(nodata) else data[data != nodata]
    valid = valid.astype(np.float64)
    assert float(tags["STATISTICS_MINIMUM"]) == valid.min()
    assert float(tags["STATISTICS_MAXIMUM"]) == valid.max()
    assert float(tags["STATISTICS_MEAN"]) == pytest.approx(valid.mean(), rel=1e-13)
    assert float(tags["STATISTICS_STDDEV"]) == pytest.approx(valid.std(), rel=1e-12)
    assert float(tags["STATISTICS_VALID_PERCENT"]) == pytest.approx(100 * valid.size / data.size)
    assert src.descriptions == ("elevation",) and src.units == ("metre",)


def test_statistics_are_stable_in_any_window_order():
    rng = np.random.default_rng(3)
    values = 1e6 + rng.standard_normal(100_000)  # a large mean: naive sums of squares fail
    whole = BandStatistics()
    whole.add(values)
    parts = BandStatistics()
    for chunk in np.array_split(values[rng.permutation(values.size)], 37):
        parts.add(chunk)
    parts.add(np.array([]))
    assert parts.count == whole.count == values.size
    assert parts.mean == pytest.approx(values.mean(), rel=1e-15)
    assert parts.stddev == pytest.approx(values.std(), rel=1e-9)
    assert BandStatistics().tags(10) == {"STATISTICS_VALID_PERCENT": "0.0"}


def test_all_nodata_band_has_only_the_valid_percentage(tmp_path):
    path = tmp_path / "empty.tif"
    with GeoTiffWriter(path, width=20, height=20, transform=TRANSFORM) as w:
        w.write(0, 0, np.full((20, 20), np.nan))
    _, src = read(path)
    assert src.band_tags == {"STATISTICS_VALID_PERCENT": "0.0"}


# ---------------------------------------------------------------- BigTIFF
def test_bigtiff_rule():
    assert bigtiff_option(30_000, 30_000, "float32") == "IF_SAFER"  # 3.6 GB
    assert bigtiff_option(40_000, 30_000, "float32") == "YES"  # 4.8 GB
    assert bigtiff_option(30_000, 30_000, "float64") == "YES"
    assert bigtiff_option(30_000, 30_000, "float32", cog=True) == "YES"  # + overviews
    assert bigtiff_option(60_000, 60_000, "uint8") == "IF_SAFER"  # 3.6 GB
    # the edge: 2**32 bytes of samples cannot fit with the tile tables and the header
    assert bigtiff_option(2**15, 2**15, "float32") == "YES"
    assert bigtiff_option(2**15, 2**15 - 64, "float32") == "IF_SAFER"


def test_bigtiff_is_written_when_the_rule_says_so(tmp_path, monkeypatch):
    small = tmp_path / "classic.tif"
    write_in_windows(small, grid(50, 60))
    assert small.read_bytes()[2:4] == b"\x2a\x00"  # classic TIFF (little-endian 42)
    monkeypatch.setattr(geotiff, "_CLASSIC_TIFF_LIMIT", 1000)
    big = tmp_path / "big.tif"
    write_in_windows(big, grid(50, 60))
    assert big.read_bytes()[2:4] == b"\x2b\x00"  # BigTIFF (43)
    np.testing.assert_array_equal(read(big)[0], read(small)[0])


# ---------------------------------------------------------------- COG
def test_cog_has_overviews_tiles_and_the_cog_layout(tmp_path):
    values = grid(700, 900)
    path = tmp_path / "cog.tif"
    write_in_windows(path, values, cog=True, crs="EPSG:32633", band="elevation", units="metre")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cog.tif"]
    with rasterio.open(path) as src:
        assert src.tags(ns="IMAGE_STRUCTURE")["LAYOUT"] == "COG"
        assert src.overviews(1) == [2, 4] and src.profile["tiled"]
        assert src.block_shapes == [(256, 256)] and src.compression.name == "deflate"
        assert src.descriptions == ("elevation",) and src.units == ("metre",)
        assert "STATISTICS_MEAN" in src.tags(1) and src.crs.to_epsg() == 32633
        np.testing.assert_array_equal(src.read(1), values.astype("float32"))


@pytest.mark.parametrize("dtype, halfway", [("uint8", False), ("float32", True)])
def test_cog_overviews_average_floats_and_pick_nearest_for_integers(tmp_path, dtype, halfway):
    checker = np.where(np.add.outer(np.arange(512), np.arange(512)) % 2, 1.0, 3.0)
    path = tmp_path / "c.tif"
    write_in_windows(path, checker, step=(256, 256), cog=True, dtype=dtype, nodata=0)
    with rasterio.open(path) as src:
        overview = src.read(1, out_shape=(256, 256))  # the first overview level
    if halfway:  # "average" of a 2 x 2 window of 1s and 3s
        assert set(np.unique(overview)) == {2.0}
    else:  # "nearest": a value of the band, never a mean of two
        assert set(np.unique(overview)) <= {1.0, 3.0}


# ---------------------------------------------------------------- atomicity
@pytest.mark.parametrize("cog", [False, True])
@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_an_exception_mid_write_leaves_the_old_file(tmp_path, cog, error):
    path = tmp_path / "dem.tif"
    path.write_bytes(b"previous")
    values = grid()
    with pytest.raises(error):
        with GeoTiffWriter(path, width=520, height=300, transform=TRANSFORM, cog=cog) as w:
            w.write(0, 0, values[:100])
            raise error("stopped")
    assert path.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dem.tif"]


def test_a_failing_cog_copy_leaves_the_old_file(tmp_path, monkeypatch):
    import rasterio.shutil

    def broken_copy(*args, **kwargs):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(rasterio.shutil, "copy", broken_copy)
    path = tmp_path / "dem.tif"
    path.write_bytes(b"previous")
    with pytest.raises(OSError, match="simulated"):
        write_in_windows(path, grid(), cog=True)
    assert path.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dem.tif"]


def test_read_only_and_symlinked_outputs(tmp_path):
    target = tmp_path / "store.tif"
    target.write_bytes(b"old")
    link = tmp_path / "link.tif"
    link.symlink_to(target)
    write_in_windows(link, grid(20, 30))
    assert link.is_symlink() and read(target)[0].shape == (20, 30)
    target.chmod(0o444)
    with pytest.raises(FileExistsError, match="read-only"):
        GeoTiffWriter(target, width=3, height=3, transform=TRANSFORM)
    write_in_windows(target, grid(10, 10), overwrite=True)
    assert read(target)[0].shape == (10, 10)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.tif", "store.tif"]


# ---------------------------------------------------------------- Raster.to_geotiff
def test_to_geotiff_writes_statistics_units_and_cog(tmp_path):
    surface = rough_tin()
    slope = surface.rasterize(1.0, band="slope", units="percent")
    assert slope.units == "percent"
    path = slope.to_geotiff(tmp_path / "slope.tif", cog=True)
    with rasterio.open(path) as src:
        assert src.units == ("percent",) and src.descriptions == ("slope",)
        assert src.tags(ns="IMAGE_STRUCTURE")["LAYOUT"] == "COG"
        mean = float(src.tags(1)["STATISTICS_MEAN"])
        np.testing.assert_array_equal(src.read(1), slope.data.astype("float32"))
    assert mean == pytest.approx(np.nanmean(slope.data.astype("float32")), rel=1e-6)
    assert surface.rasterize(1.0).units is None


# ---------------------------------------------------------------- VRT
def test_vrt_of_tiles_reads_back_as_the_mosaic(tmp_path):
    values = grid(300, 520)
    tiles_dir = tmp_path / "tiles"
    tiles_dir.mkdir()
    tiles = []
    for r0, r1, c0, c1 in [(0, 128, 0, 256), (0, 128, 256, 520), (128, 300, 0, 520)]:
        tile = tiles_dir / f"t{r0}_{c0}.tif"
        with GeoTiffWriter(
            tile,
            width=c1 - c0,
            height=r1 - r0,
            transform=TRANSFORM @ Affine.translation(c0, r0),
            crs="EPSG:32633",
        ) as w:
            w.write(0, 0, values[r0:r1, c0:c1])
        tiles.append((tile, r0, c0, r1 - r0, c1 - c0))
    vrt = write_vrt(
        tmp_path / "mosaic.vrt",
        tiles,
        width=520,
        height=300,
        transform=TRANSFORM,
        crs="EPSG:32633",
        dtype="float32",
        nodata=math.nan,
        band="elevation",
        units="metre",
    )
    assert "tiles/t0_0.tif" in vrt.read_text() and str(tmp_path) not in vrt.read_text()
    with rasterio.open(vrt) as src:
        assert src.driver == "VRT" and src.transform == TRANSFORM
        assert src.crs.to_epsg() == 32633 and np.isnan(src.nodata)
        assert src.descriptions == ("elevation",) and src.units == ("metre",)
        np.testing.assert_array_equal(src.read(1), values.astype("float32"))
    gap = write_vrt(
        tmp_path / "gap.vrt",
        tiles[:2],
        width=520,
        height=300,
        transform=TRANSFORM,
        dtype="float32",
        nodata=-9999.0,
    )
    with rasterio.open(gap) as src:
        data = src.read(1)
    assert (data[128:] == -9999).all()
    np.testing.assert_array_equal(
        data[:128], np.where(np.isnan(values[:128]), np.nan, values[:128]).astype("float32")
    )


# ---------------------------------------------------------------- TIN.write_raster
def rough_tin(n=3000, size=200.0, seed=1):
    rng = np.random.default_rng(seed)
    xy = np.round(rng.uniform(0, size, (n, 2)) * 100) / 100
    z = 300 + 20 * np.sin(xy[:, 0] / 9) * np.cos(xy[:, 1] / 13) + rng.normal(0, 0.2, n)
    return TIN.from_points(np.column_stack([xy + UTM, z]), crs="EPSG:32610")


@pytest.fixture(scope="module")
def sample_tin(sample_ground_csv):
    cloud = io.read_text(sample_ground_csv)
    return TIN.from_points(cloud.xyz, crs=cloud.crs)


def same_file(surface, tmp_path, resolution, **kw):
    """write_raster and rasterize+to_geotiff give the same pixels, profile and tags."""
    dtype = kw.pop("dtype", "float32")
    streamed = surface.write_raster(tmp_path / "streamed.tif", resolution, dtype=dtype, **kw)
    whole = surface.rasterize(resolution, **kw).to_geotiff(tmp_path / "whole.tif", dtype)
    with rasterio.open(streamed) as a, rasterio.open(whole) as b:
        assert {**a.profile, "nodata": 0} == {**b.profile, "nodata": 0}
        assert np.array_equal(a.nodata, b.nodata, equal_nan=True)
        assert a.descriptions == b.descriptions
        assert a.units == b.units and a.crs == b.crs
        ta, tb = a.tags(1), b.tags(1)
        for key in ("STATISTICS_MINIMUM", "STATISTICS_MAXIMUM", "STATISTICS_VALID_PERCENT"):
            assert ta[key] == tb[key]
        for key in ("STATISTICS_MEAN", "STATISTICS_STDDEV"):
            assert float(ta[key]) == pytest.approx(float(tb[key]), rel=1e-12)
        pa, pb = a.read(1), b.read(1)
    assert pa.tobytes() == pb.tobytes()  # bit for bit, NaN payloads included
    return pa


CASES = [
    {"band": "elevation"},
    {"band": "elevation", "max_edge": 15.0, "nodata": -9999.0},
    {"band": "slope", "slope_method": "horn"},
    {"band": "slope", "slope_method": "horn", "units": "percent", "max_edge": 15.0},
    {"band": "aspect", "slope_method": "horn"},
    {"band": "hillshade", "slope_method": "horn", "azimuth": 200.0, "z_factor": 2.0},
    {"band": "hillshade", "dtype": "uint8", "nodata": 0},
    {"band": "slope"},
]


@pytest.mark.parametrize(
    "kw, cells",
    [(kw, 600) for kw in CASES] + [(CASES[1], 150), (CASES[3], 150), (CASES[5], 150)],
    ids=lambda v: "-".join(map(str, v.values())) if isinstance(v, dict) else str(v),
)
def test_write_raster_equals_rasterize_in_many_small_blocks(tmp_path, monkeypatch, kw, cells):
    """Budgets of ~600 cells (blocks of 2 rows: Horn's 3x3 windows cross block edges on
    every row) and ~150 cells (rows split into columns too: they cross column edges)."""
    monkeypatch.setattr(surface_model, "BLOCK_BYTES", cells * 84)
    surface = rough_tin()
    bounds = (UTM[0] - 10, UTM[1] - 4, UTM[0] + 210, UTM[1] + 206)
    data = same_file(surface, tmp_path, 1.0, bounds=bounds, **kw)
    assert data.shape == (210, 220)
    assert same_file(surface, tmp_path, (4.0, 2.0), **kw).shape == (100, 50)


@pytest.mark.parametrize("kw", CASES[:6], ids=lambda kw: "-".join(map(str, kw.values())))
def test_write_raster_equals_rasterize_on_the_sample(sample_tin, tmp_path, monkeypatch, kw):
    monkeypatch.setattr(surface_model, "BLOCK_BYTES", 20_000 * 84)  # blocks of ~17 rows
    data = same_file(sample_tin, tmp_path, 5.0, **kw)
    assert data.shape[0] > 100


@pytest.mark.parametrize("cells", [10**6, 3000, 700])
def test_write_raster_blocks_cover_the_grid_once(monkeypatch, cells):
    monkeypatch.setattr(surface_model, "BLOCK_BYTES", cells * 84)
    grid = Grid(BoundingBox(0.0, 0.0, 1000.0, 30.0), 1.0, 1.0)
    rows, cols = grid.shape
    per_cell = RasterSpec(band="slope").bytes_per_cell + surface_model.WRITER_BYTES_PER_CELL
    cover = np.zeros((rows, cols), dtype=int)
    for r, c, nr, nc in grid.blocks(per_cell, surface_model.BLOCK_BYTES):
        assert nr * nc <= cells * 84 // per_cell
        cover[r : r + nr, c : c + nc] += 1
    assert (rows, cols) == (30, 1000) and (cover == 1).all()


def test_write_raster_progress_cog_and_errors(tmp_path, monkeypatch):
    monkeypatch.setattr(surface_model, "BLOCK_BYTES", 5_000 * 84)
    surface = rough_tin()
    calls = []
    path = surface.write_raster(
        tmp_path / "dem.tif", 0.5, cog=True, progress=lambda d, t: calls.append((d, t))
    )
    with rasterio.open(path) as src:
        assert src.tags(ns="IMAGE_STRUCTURE")["LAYOUT"] == "COG" and src.overviews(1)
    assert calls[-1] == (400, 400) and len(calls) > 10
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    with pytest.raises(ValueError, match="max_edge"):
        surface.write_raster(tmp_path / "x.tif", 1.0, max_edge=-1)
    with pytest.raises(ValueError, match="band must be one of|band"):
        surface.write_raster(tmp_path / "x.tif", 1.0, band="curvature")
    with pytest.raises(ValueError, match="too large for a GeoTIFF"):
        surface.write_raster(tmp_path / "x.tif", 1e-8)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dem.tif"]


def test_rasterize_too_large_points_to_write_raster(monkeypatch):
    from tin.raster import grid

    monkeypatch.setattr(grid, "available_memory", lambda: 10_000_000)
    with pytest.raises(ValueError, match=r"too large to rasterize.*TIN\.write_raster\(\)"):
        rough_tin(n=100).rasterize(0.1)


def test_gdal_cache_is_bounded_while_writing_and_restored(tmp_path):
    from rasterio.env import get_gdal_config, set_gdal_config

    previous = get_gdal_config("GDAL_CACHEMAX")
    set_gdal_config("GDAL_CACHEMAX", 2**30)
    try:
        with GeoTiffWriter(tmp_path / "a.tif", width=1000, height=10, transform=TRANSFORM) as w:
            assert get_gdal_config("GDAL_CACHEMAX") == geotiff._CACHE_FLOOR
            w.write(0, 0, np.ones((10, 1000)))
        assert get_gdal_config("GDAL_CACHEMAX") == 2**30
        wide = 200_000  # two rows of 256 x 256 float64 tiles: 800 MiB
        with GeoTiffWriter(
            tmp_path / "b.tif", width=wide, height=1, transform=TRANSFORM, dtype="float64"
        ):
            assert get_gdal_config("GDAL_CACHEMAX") == 2 * 256 * wide * 8
        set_gdal_config("GDAL_CACHEMAX", 2**20)  # a smaller cache is kept
        with GeoTiffWriter(tmp_path / "c.tif", width=10, height=10, transform=TRANSFORM):
            assert get_gdal_config("GDAL_CACHEMAX") == 2**20
    finally:
        set_gdal_config("GDAL_CACHEMAX", previous)


def test_write_raster_interrupted_leaves_the_old_file(tmp_path, monkeypatch):
    monkeypatch.setattr(surface_model, "BLOCK_BYTES", 5_000 * 84)
    path = tmp_path / "dem.tif"
    path.write_bytes(b"previous")

    def interrupt(done, total):
        if done > total // 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        rough_tin().write_raster(path, 0.5, cog=True, progress=interrupt)
    assert path.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dem.tif"]


def test_a_small_cog_still_has_overviews(tmp_path):
    """GDAL's COG driver makes no overview for a raster within one block; gdalinfo users
    expect them on every output (issue 10)."""
    from affine import Affine

    from tin.raster.geotiff import GeoTiffWriter, small_overview_count

    assert small_overview_count(160, 140, 256) == 2 and small_overview_count(1000, 900, 256) == 0
    path = tmp_path / "small.tif"
    with GeoTiffWriter(path, width=160, height=140, transform=Affine(1, 0, 0, 0, -1, 140),
                       crs=None, cog=True) as writer:  # fmt: skip
        writer.write(0, 0, np.arange(140 * 160, dtype=np.float64).reshape(140, 160))
    with rasterio.open(path) as src:
        assert src.overviews(1) == [2, 4]
        assert src.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG"


@pytest.mark.parametrize("cog", [False, True])
def test_threaded_deflate_writes_the_same_bytes(tmp_path, monkeypatch, cog):
    """GDAL compresses the blocks on every core (NUM_THREADS): the file must be the one a
    single thread writes, byte for byte, overviews included."""
    rng = np.random.default_rng(4)
    values = np.cumsum(rng.normal(size=(700, 900)), axis=1)
    values[100:180, 200:450] = np.nan
    files = []
    for threads in ("1", "ALL_CPUS"):
        monkeypatch.setattr(geotiff, "_DEFLATE_THREADS", threads)
        path = tmp_path / f"out-{threads}.tif"
        write_in_windows(path, values, step=(256, 300), dtype="float32", block=128, cog=cog)
        files.append(path.read_bytes())
    assert files[0] == files[1]

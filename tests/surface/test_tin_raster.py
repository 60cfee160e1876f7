"""TIN.rasterize and tin.Raster: grid conventions, masking, terrain bands, gdaldem, GeoTIFF."""

import shutil
import subprocess

import numpy as np
import pytest

from tin.raster import Raster
from tin.surface import TIN

UTM = (500_000.0, 5_000_000.0)
GDALDEM = shutil.which("gdaldem")
needs_gdaldem = pytest.mark.skipif(
    GDALDEM is None, reason="gdaldem (Debian gdal-bin) not installed"
)


def hand_tin(offset=(0.0, 0.0)):
    """One triangle (0,0) (3,0) (0,3) on the plane z = x + 2y (x, y relative to offset)."""
    xy = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]])
    z = xy[:, 0] + 2 * xy[:, 1]
    return TIN.from_points(np.column_stack([xy + offset, z]))


def rough_surface(n=4000, size=100.0, seed=1, offset=UTM):
    """A bumpy terrain on random 1 cm-quantised points, with projected-size coordinates."""
    rng = np.random.default_rng(seed)
    xy = np.round(rng.uniform(0, size, (n, 2)) * 100) / 100
    z = (
        300
        + 20 * np.sin(xy[:, 0] / 9) * np.cos(xy[:, 1] / 13)
        + 0.08 * xy[:, 0]
        + rng.normal(0, 0.2, n)
    )
    return TIN.from_points(np.column_stack([xy + offset, z]), crs="EPSG:32610")


def numpy_horn(elev, xres, yres):
    """Independent Horn gradient (dz/dx east, dz/dy north) by array slicing; NaN propagates."""
    e = np.pad(elev, 1, constant_values=np.nan)
    win = {
        (di, dj): e[1 + di : e.shape[0] - 1 + di, 1 + dj : e.shape[1] - 1 + dj]
        for di in (-1, 0, 1)
        for dj in (-1, 0, 1)
    }
    dzdx = (
        (win[-1, 1] + 2 * win[0, 1] + win[1, 1]) - (win[-1, -1] + 2 * win[0, -1] + win[1, -1])
    ) / (8 * xres)
    dzdy = (
        (win[-1, -1] + 2 * win[-1, 0] + win[-1, 1]) - (win[1, -1] + 2 * win[1, 0] + win[1, 1])
    ) / (8 * yres)
    return dzdx, dzdy


# ---------------------------------------------------------------- grid conventions
@pytest.mark.parametrize("offset", [(0.0, 0.0), UTM])
def test_hand_computed_grid_cell_centres_and_nodata(offset):
    # Centres at 0.5, 1.5, 2.5; covered where x + y <= 3 (the hypotenuse is on the hull,
    # so the centres exactly on it are inside). z = x + 2y at each centre, row 0 on top.
    nan = np.nan
    expected = np.array([[5.5, nan, nan], [3.5, 4.5, nan], [1.5, 2.5, 3.5]])
    tin = hand_tin(offset)
    for bounds in (None, (offset[0], offset[1], offset[0] + 3, offset[1] + 3)):
        r = tin.rasterize(1.0, bounds=bounds)
        np.testing.assert_array_equal(r.data, expected)
        assert tuple(r.bounds) == (offset[0], offset[1], offset[0] + 3, offset[1] + 3)
        assert tuple(r.transform)[:6] == (1.0, 0.0, offset[0], 0.0, -1.0, offset[1] + 3)
    r = tin.rasterize(1.0, nodata=-9999.0)
    assert r.nodata == -9999.0
    np.testing.assert_array_equal(r.data, np.where(np.isnan(expected), -9999.0, expected))
    np.testing.assert_array_equal(r.valid, ~np.isnan(expected))


def test_larger_bounds_and_rectangular_cells():
    tin = hand_tin()
    r = tin.rasterize((2.0, 1.0), bounds=(-2, -1, 4, 3))
    assert r.shape == (4, 3) and r.res == (2.0, 1.0)
    xs, ys = r.cell_centers()
    np.testing.assert_array_equal(xs, [-1.0, 1.0, 3.0])
    np.testing.assert_array_equal(ys, [2.5, 1.5, 0.5, -0.5])
    nan = np.nan
    # Inside x + y <= 3 only (1, 0.5) -> z = 2 and (1, 1.5) -> z = 4; (1, 2.5) and (3, 0.5)
    # have x + y = 3.5, and x = -1 or y = -0.5 is outside.
    np.testing.assert_array_equal(
        r.data, [[nan, nan, nan], [nan, 4.0, nan], [nan, 2.0, nan], [nan, nan, nan]]
    )


def test_default_bounds_align_to_multiples_of_resolution():
    xy = np.array([[0.3, 0.2], [2.7, 0.4], [1.1, 2.6]]) + (1000.0, 2000.0)
    tin = TIN.from_points(np.column_stack([xy, [1.0, 2.0, 3.0]]))
    r = tin.rasterize(0.5)
    assert tuple(r.bounds) == (1000.0, 2000.0, 1003.0, 2003.0)
    assert r.shape == (6, 6)


def test_bounds_must_be_whole_cells_and_valid():
    tin = hand_tin()
    with pytest.raises(ValueError, match="bounds width 2.5 is not a whole number of cells"):
        tin.rasterize(1.0, bounds=(0, 0, 2.5, 3))
    with pytest.raises(ValueError, match="left < right and bottom < top"):
        tin.rasterize(1.0, bounds=(3, 0, 0, 3))
    with pytest.raises(ValueError, match=r"bounds must be \(left, bottom, right, top\)"):
        tin.rasterize(1.0, bounds=(0, 0, 3))
    with pytest.raises(ValueError, match="resolution must be a positive number"):
        tin.rasterize(-1.0)
    with pytest.raises(ValueError, match="resolution must be a positive number"):
        tin.rasterize((1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="band must be one of"):
        tin.rasterize(1.0, band="curvature")
    with pytest.raises(ValueError, match="slope_method must be one of"):
        tin.rasterize(1.0, band="slope", slope_method="zevenbergen")
    with pytest.raises(ValueError, match="max_edge must be a positive number"):
        tin.rasterize(1.0, max_edge=0)
    with pytest.raises(ValueError, match="too large to rasterize"):
        tin.rasterize(1e-5)


def test_max_edge_masks_long_triangles():
    # (2, 0) lies on the hull edge (0,0)-(10,0): the only triangulation is the small triangle
    # (0,0) (2,0) (0,2), edges 2, 2, 2.83, and the long one (2,0) (10,0) (0,2), edges 8, 10.2.
    pts = np.array([[0, 0, 0.0], [2, 0, 0.0], [10, 0, 0.0], [0, 2, 0.0]])
    pts[:, 2] = pts[:, 0] + pts[:, 1]
    tin = TIN.from_points(pts)
    full = tin.rasterize(1.0, bounds=(0, 0, 10, 2))
    valid = full.valid
    xs, ys = full.cell_centers()
    cx, cy = np.meshgrid(xs, ys)
    inside_hull = cx / 10 + cy / 2 <= 1
    np.testing.assert_array_equal(valid, inside_hull)
    np.testing.assert_allclose(full.data[valid], (cx + cy)[valid])

    small = tin.rasterize(1.0, bounds=(0, 0, 10, 2), max_edge=3.0)
    # Small triangle: x + y <= 2. Centres on its edge x + y = 2 shared with the long triangle,
    # (1.5, 0.5) and (0.5, 1.5), belong to the triangle on their +x side: the long one.
    np.testing.assert_array_equal(small.valid, cx + cy < 2)
    assert small.valid.sum() == 1 and small.data[1, 0] == 1.0
    same = tin.rasterize(1.0, bounds=(0, 0, 10, 2), max_edge=np.hypot(10, 2))
    np.testing.assert_array_equal(same.data, full.data)  # max_edge is inclusive


def test_every_cell_in_the_hull_is_owned_by_one_containing_triangle():
    """Lattice points (many cocircular) sampled on vertices, edges and edge midpoints.

    Each facet gets a distinct slope; the slope band then names the owning facet, which
    must be the one containing the centre nudged by (+1e-6, +1e-8) (the documented
    tie rule), except on the hull where the nudge may leave the TIN.
    """
    rng = np.random.default_rng(3)
    gx, gy = np.meshgrid(np.arange(8.0), np.arange(6.0))
    xy = np.column_stack([gx.ravel(), gy.ravel()]) + UTM
    z = rng.uniform(0, 10, xy.shape[0])
    tin = TIN.from_points(np.column_stack([xy, z]))
    bounds = (UTM[0] - 0.25, UTM[1] - 0.25, UTM[0] + 7.25, UTM[1] + 5.25)
    elev = tin.rasterize(0.5, bounds=bounds)
    slope = tin.rasterize(0.5, bounds=bounds, band="slope")
    xs, ys = elev.cell_centers()
    cx, cy = np.meshgrid(xs, ys)
    assert elev.valid.all()  # the hull is the whole lattice rectangle: no gaps at all
    np.testing.assert_allclose(elev.data, tin.interpolate(cx, cy), atol=1e-9)
    # the y nudge must survive at UTM northings (ulp 1e-9): 1e-8 is still far below the
    # x nudge, so it only decides for horizontal edges; a smaller one left centres on
    # those edges, whose owner then depended on the direction the walk came from
    owner = tin.triangulation.locate(cx + 1e-6, cy + 1e-8)
    nudged_inside = owner >= 0
    assert nudged_inside.mean() > 0.8  # the right column and the top row leave the TIN
    np.testing.assert_allclose(
        slope.data[nudged_inside], tin.slope()[owner[nudged_inside]], rtol=1e-12
    )


def test_rasterize_equals_interpolate_at_cell_centres():
    tin = rough_surface(n=1500)
    r = tin.rasterize(0.7, bounds=(UTM[0] - 7, UTM[1] - 7, UTM[0] + 105, UTM[1] + 105))
    xs, ys = r.cell_centers()
    cx, cy = np.meshgrid(xs, ys)
    ref = tin.interpolate(cx, cy)
    np.testing.assert_array_equal(r.valid, ~np.isnan(ref))
    # Centres are computed in local coordinates by rasterize and in global ones here; the
    # ~1e-10 rounding of a centre times the steep gradients of noisy slivers bounds the gap.
    np.testing.assert_allclose(r.data[r.valid], ref[r.valid], rtol=1e-9)
    assert 0.7 < r.valid.mean() < 0.95


# ---------------------------------------------------------------- terrain bands
def test_plane_bands_tin_method():
    a, b = 0.3, -0.4
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 50, (200, 2)) + UTM
    z = a * (xy[:, 0] - UTM[0]) + b * (xy[:, 1] - UTM[1]) + 100
    tin = TIN.from_points(np.column_stack([xy, z]))
    slope = tin.rasterize(1.0, band="slope")
    assert slope.valid.mean() > 0.8
    np.testing.assert_allclose(slope.data[slope.valid], np.degrees(np.arctan(0.5)), rtol=1e-9)
    pct = tin.rasterize(1.0, band="slope", units="percent")
    np.testing.assert_allclose(pct.data[pct.valid], 50.0, rtol=1e-9)
    aspect = tin.rasterize(1.0, band="aspect")
    np.testing.assert_allclose(
        aspect.data[aspect.valid], np.degrees(np.arctan2(-a, -b)) % 360, rtol=1e-9
    )
    shade = tin.rasterize(1.0, band="hillshade", azimuth=90, altitude=30)
    # Normal (-a, -b, 1)/|.|, sun (sin az cos alt, cos az cos alt, sin alt).
    sun = np.array([np.cos(np.radians(30)), 0.0, np.sin(np.radians(30))])
    expected = 1 + 254 * max(0.0, np.dot([-a, -b, 1.0], sun) / np.sqrt(1 + a * a + b * b))
    np.testing.assert_allclose(shade.data[shade.valid], expected, rtol=1e-9)
    np.testing.assert_array_equal(slope.valid, shade.valid)
    steep = tin.rasterize(1.0, band="slope", z_factor=2.0)
    np.testing.assert_allclose(steep.data[steep.valid], np.degrees(np.arctan(1.0)), rtol=1e-9)


def test_flat_aspect_is_nodata_as_in_gdaldem():
    xy = np.random.default_rng(1).uniform(0, 10, (30, 2))
    tin = TIN.from_points(np.column_stack([xy, np.full(30, 7.0)]))
    for method in ("tin", "horn"):
        r = tin.rasterize(1.0, band="aspect", slope_method=method, nodata=-9999.0)
        assert (r.data == -9999.0).all()
    shade = tin.rasterize(1.0, band="hillshade")
    np.testing.assert_allclose(shade.data[shade.valid], 1 + 254 * np.sin(np.radians(45)))


def test_horn_matches_independent_numpy_implementation():
    tin = rough_surface()
    kw = dict(bounds=(UTM[0], UTM[1], UTM[0] + 100, UTM[1] + 99), max_edge=4.0)
    res = (1.0, 0.9)
    elev = tin.rasterize(res, **kw).data
    assert np.isnan(elev).sum() > 100  # hull margin and max_edge holes exercise nodata
    dzdx, dzdy = numpy_horn(elev, *res)
    ref_slope = np.degrees(np.arctan(np.hypot(dzdx, dzdy)))
    ref_aspect = np.degrees(np.arctan2(-dzdx, -dzdy)) % 360
    slope = tin.rasterize(res, band="slope", slope_method="horn", **kw)
    aspect = tin.rasterize(res, band="aspect", slope_method="horn", **kw)
    np.testing.assert_array_equal(slope.valid, ~np.isnan(ref_slope))
    np.testing.assert_allclose(slope.data[slope.valid], ref_slope[slope.valid], rtol=1e-12)
    np.testing.assert_allclose(aspect.data[aspect.valid], ref_aspect[aspect.valid], rtol=1e-10)
    # The facet slope is a different (non-smoothed) estimate but close on average.
    facet = tin.rasterize(res, band="slope", **kw)
    both = facet.valid & slope.valid
    assert abs(np.median(facet.data[both] - slope.data[both])) < 1.0


def run_gdaldem(mode, src, dst, *args):
    subprocess.run([GDALDEM, mode, str(src), str(dst), "-q", *args], check=True)
    import rasterio

    with rasterio.open(dst) as ds:
        return ds.read(1), ds.nodata


@needs_gdaldem
def test_horn_slope_aspect_hillshade_match_gdaldem(tmp_path):
    """``gdaldem slope|aspect|hillshade elevation.tif out.tif`` (Horn, no -compute_edges)."""
    tin = rough_surface()
    kw = dict(bounds=(UTM[0], UTM[1], UTM[0] + 100, UTM[1] + 100), max_edge=4.0)
    elev = tin.rasterize(1.0, **kw)
    src = elev.to_geotiff(tmp_path / "elevation.tif", dtype="float64")

    gd_slope, gd_nodata = run_gdaldem("slope", src, tmp_path / "slope.tif")
    slope = tin.rasterize(1.0, band="slope", slope_method="horn", **kw)
    np.testing.assert_array_equal(slope.valid, gd_slope != gd_nodata)
    assert slope.valid.sum() > 6500
    assert np.abs(slope.data[slope.valid] - gd_slope[slope.valid]).max() < 0.01

    gd_aspect, gd_nodata = run_gdaldem("aspect", src, tmp_path / "aspect.tif")
    aspect = tin.rasterize(1.0, band="aspect", slope_method="horn", **kw)
    np.testing.assert_array_equal(aspect.valid, gd_aspect != gd_nodata)
    # gdaldem reads elevations as float32 and sums the 3x3 window in float32, an error of a
    # few float32 ulps of 4 * z (~1e-4 here) in each Horn sum; that moves the aspect of gentle
    # cells (by up to ~0.05 degrees here). Cells steeper than 2 degrees must agree within
    # 0.01 degrees, and every cell within that float32 error bound.
    steep = aspect.valid & (slope.data > 2.0)
    assert steep.sum() > 0.8 * aspect.valid.sum()
    assert circular(aspect.data[steep] - gd_aspect[steep]).max() < 0.01
    zmax = np.nanmax(np.abs(elev.data))
    grad_err = 2 * 4 * float(np.spacing(np.float32(4 * zmax))) / 8  # two sums, each <= 4 ulps
    steepness = np.tan(np.radians(slope.data[aspect.valid]))
    bound = np.degrees(np.arcsin(np.minimum(1.0, np.sqrt(2) * grad_err / steepness)))
    assert (circular(aspect.data[aspect.valid] - gd_aspect[aspect.valid]) <= bound + 1e-3).all()

    for az, alt in ((315, 45), (120, 30)):
        gd_shade, gd_nodata = run_gdaldem(
            "hillshade", src, tmp_path / f"shade{az}.tif", "-az", str(az), "-alt", str(alt)
        )
        shade = tin.rasterize(
            1.0, band="hillshade", slope_method="horn", azimuth=az, altitude=alt, **kw
        )
        assert gd_nodata == 0
        np.testing.assert_array_equal(shade.valid, gd_shade != 0)
        # Ours is the unrounded value; gdaldem rounds to Byte after float32 window sums and an
        # approximate inverse square root, so a value near k + 0.5 may round either way.
        diff = shade.data[shade.valid] - gd_shade[shade.valid]
        assert np.abs(diff).max() <= 0.5 + 0.01
        assert (np.rint(shade.data[shade.valid]) == gd_shade[shade.valid]).mean() > 0.99


def circular(d):
    d = np.abs(d) % 360
    return np.minimum(d, 360 - d)


# ---------------------------------------------------------------- GeoTIFF
@pytest.mark.parametrize("dtype, nodata", [("float32", np.nan), ("float64", -9999.0)])
def test_geotiff_round_trip(tmp_path, dtype, nodata):
    import rasterio
    from rasterio.enums import Compression

    tin = rough_surface(n=800, size=600.0)  # > 256 cells wide: several tiles
    r = tin.rasterize(1.0, bounds=(UTM[0], UTM[1], UTM[0] + 600, UTM[1] + 300), nodata=nodata)
    path = r.to_geotiff(tmp_path / "dem.tif", dtype=dtype)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dem.tif"]  # no temp file left
    with rasterio.open(path) as ds:
        assert ds.transform == r.transform
        assert ds.crs == r.crs and ds.crs.to_epsg() == 32610
        assert ds.dtypes == (dtype,)
        assert np.isnan(ds.nodata) if np.isnan(nodata) else ds.nodata == nodata
        assert ds.compression == Compression.deflate
        assert ds.profile["tiled"] and ds.block_shapes == [(256, 256)]
        assert ds.descriptions == ("elevation",)
        data = ds.read(1)
        mask = ds.read_masks(1) > 0
    np.testing.assert_array_equal(mask, r.valid)
    np.testing.assert_allclose(data[mask], r.data[r.valid].astype(dtype), rtol=0)


def test_geotiff_integer_output_and_errors(tmp_path):
    import rasterio

    tin = rough_surface(n=500)
    shade = tin.rasterize(2.0, band="hillshade")
    with pytest.raises(ValueError, match="nodata is NaN, which uint8 cannot hold"):
        shade.to_geotiff(tmp_path / "shade.tif", dtype="uint8")
    path = shade.to_geotiff(tmp_path / "shade.tif", dtype="uint8", nodata=0)
    with rasterio.open(path) as ds:
        data = ds.read(1)
        assert ds.nodata == 0 and ds.dtypes == ("uint8",)
    np.testing.assert_array_equal(data[shade.valid], np.rint(shade.data[shade.valid]))
    assert (data[~shade.valid] == 0).all()
    elev = tin.rasterize(2.0)
    with pytest.raises(ValueError, match="outside the range of uint8"):
        elev.to_geotiff(tmp_path / "elev.tif", dtype="uint8", nodata=0)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        elev.to_geotiff(tmp_path / "missing" / "elev.tif")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shade.tif"]


def test_geotiff_failure_leaves_no_partial_file(tmp_path, monkeypatch):
    import rasterio.io

    tin = rough_surface(n=300)
    r = tin.rasterize(2.0)
    target = tmp_path / "dem.tif"
    target.write_bytes(b"previous")

    def broken_write(self, *args, **kwargs):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(rasterio.io.DatasetWriter, "write", broken_write)
    with pytest.raises(OSError, match="simulated"):
        r.to_geotiff(target)
    assert target.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dem.tif"]


def test_raster_validates_its_inputs():
    from affine import Affine

    with pytest.raises(ValueError, match="must be 2-D"):
        Raster(np.zeros(3), Affine(1, 0, 0, 0, -1, 0))
    with pytest.raises(ValueError, match="north-up"):
        Raster(np.zeros((2, 2)), Affine(1, 0, 0, 0, 1, 0))
    with pytest.raises(TypeError, match="affine.Affine"):
        Raster(np.zeros((2, 2)), (1, 0, 0, 0, -1, 0))


# ---------------------------------------------------------------- kernel internals
def test_orientation_predicate_is_exact_near_degenerate_input():
    """Points a few ulps off a line through large coordinates: float arithmetic gets the
    sign wrong, the filtered predicate with its exact fallback must not."""
    from fractions import Fraction

    from tin.mesh.scan import orient2d

    rng = np.random.default_rng(9)
    wrong_naive = 0
    for _ in range(400):
        a = np.array([0.5, 0.5]) + rng.integers(0, 4, 2) * 1e-3
        b = a + np.array([12.0, 12.0]) * rng.uniform(0.5, 2.0)
        t = rng.uniform(-1, 2)
        c = a + t * (b - a)
        c = c + rng.integers(-3, 4, 2) * np.spacing(c)
        exact = (Fraction(a[0]) - Fraction(c[0])) * (Fraction(b[1]) - Fraction(c[1])) - (
            Fraction(a[1]) - Fraction(c[1])
        ) * (Fraction(b[0]) - Fraction(c[0]))
        got = orient2d(a[0], a[1], b[0], b[1], c[0], c[1])
        assert np.sign(got) == (exact > 0) - (exact < 0)
        naive = (a[0] - c[0]) * (b[1] - c[1]) - (a[1] - c[1]) * (b[0] - c[0])
        wrong_naive += np.sign(naive) != (exact > 0) - (exact < 0)
    assert wrong_naive > 20  # the cases really are hard


def test_parallel_row_bands_give_identical_results():
    from tin.mesh import scan as _rasterize

    tin = rough_surface(n=2000)
    out = []
    for bands in (1, 3, 7):
        owner = np.full((97, 103), -1, dtype=np.int32)
        elev = np.full((97, 103), np.nan)
        _rasterize.scan_triangles(
            tin.mesh.local_x,
            tin.mesh.local_y,
            tin.mesh.local_z,
            tin.triangles,
            tin.neighbors,
            np.ones(tin.n_triangles, bool),
            -1.0,
            98.0,
            1.0,
            1.0,
            owner,
            elev,
            bands,
        )
        out.append((owner, elev))
    for owner, elev in out[1:]:
        np.testing.assert_array_equal(owner, out[0][0])
        np.testing.assert_array_equal(elev, out[0][1])
    assert (out[0][0] >= 0).mean() > 0.8

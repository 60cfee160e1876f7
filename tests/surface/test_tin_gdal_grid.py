"""Elevation raster of real LiDAR ground points against ``gdal_grid -a linear``.

The points are the 26,107 ground points (class 2) of ``data_samples/autzen_trim.laz``,
read with laspy directly so that tin's own reader is not part of the comparison.

gdal_grid triangulates with Qhull, which loses precision on raw projected coordinates, so
it is run on coordinates shifted to a local origin (the workaround); tin runs on the raw
coordinates. The exact command, with the shifted grid edges matching tin's bounds::

    gdal_grid -q -a linear:radius=0:nodata=-9999 -zfield z -ot Float64 -of GTiff \\
        -txe 0 1180 -tye 35 600 -outsize 472 226 points.vrt gdal.tif

``points.vrt`` is an OGR VRT over a CSV of ``x - 636000, y - 848900, z`` (written with 17
significant digits). GDAL 3.6 samples cell centres at ``xmin + (j + 0.5) * dx`` and
``ymax - (i + 0.5) * dy`` and writes a north-up GeoTIFF, the same grid as
``TIN.rasterize(2.5, bounds=(636000, 848935, 637180, 849500))``.
"""

import shutil
import subprocess

import laspy
import numpy as np
import pytest

from tin.surface import TIN

GDAL_GRID = shutil.which("gdal_grid")
ORIGIN = (636000.0, 848900.0)
BOUNDS = (636000.0, 848935.0, 637180.0, 849500.0)  # feet, EPSG:2994
RES = 2.5

VRT = """<OGRVRTDataSource>
  <OGRVRTLayer name="points">
    <SrcDataSource>{csv}</SrcDataSource>
    <GeometryType>wkbPoint25D</GeometryType>
    <GeometryField encoding="PointFromColumns" x="x" y="y" z="z"/>
  </OGRVRTLayer>
</OGRVRTDataSource>
"""


@pytest.fixture(scope="module")
def ground(sample_laz):
    """The sample's ground points as an (n, 3) array of x, y, z in feet."""
    las = laspy.read(sample_laz)
    keep = np.asarray(las.classification) == 2
    xyz = np.column_stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)])[keep]
    assert xyz.shape == (26107, 3)
    return xyz


def run_gdal_grid(xyz, folder):
    csv = folder / "points.csv"
    local = xyz - (ORIGIN[0], ORIGIN[1], 0.0)  # exact: integer origin, 0.01 ft data
    with open(csv, "w") as f:
        f.write("x,y,z\n")
        np.savetxt(f, local, fmt="%.17g", delimiter=",")
    vrt = folder / "points.vrt"
    vrt.write_text(VRT.format(csv=csv))
    left, bottom, right, top = BOUNDS
    ncols, nrows = round((right - left) / RES), round((top - bottom) / RES)
    out = folder / "gdal.tif"
    subprocess.run(
        [
            GDAL_GRID,
            "-q",
            "-a",
            "linear:radius=0:nodata=-9999",
            "-zfield",
            "z",
            "-ot",
            "Float64",
            "-of",
            "GTiff",
            "-txe",
            repr(left - ORIGIN[0]),
            repr(right - ORIGIN[0]),
            "-tye",
            repr(bottom - ORIGIN[1]),
            repr(top - ORIGIN[1]),
            "-outsize",
            str(ncols),
            str(nrows),
            str(vrt),
            str(out),
        ],
        check=True,
    )
    import rasterio

    with rasterio.open(out) as ds:
        return ds.read(1), ds.transform, ds.nodata


@pytest.mark.skipif(GDAL_GRID is None, reason="gdal_grid (Debian gdal-bin) not installed")
def test_autzen_ground_elevation_matches_gdal_grid_on_local_coordinates(ground, tmp_path):
    tin = TIN.from_points(ground, crs="EPSG:2994")
    assert tin.duplicates_merged == 0 and tin.n_vertices == 26107
    dem = tin.rasterize(RES, bounds=BOUNDS)
    ref, ref_transform, ref_nodata = run_gdal_grid(ground, tmp_path)

    assert ref.shape == dem.shape == (226, 472)
    # Same grid: gdal's transform is ours shifted by the origin.
    assert tuple(ref_transform)[:6] == (
        RES,
        0.0,
        BOUNDS[0] - ORIGIN[0],
        0.0,
        -RES,
        BOUNDS[3] - ORIGIN[1],
    )
    ref_valid = ref != ref_nodata
    np.testing.assert_array_equal(dem.valid, ref_valid)
    assert dem.valid.mean() > 0.8  # the hull of the ground points covers most of the grid
    diff = np.abs(dem.data[dem.valid] - ref[ref_valid])
    assert diff.max() < 1e-6, f"max |tin - gdal_grid| = {diff.max():.3g} ft"

"""The public face: one exception root, one CRS type, no deprecated aliases."""

import pickle

import numpy as np
import pyproj
import pytest

import tin
from tin.errors import Problem

PLANE = np.array(
    [[x, y, 3.0 * x + y] for x in (0.0, 1.0, 2.0, 3.0) for y in (0.0, 1.0, 2.0)],
    dtype=np.float64,
)


# ---------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "exc, builtin",
    [
        (tin.DegenerateInputError("x"), ValueError),
        (tin.ReadError("a.laz", "truncated"), OSError),
        (tin.ConfigError([Problem("p.toml", None, "resolution", "must be > 0")]), ValueError),
        (tin.PipelineError("triangulate", "no points"), RuntimeError),
    ],
)
def test_every_error_derives_from_tin_error_and_its_builtin(exc, builtin):
    assert isinstance(exc, tin.TinError)
    assert isinstance(exc, builtin)
    again = pickle.loads(pickle.dumps(exc))  # process pools send errors between processes
    assert type(again) is type(exc) and str(again) == str(exc)


def test_read_error_message_names_file_and_problem():
    exc = tin.ReadError("tile.laz", "truncated after 10 points")
    assert str(exc) == "tile.laz: truncated after 10 points"
    assert exc.path == "tile.laz" and exc.problem == "truncated after 10 points"


def test_errors_raised_by_the_api_are_tin_errors(tmp_path):
    with pytest.raises(tin.TinError, match="collinear"):
        tin.triangulate([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])
    with pytest.raises(tin.TinError, match="no such file"):
        tin.read(tmp_path / "missing.laz")
    with pytest.raises(tin.TinError):
        tin.load_pipeline(tmp_path / "missing.toml")


def test_tin_warning_is_a_user_warning():
    assert issubclass(tin.TinWarning, UserWarning)


# ---------------------------------------------------------------- crs
def test_one_crs_type_on_point_cloud_tin_and_raster():
    cloud = tin.from_array(PLANE, crs="EPSG:32633")
    surface = tin.TIN.from_points(cloud.xyz, crs=cloud.crs)
    raster = surface.rasterize(0.5)
    for crs in (cloud.crs, surface.crs, raster.crs):
        assert isinstance(crs, pyproj.CRS)
        assert crs.to_epsg() == 32633


def test_as_crs_accepts_user_input_and_rasterio_crs():
    from rasterio.crs import CRS as RasterioCRS

    from tin.crs import to_rasterio

    for given in ("EPSG:2994", 2994, pyproj.CRS(2994), RasterioCRS.from_epsg(2994)):
        crs = tin.as_crs(given)
        assert isinstance(crs, pyproj.CRS) and crs.to_epsg() == 2994
    assert tin.as_crs(None) is None
    assert to_rasterio("EPSG:2994") == RasterioCRS.from_epsg(2994)
    with pytest.raises(ValueError, match="'nonsense' is not a coordinate reference system"):
        tin.as_crs("nonsense")


def test_geotiff_written_from_a_pyproj_crs_reads_back_with_it(tmp_path):
    import rasterio

    raster = tin.TIN.from_points(PLANE, crs="EPSG:32633").rasterize(0.5)
    path = raster.to_geotiff(tmp_path / "dem.tif")
    with rasterio.open(path) as src:
        assert src.crs.to_epsg() == 32633


# ---------------------------------------------------------------- removed names
def test_the_old_names_are_gone():
    """The project was never released: the renamed spellings are removed, not kept as
    deprecated aliases."""
    rows = np.vstack([PLANE, [[0.0, 0.0, -5.0]]])
    with pytest.raises(TypeError, match="duplicates"):
        tin.TIN.from_points(rows, duplicates="lowest")
    assert tin.TIN.from_points(rows, duplicate_policy="lowest").vertices[:, 2].min() == -5.0
    assert not hasattr(tin, "Bounds")
    assert not hasattr(tin.TIN.from_points(PLANE).rasterize(1.0), "cell_centres")


def test_version_is_defined_once():
    from importlib.metadata import version

    assert tin.__version__ == version("tin")

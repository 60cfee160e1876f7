"""Natural-neighbour (Sibson) interpolation: planes, vertices, the hull, startinpy."""

from __future__ import annotations

import numpy as np
import pytest

import tin
from tin.interpolate.natural import interpolate_natural


def _plane(xy, origin=(0.0, 0.0)):
    return 0.3 * (xy[:, 0] - origin[0]) - 0.2 * (xy[:, 1] - origin[1]) + 7.0


@pytest.mark.parametrize("origin", [(0.0, 0.0), (500_000.0, 4_000_000.0)])
def test_reproduces_planes(origin):
    rng = np.random.default_rng(0)
    xy = rng.random((3000, 2)) * 100 + origin
    surface = tin.TIN.from_points(np.column_stack([xy, _plane(xy, origin)]))
    q = rng.random((3000, 2)) * 100 + origin
    value = interpolate_natural(surface.mesh, q[:, 0], q[:, 1])
    inside = surface.locate(q[:, 0], q[:, 1]) >= 0
    assert np.isnan(value[~inside]).all()
    assert np.abs(value[inside] - _plane(q[inside], origin)).max() <= 1e-9


def test_cocircular_grid_and_vertices():
    g = np.mgrid[0:20, 0:15].reshape(2, -1).T.astype(np.float64)
    surface = tin.TIN.from_points(np.column_stack([g, _plane(g)]))
    rng = np.random.default_rng(1)
    q = np.concatenate([rng.random((2000, 2)) * [19, 14], g + 0.5, g[:50]])  # centres: cocircular
    q = q[(q[:, 0] <= 19) & (q[:, 1] <= 14)]
    value = interpolate_natural(surface.mesh, q[:, 0], q[:, 1])
    assert np.abs(value - _plane(q)).max() <= 1e-9  # hull boundary points included
    vertex = interpolate_natural(surface.mesh, g[:, 0], g[:, 1])
    assert (vertex == _plane(g)).all()


def test_equals_startinpy_nni():
    startinpy = pytest.importorskip("startinpy")
    rng = np.random.default_rng(2)
    xy = rng.random((3000, 2)) * 100  # startinpy computes on raw coordinates: keep them small
    z = 5 * np.sin(xy[:, 0] / 10) + 3 * np.cos(xy[:, 1] / 7)
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    dt = startinpy.DT()
    dt.insert(np.column_stack([xy, z]))
    q = rng.random((3000, 2)) * 80 + 10
    ours = interpolate_natural(surface.mesh, q[:, 0], q[:, 1])
    theirs = np.asarray(dt.interpolate({"method": "NNI"}, q))
    assert np.abs(ours - theirs).max() <= 1e-9
    linear = surface.interpolate(q[:, 0], q[:, 1])
    assert np.abs(ours - linear).max() > 1e-3  # not the linear value


def test_outside_and_strict():
    surface = tin.TIN.from_points(np.random.default_rng(3).random((100, 3)))
    assert np.isnan(interpolate_natural(surface.mesh, [5.0], [5.0])).all()
    with pytest.raises(ValueError, match="outside"):
        interpolate_natural(surface.mesh, [5.0], [5.0], strict=True)
    with pytest.raises(ValueError, match="same shape"):
        interpolate_natural(surface.mesh, [0.5, 0.5], [0.5])
    assert interpolate_natural(surface.mesh, np.full((2, 3), 0.5), np.full((2, 3), 0.5)).shape == (
        2,
        3,
    )


# ---------------------------------------------------------------- Laplace, coordinates, rasters
from tin.interpolate.natural import natural_coordinates  # noqa: E402


def _terrain(n, seed, scale=100.0):
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * scale
    z = 5 * np.sin(xy[:, 0] / 10) + 3 * np.cos(xy[:, 1] / 7)
    return rng, xy, z


@pytest.mark.parametrize("origin", [(0.0, 0.0), (500_000.0, 4_000_000.0)])
@pytest.mark.parametrize("method", ["natural", "laplace"])
def test_methods_reproduce_planes(origin, method):
    rng = np.random.default_rng(4)
    xy = rng.random((2000, 2)) * 100 + origin
    surface = tin.TIN.from_points(np.column_stack([xy, _plane(xy, origin)]))
    q = rng.random((2000, 2)) * 100 + origin
    value = surface.interpolate(q[:, 0], q[:, 1], method=method)
    inside = surface.locate(q[:, 0], q[:, 1]) >= 0
    assert np.isnan(value[~inside]).all()
    assert np.abs(value[inside] - _plane(q[inside], origin)).max() <= 1e-9


def test_laplace_on_cocircular_grid():
    g = np.mgrid[0:20, 0:15].reshape(2, -1).T.astype(np.float64)
    surface = tin.TIN.from_points(np.column_stack([g, _plane(g)]))
    rng = np.random.default_rng(5)
    q = np.concatenate([rng.random((1000, 2)) * [19, 14], g + 0.5, g[:40] + [0.5, 0.0]])
    q = q[(q[:, 0] <= 19) & (q[:, 1] <= 14)]
    value = surface.interpolate(q[:, 0], q[:, 1], method="laplace")
    assert np.abs(value - _plane(q)).max() <= 1e-9
    assert (surface.interpolate(g[:, 0], g[:, 1], method="laplace") == _plane(g)).all()


def test_equals_startinpy_laplace():
    startinpy = pytest.importorskip("startinpy")
    rng, xy, z = _terrain(3000, 6)
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    dt = startinpy.DT()
    dt.insert(np.column_stack([xy, z]))
    q = rng.random((3000, 2)) * 80 + 10
    ours = surface.interpolate(q[:, 0], q[:, 1], method="laplace")
    theirs = np.asarray(dt.interpolate({"method": "Laplace"}, q))
    assert np.abs(ours - theirs).max() <= 1e-9
    sibson = surface.interpolate(q[:, 0], q[:, 1], method="natural")
    assert np.abs(ours - sibson).max() > 1e-3  # a different interpolant


@pytest.mark.parametrize("method", ["natural", "laplace"])
@pytest.mark.parametrize("kind", ["random", "cocircular"])
def test_coordinates_are_convex_and_linear(method, kind):
    if kind == "random":
        rng, xy, z = _terrain(500, 7, scale=10.0)
        xy = xy + (600_000.0, 5_000_000.0)
        q = rng.random((300, 2)) * 8 + 1 + (600_000.0, 5_000_000.0)
    else:
        xy = np.mgrid[0:12, 0:12].reshape(2, -1).T.astype(np.float64)
        z = np.zeros(len(xy))
        q = np.concatenate([xy + 0.5, xy + [0.5, 0.0], xy + 0.25])
        q = q[(q < 11).all(axis=1) & (q[:, 1] > 0)]  # inside, off the hull boundary
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    for px, py in q:
        ids, coords = natural_coordinates(surface.mesh, px, py, method=method)
        assert (coords >= 0).all()
        assert abs(coords.sum() - 1.0) <= 1e-12
        v = surface.vertices[ids, :2]
        centred = coords @ (v - v.mean(axis=0)) + v.mean(axis=0)
        assert np.abs(centred - [px, py]).max() <= 1e-9 * max(1.0, np.abs(v).max() / 1e6)
        assert len(ids) >= 3 or np.allclose(v[0], [px, py])


def test_coordinates_errors():
    xy = np.mgrid[0:5, 0:5].reshape(2, -1).T.astype(np.float64)
    surface = tin.TIN.from_points(np.column_stack([xy, np.zeros(len(xy))]))
    ids, coords = natural_coordinates(surface.mesh, 2.0, 3.0)
    assert coords.tolist() == [1.0] and np.array_equal(surface.vertices[ids[0], :2], [2, 3])
    with pytest.raises(ValueError, match="hull boundary"):
        natural_coordinates(surface.mesh, 0.0, 2.5)
    with pytest.raises(ValueError, match="outside"):
        natural_coordinates(surface.mesh, 9.0, 9.0)
    with pytest.raises(ValueError, match="method"):
        natural_coordinates(surface.mesh, 2.5, 2.5, method="kriging")


@pytest.mark.parametrize("method", ["natural", "laplace", "nearest"])
def test_rasterize_method_equals_interpolate_at_centres(method):
    _, xy, z = _terrain(4000, 8)
    xy = xy + (400_000.0, 6_000_000.0)
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    raster = surface.rasterize(0.7, method=method, max_edge=6.0)
    rows, cols = np.nonzero(raster.valid)
    cx = raster.transform.c + (cols + 0.5) * 0.7
    cy = raster.transform.f - (rows + 0.5) * 0.7
    # the centres in CRS units differ from the scan's local ones by rounding only
    at_centres = surface.interpolate(cx, cy, method=method)
    assert np.abs(raster.data[rows, cols] - at_centres).max() <= 1e-9
    linear = surface.rasterize(0.7, max_edge=6.0)
    assert np.array_equal(raster.valid, linear.valid)  # the same cells: hull and max_edge
    assert np.abs(raster.data[raster.valid] - linear.data[raster.valid]).max() > 1e-3


def test_write_raster_natural_equals_rasterize(tmp_path, monkeypatch):
    import rasterio

    import tin.surface.model as model

    monkeypatch.setattr(model, "BLOCK_BYTES", 4096)  # many blocks of rows
    _, xy, z = _terrain(3000, 9)
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    path = surface.write_raster(tmp_path / "n.tif", 0.5, method="natural", dtype="float64")
    with rasterio.open(path) as src:
        written = src.read(1)
    expected = surface.rasterize(0.5, method="natural").data
    assert np.array_equal(np.isnan(written), np.isnan(expected))
    assert np.array_equal(written[~np.isnan(written)], expected[~np.isnan(expected)])
    horn = surface.rasterize(0.5, method="natural", band="slope", slope_method="horn")
    path = surface.write_raster(
        tmp_path / "s.tif",
        0.5,
        method="natural",
        band="slope",
        slope_method="horn",
        dtype="float64",
    )
    with rasterio.open(path) as src:
        assert np.array_equal(src.read(1), horn.data, equal_nan=True)


def test_method_is_checked():
    surface = tin.TIN.from_points(np.random.default_rng(3).random((50, 3)))
    with pytest.raises(ValueError, match="method"):
        surface.rasterize(0.1, method="spline")
    with pytest.raises(ValueError, match="method"):
        surface.interpolate([0.5], [0.5], method="spline")


def test_tin_dem_method_natural(tmp_path, capsys):
    import rasterio

    from tin.cli import main

    _, xy, z = _terrain(2000, 10)
    csv = tmp_path / "pts.csv"
    np.savetxt(csv, np.column_stack([xy, z]), delimiter=",", header="x,y,z", comments="")
    out = tmp_path / "nat.tif"
    args = ["dem", str(csv), str(out), "-r", "1", "--method", "natural", "--max-edge", "none"]
    code = main([*args, "--quiet"])
    assert code == 0, capsys.readouterr().err
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    expected = surface.rasterize(1.0, method="natural")
    with rasterio.open(out) as src:
        written = src.read(1)
        assert src.transform == expected.transform
    same = expected.data.astype(np.float32)
    assert np.array_equal(written, same, equal_nan=True)
    assert main(["dem", str(csv), str(out), "-r", "1", "--method", "sibson"]) == 2
    assert "natural" in capsys.readouterr().err  # the choices are listed


def test_tiled_run_refuses_idw_and_nearest(tmp_path):
    from tin.errors import ConfigError
    from tin.pipeline import pipeline_from_dict

    (tmp_path / "a.laz").write_bytes(b"")
    stages = [
        {"type": "read.las", "path": "a.laz"},
        {"type": "triangulate"},
        {"type": "write.raster", "path": "d.tif", "resolution": 1.0, "method": "idw"},
    ]
    with pytest.raises(ConfigError, match="method = 'idw' is not available in a tiled"):
        pipeline_from_dict({"pipeline": {"tile_size": 100.0}, "stages": stages}, base_dir=tmp_path)
    stages[2]["method"] = "natural"
    assert pipeline_from_dict({"pipeline": {"tile_size": 100.0}, "stages": stages},
                              base_dir=tmp_path).tiled  # fmt: skip


@pytest.mark.parametrize(("ours", "theirs"), [("natural", "NNI"), ("laplace", "Laplace")])
def test_equals_startinpy_on_the_terrain_sample(ours, theirs):
    """The bundled LiDAR ground sample (Autzen, 9,395 points, feet): tin on its raw
    coordinates, startinpy (which computes on raw coordinates) on coordinates shifted
    to the sample's corner; the queries are a 2 ft grid over its middle."""
    startinpy = pytest.importorskip("startinpy")
    from pathlib import Path

    xyz = np.loadtxt(Path(__file__).parents[2] / "data_samples/autzen_ground.csv",
                     delimiter=",", skiprows=1)  # fmt: skip
    corner = np.floor(xyz[:, :2].min(axis=0))
    surface = tin.TIN.from_points(xyz)
    dt = startinpy.DT()
    dt.insert(np.column_stack([xyz[:, :2] - corner, xyz[:, 2]]))
    lo, hi = xyz[:, :2].min(axis=0), xyz[:, :2].max(axis=0)
    mid = (lo + hi) / 2
    gx, gy = np.meshgrid(np.arange(-60, 60, 2.0) + mid[0], np.arange(-60, 60, 2.0) + mid[1])
    q = np.column_stack([gx.ravel(), gy.ravel()])
    mine = surface.interpolate(q[:, 0], q[:, 1], method=ours)
    ref = np.asarray(dt.interpolate({"method": theirs}, q - corner))
    assert np.isfinite(mine).all()
    assert np.abs(mine - ref).max() <= 1e-9


@pytest.mark.parametrize("method", ["natural", "laplace"])
def test_cavities_longer_than_the_scratch_lists(method):
    """Points on a circle: a query inside has 40 to 300 natural neighbours and a cavity
    of as many triangles, more than the first scratch lists hold (32 neighbours, 64
    triangles), so the query runs again with longer ones. On main that second run saw
    the first run's stamps and gave NaN (40 points) or garbage; now it reproduces the
    plane, at points and on raster cells."""
    for n in (40, 100, 300):
        a = np.arange(n) * 2 * np.pi / n
        xy = np.round(np.column_stack([np.cos(a), np.sin(a)]) * 10.0, 6)
        surface = tin.TIN.from_points(np.column_stack([xy, _plane(xy)]))
        q = np.array([[0.01, 0.02], [0.3, -0.2], [-2.0, 1.5]])
        value = surface.interpolate(q[:, 0], q[:, 1], method)
        assert np.abs(value - _plane(q)).max() <= 1e-9, (n, value)
        raster = surface.rasterize(1.0, bounds=(-3.0, -3.0, 3.0, 3.0), method=method)
        cx, cy = np.meshgrid(np.arange(6) - 2.5, 2.5 - np.arange(6))
        expect = _plane(np.column_stack([cx.ravel(), cy.ravel()])).reshape(6, 6)
        assert np.abs(raster.data - expect).max() <= 1e-9, n

"""TIN rasters without interpolation (count, density, min, max, mean) and IDW on a TIN."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio

import tin
from tin.cli import main


def _points(seed=0, n=3000, origin=(500_000.0, 4_000_000.0)):
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 100 + origin
    xy = np.concatenate([xy, xy[:200], np.round(xy[:300], 0)])  # duplicates, edge points
    z = rng.normal(50, 5, len(xy))
    return xy, z


def _reference(xy, z, raster, band):
    rows, cols = raster.shape
    left, top = raster.transform.c, raster.transform.f
    res = raster.transform.a
    xe = left + res * np.arange(cols + 1)
    ye = top - res * np.arange(rows + 1)
    count, _, _ = np.histogram2d(xy[:, 0], -xy[:, 1], bins=[xe, -ye])
    count = count.T
    if band == "count":
        return count
    if band == "density":
        return count / res**2
    c = np.clip(np.searchsorted(xe, xy[:, 0], side="right") - 1, 0, cols - 1)
    r = np.clip(np.searchsorted(-ye, -xy[:, 1], side="right") - 1, 0, rows - 1)
    inside = (xy[:, 0] >= xe[0]) & (xy[:, 0] <= xe[-1]) & (xy[:, 1] <= ye[0]) & (xy[:, 1] >= ye[-1])
    out = np.full((rows, cols), np.inf if band == "min" else -np.inf)
    (np.minimum if band == "min" else np.maximum).at(out, (r[inside], c[inside]), z[inside])
    out[count == 0] = np.nan
    return out


@pytest.mark.parametrize("band", ["count", "density", "min", "max"])
def test_point_bands_equal_numpy(band):
    xy, z = _points()
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    raster = surface.rasterize(7.0, band=band)
    expected = _reference(xy, z, raster, band)
    assert np.array_equal(raster.data, expected, equal_nan=True)
    if band == "count":
        assert raster.data.sum() == len(xy)  # every input row, duplicates included


def test_mean_band_and_window_writer(tmp_path, monkeypatch):
    import tin.surface.model as model

    xy, z = _points(1)
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    mean = surface.rasterize(5.0, band="mean")
    total = surface.rasterize(5.0, band="count").data
    assert np.nanmax(np.abs(mean.data * total - _sum(xy, z, mean))) <= 1e-9
    monkeypatch.setattr(model, "BLOCK_BYTES", 2048)  # many blocks of rows
    for band in ("count", "mean"):
        path = surface.write_raster(tmp_path / f"{band}.tif", 5.0, band=band, dtype="float64")
        with rasterio.open(path) as src:
            written = src.read(1)
        assert np.array_equal(written, surface.rasterize(5.0, band=band).data, equal_nan=True)


def _sum(xy, z, raster):
    rows, cols = raster.shape
    res = raster.transform.a
    xe = raster.transform.c + res * np.arange(cols + 1)
    ye = raster.transform.f - res * np.arange(rows + 1)
    s, _, _ = np.histogram2d(xy[:, 0], -xy[:, 1], bins=[xe, -ye], weights=z)
    return s.T


def test_point_bands_need_no_projected_crs():
    xy, z = _points(2, origin=(10.0, 45.0))
    surface = tin.TIN.from_points(np.column_stack([xy * 0.001 + (10, 45), z]), crs="EPSG:4326")
    assert surface.rasterize(0.01, band="count").data.sum() == len(xy)


def test_idw_equals_numpy_formula():
    rng = np.random.default_rng(3)
    xy = rng.random((400, 2)) * 50 + (300_000.0, 5_000_000.0)
    z = rng.normal(size=400)
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    q = rng.random((300, 2)) * 40 + 5 + (300_000.0, 5_000_000.0)
    for k, radius, power in [(12, None, 2.0), (5, 8.0, 1.5), (None, 6.0, 3.0)]:
        ours = surface.interpolate(
            q[:, 0], q[:, 1], "idw", idw_power=power, idw_radius=radius, idw_k=k
        )
        d = np.hypot(*(q[:, None, :] - surface.vertices[None, :, :2]).transpose(2, 0, 1))
        order = np.argsort(d, axis=1, kind="stable")
        expected = np.empty(len(q))
        for i in range(len(q)):
            pick = order[i] if k is None else order[i, :k]
            if radius is not None:
                pick = pick[d[i, pick] <= radius]
            w = 1.0 / d[i, pick] ** power
            expected[i] = (
                np.nan if pick.size == 0 else (w * surface.vertices[pick, 2]).sum() / w.sum()
            )
        assert np.allclose(ours, expected, rtol=1e-12, atol=1e-12, equal_nan=True)
    assert np.isnan(surface.interpolate([0.0], [0.0], "idw")).all()  # outside the hull
    with pytest.raises(ValueError, match="k must be"):
        surface.interpolate(q[:, 0], q[:, 1], "idw", idw_k=0)


def test_rasterize_idw_equals_interpolate():
    xy, z = _points(4, n=2000)
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    raster = surface.rasterize(2.0, method="idw", idw_k=6, idw_power=1.0, max_edge=20.0)
    rows, cols = np.nonzero(raster.valid)
    cx = raster.transform.c + (cols + 0.5) * 2.0
    cy = raster.transform.f - (rows + 0.5) * 2.0
    expected = surface.interpolate(cx, cy, "idw", idw_k=6, idw_power=1.0)
    assert np.array_equal(raster.data[rows, cols], expected)
    assert np.array_equal(raster.valid, surface.rasterize(2.0, max_edge=20.0).valid)


def test_tin_dem_band_count_and_idw(tmp_path, capsys):
    xy, z = _points(5, n=1000)
    csv = tmp_path / "pts.csv"
    np.savetxt(csv, np.column_stack([xy, z]), delimiter=",", header="x,y,z", comments="")
    out = tmp_path / "count.tif"
    assert main(["dem", str(csv), str(out), "-r", "10", "--band", "count", "--quiet"]) == 0
    with rasterio.open(out) as src:
        assert src.read(1).sum() == len(xy)
    out = tmp_path / "idw.tif"
    args = ["dem", str(csv), str(out), "-r", "5", "--method", "idw", "--idw-k", "4"]
    assert main([*args, "--idw-power", "1", "--max-edge", "none", "--quiet"]) == 0
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    expected = surface.rasterize(5.0, method="idw", idw_k=4, idw_power=1.0)
    with rasterio.open(out) as src:
        assert np.array_equal(src.read(1), expected.data.astype(np.float32), equal_nan=True)
    capsys.readouterr()


def test_pipeline_idw_options_are_checked(tmp_path):
    from tin.errors import ConfigError
    from tin.pipeline import pipeline_from_dict

    (tmp_path / "p.csv").write_text("x,y,z\n0,0,0\n1,0,0\n0,1,1\n")
    stages = [
        {"type": "read.text", "path": "p.csv"},
        {"type": "triangulate"},
        {"type": "write.raster", "path": "d.tif", "resolution": 0.1, "method": "idw",
         "idw_k": 0, "idw_radius": "far"},
    ]  # fmt: skip
    with pytest.raises(ConfigError) as excinfo:
        pipeline_from_dict({"stages": stages}, base_dir=tmp_path)
    text = str(excinfo.value)
    assert "idw_k" in text and "at least 1" in text and "idw_radius" in text
    stages[2].update(idw_k="none", idw_radius=2.0)
    pipe = pipeline_from_dict({"stages": stages}, base_dir=tmp_path)
    assert pipe.stages[2].options["idw_k"] is None


def test_tiled_pipeline_takes_point_bands(tmp_path):
    from tin.pipeline import pipeline_from_dict

    (tmp_path / "a.laz").write_bytes(b"")
    stages = [
        {"type": "read.las", "path": "a.laz"},
        {"type": "triangulate"},
        {"type": "write.raster", "path": "d.tif", "resolution": 1.0, "band": "density"},
    ]
    pipe = pipeline_from_dict(
        {"pipeline": {"tile_size": 100.0}, "stages": stages}, base_dir=tmp_path
    )
    assert pipe.tiled and pipe.stages[2].options["band"] == "density"


@pytest.mark.parametrize("band", ["count", "mean", "elevation"])
def test_tin_owns_its_points_after_triangulation_insert(band):
    """A TIN built from a Triangulation keeps answering for the rows it was built from:
    inserting 50 more points into the triangulation afterwards changes neither the point
    bands (``count`` used to count the new points, ``mean`` raised "z must have one value
    per point (250), got 200") nor the surface bands."""
    rng = np.random.default_rng(5)
    xy = rng.random((200, 2)) * 100.0
    z = rng.random(200) * 10.0
    tri = tin.triangulate(xy)
    surface = tin.TIN(tri, z)
    before = surface.rasterize(5.0, band=band).data.copy()
    tri.insert(rng.random((50, 2)) * 100.0)
    after = surface.rasterize(5.0, band=band).data
    np.testing.assert_array_equal(after, before)
    if band == "count":
        assert np.nansum(after) == 200

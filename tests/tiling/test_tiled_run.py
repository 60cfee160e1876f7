"""Tiled runs from LAS/LAZ files (tin.tiling.run): the same rasters as one in-memory run.

Each case writes several LAS files with laspy, runs them tiled (small tiles, so there are
many), and compares every cell, bit for bit, with ``TIN.from_points`` of all the files'
points (read with the same filters, in file order) rasterized on the same grid.
"""

from __future__ import annotations

import math

import numpy as np
import pyproj
import pytest
import rasterio
from _lidar import X0, Y0, lidar_files, reference, surface, write_las

from tin import io
from tin.errors import ReadError
from tin.surface import TIN
from tin.surface.bands import RasterSpec
from tin.tiling.run import RasterTarget, TiledRun, run_tiled


def run(paths, tmp_path, resolution, tile_size, bands=("elevation",), method="linear", **kw):
    targets = [
        RasterTarget(tmp_path / f"{b}.tif",
                     RasterSpec(band=b, method=method,
                                slope_method="horn" if method != "linear" else "tin"),
                     dtype="float64")
        for b in bands
    ]  # fmt: skip
    settings = TiledRun(paths, resolution, tile_size=tile_size, executor="serial", **kw)
    result = run_tiled(settings, targets)
    data = []
    for t in targets:
        with rasterio.open(t.path) as src:
            data.append(src.read(1))
    return result, data


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def test_tiled_files_equal_one_run(tmp_path):
    paths = lidar_files(tmp_path, np.random.default_rng(1))
    result, (dem, slope) = run(paths, tmp_path, 1.0, 20.0, bands=("elevation", "slope"))
    assert result.tiles >= 30 and result.inputs == 6
    assert same_bits(dem, reference(paths, 1.0))
    assert same_bits(slope, reference(paths, 1.0, band="slope"))
    assert not result.work_dir.joinpath("store").exists()  # the store is gone


def test_auto_max_edge_comes_from_the_whole_run(tmp_path):
    """max_edge = "auto" is resolved once from every file's points and their hull, so the
    tiled DEM equals the in-memory one with TIN's own "auto" (and differs from none)."""
    from tin.tiling.run import resolved_max_edge

    paths = lidar_files(tmp_path, np.random.default_rng(1))
    _, (dem,) = run(paths, tmp_path, 1.0, 20.0, max_edge="auto")
    assert same_bits(dem, reference(paths, 1.0, max_edge="auto"))
    assert not same_bits(dem, reference(paths, 1.0))
    square_x, square_y = np.array([0.0, 8.0, 8.0, 0.0]), np.array([0.0, 0.0, 8.0, 8.0])
    # 400 points on a 4 x 4 square (scale 2): spacing sqrt(16 / 400) = 0.2, auto 2.0
    assert resolved_max_edge("auto", 400, square_x, square_y, 2.0) == 2.0
    assert resolved_max_edge(None, 400, square_x, square_y, 2.0) is None
    assert resolved_max_edge(3, 400, square_x, square_y, 2.0) == 3.0


def test_dense_cluster_beside_sparse_grows_buffers(tmp_path):
    rng = np.random.default_rng(2)
    sparse = np.column_stack([X0 + 200 * rng.random(150), Y0 + 200 * rng.random(150)])
    dense = np.column_stack([X0 + 20 + 10 * rng.random(4000), Y0 + 20 + 10 * rng.random(4000)])
    xy = np.round(np.concatenate([sparse, dense]), 2)
    xyz = np.column_stack([xy, np.round(surface(xy[:, 0], xy[:, 1]), 2)])
    paths = [write_las(tmp_path / "a.las", xyz[: len(xyz) // 2]),
             write_las(tmp_path / "b.las", xyz[len(xyz) // 2 :])]  # fmt: skip
    result, (dem,) = run(paths, tmp_path, 2.0, 20.0)
    assert result.tiles_grown > 0
    assert same_bits(dem, reference(paths, 2.0))


def test_integer_grid_full_of_cocircular_ties(tmp_path):
    gx, gy = np.meshgrid(np.arange(0, 40.0), np.arange(0, 30.0))
    x, y = X0 + gx.ravel(), Y0 + gy.ravel()
    z = np.round(surface(x, y), 2)
    order = np.random.default_rng(3).permutation(x.size)  # rows in no grid order
    xyz = np.column_stack([x, y, z])[order]
    paths = [
        write_las(tmp_path / f"g{k}.las", part) for k, part in enumerate(np.array_split(xyz, 3))
    ]
    result, (dem, slope) = run(paths, tmp_path, 0.75, 7.5, bands=("elevation", "slope"))
    assert result.tiles >= 20
    assert same_bits(dem, reference(paths, 0.75))
    assert same_bits(slope, reference(paths, 0.75, band="slope"))


def test_empty_tiles_and_tiles_with_few_points(tmp_path):
    rng = np.random.default_rng(4)
    xy = np.concatenate([
        np.column_stack([X0 + 30 * rng.random(400), Y0 + 30 * rng.random(400)]),
        [[X0 + 95.0, Y0 + 95.0], [X0 + 96.5, Y0 + 5.0]],  # lonely points far away
    ])  # fmt: skip
    xy = np.round(xy, 2)
    xyz = np.column_stack([xy, np.round(surface(xy[:, 0], xy[:, 1]), 2)])
    paths = [write_las(tmp_path / "c.las", xyz)]
    result, (dem,) = run(paths, tmp_path, 1.0, 20.0)  # 25 tiles: 19 empty, 2 of one point
    assert result.tiles == 25
    assert same_bits(dem, reference(paths, 1.0))


def test_reader_filters_apply_as_in_memory(tmp_path):
    paths = lidar_files(tmp_path, np.random.default_rng(5), nx=2, ny=1)
    opts = {"classes": [1, 2], "z_range": (100.0, 130.0)}
    result, (dem,) = run(paths, tmp_path, 1.0, 15.0, reader_options=opts)
    assert same_bits(dem, reference(paths, 1.0, classes=[1, 2], z_range=(100.0, 130.0)))
    assert result.points == sum(len(io.read_las(p, **opts)) for p in paths)


def test_inputs_in_different_crs_name_the_files(tmp_path):
    rng = np.random.default_rng(6)
    a, b = lidar_files(tmp_path, rng, nx=2, ny=1)
    xyz = io.read_las(b).xyz
    c = write_las(tmp_path / "other.las", xyz, crs=pyproj.CRS.from_epsg(32611))
    with pytest.raises(ReadError, match="other.las"):
        run([a, b, c], tmp_path, 1.0, 15.0)


def test_resume_recomputes_only_unfinished_tiles(tmp_path, monkeypatch):
    import tin.tiling.run as tiled

    paths = lidar_files(tmp_path, np.random.default_rng(7), nx=2, ny=1)
    real = tiled.run_tile
    calls: list[str] = []

    def failing_after_five(job):
        if len(calls) >= 5:
            raise KeyboardInterrupt
        calls.append(job.key)
        return real(job)

    monkeypatch.setattr(tiled, "run_tile", failing_after_five)
    with pytest.raises(KeyboardInterrupt):
        run(paths, tmp_path, 1.0, 15.0)
    assert not (tmp_path / ".elevation.tif.tin-work" / "store").exists()
    assert not (tmp_path / "elevation.tif").exists()
    calls.clear()
    monkeypatch.setattr(tiled, "run_tile", lambda job: (calls.append(job.key), real(job))[1])
    result, (dem,) = run(paths, tmp_path, 1.0, 15.0)
    assert result.tiles_done_before == 5 and len(calls) == result.tiles - 5
    assert same_bits(dem, reference(paths, 1.0))


def test_auto_tile_size_is_whole_cells(tmp_path):
    paths = lidar_files(tmp_path, np.random.default_rng(8), nx=1, ny=1)
    result, (dem,) = run(paths, tmp_path, 0.5, "auto")
    assert math.isclose(result.tile_size / 0.5, round(result.tile_size / 0.5))
    assert same_bits(dem, reference(paths, 0.5))


def read_ply(path):
    """Vertices (n, 3) and faces (m, 3) with slope (m,) of a PLY written by tin."""
    raw = path.read_bytes()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    header = raw[:end].decode().splitlines()
    nv = int(next(h for h in header if h.startswith("element vertex")).split()[-1])
    nf = int(next(h for h in header if h.startswith("element face")).split()[-1])
    vdt = np.dtype([("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("elevation", "<f8")])
    fdt = np.dtype([("n", "u1"), ("v", "<i4", (3,)), ("slope", "<f8"), ("aspect", "<f8")])
    verts = np.frombuffer(raw, vdt, nv, end)
    faces = np.frombuffer(raw, fdt, nf, end + nv * vdt.itemsize)
    xyz = np.column_stack([verts["x"], verts["y"], verts["z"]])
    return xyz, faces["v"], faces["slope"]


def triangle_set(xyz, faces, slope):
    """Each triangle as (its corners from the lowest, CCW, and its slope's bits)."""
    out = set()
    for f, s in zip(faces, slope, strict=True):
        corners = [tuple(xyz[v]) for v in f]
        k = min(range(3), key=lambda i: corners[i][:2])
        out.add((tuple(corners[k:] + corners[:k]), float(s).hex()))
    return out


def test_tile_meshes_hold_each_global_triangle_once(tmp_path):
    from tin.tiling.run import MeshTarget

    paths = lidar_files(tmp_path, np.random.default_rng(9), nx=2, ny=2, side=40.0, n=400)
    result, _ = run(paths, tmp_path, 1.0, 10.0, mesh=MeshTarget(tmp_path / "m_{tile}.ply"))
    assert len(result.meshes) >= 12
    got: set = set()
    count = 0
    for path in result.meshes.values():
        xyz, faces, slope = read_ply(path)
        part = triangle_set(xyz, faces, slope)
        count += len(faces)
        assert not (part & got)  # no triangle in two tiles
        got |= part
    xyz = np.concatenate([io.read_las(p).xyz for p in paths])
    tin = TIN.from_points(xyz)
    want = triangle_set(tin.vertices, tin.triangles, tin.slope("degrees"))
    assert count == len(want) and got == want


def corrupt_points(path):
    """Overwrite the X of the 100th point record with a value far outside the header
    bounds: damaged point data that only reading the points finds."""
    import struct

    raw = bytearray(path.read_bytes())
    offset = struct.unpack_from("<I", raw, 96)[0]
    length = struct.unpack_from("<H", raw, 105)[0]
    struct.pack_into("<i", raw, offset + 100 * length, 2**31 - 1)
    path.write_bytes(bytes(raw))


def test_a_corrupt_file_fails_the_run_or_is_skipped(tmp_path):
    paths = lidar_files(tmp_path, np.random.default_rng(13), nx=3, ny=1)
    corrupt_points(paths[2])
    with pytest.raises(ReadError, match="tile_2_0.las.*corrupt point data"):
        run(paths, tmp_path, 1.0, 15.0)
    assert not list(tmp_path.glob(".*.tin-work/store"))
    result, (dem,) = run(paths, tmp_path, 1.0, 15.0, on_error="skip")
    assert result.failures and all("tile_2_0.las" in f.cause for f in result.failures)
    assert all("tile_2_0.las" in f.description for f in result.failures)
    # the other tiles are those of a run without the corrupt file (so is the grid: the
    # kept points make it), and the tiles over the corrupt file are nodata
    good = reference(paths[:2], 1.0)
    assert dem.shape == good.shape
    lost = np.zeros(dem.shape, dtype=bool)
    for f in result.failures:
        r, c = (int(v) for v in f.key[1:].split("c"))
        lost[r * 15 : (r + 1) * 15, c * 15 : (c + 1) * 15] = True
    assert np.isnan(dem[lost]).all()
    assert lost.any() and not lost.all()
    assert same_bits(dem[~lost], good[~lost])


def test_tiled_point_bands_equal_one_run(tmp_path):
    """count, density, min, max and mean per cell need no certification: a tile holds
    every point of its core's cells. Empty cells stay 0 (count) or nodata (the others)."""
    paths = lidar_files(tmp_path, np.random.default_rng(4))
    bands = ("count", "density", "min", "max", "mean")
    result, data = run(paths, tmp_path, 2.0, 20.0, bands=bands)
    assert result.tiles >= 9
    for band, tiled in zip(bands, data, strict=True):
        # mean too: summed by increasing z, whatever order a tile reads its points in
        assert same_bits(tiled, reference(paths, 2.0, band=band)), band


@pytest.mark.parametrize("method", ["natural", "laplace"])
def test_tiled_natural_neighbours_equal_one_run(tmp_path, method):
    """A natural-neighbour cell is certified when its cavity and the triangles around it
    are: the tiled DEM (and Horn's slope of it) has the bits of the in-memory one."""
    paths = lidar_files(tmp_path, np.random.default_rng(5))
    result, (dem, slope) = run(paths, tmp_path, 1.0, 20.0, ("elevation", "slope"), method)
    assert result.tiles >= 30
    xyz = np.concatenate([io.read_las(p).xyz for p in paths])
    surface_ = TIN.from_points(xyz)
    assert same_bits(dem, surface_.rasterize(1.0, method=method).data)
    horn = surface_.rasterize(1.0, band="slope", slope_method="horn", method=method)
    assert same_bits(slope, horn.data)
    assert not same_bits(dem, reference(paths, 1.0))  # not the linear DEM


@pytest.mark.parametrize("method", ["nearest", "idw"])
def test_run_tiled_itself_refuses_what_tiles_cannot_certify(tmp_path, method):
    """The rule lived only in the pipeline validator, so run_tiled called from Python
    computed uncertified nearest/idw tiles; now run_tiled and rasterize_tiled refuse them
    before anything is read or written."""
    from tin.tiling import rasterize_tiled

    paths = lidar_files(tmp_path, np.random.default_rng(3), nx=2, ny=1, n=300)
    target = RasterTarget(tmp_path / "dem.tif", RasterSpec(method=method))
    with pytest.raises(ValueError, match=f"method = '{method}' cannot run in tiles"):
        run_tiled(TiledRun(paths, 2.0, tile_size=20.0, executor="serial"), [target])
    assert not (tmp_path / "dem.tif").exists()
    assert not list(tmp_path.glob(".*.tin-work"))
    xyz = io.read(paths[0]).xyz
    with pytest.raises(ValueError, match=f"method = '{method}' cannot run in tiles"):
        rasterize_tiled(xyz, 2.0, tile_size=20.0, method=method)

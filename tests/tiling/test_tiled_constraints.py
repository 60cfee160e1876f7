"""Tiled runs with breaklines, a boundary, holes and lakes (tin.tiling.constrained): every
cell, bit for bit, equals one in-memory constrained TIN (``TIN.from_points`` with the same
constraints) rasterized on its own grid."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio
import shapely
import trimesh
from _lidar import CRS, X0, Y0, surface, write_las, write_vector

from tin import io
from tin.surface import TIN
from tin.surface.bands import RasterSpec
from tin.tiling.run import MeshTarget, RasterTarget, TiledRun, run_tiled

REPO = Path(__file__).resolve().parents[2]
LAZ = REPO / "data_samples" / "autzen_trim.laz"
BREAKLINES = REPO / "data_samples" / "autzen_breaklines.gpkg"
BOUNDARY = REPO / "data_samples" / "autzen_boundary.gpkg"


def tiled(inputs, tmp_path, resolution, tile_size, constraints, bands=("elevation",), **kw):
    targets = [
        RasterTarget(tmp_path / f"{b}_{tile_size:g}.tif", RasterSpec(band=b), dtype="float64")
        for b in bands
    ]
    given = {k: tuple((str(p), None) for p in v) for k, v in constraints.items()}
    run = TiledRun(inputs, resolution, tile_size=tile_size, executor="serial",
                   constraints=given, **kw)  # fmt: skip
    result = run_tiled(run, targets)
    result.remove_work()
    out = []
    for t in targets:
        with rasterio.open(t.path) as src:
            out.append(src.read(1))
    return result, out


def in_memory(xyz, constraints, crs=None):
    return TIN.from_points(xyz, crs=crs, **{k: [str(p) for p in v] for k, v in constraints.items()})


def same_bits(a, b):
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def autzen():
    """The ground points (as the tiled reader's classes="auto"), the bundled 3D contours
    and outline, and the in-memory DEM and slope (10 ft, max_edge 60 ft)."""
    cloud = io.read(LAZ)
    constraints = {"breaklines": [BREAKLINES], "boundary": [BOUNDARY]}
    tin = in_memory(cloud, constraints)
    dem, slope = (tin.rasterize(10.0, band=b, max_edge=60.0).data for b in ("elevation", "slope"))
    return cloud, constraints, dem, slope


def test_autzen_breaklines_and_boundary_tiled_equal_one_run(autzen, tmp_path):
    """The 3D contours and the survey outline (across every border tile): the same bits,
    and different from the TIN without constraints."""
    cloud, constraints, expected, expected_slope = autzen
    result, (dem, slope) = tiled(LAZ, tmp_path, 10.0, 400.0, constraints,
                                 bands=("elevation", "slope"), max_edge=60.0)  # fmt: skip
    assert result.tiles == 6
    assert same_bits(dem, expected)
    assert same_bits(slope, expected_slope)
    plain = TIN.from_points(cloud).rasterize(10.0, max_edge=60.0).data
    assert not same_bits(dem, plain)
    assert np.isnan(dem).sum() > np.isnan(plain).sum()  # the cut along the boundary


@pytest.fixture(scope="module")
def field(tmp_path_factory):
    """Two LAS files (a 120 x 80 m field split at x = 60), a lake with a z level across
    the split and the tile borders, a hole, two crossing soft breaklines (one into the
    lake) and a hard one."""
    folder = tmp_path_factory.mktemp("field")
    rng = np.random.default_rng(7)
    xy = np.round(np.column_stack([X0 + 120 * rng.random(3000), Y0 + 80 * rng.random(3000)]), 2)
    xyz = np.column_stack([xy, np.round(surface(xy[:, 0], xy[:, 1]), 2)])
    left = xyz[:, 0] < X0 + 60
    paths = [write_las(folder / "a.las", xyz[left]), write_las(folder / "b.las", xyz[~left])]
    lake = shapely.Polygon([(X0 + 40.3, Y0 + 20.7), (X0 + 75.1, Y0 + 25.2),
                            (X0 + 70.4, Y0 + 50.9), (X0 + 45.6, Y0 + 45.3)])  # fmt: skip
    hole = shapely.Polygon([(X0 + 90.2, Y0 + 50.1), (X0 + 110.7, Y0 + 55.3),
                            (X0 + 100.5, Y0 + 72.8)])  # fmt: skip
    soft = shapely.LineString([(X0 + 5.3, Y0 + 60.1), (X0 + 85.7, Y0 + 75.4)])
    # crosses the first (a crossing point off hard lines: the points' TIN's height) and
    # the shoreline, and ends in the lake (both at the lake's level)
    into = shapely.LineString([(X0 + 20.5, Y0 + 70.3), (X0 + 60.2, Y0 + 35.1)])
    hard = shapely.LineString([(X0 + 10.2, Y0 + 5.9, 118.0), (X0 + 110.9, Y0 + 30.3, 126.0)])
    constraints = {
        "lakes": [write_vector(folder / "lake.gpkg", [lake], fields={"z": [119.25]})],
        "holes": [write_vector(folder / "hole.gpkg", [hole])],
        "breaklines": [
            write_vector(folder / "soft.gpkg", [soft, into]),
            write_vector(folder / "hard.gpkg", [hard]),
        ],  # fmt: skip
    }
    xyz = np.concatenate([io.read_las(p).xyz for p in paths])  # as stored (1 cm steps)
    return paths, xyz, constraints, lake, hole


@pytest.fixture(scope="module")
def field_dem(field):
    _, xyz, constraints, _, _ = field
    return in_memory(xyz, constraints, CRS).rasterize(1.0)


@pytest.mark.parametrize("tile_size", [30.0, 45.0])
def test_lake_hole_and_breaklines_across_tiles_equal_one_run(field, field_dem, tmp_path, tile_size):
    """Tiles smaller than the breaklines, the lake and the hole, and larger ones."""
    paths, _, constraints, lake, hole = field
    _, (dem,) = tiled(paths, tmp_path, 1.0, tile_size, constraints)
    ref = field_dem
    assert same_bits(dem, ref.data)
    # the lake is flat at its level, the hole has no data (cell centres well inside)
    rows, cols = np.indices(dem.shape)
    x, y = ref.transform * (cols + 0.5, rows + 0.5)
    centres = shapely.points(x, y)
    in_lake = shapely.contains(lake.buffer(-1.0), centres)
    in_hole = shapely.contains(hole.buffer(-1.0), centres)
    assert in_lake.sum() > 300 and in_hole.sum() > 50
    assert (dem[in_lake] == 119.25).all()
    assert np.isnan(dem[in_hole]).all()


def test_cli_tiled_dem_with_breaklines_and_boundary(autzen, tmp_path):
    """``tin dem folder/ --tile-size --breaklines --boundary`` (refused before): the
    GeoTIFF read back equals the in-memory constrained DEM; 250 ft tiles are shorter
    than every contour (each over 300 ft long)."""
    _, _, expected, _ = autzen
    folder = tmp_path / "laz"
    folder.mkdir()
    (folder / "autzen.laz").symlink_to(LAZ)
    out = tmp_path / "dem.tif"
    cmd = [sys.executable, "-m", "tin", "dem", str(folder), str(out), "-r", "10",
           "--tile-size", "250", "--max-edge", "60", "--dtype", "float64",
           "--breaklines", str(BREAKLINES), "--boundary", str(BOUNDARY)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=600)
    assert proc.returncode == 0, proc.stderr
    with rasterio.open(out) as src:
        dem = src.read(1)
        assert src.crs is not None
    assert same_bits(dem, expected)


@pytest.fixture(scope="module")
def clipped(field, tmp_path_factory):
    """The field's constraints and a boundary with a notch (cut across tiles), tiled in
    40 m tiles with the full tile meshes and the point bands count and mean; the PLYs
    read back with trimesh, and the in-memory constrained TIN."""
    paths, xyz, constraints, lake, _ = field
    folder = tmp_path_factory.mktemp("clipped")
    outline = shapely.Polygon([(X0 + 2.1, Y0 + 3.3), (X0 + 117.2, Y0 + 1.9), (X0 + 80.3, Y0 + 40.2),
                               (X0 + 115.4, Y0 + 77.9), (X0 + 3.7, Y0 + 76.6)])  # fmt: skip
    constraints = {**constraints, "boundary": [write_vector(folder / "b.gpkg", [outline])]}
    bands = ("count", "mean")
    targets = [RasterTarget(folder / f"{b}.tif", RasterSpec(band=b), dtype="float64")
               for b in bands]  # fmt: skip
    given = {k: tuple((str(p), None) for p in v) for k, v in constraints.items()}
    run = TiledRun(paths, 1.0, tile_size=40.0, executor="serial", workers=1, constraints=given,
                   mesh=MeshTarget(folder / "tin_{tile}.ply"))  # fmt: skip
    result = run_tiled(run, targets)
    meshes = {k: trimesh.load(p, process=False) for k, p in result.meshes.items()}
    slopes = {k: _ply_faces(p)["slope"] for k, p in result.meshes.items()}
    result.remove_work()
    rasters = []
    for t in targets:
        with rasterio.open(t.path) as src:
            rasters.append(src.read(1))
    return result, meshes, slopes, rasters, in_memory(xyz, constraints, CRS), xyz, run, lake


def _ply_faces(path: Path) -> np.ndarray:
    """The face records of a PLY written by tin (numpy, independent of tin's reader)."""
    data = path.read_bytes()
    head, body = data.split(b"end_header\n", 1)
    counts = {w[1]: int(w[2]) for w in (ln.split() for ln in head.decode().splitlines())
              if w[0] == "element"}  # fmt: skip
    verts = counts["vertex"] * 32
    face = np.dtype([("n", "u1"), ("v", "<i4", (3,)), ("slope", "<f8"), ("aspect", "<f8")])
    return np.frombuffer(body[verts:], dtype=face, count=counts["face"])


def _canonical(triangles: np.ndarray) -> list[tuple]:
    """Triangles (m, 3, 3) as sorted tuples of their sorted corners."""
    return sorted(tuple(sorted(map(tuple, t.tolist()))) for t in triangles)


def test_tile_meshes_with_constraints_hold_each_global_triangle_once(clipped):
    """(Refused before.) The union of the tile PLYs is the in-memory constrained TIN's
    triangles, each in one tile, with its slope's bits; the boundary, hole and lake cut
    it, and every constrained edge of that TIN is an edge of a tile mesh."""
    result, meshes, slopes, _, ref, *_ = clipped
    assert result.tiles == 6 and len(meshes) == 6
    got, slope = [], {}
    for key, mesh in meshes.items():
        corners = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
        got += _canonical(corners)
        for t, s in zip(corners, slopes[key], strict=True):
            slope[tuple(sorted(map(tuple, t.tolist())))] = s
    expected = _canonical(ref.vertices[ref.triangles])
    assert sorted(got) == expected  # each once (sorted lists, duplicates kept)
    ref_slope = ref.slope("degrees")
    for t, s in zip(ref.vertices[ref.triangles], ref_slope, strict=True):
        assert slope[tuple(sorted(map(tuple, t.tolist())))].tobytes() == s.tobytes()
    plain = TIN.from_points(clipped[5], crs=CRS)
    assert ref.n_triangles < 0.8 * plain.n_triangles
    edges = {tuple(sorted(map(tuple, e.tolist()))) for t in ref.vertices[ref.triangles]
             for e in (t[[0, 1]], t[[1, 2]], t[[2, 0]])}  # fmt: skip
    seg = ref.vertices[np.asarray(ref.segments)]
    assert seg.shape[0] >= 15
    assert all(tuple(sorted(map(tuple, e.tolist()))) in edges for e in seg)


def test_point_bands_with_constraints_equal_one_run(clipped):
    """(Refused before.) count and mean per cell count the points the constrained TIN
    keeps (none in the lake, the hole or outside the boundary): the in-memory bits."""
    _, _, _, (count, mean), ref, xyz, _, _ = clipped
    assert same_bits(count, ref.rasterize(1.0, band="count").data)
    assert same_bits(mean, ref.rasterize(1.0, band="mean").data)
    assert 0 < count.sum() < 0.8 * xyz.shape[0]


def test_simplified_tile_meshes_with_constraints_join_watertight(clipped, tmp_path):
    """(Refused before.) ``max_error`` 0.05 over the clipped field in 40 m tiles, the PLYs
    read back with trimesh: shared vertices bit-identical, every edge in one tile or two,
    no T-junction, every unshared edge on the in-memory TIN's outline and the union its
    area (nothing in the hole or outside the boundary); every constrained vertex kept and
    every constrained edge a chain of mesh edges; the bound each header certifies holds
    at every vertex of the in-memory TIN, and the lake is flat."""
    from dataclasses import replace

    from tin.tiling.run import mesh_error

    _, _, _, _, ref, _, full, lake = clipped
    run = replace(full, mesh=MeshTarget(tmp_path / "tin_{tile}.ply", max_error=0.05))
    simplified = run_tiled(run, [])
    tiles = {
        k: (trimesh.load(p, process=False), mesh_error(p)) for k, p in simplified.meshes.items()
    }
    simplified.remove_work()
    assert len(tiles) == 6
    ids: dict[bytes, int] = {}
    coords, edges, faces = [], {}, []
    for key, (mesh, _) in tiles.items():
        g = []
        for row in np.asarray(mesh.vertices, dtype=np.float64):
            g.append(ids.setdefault(row.tobytes(), len(ids)))
            if g[-1] == len(coords):
                coords.append(row)
        for f in np.asarray(g)[np.asarray(mesh.faces)]:
            faces.append(f)
            for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
                edges.setdefault((min(a, b), max(a, b)), []).append(key)
    xyz = np.asarray(coords)
    assert np.unique(xyz[:, :2], axis=0).shape[0] == xyz.shape[0]  # one height per XY
    assert all(len(owners) <= 2 for owners in edges.values())
    assert sum(len(set(o)) == 2 for o in edges.values()) > 10  # the tiles share sides
    domain = shapely.unary_union(
        [shapely.Polygon(t) for t in ref.vertices[ref.triangles][:, :, :2]]
    )
    polys = [shapely.Polygon(xyz[f, :2]) for f in faces]
    assert all(p.exterior.is_ccw for p in polys)
    assert abs(sum(p.area for p in polys) - domain.area) < 1e-9 * domain.area
    assert shapely.unary_union(polys).symmetric_difference(domain).area < 1e-9 * domain.area
    for (a, b), owners in edges.items():
        if len(owners) == 1:
            mid = shapely.Point((xyz[a, :2] + xyz[b, :2]) / 2)
            assert domain.boundary.distance(mid) < 1e-6, (a, b)
        lo, hi = np.minimum(xyz[a, :2], xyz[b, :2]), np.maximum(xyz[a, :2], xyz[b, :2])
        for v in np.flatnonzero(((xyz[:, :2] >= lo) & (xyz[:, :2] <= hi)).all(axis=1)):
            assert v in (a, b) or not _inside_segment(xyz[v, :2], xyz[a, :2], xyz[b, :2])
    seg = np.asarray(ref.segments)
    assert all(ref.vertices[v].tobytes() in ids for v in np.unique(seg))
    for a, b in ref.vertices[seg][:, :, :2]:  # a chain of edges from a to b
        d = b - a
        t = ((xyz[:, :2] - a) @ d) / (d @ d)
        off = np.abs((xyz[:, 0] - a[0]) * d[1] - (xyz[:, 1] - a[1]) * d[0]) / np.hypot(*d)
        on = np.flatnonzero((off < 1e-6) & (t > -1e-9) & (t < 1 + 1e-9))
        on = on[np.argsort(t[on])]
        assert len(on) >= 2 and all(
            (min(u, v), max(u, v)) in edges for u, v in zip(on[:-1], on[1:], strict=True)
        )
    pts = ref.vertices
    for key, (mesh, note) in tiles.items():
        assert 0.0 <= note.max_error <= 0.05, key
        for a, b, c in np.asarray(mesh.vertices)[np.asarray(mesh.faces)]:
            det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
            l1 = ((pts[:, 0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (pts[:, 1] - a[1])) / det
            l2 = ((b[0] - a[0]) * (pts[:, 1] - a[1]) - (pts[:, 0] - a[0]) * (b[1] - a[1])) / det
            inside = (l1 >= -1e-12) & (l2 >= -1e-12) & (l1 + l2 <= 1 + 1e-12)
            z = a[2] + l1 * (b[2] - a[2]) + l2 * (c[2] - a[2])
            assert (np.abs(pts[inside, 2] - z[inside]) <= note.max_error + 1e-9).all(), key
    assert xyz.shape[0] < 0.4 * pts.shape[0]  # it did simplify
    corners = xyz[np.asarray(faces)]
    wet = shapely.contains(lake, shapely.points(corners.mean(axis=1)[:, :2]))
    assert wet.sum() >= 2 and (corners[wet][:, :, 2] == 119.25).all()


def _inside_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """p lies strictly inside the segment a-b (exact, in rationals)."""
    from fractions import Fraction as F

    px, py, ax, ay, bx, by = (F(float(v)) for v in (*p, *a, *b))
    if (bx - ax) * (py - ay) != (by - ay) * (px - ax):
        return False
    dot = (px - ax) * (bx - ax) + (py - ay) * (by - ay)
    return 0 < dot < (bx - ax) ** 2 + (by - ay) ** 2


def test_cli_tiled_count_and_tile_meshes_with_a_lake(field, tmp_path):
    """``tin dem FOLDER --tile-size --band count --lakes`` and ``tin mesh FOLDER
    mesh/tin_{tile}.ply --lakes --holes [--max-error]`` (refused before), in process: the
    count GeoTIFF has the in-memory bits, the tile PLYs hold its triangles once."""
    from tin.cli import main

    paths, xyz, constraints, _, _ = field
    folder = paths[0].parent
    lake, hole = str(constraints["lakes"][0]), str(constraints["holes"][0])
    ref = in_memory(xyz, {"lakes": [lake], "holes": [hole]}, CRS)
    out = tmp_path / "count.tif"
    code = main(["dem", str(folder), str(out), "-r", "1", "--tile-size", "40", "--workers", "1",
                 "--band", "count", "--lakes", lake, "--holes", hole, "--dtype", "float64",
                 "--quiet"])  # fmt: skip
    assert code == 0
    with rasterio.open(out) as src:
        assert same_bits(src.read(1), ref.rasterize(1.0, band="count").data)
    pattern = tmp_path / "mesh" / "tin_{tile}.ply"
    code = main(["mesh", str(folder), str(pattern), "--lakes", lake, "--holes", hole, "--quiet"])
    assert code == 0
    got = []
    for path in sorted((tmp_path / "mesh").glob("tin_*.ply")):
        mesh = trimesh.load(path, process=False)
        got += _canonical(np.asarray(mesh.vertices)[np.asarray(mesh.faces)])
    assert got and sorted(got) == _canonical(ref.vertices[ref.triangles])
    # and simplified (refused before): each PLY certifies its bound, and keeps every
    # vertex of the lake's and the hole's rings
    from tin.tiling.run import mesh_error

    pattern = tmp_path / "simple" / "tin_{tile}.ply"
    code = main(["mesh", str(folder), str(pattern), "--max-error", "0.1", "--lakes", lake,
                 "--holes", hole, "--quiet"])  # fmt: skip
    assert code == 0
    kept = set()
    for path in sorted((tmp_path / "simple").glob("tin_*.ply")):
        assert 0.0 <= mesh_error(path).max_error <= 0.1
        kept |= {row.tobytes() for row in np.asarray(trimesh.load(path, process=False).vertices)}
    rings = np.unique(np.asarray(ref.segments))
    assert all(ref.vertices[v].tobytes() in kept for v in rings)
    assert len(kept) < 0.5 * ref.n_vertices

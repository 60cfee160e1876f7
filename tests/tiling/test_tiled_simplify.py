"""Simplified tile meshes of a tiled ``tin run`` (``simplify`` + ``write.mesh`` with
``{tile}``), end to end in a subprocess: the PLYs read back with trimesh join watertight
(every open edge of a tile is an edge of its neighbour or of the data's hull, with
identical vertex coordinates; no vertex of one tile inside an edge of another), their
union is the data's convex hull without overlaps (shapely), and the certified bound
holds at every vertex of the global TIN against the union, tile by tile as each PLY
header states."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh
from _lidar import X0, Y0, lidar_files, surface, write_las

from tin import io
from tin.surface import TIN

MAX_ERROR = 0.05
TILE = 20.0


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> list[Path]:
    # 2 x 2 files of 30 m: 3 x 3 tiles of 20 m; points exactly on the files' edges, some
    # on the tiles' too (x = X0 + 0, y = Y0 + 0: the grid's left and bottom sides)
    folder = tmp_path_factory.mktemp("lidar")
    paths = lidar_files(folder, np.random.default_rng(7), nx=2, ny=2, side=30.0, n=500)
    # and ground points exactly on inner tile sides and at an inner tile corner
    # (the grid: left X0, top Y0 + 60, tiles of 20)
    s = np.array([3.0, 7.5, 11.25, 20.0, 33.33, 47.1])
    x = np.concatenate([X0 + 20.0 + 0 * s, X0 + s, [X0 + 40.0]])
    y = np.concatenate([Y0 + s, Y0 + 40.0 + 0 * s, [Y0 + 20.0]])
    z = np.round(surface(x, y), 2)
    return [*paths, write_las(folder / "sides.las", np.column_stack([x, y, z]))]


def tin_run(toml: Path) -> tuple[int, str]:
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2]), COLUMNS="250")
    proc = subprocess.run(
        [sys.executable, "-m", "tin", "run", str(toml)], env=env, capture_output=True,
        timeout=600,
    )  # fmt: skip
    return proc.returncode, (proc.stdout + proc.stderr).decode()


def write_pipeline(folder: Path, files: list[Path], *extra: str, simplify: bool = True) -> Path:
    paths = ", ".join(f'"{p}"' for p in files)
    stages = [
        f"[pipeline]\ntile_size = {TILE}\nworkers = 1\n",
        f'[[stages]]\ntype = "read.las"\npath = [{paths}]\n',
        '[[stages]]\ntype = "triangulate"\n',
    ]
    if simplify:
        stages.append(f'[[stages]]\ntype = "simplify"\nmax_error = {MAX_ERROR}\n' + "".join(extra))
    stages.append('[[stages]]\ntype = "write.mesh"\npath = "mesh/tin_{tile}.ply"\n')
    toml = folder / "p.toml"
    toml.write_text("\n".join(stages))
    return toml


def global_tin(files: list[Path]) -> TIN:
    xyz = np.concatenate([io.read_las(p, classes=[2]).xyz for p in files])
    return TIN.from_points(xyz)


def tile_meshes(folder: Path) -> dict[str, tuple[trimesh.Trimesh, float]]:
    """Each tile's mesh (trimesh, not processed: the file's vertices as they are) and the
    max error its PLY header certifies."""
    out = {}
    for path in sorted((folder / "mesh").glob("tin_*.ply")):
        mesh = trimesh.load(path, process=False)
        header = path.read_bytes().split(b"end_header")[0].decode()
        note = [ln.split() for ln in header.splitlines() if ln.startswith("comment tin_max_error")]
        out[path.stem.removeprefix("tin_")] = (mesh, float(note[0][2]))
    return out


def _on_segment_inside(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """p lies strictly inside the segment a-b (exact, in rationals)."""
    from fractions import Fraction as F

    px, py, ax, ay, bx, by = (F(float(v)) for v in (*p, *a, *b))
    if (bx - ax) * (py - ay) != (by - ay) * (px - ax):
        return False
    dot = (px - ax) * (bx - ax) + (py - ay) * (by - ay)
    return 0 < dot < (bx - ax) ** 2 + (by - ay) ** 2


@pytest.fixture(scope="module")
def run(files, tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    code, text = tin_run(write_pipeline(folder, files))
    assert code == 0, text
    return folder, text


def test_tile_meshes_join_watertight(files, run):
    folder, text = run
    meshes = tile_meshes(folder)
    assert len(meshes) == 9
    ref = global_tin(files)
    hull = shapely.MultiPoint(ref.vertices[:, :2]).convex_hull
    # one id per distinct (x, y, z) over all tiles: shared vertices are bit-identical
    ids: dict[bytes, int] = {}
    edges: dict[tuple[int, int], list[str]] = {}
    coords = []
    for key, (mesh, _) in meshes.items():
        v = np.asarray(mesh.vertices, dtype=np.float64)
        assert np.unique(v[:, :2], axis=0).shape[0] == v.shape[0], key
        g = []
        for row in v:
            k = row.tobytes()
            if k not in ids:
                ids[k] = len(ids)
                coords.append(row)
            g.append(ids[k])
        g = np.asarray(g)
        for face in np.asarray(mesh.faces):
            for i, j in ((0, 1), (1, 2), (2, 0)):
                a, b = sorted((int(g[face[i]]), int(g[face[j]])))
                edges.setdefault((a, b), []).append(key)
    xyz = np.asarray(coords)
    # two tiles never disagree on a height at one XY
    assert np.unique(xyz[:, :2], axis=0).shape[0] == xyz.shape[0]
    open_edges = [e for e, owners in edges.items() if len(owners) == 1]
    assert all(len(owners) <= 2 for owners in edges.values())
    seams = [e for e, owners in edges.items() if len(owners) == 2 and owners[0] != owners[1]]
    assert len(seams) > 20  # the tiles do share edges along their sides
    for a, b in open_edges:  # every unshared edge is on the data's hull
        seg = shapely.LineString([xyz[a, :2], xyz[b, :2]])
        assert hull.exterior.distance(seg.interpolate(0.5, normalized=True)) < 1e-6, (a, b)
    # no T-junction: no vertex strictly inside an edge of the meshes
    for a, b in edges:
        lo, hi = np.minimum(xyz[a, :2], xyz[b, :2]), np.maximum(xyz[a, :2], xyz[b, :2])
        near = np.flatnonzero(((xyz[:, :2] >= lo) & (xyz[:, :2] <= hi)).all(axis=1))
        for p in near:
            if p not in (a, b):
                assert not _on_segment_inside(xyz[p, :2], xyz[a, :2], xyz[b, :2]), (p, a, b)


def test_tile_meshes_cover_the_hull_once(files, run):
    folder, _ = run
    ref = global_tin(files)
    hull = shapely.MultiPoint(ref.vertices[:, :2]).convex_hull
    polygons, area = [], 0.0
    for key, (mesh, _) in tile_meshes(folder).items():
        tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)][:, :, :2]
        polys = [shapely.Polygon(t) for t in tri]
        assert all(p.area > 0 and p.exterior.is_ccw for p in polys), key
        tile = shapely.unary_union(polys)
        i, j = (int(v) for v in key[1:].split("c"))
        polygons.append(tile)
        area += sum(p.area for p in polys)
        assert tile.geom_type == "Polygon", key  # one piece, no hole
    union = shapely.unary_union(polygons)
    assert abs(area - union.area) < 1e-6 * union.area  # no overlap
    assert abs(union.area - hull.area) < 1e-6 * hull.area
    assert union.symmetric_difference(hull).area < 1e-6 * hull.area


def test_the_bound_holds_at_every_vertex_of_the_global_tin(files, run):
    """Interpolated on the union of the tile meshes (barycentric, in numpy), at every
    vertex of the in-memory TIN of all the points; each tile's own bound is the one its
    PLY header gives, at most max_error, and the run reports the largest."""
    folder, text = run
    ref = global_tin(files)
    pts = ref.vertices
    worst_seen = np.full(pts.shape[0], np.inf)
    meshes = tile_meshes(folder)
    for key, (mesh, certified) in meshes.items():
        assert 0.0 <= certified <= MAX_ERROR, key
        v = np.asarray(mesh.vertices)
        err = np.full(pts.shape[0], np.nan)
        for f in np.asarray(mesh.faces):
            a, b, c = v[f]
            det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
            l1 = ((pts[:, 0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (pts[:, 1] - a[1])) / det
            l2 = ((b[0] - a[0]) * (pts[:, 1] - a[1]) - (pts[:, 0] - a[0]) * (b[1] - a[1])) / det
            inside = (l1 >= -1e-12) & (l2 >= -1e-12) & (l1 + l2 <= 1 + 1e-12)
            z = a[2] + l1 * (b[2] - a[2]) + l2 * (c[2] - a[2])
            e = np.abs(pts[:, 2] - z)
            err[inside] = np.fmax(err[inside], e[inside])
        seen = ~np.isnan(err)
        assert (err[seen] <= certified + 1e-9).all(), (key, float(np.nanmax(err)), certified)
        worst_seen = np.where(seen, np.fmin(worst_seen, err), worst_seen)
    assert np.isfinite(worst_seen).all()  # every vertex lies in some tile's mesh
    worst = max(c for _, c in meshes.values())
    assert f"{worst:.6g} (tile r" in " ".join(text.split())  # the table may wrap
    n_vertices = sum(m.vertices.shape[0] for m, _ in meshes.values())
    assert n_vertices < 0.5 * pts.shape[0]  # it did simplify


def test_tile_vertices_are_global_vertices_or_on_the_tile_sides(files, run):
    """Each tile's mesh lies in its square; a vertex that is not a global vertex (same x,
    y, z) is on a side of the square: a seam vertex."""
    folder, _ = run
    ref = global_tin(files)
    known = {row.tobytes() for row in ref.vertices}
    left, top = np.floor(ref.vertices[:, 0].min()), np.ceil(ref.vertices[:, 1].max())
    added = 0
    for key, (mesh, _) in tile_meshes(folder).items():
        i, j = (int(v) for v in key[1:].split("c"))
        lo_x, hi_x = left + j * TILE, left + (j + 1) * TILE
        lo_y, hi_y = top - (i + 1) * TILE, top - i * TILE
        v = np.asarray(mesh.vertices, dtype=np.float64)
        x, y = v[:, 0], v[:, 1]
        assert ((x >= lo_x) & (x <= hi_x) & (y >= lo_y) & (y <= hi_y)).all(), key
        new = np.array([row.tobytes() not in known for row in v])
        side = np.isin(x, [lo_x, hi_x]) | np.isin(y, [lo_y, hi_y])
        assert side[new].all(), key
        added += int(new.sum())
    assert added > 0


def test_a_tiled_run_writes_tile_meshes_without_a_raster(files, tmp_path):
    """Regression: a tiled run of write.mesh alone (no write.raster, no simplify) failed
    on stacking zero bands; its tiles hold each global triangle once."""
    from tin.pipeline import load_pipeline, run_pipeline

    run_pipeline(load_pipeline(write_pipeline(tmp_path, files, simplify=False)))
    ref = global_tin(files)
    got = []
    for path in sorted((tmp_path / "mesh").glob("tin_*.ply")):
        mesh = trimesh.load(path, process=False)
        got += _canonical(np.asarray(mesh.vertices)[np.asarray(mesh.faces)])
    assert sorted(got) == _canonical(ref.vertices[ref.triangles])


def _canonical(triangles: np.ndarray) -> list[tuple]:
    """Triangles (m, 3, 3) as sorted tuples of their sorted corners."""
    return sorted(tuple(sorted(map(tuple, t.tolist()))) for t in triangles)

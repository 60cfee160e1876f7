"""``tin mesh`` with ``--breaklines``, ``--boundary``, ``--holes`` and ``--lakes`` through a
real process; the PLY and GLB read back with trimesh, the features with pyogrio and
shapely. Checked independently of tin: every segment of the breaklines and of the
boundary inside the kept region is a chain of mesh edges (the mesh vertices on it, in
order along it, are joined by edges); the reported bound holds at every ground point of
the kept region (the LAZ read with laspy, the mesh interpolated on its faces by
matplotlib); the lake is flat."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import laspy
import numpy as np
import pytest
import trimesh
from matplotlib.tri import LinearTriInterpolator, Triangulation

pyogrio = pytest.importorskip("pyogrio")
shapely = pytest.importorskip("shapely")

REPO = Path(__file__).resolve().parents[2]
BREAKLINES = REPO / "data_samples" / "autzen_breaklines.gpkg"
BOUNDARY = REPO / "data_samples" / "autzen_boundary.gpkg"
LAZ = REPO / "data_samples" / "autzen_trim.laz"
LAKE = [(636172, 849045), (636238, 849050), (636232, 849108), (636175, 849100)]
HOLE = [(636135, 849165), (636195, 849162), (636198, 849225), (636140, 849228)]


def tin_cli(*args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run(
        [sys.executable, "-m", "tin", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
        env=env,
    )


def write_polygon(path: Path, ring: list[tuple[float, float]]) -> Path:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        pyogrio.raw.write(
            str(path),
            shapely.to_wkb(np.array([shapely.Polygon(ring)], dtype=object)),
            [],
            [],
            layer="features",
            driver="GPKG",
            geometry_type="Polygon",
            crs="EPSG:2994",
        )
    return path


def geometries(path: Path) -> np.ndarray:
    return shapely.from_wkb(pyogrio.raw.read(str(path))[2])


def segments_inside(region) -> list[tuple[np.ndarray, np.ndarray]]:
    """The breakline and boundary segments (XY) that lie in the closed kept region."""
    out = []
    rings = [shapely.get_coordinates(g) for g in geometries(BOUNDARY)]
    lines = [shapely.get_coordinates(g) for g in geometries(BREAKLINES)]
    for coords in lines + rings:
        for a, b in zip(coords[:-1], coords[1:], strict=True):
            if region.buffer(1e-6).contains(shapely.LineString([a, b])):
                out.append((a, b))
    return out


def assert_chain_of_edges(vertices: np.ndarray, edges: set, a, b, tol: float) -> None:
    """The mesh vertices within ``tol`` of segment a-b, sorted along it, start at a, end at
    b, and each consecutive pair is one of ``edges`` (pairs of vertex indices)."""
    d = b - a
    length = float(np.hypot(*d))
    rel = vertices[:, :2] - a
    t = (rel @ d) / length**2
    off = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]) / length
    on = np.flatnonzero((off <= tol) & (t >= -tol / length) & (t <= 1 + tol / length))
    on = on[np.argsort(t[on])]
    assert len(on) >= 2
    assert np.hypot(*(vertices[on[0], :2] - a)) <= tol
    assert np.hypot(*(vertices[on[-1], :2] - b)) <= tol
    for u, v in zip(on[:-1], on[1:], strict=True):
        assert frozenset((int(u), int(v))) in edges, (a, b)


def vertical_errors(vertices: np.ndarray, faces: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    origin = vertices[:, :2].min(axis=0)
    v = vertices[:, :2] - origin
    interp = LinearTriInterpolator(Triangulation(v[:, 0], v[:, 1], faces), vertices[:, 2])
    p = xyz[:, :2] - origin
    z = interp(p[:, 0], p[:, 1])
    found = ~np.ma.getmaskarray(z)
    assert found.mean() > 0.999  # points the finder misses are on the cut, to rounding
    return np.abs(np.asarray(z[found]) - xyz[found, 2])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mesh_constraints")
    lake = write_polygon(tmp / "lake.gpkg", LAKE)
    hole = write_polygon(tmp / "hole.gpkg", HOLE)
    out = {}
    for suffix in (".ply", ".glb"):
        path = tmp / f"terrain{suffix}"
        done = tin_cli(
            "mesh",
            LAZ,
            path,
            "--max-error",
            0.5,
            "--breaklines",
            BREAKLINES,
            "--boundary",
            BOUNDARY,
            "--holes",
            hole,
            "--lakes",
            lake,
            cwd=tmp,
        )
        assert done.returncode == 0, done.stderr
        out[suffix] = (path, done.stdout)
    return LAZ, out


def test_ply_keeps_every_segment_as_edges_and_the_bound(runs):
    laz, out = runs
    path, stdout = out[".ply"]
    mesh = trimesh.load(path, process=False)
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    match = re.search(r"mesh: ([0-9,]+) triangles, ([0-9,]+) vertices", stdout)
    assert match, stdout
    assert len(faces) == int(match.group(1).replace(",", ""))
    assert len(vertices) == int(match.group(2).replace(",", ""))
    reported = float(re.search(r"certified max error ([0-9.e+-]+)", stdout).group(1))
    assert 0 < reported <= 0.5
    boundary = geometries(BOUNDARY)[0]
    region = boundary.difference(shapely.Polygon(HOLE))
    pieces = segments_inside(region)
    assert len(pieces) > 1000
    edges = {
        frozenset(e) for f in faces.tolist() for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))
    }
    for a, b in pieces:
        assert_chain_of_edges(vertices, edges, a, b, tol=1e-6)
    # the bound, at every ground point inside the kept region and off the lake
    las = laspy.read(laz)
    xyz = np.column_stack([las.x, las.y, las.z])[np.asarray(las.classification) == 2]
    kept = region.difference(shapely.Polygon(LAKE))
    inside = shapely.contains(kept, shapely.points(xyz[:, :2]))
    errors = vertical_errors(vertices, faces, xyz[inside])
    assert errors.max() <= reported + 1e-6
    assert errors.max() > 0.5 * reported
    assert len(vertices) < inside.sum() / 2  # it did simplify
    # nothing in the hole, nothing outside the boundary; the lake is flat
    centres = vertices[faces].mean(axis=1)
    assert not shapely.contains(shapely.Polygon(HOLE), shapely.points(centres[:, :2])).any()
    assert shapely.covers(boundary.buffer(1e-6), shapely.points(centres[:, :2])).all()
    in_lake = shapely.contains(shapely.Polygon(LAKE), shapely.points(centres[:, :2]))
    assert in_lake.sum() >= 2
    lake_z = vertices[faces[in_lake]][:, :, 2]
    assert np.all(lake_z == lake_z.flat[0])


def test_glb_is_the_same_mesh(runs):
    _, out = runs
    ply = trimesh.load(out[".ply"][0], process=False)
    scene = trimesh.load(out[".glb"][0], process=False)
    (geometry,) = scene.geometry.values()
    ox, oy, oz = scene.metadata["tin"]["origin"]
    p = np.asarray(geometry.vertices)
    back = np.column_stack([p[:, 0] + ox, -p[:, 2] + oy, p[:, 1] + oz])  # y-up to z-up
    ref = np.asarray(ply.vertices)
    assert len(back) == len(ref) and len(geometry.faces) == len(ply.faces)
    a, b = np.lexsort(back[:, :2].T), np.lexsort(ref[:, :2].T)
    assert np.abs(back[a] - ref[b]).max() < 1e-3  # feet


def test_bad_constraint_file_exits_2_naming_the_flag(tmp_path):
    (tmp_path / "roads.txt").write_text("not a vector file")
    done = tin_cli(
        "mesh", LAZ, tmp_path / "m.ply", "--max-error", 1, "--breaklines", "roads.txt", cwd=tmp_path
    )
    assert done.returncode == 2
    assert "--breaklines" in done.stderr and "roads.txt" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["roads.txt"]

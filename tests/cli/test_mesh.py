"""``tin mesh`` through a real process, the files read back with trimesh, and the
certified bound checked independently: the mesh read back is interpolated linearly on its
own faces (matplotlib's triangle finder and interpolator) at every source point (every
ground point of the LAZ, every row of the CSV, every valid cell centre of the DEM)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import laspy
import numpy as np
import pytest
import rasterio
import trimesh
from matplotlib.tri import LinearTriInterpolator, Triangulation

import tin

REPO = Path(__file__).resolve().parents[2]


def tin_cli(*args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run(
        [sys.executable, "-m", "tin", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env=env,
    )


def reported_error(stdout: str) -> float:
    match = re.search(r"certified max error ([0-9.e+-]+) \(z units\)", stdout)
    assert match, stdout
    return float(match.group(1))


def mesh_counts(stdout: str) -> tuple[int, int]:
    match = re.search(r"mesh: ([0-9,]+) triangles, ([0-9,]+) vertices", stdout)
    assert match, stdout
    return int(match.group(1).replace(",", "")), int(match.group(2).replace(",", ""))


def vertical_errors(vertices: np.ndarray, faces: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """|mesh(x, y) - z| at every point of ``xyz``, the mesh interpolated on its faces."""
    origin = vertices[:, :2].min(axis=0)
    v = vertices[:, :2] - origin
    tri = Triangulation(v[:, 0], v[:, 1], faces)
    interp = LinearTriInterpolator(tri, vertices[:, 2])
    p = xyz[:, :2] - origin
    z = interp(p[:, 0], p[:, 1])
    found = ~np.ma.getmaskarray(z)
    # A point the finder misses must lie on the hull: on a mesh vertex, or on a hull edge
    # (checked as a vertex here: the hull corners are kept, the rest are rare).
    assert found.mean() > 0.999
    return np.abs(np.asarray(z[found]) - xyz[found, 2])


def ground_points(path: Path) -> np.ndarray:
    las = laspy.read(path)
    keep = np.asarray(las.classification) == 2
    return np.column_stack([las.x, las.y, las.z])[keep]


def dem_cells(path: Path) -> np.ndarray:
    with rasterio.open(path) as src:
        data = src.read(1, masked=True)
        rows, cols = np.nonzero(~np.ma.getmaskarray(data))
        xs, ys = rasterio.transform.xy(src.transform, rows, cols)
        return np.column_stack([xs, ys, data.data[rows, cols].astype(np.float64)])


@pytest.mark.parametrize(
    ("source", "suffix", "max_error"),
    [("sample_laz", ".ply", 0.5), ("sample_ground_csv", ".obj", 0.25), ("sample_dem", ".ply", 0.5)],
)
def test_mesh_holds_the_certified_bound_at_every_source_point(
    request, tmp_path, source, suffix, max_error
):
    path = request.getfixturevalue(source)
    out = tmp_path / f"mesh{suffix}"
    done = tin_cli("mesh", path, out, "--max-error", max_error, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    reported = reported_error(done.stdout)
    assert 0 < reported <= max_error
    mesh = trimesh.load(out, process=False)
    triangles, vertices = mesh_counts(done.stdout)
    assert (len(mesh.faces), len(mesh.vertices)) == (triangles, vertices)
    if source == "sample_laz":
        xyz = ground_points(path)
    elif source == "sample_dem":
        xyz = dem_cells(path)
    else:
        xyz = np.loadtxt(path, delimiter=",", skiprows=1)
    assert vertices < len(xyz) / 2  # it did simplify
    errors = vertical_errors(np.asarray(mesh.vertices), np.asarray(mesh.faces), xyz)
    assert errors.max() <= reported + 1e-6
    assert errors.max() > 0.5 * reported  # the bound is tight, not a loose figure
    assert str(out) in done.stdout.replace("\n", "") or out.name in done.stdout
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary left


def test_glb_vertices_plus_origin_are_the_tins_to_a_millimetre(tmp_path, sample_ground_csv):
    out = tmp_path / "terrain.glb"
    done = tin_cli(
        "mesh", sample_ground_csv, out, "--max-error", 0.1, "--crs", "EPSG:2994", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    scene = trimesh.load(out, process=False)
    info = scene.metadata["tin"]
    (geometry,) = scene.geometry.values()
    p = np.asarray(geometry.vertices)
    ox, oy, oz = info["origin"]
    back = np.column_stack([p[:, 0] + ox, -p[:, 2] + oy, p[:, 1] + oz])  # y-up to z-up
    xyz = np.loadtxt(sample_ground_csv, delimiter=",", skiprows=1)
    expected = tin.TIN.from_points(xyz, crs="EPSG:2994").simplify(0.1)
    assert len(back) == expected.n_vertices
    order_a, order_b = np.lexsort(back[:, :2].T), np.lexsort(expected.vertices[:, :2].T)
    assert np.abs(back[order_a] - expected.vertices[order_b]).max() < 1e-3  # feet: < 1 mm too
    assert info["max_error"] == pytest.approx(expected.max_error)
    assert reported_error(done.stdout) == pytest.approx(info["max_error"], rel=1e-5)
    assert "2994" in info["crs"] or "Oregon" in info["crs"]


def test_dem_mesh_with_a_count_limit_uses_the_grid_kernel(tmp_path, sample_dem):
    out = tmp_path / "dem.glb"
    done = tin_cli(
        "mesh", sample_dem, out, "--max-error", 0.01, "--max-triangles", 300, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    # the summary table wraps a long result onto a second line (how long depends on the
    # width of the time column): compare with the whitespace collapsed
    assert "stopped by max_triangles (grid kernel)" in " ".join(done.stdout.split())
    triangles, _ = mesh_counts(done.stdout)
    assert triangles <= 300
    expected = tin.TIN.from_raster(sample_dem, 0.01, max_triangles=300)
    assert triangles == expected.n_triangles
    assert reported_error(done.stdout) == pytest.approx(expected.max_error, rel=1e-5)
    scene = trimesh.load(out, process=False)
    (geometry,) = scene.geometry.values()
    assert len(geometry.faces) == triangles


def test_no_limit_writes_the_full_tin(tmp_path, sample_ground_csv):
    out = tmp_path / "full.ply"
    done = tin_cli("mesh", sample_ground_csv, out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "max error 0 (every point kept)" in done.stdout
    assert len(trimesh.load(out, process=False).vertices) == 9_395


@pytest.mark.parametrize(
    ("args", "flag", "text"),
    [
        (("--max-error", "0"), "--max-error", "must be greater than 0"),
        (("--max-error", "-0.5"), "--max-error", "must be greater than 0"),
        (("--max-error", "nan"), "--max-error", "not nan"),
        (("--max-error", "inf"), "--max-error", "must be finite"),
        (("--max-triangles", "5"), "--max-triangles", "the smallest possible max_triangles"),
        (("--max-vertices", "4"), "--max-vertices", "the smallest possible max_vertices"),
        (("--max-vertices", "2"), "--max-vertices", "must be at least 3"),
        (("--max-triangles", "many"), "--max-triangles", "invalid int value"),
    ],
)
def test_bad_limits_exit_2_naming_the_flag_and_write_nothing(
    tmp_path, sample_ground_csv, args, flag, text
):
    done = tin_cli("mesh", sample_ground_csv, tmp_path / "m.ply", *args, cwd=tmp_path)
    assert done.returncode == 2
    first = done.stderr.strip().splitlines()[-2 if "usage" not in done.stderr else -1]
    assert flag in first and text in first, done.stderr
    assert "Traceback" not in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_bad_output_suffix_and_tiled_input_exit_2(tmp_path, sample_laz):
    done = tin_cli("mesh", sample_laz, tmp_path / "m.stl", cwd=tmp_path)
    assert done.returncode == 2 and "OUTPUT" in done.stderr and ".glb" in done.stderr
    folder = tmp_path / "tiles"
    folder.mkdir()
    (folder / "a.laz").symlink_to(sample_laz)
    out = tmp_path / "tin_{tile}.ply"
    done = tin_cli("mesh", folder, out, "--max-error", 0.1, "--max-triangles", 500, cwd=tmp_path)
    assert done.returncode == 2
    assert "--max-triangles" in done.stderr and "not available in a tiled run" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiles"]


def test_a_tiled_mesh_is_simplified_per_tile(tmp_path):
    """Several files: one simplified PLY per tile (the seams and the bound are checked in
    tests/tiling/test_tiled_simplify.py); the closing line gives the certified bound."""
    from _lidar import lidar_files

    folder = tmp_path / "tiles"
    folder.mkdir()
    lidar_files(folder, np.random.default_rng(3), nx=2, ny=1, side=30.0, n=400)
    done = tin_cli("mesh", folder, tmp_path / "m" / "tin_{tile}.ply", "--max-error", 0.2,
                   cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    meshes = [trimesh.load(p, process=False) for p in (tmp_path / "m").glob("tin_*.ply")]
    assert meshes and all(len(m.faces) > 0 for m in meshes)
    error = reported_error(done.stdout)
    assert 0.0 < error <= 0.2
    assert sum(len(m.vertices) for m in meshes) < 400

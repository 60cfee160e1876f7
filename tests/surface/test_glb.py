"""GLB export (issue 20): float32 positions relative to an origin kept in the extras."""

from __future__ import annotations

import numpy as np
import trimesh

import tin


def _load(path):
    scene = trimesh.load(path, process=False)
    assert isinstance(scene, trimesh.Scene)
    (mesh,) = scene.geometry.values()
    return scene.metadata["tin"], mesh


def _back(info, positions):
    ox, oy, oz = info["origin"]
    assert info["axes"] == "x, z, -y"
    p = np.asarray(positions, dtype=np.float64)
    return np.column_stack([p[:, 0] + ox, oy - p[:, 2], p[:, 1] + oz])


def test_glb_round_trip_to_a_millimetre(sample_ground_csv, tmp_path):
    xyz = np.loadtxt(sample_ground_csv, delimiter=",", skiprows=1)
    # feet in a state plane: x ~ 6.4e6, y ~ 8.6e5, where float32 steps are 0.5 ft
    source = tin.TIN.from_points(xyz, crs="EPSG:2994").simplify(0.5)
    path = source.export(tmp_path / "autzen.glb")
    info, mesh = _load(path)
    assert info["origin"] == [source.origin[0], source.origin[1], 0.0]
    assert info["max_error"] == source.max_error
    assert "2994" in info["crs"] or "Oregon" in info["crs"]
    back = _back(info, mesh.vertices)
    assert back.shape == source.vertices.shape
    assert np.abs(back - source.vertices).max() < 1e-3
    np.testing.assert_array_equal(mesh.faces, source.triangles)
    # y-up: the faces are still counter-clockwise seen from above (normals to +y)
    assert (mesh.face_normals[:, 1] > 0).all()
    # absolute float32 would not have kept them
    assert np.abs(source.vertices.astype(np.float32) - source.vertices).max() > 1e-3


def test_glb_with_a_given_offset_leaves_no_temporary_file(tmp_path):
    source = tin.TIN.from_points([[500000.0, 4e6, 10], [500010, 4e6, 11], [500000, 4e6 + 10, 12]])
    path = source.export(tmp_path / "t.glb", offset=(500000.0, 4e6, 10.0))
    info, mesh = _load(path)
    assert info["origin"] == [500000.0, 4e6, 10.0] and "max_error" not in info
    assert np.abs(_back(info, mesh.vertices) - source.vertices).max() < 1e-6
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.glb"]

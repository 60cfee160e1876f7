"""Mesh export: Trimesh conversion, binary PLY and OBJ round-trips through trimesh."""

import numpy as np
import pytest
import trimesh

from tin.surface import TIN

UTM = (636001.0, 848935.0)


@pytest.fixture(scope="module")
def tin():
    rng = np.random.default_rng(2)
    xy = np.round(rng.uniform(0, 50, (400, 2)) * 100) / 100 + UTM
    z = np.round((410 + 3 * np.sin(xy[:, 0] / 5) + 0.1 * (xy[:, 1] - UTM[1])) * 100) / 100
    xy[5] = (UTM[0] + 1, UTM[1] + 1)
    z[5:9] = 420.0  # a flat face is likely somewhere; aspect NaN must survive the file
    return TIN.from_points(np.column_stack([xy, z]), crs="EPSG:2994")


def ply_header(path):
    raw = path.read_bytes()
    return raw[: raw.index(b"end_header\n")].decode("ascii").splitlines()


def test_to_trimesh(tin):
    mesh = tin.to_trimesh()
    assert isinstance(mesh, trimesh.Trimesh)
    np.testing.assert_array_equal(mesh.vertices, tin.vertices)
    np.testing.assert_array_equal(mesh.faces, tin.triangles)
    assert (mesh.face_normals[:, 2] > 0).all()  # CCW from above: normals up
    np.testing.assert_allclose(mesh.face_normals, tin.face_normals, atol=1e-9)
    assert mesh.area == pytest.approx(tin.area.surface, rel=1e-12)
    np.testing.assert_array_equal(mesh.vertex_attributes["elevation"], tin.vertices[:, 2])
    np.testing.assert_array_equal(mesh.face_attributes["slope"], tin.slope())
    assert mesh.metadata["offset"] == (0.0, 0.0, 0.0)
    assert "2994" in mesh.metadata["crs"] or "Oregon" in mesh.metadata["crs"]
    shifted = tin.to_trimesh(offset="origin")
    np.testing.assert_array_equal(shifted.vertices + (*tin.origin, 0.0), tin.vertices)


@pytest.mark.parametrize("offset", [None, "origin", (636000.0, 848900.0, 400.0)])
def test_ply_round_trip(tin, tmp_path, offset):
    path = tin.export(tmp_path / "tin.ply", offset=offset)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tin.ply"]
    header = ply_header(path)
    assert header[1] == "format binary_little_endian 1.0"
    assert "property double x" in header and "property double elevation" in header
    assert "property double slope" in header and "property double aspect" in header
    recorded = next(h for h in header if h.startswith("comment tin_offset "))
    shift = np.array([float(v) for v in recorded.split()[2:]])
    expected_shift = {None: (0.0, 0.0, 0.0), "origin": (*tin.origin, 0.0)}.get(offset, offset)
    np.testing.assert_array_equal(shift, expected_shift)
    assert any(h.startswith("comment crs ") and "Oregon" in h for h in header)

    mesh = trimesh.load(path, process=False)
    assert len(mesh.vertices) == tin.n_vertices and len(mesh.faces) == tin.n_triangles
    np.testing.assert_array_equal(mesh.faces, tin.triangles)
    np.testing.assert_array_equal(mesh.vertices + shift, tin.vertices)  # full precision
    raw = mesh.metadata["_ply_raw"]
    np.testing.assert_array_equal(raw["vertex"]["data"]["elevation"], tin.vertices[:, 2])
    np.testing.assert_array_equal(raw["face"]["data"]["slope"], tin.slope())
    np.testing.assert_array_equal(raw["face"]["data"]["aspect"], tin.aspect())  # NaN == NaN


@pytest.mark.parametrize("offset", [None, "origin"])
def test_obj_round_trip(tin, tmp_path, offset):
    path = tin.export(tmp_path / "tin.obj", offset=offset)
    text = path.read_text()
    shift = np.array([0.0, 0.0, 0.0]) if offset is None else np.array([*tin.origin, 0.0])
    assert text.startswith("# tin_offset " + " ".join(repr(float(v)) for v in shift))
    mesh = trimesh.load(path, process=False, maintain_order=True)
    assert len(mesh.vertices) == tin.n_vertices and len(mesh.faces) == tin.n_triangles
    np.testing.assert_array_equal(mesh.faces, tin.triangles)
    np.testing.assert_array_equal(mesh.vertices + shift, tin.vertices)


def test_export_errors(tin, tmp_path):
    with pytest.raises(ValueError, match=r"suffix must be one of \('.ply', '.obj', '.glb'\)"):
        tin.export(tmp_path / "tin.stl")
    with pytest.raises(ValueError, match="offset must be None, 'origin'"):
        tin.export(tmp_path / "tin.ply", offset="centre")
    with pytest.raises(ValueError, match="three finite numbers"):
        tin.export(tmp_path / "tin.ply", offset=(1.0, 2.0))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("crs", ["EPSG:32610", "EPSG:4979"])
def test_ply_header_is_ascii_for_any_crs(tmp_path, crs):
    """WKT2 of EPSG:32610 names its area of use with a degree sign ("126°W"); the PLY
    header is ASCII, so the export crashed with a UnicodeEncodeError."""
    import pyproj

    xy = np.random.default_rng(3).random((50, 2)) * 100
    surface = TIN.from_points(np.column_stack([xy, xy[:, 0]]), crs=crs)
    path = surface.export(tmp_path / "tin.ply")
    line = next(h for h in ply_header(path) if h.startswith("comment crs "))
    assert pyproj.CRS.from_wkt(line[len("comment crs ") :]) == pyproj.CRS(crs)

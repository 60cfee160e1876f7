"""Mesh export of a TIN: a :class:`trimesh.Trimesh`, binary PLY, Wavefront OBJ and glTF
binary (GLB) files.

Coordinates and ``offset``
--------------------------
``offset`` picks what is written as vertex coordinates:

* ``None`` (default): the coordinates as they are, at full float64 precision.
* ``"origin"``: minus the TIN's local origin ``(x0, y0, 0)`` (small numbers, convenient for
  viewers and game engines that use float32).
* ``(ox, oy, oz)``: minus that offset.

The offset subtracted is recorded in the file (a ``comment tin_offset ox oy oz`` line in
the PLY header, a ``# tin_offset ox oy oz`` line at the top of the OBJ) and in
``Trimesh.metadata["offset"]``; add it back to get the true coordinates.

PLY files are binary little-endian with float64 ``x y z`` and these extra properties:
vertex ``elevation`` (the true z, offset or not), face ``slope`` (degrees) and ``aspect``
(degrees clockwise from north, NaN on flat faces; both NaN for a geographic CRS, whose
XY are degrees). trimesh's own PLY writer stores vertices
as float32, which rounds projected coordinates to centimetres or worse (636001.76 becomes
636001.75), so the PLY is written here directly; trimesh and other PLY readers load it.
OBJ files hold positions and faces only, written by trimesh with enough decimals to
reproduce every float64 coordinate.

GLB files (glTF 2.0 binary, for web viewers and Blender) store float32 positions, so
they are always written relative to an origin: ``offset=None`` means ``"origin"`` there
(the TIN's ``(x0, y0, 0)``). glTF is y-up: a vertex ``(x, y, z)`` is stored as ``(x - ox,
z - oz, -(y - oy))`` (a rotation: the faces stay counter-clockwise seen from above, their
normals point to +y). The scene's ``extras`` (trimesh's ``Scene.metadata``) hold
``{"tin": {"origin": [ox, oy, oz], "axes": "x, z, -y", "crs": WKT or null}}`` plus
``"max_error"`` for a simplified TIN: ``x = X + ox``, ``y = oy - Z``, ``z = Y + oz``.
UTM-sized coordinates then keep about 1 mm of precision over a 16 km extent.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tin._files import atomic_output

if TYPE_CHECKING:
    import pyproj
    import trimesh

    from tin.surface.model import TIN

__all__ = [
    "EXPORT_FORMATS",
    "GLB_AXES",
    "export",
    "glb_bytes",
    "resolve_offset",
    "to_trimesh",
    "write_ply",
]

EXPORT_FORMATS = (".ply", ".obj", ".glb")

GLB_AXES = "x, z, -y"  # how a glTF position (X, Y, Z) maps to the TIN's axes


def resolve_offset(tin: TIN, offset: Any) -> np.ndarray:
    """The (3,) float64 offset subtracted from vertex coordinates for ``offset``."""
    if offset is None:
        return np.zeros(3)
    if isinstance(offset, str):
        if offset != "origin":
            raise ValueError(f"offset must be None, 'origin' or (ox, oy, oz), got {offset!r}")
        return np.array([tin.origin[0], tin.origin[1], 0.0])
    arr = np.asarray(offset, dtype=np.float64)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise ValueError(f"offset must be None, 'origin' or three finite numbers, got {offset!r}")
    return arr


def _face_attributes(tin: TIN) -> dict[str, Any]:
    """Face slope and aspect in degrees; NaN for a TIN in a geographic CRS, whose slope
    would mix degrees of XY with the unit of z (a mesh in lon/lat is still a mesh)."""
    from tin.errors import UnitsError

    try:
        return {"slope": tin.slope("degrees"), "aspect": tin.aspect()}
    except UnitsError:
        unknown = np.full(tin.n_triangles, np.nan)
        return {"slope": unknown, "aspect": unknown.copy()}


def to_trimesh(tin: TIN, offset: Any = None) -> trimesh.Trimesh:
    """The TIN as a :class:`trimesh.Trimesh` (vertices untouched, faces CCW so normals are up).

    ``vertex_attributes["elevation"]`` holds z and ``face_attributes`` hold ``slope`` and
    ``aspect`` in degrees; ``metadata`` records ``offset`` and ``crs`` (WKT or None).
    """
    import trimesh

    shift = resolve_offset(tin, offset)
    mesh = trimesh.Trimesh(
        vertices=tin.vertices - shift,
        faces=tin.triangles,
        vertex_attributes={"elevation": tin.vertices[:, 2].copy()},
        face_attributes=_face_attributes(tin),
        process=False,
        validate=False,
    )
    mesh.metadata["offset"] = tuple(float(v) for v in shift)
    mesh.metadata["crs"] = tin.crs.to_wkt() if tin.crs is not None else None
    return mesh


def export(
    tin: TIN, path: str | os.PathLike[str], offset: Any = None, *, overwrite: bool = False
) -> Path:
    """Write the TIN to ``path`` (``.ply``, ``.obj`` or ``.glb``, chosen by suffix); return
    the path.

    The file is written to a temporary file in the same folder and renamed when complete.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in EXPORT_FORMATS:
        raise ValueError(
            f"cannot export {str(path)!r}: the suffix must be one of "
            f"{EXPORT_FORMATS}, got {path.suffix!r}"
        )
    if suffix == ".glb" and offset is None:
        offset = "origin"  # float32 positions: never absolute UTM values
    shift = resolve_offset(tin, offset)
    with atomic_output(path, overwrite=overwrite) as tmp:
        if suffix == ".ply":
            _write_ply(tin, tmp, shift)
        elif suffix == ".glb":
            _write_glb(tin, tmp, shift)
        else:
            _write_obj(tin, tmp, shift)
    return path


def glb_bytes(tin: TIN, shift: np.ndarray) -> bytes:
    """The GLB file of the module notes, ``shift`` (3,) the origin subtracted."""
    import trimesh
    from trimesh.exchange.gltf import export_glb

    local = tin.vertices - shift
    positions = np.column_stack([local[:, 0], local[:, 2], -local[:, 1]])
    mesh = trimesh.Trimesh(vertices=positions, faces=tin.triangles, process=False, validate=False)
    scene = trimesh.Scene(mesh)
    info: dict[str, Any] = {
        "origin": [float(v) for v in shift],
        "axes": GLB_AXES,
        "crs": tin.crs.to_wkt() if tin.crs is not None else None,
    }
    if tin.max_error is not None:
        info["max_error"] = tin.max_error
    scene.metadata["tin"] = info
    data: bytes = export_glb(scene, include_normals=False)
    return data


def _write_glb(tin: TIN, path: Path, shift: np.ndarray) -> None:
    with open(path, "wb") as f:
        f.write(glb_bytes(tin, shift))


def ascii_wkt(crs: pyproj.CRS) -> str:
    """One-line WKT of ``crs`` for headers that must be ASCII (PLY): GDAL's WKT1, which has
    no area-of-use text (WKT2's "126°W"), else WKT2 with non-ASCII characters escaped."""
    from pyproj.enums import WktVersion

    try:
        wkt = crs.to_wkt(WktVersion.WKT1_GDAL)
    except Exception:  # pyproj raises CRSError for CRSs that WKT1 cannot express
        wkt = None
    if not wkt:
        wkt = crs.to_wkt()
    return wkt.encode("ascii", "backslashreplace").decode("ascii")


def _offset_text(shift: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in shift)


def _write_ply(tin: TIN, path: Path, shift: np.ndarray) -> None:
    attrs = _face_attributes(tin)
    write_ply(path, tin.vertices, tin.triangles, attrs["slope"], attrs["aspect"], tin.crs, shift)


def write_ply(
    path: Path,
    vertices: np.ndarray,
    triangles: np.ndarray,
    slope: np.ndarray,
    aspect: np.ndarray,
    crs: pyproj.CRS | None,
    shift: np.ndarray,
    comments: tuple[str, ...] = (),
) -> None:
    """Write a binary PLY (the format of the module notes) of ``vertices`` (n, 3, CRS
    units), CCW ``triangles`` (m, 3) and their ``slope`` and ``aspect`` (degrees), with
    ``shift`` (3,) subtracted from the coordinates; ``comments``: more header comment
    lines (ASCII, one line each)."""
    verts = np.empty(
        len(vertices), dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("elevation", "<f8")]
    )
    shifted = vertices - shift
    verts["x"], verts["y"], verts["z"] = shifted[:, 0], shifted[:, 1], shifted[:, 2]
    verts["elevation"] = vertices[:, 2]
    faces = np.empty(
        len(triangles),
        dtype=[("n", "u1"), ("vertex_indices", "<i4", (3,)), ("slope", "<f8"), ("aspect", "<f8")],
    )
    faces["n"] = 3
    faces["vertex_indices"] = triangles
    faces["slope"], faces["aspect"] = slope, aspect
    header = [
        "ply",
        "format binary_little_endian 1.0",
        "comment written by tin",
        f"comment tin_offset {_offset_text(shift)}",
    ]
    if crs is not None:
        header.append(f"comment crs {ascii_wkt(crs)}")
    header += [f"comment {c}" for c in comments]
    header += [
        f"element vertex {len(verts)}",
        "property double x",
        "property double y",
        "property double z",
        "property double elevation",
        f"element face {len(faces)}",
        "property list uchar int vertex_indices",
        "property double slope",
        "property double aspect",
        "end_header",
    ]
    with open(path, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        f.write(verts.tobytes())
        f.write(faces.tobytes())


def _decimals_for_full_precision(values: np.ndarray) -> int:
    """Fixed decimals that reproduce every float64 in ``values`` (17 significant digits for
    the smallest non-zero magnitude, at most 20 decimals)."""
    mags = np.abs(values[values != 0])
    if mags.size == 0:
        return 1
    smallest_exponent = math.floor(math.log10(float(mags.min())))
    return int(min(20, max(1, 16 - smallest_exponent)))


def _write_obj(tin: TIN, path: Path, shift: np.ndarray) -> None:
    from trimesh.exchange.obj import export_obj

    mesh = to_trimesh(tin, offset=tuple(shift))
    text = export_obj(
        mesh,
        include_normals=False,
        include_color=False,
        include_texture=False,
        digits=_decimals_for_full_precision(mesh.vertices),
        header=f"tin_offset {_offset_text(shift)}",
    )
    with open(path, "w", encoding="ascii") as f:
        f.write(text)

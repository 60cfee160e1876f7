"""Synthetic LAS files for the tests of tiled runs, and the in-memory reference run."""

from __future__ import annotations

import sys
from pathlib import Path

import laspy
import numpy as np
import pyproj

from tin import io
from tin.surface import TIN

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import _common as common  # noqa: E402

X0, Y0 = 500_000.0, 4_100_000.0
CRS = pyproj.CRS.from_epsg(32610)


def write_las(
    path: Path, xyz: np.ndarray, classes: np.ndarray | None = None, crs=CRS, scale: float = 0.01
) -> Path:
    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = np.array([scale, scale, 0.01])
    header.offsets = np.floor(xyz.min(axis=0)) if scale != 0.01 else np.array([X0, Y0, 0.0])
    if crs is not None:
        header.add_crs(crs)
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.classification = np.full(len(xyz), 2, np.uint8) if classes is None else classes
    las.write(path)
    return path


def write_vector(path: Path, geometries, crs=CRS, fields=None) -> Path:
    """A one-layer GeoPackage (layer ``features``) of shapely ``geometries``, all of the
    first one's type, with optional attribute ``fields`` (name -> values): the writer of
    the benchmarks (``benchmarks/_common.py``), in :data:`CRS` by default."""
    return common.write_vector(path, geometries, crs, fields)


def surface(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    u, v = (x - X0) / 37.0, (y - Y0) / 23.0
    return 120.0 + 8.0 * np.sin(u) * np.cos(v) + 0.05 * (x - X0)


def lidar_files(folder: Path, rng: np.random.Generator, nx=3, ny=2, side=60.0, n=900) -> list[Path]:
    """``nx`` by ``ny`` files of ``side`` metres, jittered points quantised to 1 cm, some
    non-ground (class 1) points above the ground, and points on the files' edges."""
    paths = []
    for j in range(ny):
        for i in range(nx):
            x = X0 + side * (i + rng.random(n))
            y = Y0 + side * (j + rng.random(n))
            x[:20] = X0 + side * i  # exactly on the file's (and tiles') left edge
            y[20:40] = Y0 + side * j
            x, y = np.round(x, 2), np.round(y, 2)
            z = np.round(surface(x, y), 2)
            cls = np.where(rng.random(n) < 0.3, 1, 2).astype(np.uint8)
            z = np.where(cls == 1, z + 5.0, z)
            paths.append(write_las(folder / f"tile_{i}_{j}.las", np.column_stack([x, y, z]), cls))
    return paths


def reference(paths, resolution, band="elevation", max_edge=None, **read_kw) -> np.ndarray:
    """One global TIN of every file's points, in file order, rasterized (``max_edge`` as
    :meth:`TIN.rasterize` takes it: None, a length or "auto")."""
    xyz = np.concatenate([io.read_las(p, **read_kw).xyz for p in paths])
    return TIN.from_points(xyz).rasterize(resolution, band=band, max_edge=max_edge).data

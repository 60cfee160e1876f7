"""Shared by the ``tin ground`` CLI tests (in memory and tiled): the command in a real
process, and the check that a written LAS/LAZ differs from its input only in the class."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import laspy
import numpy as np
import pyproj
from laspy.vlrs.vlrlist import VLRList

ROOT = Path(__file__).resolve().parents[1]


def write_attributed_las(
    path: Path,
    xyz: np.ndarray,
    classes: np.ndarray,
    rng: np.random.Generator,
    *,
    offsets: np.ndarray,
    noise_and_water: int,
    user_data: bool = False,
    evlr: bool = False,
) -> None:
    """A LAS 1.4 point format 7 file of ``xyz`` (EPSG:32610, 1 cm scales, ``offsets``)
    with every kind of attribute ``tin ground`` must keep: an extra-bytes dimension
    (``reflectance``), a VLR of its own (and an EVLR if ``evlr``), and intensity, returns,
    GPS time, red, ``user_data`` if asked and the withheld flag drawn from ``rng``.
    ``classes`` (changed in place) gets ``noise_and_water`` random points each of class
    7, 18 and 9."""
    n = len(xyz)
    header = laspy.LasHeader(point_format=7, version="1.4")
    header.scales = np.array([0.01, 0.01, 0.01])
    header.offsets = offsets
    header.add_crs(pyproj.CRS.from_epsg(32610))
    header.add_extra_dim(laspy.ExtraBytesParams(name="reflectance", type=np.float32))
    header.vlrs.append(laspy.VLR("tin_test", 42, "a VLR of our own", b"\x01\x02\x03"))
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    k = noise_and_water
    special = rng.choice(n, 3 * k, replace=False)
    classes[special[:k]], classes[special[k : 2 * k]], classes[special[2 * k :]] = 7, 18, 9
    las.classification = classes
    las.intensity = rng.integers(0, 65535, n, dtype=np.uint16)
    las.return_number = rng.integers(1, 4, n)
    las.number_of_returns = np.full(n, 3, np.uint8)
    las.gps_time = np.sort(rng.uniform(0, 1e5, n))
    las.red = rng.integers(0, 65535, n, dtype=np.uint16)
    if user_data:
        las.user_data = rng.integers(0, 255, n, dtype=np.uint8)
    las.reflectance = rng.random(n).astype(np.float32)
    las.withheld = rng.random(n) < 0.01
    if evlr:
        las.evlrs = VLRList([laspy.VLR("tin_test", 7, "an EVLR", b"evlr bytes")])
    las.write(path)


def run(*args: object) -> subprocess.CompletedProcess:
    """``python -m tin ground ARGS...`` with this tree on the path."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "tin", "ground", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )


def assert_only_classes_changed(
    src: Path, dst: Path, *, bounds: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Every dimension but the class, the header's format, version, scales, offsets and
    bounds (unless ``bounds=False``: the in-memory writer recomputes them), the VLRs, EVLRs
    and CRS of ``dst`` equal ``src``'s; returns both classes."""
    a, b = laspy.read(src), laspy.read(dst)
    assert a.header.point_format.id == b.header.point_format.id
    assert a.header.version == b.header.version
    assert len(a.points) == len(b.points)
    for name in a.point_format.dimension_names:
        if name == "classification":
            continue
        assert np.array_equal(np.asarray(a[name]), np.asarray(b[name])), name
    assert np.array_equal(a.header.scales, b.header.scales)
    assert np.array_equal(a.header.offsets, b.header.offsets)
    if bounds:
        assert np.array_equal(a.header.mins, b.header.mins)
        assert np.array_equal(a.header.maxs, b.header.maxs)
    for old, new in ((a.header.vlrs, b.header.vlrs), (a.header.evlrs, b.header.evlrs)):
        assert [(v.user_id, v.record_id, v.record_data_bytes()) for v in old or []] == [
            (v.user_id, v.record_id, v.record_data_bytes()) for v in new or []
        ]
    assert a.header.parse_crs() == b.header.parse_crs()
    return np.asarray(a.classification), np.asarray(b.classification)

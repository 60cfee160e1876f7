"""Shared by the ``tin ground`` CLI tests (in memory and tiled): the command in a real
process, and the check that a written LAS/LAZ differs from its input only in the class."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import laspy
import numpy as np

ROOT = Path(__file__).resolve().parents[1]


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

"""``triangulate(..., progress=callback)``: real counts, and the very same triangulation.

The build with a callback inserts the points in slices (one call of the insertion loop
each, :func:`tin.delaunay._build._insert_points`); everything the loop keeps between
points is carried from slice to slice, so every array and counter must equal the build
without a callback. One slice per point (``PROGRESS_STEPS`` raised) is the hardest case:
slices that end on a duplicate, walks that start where the previous slice stopped.
"""

from __future__ import annotations

import numpy as np
import pytest

import tin
from tin import io
from tin.delaunay import _build

MODES = ("walk", "dag")


def _random(n=20_000, seed=1):
    return np.random.default_rng(seed).random((n, 2))


def _grid(side=120, seed=2):  # cocircular quadruples everywhere, points on edges
    g = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)
    return np.random.default_rng(seed).permutation(g.astype(np.float64))


def _lidar_like(n=20_000, seed=3):
    """UTM-offset points on a 1 cm lattice, 3 % of the rows exact copies of others."""
    rng = np.random.default_rng(seed)
    xy = np.round(rng.uniform(0.0, 80.0, (n, 2)) + (500_000.0, 4_100_000.0), 2)
    copies = rng.integers(0, n, n // 33)
    xy[rng.integers(0, n, copies.size)] = xy[copies]
    return xy


DATA = {"random": _random, "grid": _grid, "lidar-like": _lidar_like}


def _arrays(tri: tin.Triangulation) -> dict[str, object]:
    return {
        "points": np.array(tri.points),
        "triangles": np.array(tri.triangles),
        "neighbors": np.array(tri.neighbors),
        "duplicates": np.array(tri.duplicates),
        "hull": np.array(tri.hull),
        "stats": dict(tri.stats),
    }


def _assert_same(a: tin.Triangulation, b: tin.Triangulation) -> None:
    got, want = _arrays(a), _arrays(b)
    assert got["stats"] == want["stats"]
    for key in ("points", "triangles", "neighbors", "duplicates", "hull"):
        assert got[key].dtype == want[key].dtype, key
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)
    # the state a later insert() starts from is the same too
    extra = np.random.default_rng(9).random((50, 2)) * 0.5 + a.points.min(axis=0)
    a.insert(extra)
    b.insert(extra)
    assert _arrays(a)["stats"] == _arrays(b)["stats"]
    np.testing.assert_array_equal(a.triangles, b.triangles)
    np.testing.assert_array_equal(a.neighbors, b.neighbors)


def _ignore(done: int, total: int) -> None:
    pass


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", list(DATA))
def test_progress_gives_the_same_triangulation(name, mode):
    xy = DATA[name]()
    _assert_same(
        tin.triangulate(xy, locate=mode, progress=_ignore), tin.triangulate(xy, locate=mode)
    )


@pytest.mark.parametrize("mode", MODES)
def test_one_slice_per_point_gives_the_same_triangulation(mode, monkeypatch):
    rng = np.random.default_rng(4)
    xy = np.round(rng.random((3_000, 2)) * 30) / 2  # about 1 in 4 rows a duplicate
    want = tin.triangulate(xy, locate=mode)
    assert want.stats["duplicates"] > 500
    monkeypatch.setattr(_build, "PROGRESS_STEPS", 10**9)
    calls = []
    got = tin.triangulate(xy, locate=mode, progress=lambda d, t: calls.append(d))
    assert calls == [0, *range(2, len(xy) + 1)]  # 0 first, then p0 and one more per slice
    _assert_same(got, want)


def test_progress_on_a_real_lidar_sample(sample_laz):
    xy = io.read_las(sample_laz).xyz[:, :2]
    _assert_same(tin.triangulate(xy, progress=_ignore), tin.triangulate(xy))


@pytest.mark.parametrize("mode", MODES)
def test_callback_counts_increase_to_the_total(mode):
    xy = _random(10_001)
    calls = []
    tin.triangulate(xy, locate=mode, progress=lambda done, total: calls.append((done, total)))
    done = [d for d, _ in calls]
    assert {t for _, t in calls} == {len(xy)}
    assert done[0] == 0 and done[-1] == len(xy)
    assert all(a < b for a, b in zip(done, done[1:], strict=False))
    # every 1/64 of the points at least (the first step is the ordering, then p0)
    steps = np.diff(done[1:])
    assert steps.max() <= -(-(len(xy) - 1) // _build.PROGRESS_STEPS)
    assert len(calls) >= _build.PROGRESS_STEPS


def test_tin_from_points_passes_progress_on():
    xyz = np.column_stack([_random(5_000), np.arange(5_000.0)])
    calls = []
    surface = tin.TIN.from_points(xyz, progress=lambda d, t: calls.append((d, t)))
    assert calls[0] == (0, 5_000) and calls[-1] == (5_000, 5_000)
    np.testing.assert_array_equal(surface.triangles, tin.TIN.from_points(xyz).triangles)


def test_small_inputs_report_too():
    calls = []
    tin.triangulate([[0, 0], [1, 0], [0, 1]], progress=lambda d, t: calls.append((d, t)))
    assert calls[0] == (0, 3) and calls[-1] == (3, 3)

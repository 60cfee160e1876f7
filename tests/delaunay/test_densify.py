"""tin.delaunay.densify: the compiled rounds against a plain re-implementation that
rebuilds the TIN from scratch with ``triangulate`` every round and tests every candidate
in numpy; the final heights against barycentric interpolation on ``triangulate`` of the
kept rows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from tin.delaunay import triangulate
from tin.delaunay.densify import progressive_densification


def _frame(xy: np.ndarray, z: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Four corners ``margin`` outside the bounds at the mean z (the top-right one is the
    lexicographically highest row), followed by the points."""
    (x0, y0), (x1, y1) = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return np.vstack([corners, xy]), np.concatenate([np.full(4, z.mean()), z])


def _normals(tri: np.ndarray, xy: np.ndarray, z: np.ndarray) -> np.ndarray:
    a, b, c = (np.column_stack([xy[tri[:, k]], z[tri[:, k]]]) for k in range(3))
    n = np.cross(b - a, c - a)
    return n / np.linalg.norm(n, axis=1)[:, None]


def _reference(xy, z, fixed, cand, max_d, max_angle, max_rounds):  # type: ignore[no-untyped-def]
    """Axelsson's rounds, the slow and obvious way: (kept rows as a set, per-round counts)."""
    kept = list(fixed)
    rest = np.array(cand)
    rounds = []
    sin_a = math.sin(math.radians(max_angle))
    for _ in range(max_rounds):
        tri_obj = triangulate(xy[kept])
        tri = np.asarray(kept)[tri_obj.triangles]
        loc = tri_obj.locate(xy[rest, 0], xy[rest, 1])
        n = _normals(tri, xy, z)[loc]
        p = np.column_stack([xy[rest], z[rest]])
        a = np.column_stack([xy[tri[loc, 0]], z[tri[loc, 0]]])
        d = np.abs(((p - a) * n).sum(axis=1))
        ok = (loc >= 0) & (d <= max_d)
        for k in range(3):
            v = tri[loc, k]
            r = np.linalg.norm(p - np.column_stack([xy[v], z[v]]), axis=1)
            ok &= (r > 0) & (d <= sin_a * r)
        picks = []
        for t in np.unique(loc[ok]):
            mine = np.flatnonzero(ok & (loc == t))
            picks.append(int(rest[mine[np.argmin(d[mine])]]))
        if not picks:
            break
        rounds.append(len(picks))
        kept += picks
        rest = rest[~np.isin(rest, picks)]
    return set(kept), rounds


def _terrain(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Rolling ground, a third of the points lifted 1-10 m (vegetation)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 60.0, (n, 2)) + [500_000.0, 4_100_000.0]
    u, v = (xy - xy.min(axis=0)).T
    z = 3.0 * np.sin(u / 9.0) + 0.05 * v + rng.normal(0, 0.03, n)
    lift = rng.random(n) < 0.33
    z[lift] += rng.uniform(1.0, 10.0, int(lift.sum()))
    return xy, z


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rounds_equal_a_rebuild_every_round(seed: int):
    pts_xy, pts_z = _terrain(600, seed)
    xy, z = _frame(pts_xy, pts_z, 20.0)
    # seeds: the lowest point of each 20 m cell
    cells = ((pts_xy - pts_xy.min(axis=0)) // 20.0).astype(int)
    key = cells[:, 0] * 100 + cells[:, 1]
    seeds = [int(np.flatnonzero(key == c)[np.argmin(pts_z[key == c])]) + 4 for c in np.unique(key)]
    fixed = np.array([0, 1, 2, 3, *seeds])
    cand = np.setdiff1d(np.arange(4, len(z)), fixed)
    out = progressive_densification(
        xy, z, fixed, cand, max_distance=1.2, max_angle=25.0, max_rounds=50, queries=cand
    )
    want, want_rounds = _reference(xy, z, list(fixed), cand, 1.2, 25.0, 50)
    assert set(out.kept.tolist()) == want
    assert out.rounds == want_rounds
    assert len(out.rounds) > 3 and 100 < len(want) < len(z)  # it did densify, not all
    assert list(out.kept[: len(fixed)]) == [2, *[int(f) for f in fixed if f != 2]]
    _check_heights(xy, z, out.kept, cand, out.dz, out.gradient)


def _check_heights(xy, z, kept, queries, dz, grad):  # type: ignore[no-untyped-def]
    """dz and gradient against barycentric interpolation on triangulate(kept rows)."""
    tri_obj = triangulate(xy[kept])
    tri = np.asarray(kept)[tri_obj.triangles]
    loc = tri_obj.locate(xy[queries, 0], xy[queries, 1])
    assert (loc >= 0).all()
    a, b, c = (xy[tri[loc, k]] for k in range(3))
    q = xy[queries]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    wb = (
        (q[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (q[:, 1] - a[:, 1])
    ) / det
    wc = (
        (b[:, 0] - a[:, 0]) * (q[:, 1] - a[:, 1]) - (q[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    ) / det
    za, zb, zc = (z[tri[loc, k]] for k in range(3))
    surface = za + wb * (zb - za) + wc * (zc - za)
    np.testing.assert_allclose(dz, z[queries] - surface, atol=1e-6)
    n = _normals(tri, xy, z)[loc]
    on_edge = np.minimum.reduce([1 - wb - wc, wb, wc]) < 1e-9  # two facets: either gradient
    np.testing.assert_allclose(
        grad[~on_edge], np.hypot(n[:, 0], n[:, 1])[~on_edge] / n[~on_edge, 2], rtol=1e-6
    )


def test_no_round_inserts_nothing_but_the_fixed_rows():
    pts_xy, pts_z = _terrain(200, 5)
    xy, z = _frame(pts_xy, pts_z, 10.0)
    cand = np.arange(4, len(z))
    out = progressive_densification(
        xy, z, np.arange(4), cand, max_distance=1.0, max_angle=20.0, max_rounds=0, queries=cand
    )
    assert out.rounds == [] and sorted(out.kept.tolist()) == [0, 1, 2, 3]
    _check_heights(xy, z, out.kept, cand, out.dz, out.gradient)


def test_bad_input_is_refused():
    xy, z = _frame(np.random.default_rng(0).random((10, 2)), np.zeros(10), 1.0)
    with pytest.raises(ValueError, match="lexicographically highest"):
        progressive_densification(
            xy, z, np.array([0, 1]), np.arange(4, 14), max_distance=1, max_angle=10,
            max_rounds=5, queries=np.arange(0),
        )  # fmt: skip
    with pytest.raises(ValueError, match=r"xy must be \(n, 2\)"):
        progressive_densification(
            xy, z[:5], np.arange(4), np.arange(4, 14), max_distance=1, max_angle=10,
            max_rounds=5, queries=np.arange(0),
        )  # fmt: skip


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(1, 80),
    seed=st.integers(0, 2**16),
    side=st.sampled_from([2, 3, 5]),
    step=st.sampled_from([0.0, 0.5, 1.0]),
)
@example(n=51, seed=51, side=2, step=0.0)  # two picks of one round at one XY (a fixed bug)
def test_grids_and_duplicates_keep_the_rounds_right(n: int, seed: int, side: int, step: float):
    """Integer grids: many points on edges, cocircular and duplicate in XY; terraced z."""
    rng = np.random.default_rng(seed)
    pts_xy = rng.integers(0, side + 1, (n, 2)).astype(float) * 10.0 + 1e5
    pts_z = np.round(rng.random(n) * 3.0) * step
    xy, z = _frame(pts_xy, pts_z, 15.0)
    cand = np.arange(4, len(z))
    out = progressive_densification(
        xy, z, np.arange(4), cand, max_distance=0.8, max_angle=30.0, max_rounds=40, queries=cand
    )
    kept = out.kept.tolist()
    assert sorted(kept[:4]) == [0, 1, 2, 3] and len(set(kept)) == len(kept)
    assert len({tuple(p) for p in xy[kept]}) == len(kept)  # never two rows at one XY
    assert sum(out.rounds) == len(kept) - 4
    assert np.isfinite(out.dz).all()
    _check_heights(xy, z, out.kept, cand, out.dz, out.gradient)

"""LiftedMesh.keep: the one-pass kernel keeps exactly the triangles that the (m, 3) edge
lengths keep (the reference: numpy on LiftedMesh.edge_lengths)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tin.surface import TIN


def _reference(mesh, max_edge):  # type: ignore[no-untyped-def]
    return mesh.edge_lengths().max(axis=1) <= max_edge


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(4, 300),
    st.sampled_from([1e-3, 1.0, 1e3, 1e6]),
    st.sampled_from([0.0, 5e5, -4.1e6]),
)
def test_keep_matches_edge_lengths(seed: int, n: int, scale: float, offset: float) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * scale + offset
    if seed % 3 == 0:  # lattice points: many equal edge lengths, ties at the limit
        xy = np.round(xy * 8 / scale) * scale / 8 + offset * 0
    xyz = np.column_stack([xy, rng.random(n)])
    try:
        tin = TIN.from_points(xyz)
    except Exception:  # collinear or too few distinct points: nothing to test
        return
    mesh = tin.mesh
    lengths = np.unique(mesh.edge_lengths())
    limits = [lengths[0], lengths[len(lengths) // 2], lengths[-1], np.nextafter(lengths[1], 0)]
    mid = lengths[len(lengths) // 2]  # either side of the kernel's squared-length margin
    limits += [np.nextafter(mid, np.inf), mid * (1 - 5e-10), mid * (1 + 5e-10)]
    limits += [mid * (1 - 3e-9), mid * (1 + 3e-9)]
    for limit in limits:
        fresh = TIN.from_points(xyz).mesh  # no lengths cached: the kernel runs
        got = fresh.keep(float(limit))
        assert got.dtype == bool and got.shape == (mesh.n_triangles,)
        np.testing.assert_array_equal(got, _reference(mesh, limit))


def test_keep_none_and_nan() -> None:
    xyz = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1], [3, 3, 0]], dtype=float)
    mesh = TIN.from_points(xyz).mesh
    assert mesh.keep(None).all()
    assert not mesh.keep(float("nan")).any()
    np.testing.assert_array_equal(mesh.keep(1.5), _reference(mesh, 1.5))

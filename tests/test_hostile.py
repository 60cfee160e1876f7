"""Regression tests for the defects that adversarial testing found (issue 8)."""

import numpy as np
import pytest

import tin


# ---------------------------------------------------------------- item 4: TIN after insert()
def test_tin_keeps_its_own_mesh_when_the_triangulation_grows():
    """Before the fix this sequence read triangle ids of the grown mesh through the TIN's
    old arrays: wrong heights (off by -3.33 on this plane) or a segfault in numba."""
    rng = np.random.default_rng(0)
    xy = rng.random((2000, 2)) * 100
    tri = tin.triangulate(xy)
    surface = tin.TIN(tri, 3 * xy[:, 0] + xy[:, 1])
    before = surface.rasterize(5.0).data.copy()
    tri.insert(rng.random((3000, 2)) * 100)
    assert tri.n_points == 5000
    q = rng.random((5000, 2)) * 90 + 5
    got = surface.interpolate(q[:, 0], q[:, 1])
    inside = surface.locate(q[:, 0], q[:, 1]) >= 0
    assert inside.sum() > 4000
    np.testing.assert_allclose(got[inside], 3 * q[inside, 0] + q[inside, 1], rtol=0, atol=1e-9)
    assert np.isnan(got[~inside]).all()
    np.testing.assert_array_equal(surface.rasterize(5.0).data, before)
    assert surface.n_vertices == 2000


def test_tin_locate_matches_its_triangles():
    rng = np.random.default_rng(1)
    xyz = np.column_stack([rng.random((500, 2)) * 10, rng.random(500)])
    surface = tin.TIN.from_points(xyz)
    q = rng.random((300, 2)) * 10
    where = surface.locate(q[:, 0], q[:, 1])
    for (qx, qy), t in zip(q, where, strict=True):
        if t < 0:
            continue
        a, b, c = surface.vertices[surface.triangles[t], :2]
        for p0, p1 in ((a, b), (b, c), (c, a)):  # CCW: the point is left of every edge
            cross = (p1[0] - p0[0]) * (qy - p0[1]) - (p1[1] - p0[1]) * (qx - p0[0])
            assert cross >= -1e-12
    with pytest.raises(ValueError, match="same shape"):
        surface.locate([0.0, 1.0], [0.0])

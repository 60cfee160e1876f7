"""Natural-neighbour (Sibson) interpolation: planes, vertices, the hull, startinpy."""

from __future__ import annotations

import numpy as np
import pytest

import tin
from tin.analysis.natural import interpolate_natural


def _plane(xy, origin=(0.0, 0.0)):
    return 0.3 * (xy[:, 0] - origin[0]) - 0.2 * (xy[:, 1] - origin[1]) + 7.0


@pytest.mark.parametrize("origin", [(0.0, 0.0), (500_000.0, 4_000_000.0)])
def test_reproduces_planes(origin):
    rng = np.random.default_rng(0)
    xy = rng.random((3000, 2)) * 100 + origin
    surface = tin.TIN.from_points(np.column_stack([xy, _plane(xy, origin)]))
    q = rng.random((3000, 2)) * 100 + origin
    value = interpolate_natural(surface, q[:, 0], q[:, 1])
    inside = surface.locate(q[:, 0], q[:, 1]) >= 0
    assert np.isnan(value[~inside]).all()
    assert np.abs(value[inside] - _plane(q[inside], origin)).max() <= 1e-9


def test_cocircular_grid_and_vertices():
    g = np.mgrid[0:20, 0:15].reshape(2, -1).T.astype(np.float64)
    surface = tin.TIN.from_points(np.column_stack([g, _plane(g)]))
    rng = np.random.default_rng(1)
    q = np.concatenate([rng.random((2000, 2)) * [19, 14], g + 0.5, g[:50]])  # centres: cocircular
    q = q[(q[:, 0] <= 19) & (q[:, 1] <= 14)]
    value = interpolate_natural(surface, q[:, 0], q[:, 1])
    assert np.abs(value - _plane(q)).max() <= 1e-9  # hull boundary points included
    vertex = interpolate_natural(surface, g[:, 0], g[:, 1])
    assert (vertex == _plane(g)).all()


def test_equals_startinpy_nni():
    startinpy = pytest.importorskip("startinpy")
    rng = np.random.default_rng(2)
    xy = rng.random((3000, 2)) * 100  # startinpy computes on raw coordinates: keep them small
    z = 5 * np.sin(xy[:, 0] / 10) + 3 * np.cos(xy[:, 1] / 7)
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    dt = startinpy.DT()
    dt.insert(np.column_stack([xy, z]))
    q = rng.random((3000, 2)) * 80 + 10
    ours = interpolate_natural(surface, q[:, 0], q[:, 1])
    theirs = np.asarray(dt.interpolate({"method": "NNI"}, q))
    assert np.abs(ours - theirs).max() <= 1e-9
    linear = surface.interpolate(q[:, 0], q[:, 1])
    assert np.abs(ours - linear).max() > 1e-3  # not the linear value


def test_outside_and_strict():
    surface = tin.TIN.from_points(np.random.default_rng(3).random((100, 3)))
    assert np.isnan(interpolate_natural(surface, [5.0], [5.0])).all()
    with pytest.raises(ValueError, match="outside"):
        interpolate_natural(surface, [5.0], [5.0], strict=True)
    with pytest.raises(ValueError, match="same shape"):
        interpolate_natural(surface, [0.5, 0.5], [0.5])
    assert interpolate_natural(surface, np.full((2, 3), 0.5), np.full((2, 3), 0.5)).shape == (2, 3)

"""The lowest height of a TIN along a shoreline (tin.surface.shoreline) against exact
references: a plane sampled on a lattice (its minimum on a polygon is at a vertex,
computed with fractions), and rotations of the ring and permutations of the points."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tin.surface import TIN
from tin.surface.shoreline import lowest_on_segments, ring_segments

A, B, C = Fraction(1, 4), Fraction(-3, 8), Fraction(5)


def plane_points(offset):
    x, y = np.meshgrid(np.arange(25.0), np.arange(20.0))
    x, y = x.ravel() + offset, y.ravel()
    pairs = zip(x - offset, y, strict=True)
    z = np.array([float(A * Fraction(u) + B * Fraction(v) + C) for u, v in pairs])
    return np.column_stack([x, y, z])


RING = np.array([[2.0, 3.0], [11.5, 3.0], [20.0, 9.0], [17.0, 17.5], [6.0, 14.0]])


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 4), st.integers(0, 2**31 - 1), st.sampled_from([0.0, 637_000.0]))
def test_plane_minimum_at_a_vertex_any_order(start, seed, offset):
    xyz = plane_points(offset)
    ring = np.roll(RING, start, axis=0) + [offset, 0.0]
    exact = min(A * Fraction(float(x - offset)) + B * Fraction(float(y)) + C for x, y in ring)
    base = TIN.from_points(xyz)
    touch = lowest_on_segments(base.mesh, ring_segments([ring]))
    assert abs(Fraction(touch.level) - exact) <= Fraction(1, 10**9)
    assert touch.segments.all()
    rng = np.random.default_rng(seed)
    shuffled = TIN.from_points(xyz[rng.permutation(len(xyz))])
    again = lowest_on_segments(shuffled.mesh, ring_segments([ring]))
    assert again.level == touch.level  # the same bits, whatever the numbering
    assert int(again.triangles.sum()) == int(touch.triangles.sum())


def test_triangles_met_are_those_shapely_finds():
    import shapely

    xyz = plane_points(0.0)
    base = TIN.from_points(xyz)
    touch = lowest_on_segments(base.mesh, ring_segments([RING]))
    tris = shapely.polygons(base.vertices[base.triangles][:, :, :2])
    ring = shapely.LinearRing(RING)
    assert (touch.triangles == shapely.intersects(tris, ring)).all()

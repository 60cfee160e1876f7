"""tin.TIN geometry and interpolation: planes, a paraboloid, duplicates, errors."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tin.delaunay import triangulate
from tin.surface import TIN, resolve_duplicates

UTM = (500_000.0, 5_000_000.0)


def random_xy(n, seed, size=100.0, offset=(0.0, 0.0)):
    """Random points quantised to 1 cm, as in LAS files, plus an offset."""
    rng = np.random.default_rng(seed)
    local = np.round(rng.uniform(0.0, size, (n, 2)) * 100.0) / 100.0
    return local + np.asarray(offset)


def circular_diff(a, b):
    """Smallest absolute difference of two angles in degrees."""
    d = np.abs(np.asarray(a) - np.asarray(b)) % 360.0
    return np.minimum(d, 360.0 - d)


def plane_tin(a, b, c, offset, seed=0, n=300):
    xy = random_xy(n, seed, offset=offset)
    # z relative to the offset keeps realistic elevations; x - offset is exact here.
    z = a * (xy[:, 0] - offset[0]) + b * (xy[:, 1] - offset[1]) + c
    return TIN.from_points(np.column_stack([xy, z])), xy, z


# ---------------------------------------------------------------- planes
@settings(max_examples=25, deadline=None)
@given(
    a=st.floats(-3, 3),
    b=st.floats(-3, 3),
    c=st.floats(-500, 3000),
    utm=st.booleans(),
    seed=st.integers(0, 10_000),
)
@example(a=0.0, b=0.0, c=5e-324, utm=False, seed=0)  # subnormal z: its scale overflowed
def test_plane_interpolation_slope_aspect_exact(a, b, c, utm, seed):
    offset = UTM if utm else (0.0, 0.0)
    tin, xy, z = plane_tin(a, b, c, offset, seed)
    rng = np.random.default_rng(seed + 1)
    qx = offset[0] + rng.uniform(0, 100, 500)
    qy = offset[1] + rng.uniform(0, 100, 500)
    got = tin.interpolate(qx, qy)
    inside = ~np.isnan(got)
    assert inside.sum() > 350  # most random queries fall in the hull of 300 points
    expected = a * (qx - offset[0]) + b * (qy - offset[1]) + c
    scale = max(1.0, np.abs(z).max())
    np.testing.assert_allclose(got[inside], expected[inside], rtol=0, atol=1e-9 * scale)

    slope = np.degrees(np.arctan(np.hypot(a, b)))
    # z itself is rounded (to ~1e-16 * |z|) before tin sees it; on a sliver facet that input
    # rounding tilts the facet by up to ~|z| * 1e-16 / height, so the tolerance scales with z
    # (found by hypothesis: a=0, b=1/32, c=1024, seed=1806 is off by 2.4e-9 degrees).
    np.testing.assert_allclose(tin.slope(), slope, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(tin.slope(per="vertex"), slope, rtol=1e-9, atol=1e-9 * scale)
    percent = 100 * np.hypot(a, b)
    np.testing.assert_allclose(tin.slope("percent"), percent, rtol=1e-9, atol=2e-9 * scale)
    if np.hypot(a, b) > 1e-3:  # aspect is ill-conditioned on near-flat planes
        aspect = np.degrees(np.arctan2(-a, -b)) % 360.0  # downhill, clockwise from north
        assert circular_diff(tin.aspect(), aspect).max() < 1e-6
        assert circular_diff(tin.aspect(per="vertex"), aspect).max() < 1e-6


def test_plane_in_raw_utm_coordinates_relative_1e9():
    """z = ax + by + c with x, y the raw projected coordinates."""
    a, b, c = 0.013, -0.021, 2500.0
    xy = random_xy(400, 3, offset=UTM)
    z = a * xy[:, 0] + b * xy[:, 1] + c
    tin = TIN.from_points(np.column_stack([xy, z]))
    qx, qy = UTM[0] + np.linspace(15, 85, 50), UTM[1] + np.linspace(85, 15, 50)
    got = tin.interpolate(qx, qy)
    expected = a * qx + b * qy + c
    assert not np.isnan(got).any()
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    np.testing.assert_allclose(tin.slope(), np.degrees(np.arctan(np.hypot(a, b))), rtol=1e-7)


def test_plane_normals_and_areas():
    a, b, c = 0.5, -0.25, 10.0
    tin, xy, _ = plane_tin(a, b, c, UTM, seed=7)
    normal = np.array([-a, -b, 1.0]) / np.sqrt(1 + a * a + b * b)
    np.testing.assert_allclose(
        tin.face_normals, np.broadcast_to(normal, (tin.n_triangles, 3)), atol=1e-12
    )
    np.testing.assert_allclose(
        tin.vertex_normals, np.broadcast_to(normal, (tin.n_vertices, 3)), atol=1e-12
    )
    hull = xy[tin.triangulation.hull] - UTM  # CCW polygon: shoelace area
    hull_area = 0.5 * np.sum(
        hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1]
    )
    area = tin.area
    assert area.planimetric == pytest.approx(hull_area, rel=1e-12)
    assert area.surface == pytest.approx(hull_area * np.sqrt(1 + a * a + b * b), rel=1e-12)


def test_flat_faces_get_the_documented_aspect():
    tin, _, _ = plane_tin(0.0, 0.0, 42.0, (0.0, 0.0))
    assert np.isnan(tin.aspect()).all()
    assert (tin.aspect(flat=-9999.0) == -9999.0).all()
    assert (tin.slope() == 0.0).all()


@pytest.mark.parametrize(
    "gradient, aspect",
    [((0, -1), 0.0), ((-1, 0), 90.0), ((0, 1), 180.0), ((1, 0), 270.0), ((-1, -1), 45.0)],
)
def test_aspect_is_downhill_clockwise_from_north(gradient, aspect):
    tin, _, _ = plane_tin(gradient[0], gradient[1], 0.0, (0.0, 0.0), n=20)
    np.testing.assert_allclose(tin.aspect(), aspect, atol=1e-9)


# ---------------------------------------------------------------- paraboloid
def paraboloid_errors(h, k=0.02, half=20.0, seed=0):
    """Facet-gradient error against the analytic gradient at the centroid, and its bound.

    z = k (x^2 + y^2) / 2, so grad z = k (x, y). For a quadratic, the facet gradient g
    satisfies g . (b - a) = grad z(midpoint of ab) . (b - a) exactly, so with centroid c,
    (g - grad z(c)) . u = k (m - c) . u for each edge direction u; |m - c| <= h / 3 gives
    |g - grad z(c)| <= 2 k h / (3 sin(theta)) for any angle theta of the triangle.
    """
    rng = np.random.default_rng(seed)
    ticks = np.arange(-half, half + h / 2, h)
    gx, gy = np.meshgrid(ticks, ticks)
    xy = np.column_stack([gx.ravel(), gy.ravel()]) + rng.uniform(-0.3, 0.3, (gx.size, 2)) * h
    z = 0.5 * k * (xy**2).sum(axis=1)
    tin = TIN.from_points(np.column_stack([xy + UTM, z]))
    p = tin.vertices[:, :2] - UTM
    t = tin.triangles
    centroid = p[t].mean(axis=1)
    exact = k * centroid
    facet = np.column_stack(tin.mesh.gradients())
    err = np.linalg.norm(facet - exact, axis=1)

    edges = [p[t[:, (i + 1) % 3]] - p[t[:, i]] for i in range(3)]
    lengths = np.column_stack([np.linalg.norm(e, axis=1) for e in edges])
    sines = []
    for i in range(3):  # angle at vertex i between edges i and i-1 (reversed)
        u, v = edges[i], -edges[i - 1]
        cross = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        sines.append(cross / (lengths[:, i] * lengths[:, i - 1]))
    bound = 2 * k * lengths.max(axis=1) / (3 * np.max(sines, axis=0))
    return tin, exact, err, bound


def test_paraboloid_facet_slopes_within_discretisation_error():
    tin, exact, err, bound = paraboloid_errors(h=1.0)
    assert (err <= bound * (1 + 1e-9) + 1e-12).all()
    slope = np.radians(tin.slope())
    analytic = np.arctan(np.linalg.norm(exact, axis=1))
    assert (np.abs(slope - analytic) <= err + 1e-12).all()  # atan is 1-Lipschitz
    steep = np.linalg.norm(exact, axis=1) > 10 * err
    analytic_aspect = np.degrees(np.arctan2(-exact[:, 0], -exact[:, 1])) % 360
    allowed = np.degrees(np.arcsin(np.minimum(1.0, err / np.linalg.norm(exact, axis=1))))
    assert (circular_diff(tin.aspect(), analytic_aspect)[steep] <= allowed[steep] + 1e-9).all()
    # The error is first order in h: halving the spacing halves it (the median is robust to
    # the few slivers along the hull, whose error is large but still within the bound).
    _, _, err_fine, bound_fine = paraboloid_errors(h=0.5)
    assert (err_fine <= bound_fine * (1 + 1e-9) + 1e-12).all()
    assert 1.7 < np.median(err) / np.median(err_fine) < 2.3


# ---------------------------------------------------------------- interpolation
def test_linear_interpolation_matches_scipy_on_the_same_delaunay():
    from scipy.interpolate import LinearNDInterpolator

    rng = np.random.default_rng(11)
    xy = rng.uniform(0, 50, (500, 2))
    z = np.sin(xy[:, 0] / 7) * 20 + np.cos(xy[:, 1] / 5) * 10
    tin = TIN.from_points(np.column_stack([xy + UTM, z]))
    q = rng.uniform(-5, 55, (2000, 2))
    got = tin.interpolate(q[:, 0] + UTM[0], q[:, 1] + UTM[1])
    ref = LinearNDInterpolator(xy, z)(q)  # local coordinates: Qhull is reliable there
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    np.testing.assert_allclose(got[~np.isnan(got)], ref[~np.isnan(ref)], atol=1e-9)


def test_nearest_matches_brute_force():
    rng = np.random.default_rng(5)
    xy = rng.uniform(0, 10, (300, 2)) + UTM
    z = rng.normal(size=300)
    tin = TIN.from_points(np.column_stack([xy, z]))
    q = rng.uniform(0, 10, (1000, 2)) + UTM
    got = tin.interpolate(q[:, 0], q[:, 1], method="nearest")
    d2 = ((q[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2)
    expected = z[d2.argmin(axis=1)]
    inside = ~np.isnan(tin.interpolate(q[:, 0], q[:, 1]))
    np.testing.assert_array_equal(np.isnan(got), ~inside)
    np.testing.assert_array_equal(got[inside], expected[inside])


def test_interpolate_keeps_shape_and_vertices_exact():
    tin, xy, z = plane_tin(0.2, 0.1, 5.0, UTM, n=50)
    vx, vy = tin.vertices[:, 0].reshape(5, 10), tin.vertices[:, 1].reshape(5, 10)
    got = tin.interpolate(vx, vy)
    assert got.shape == (5, 10)
    np.testing.assert_allclose(got.ravel(), tin.vertices[:, 2], atol=1e-9)
    assert np.isscalar(tin.interpolate(vx[0, 0], vy[0, 0]).item())
    assert tin.interpolate(vx[0, 0], vy[0, 0], method="nearest") == tin.vertices[0, 2]


def test_outside_hull_nan_or_strict_raises():
    tin = TIN.from_points([[0, 0, 0], [1, 0, 1], [0, 1, 2]])
    got = tin.interpolate([0.25, 2.0], [0.25, 2.0])
    assert got[0] == pytest.approx(0.75) and np.isnan(got[1])
    assert tin.interpolate([1.0], [0.0], strict=True)[0] == pytest.approx(1.0)  # hull vertex
    with pytest.raises(ValueError, match=r"1 of 2 point\(s\) are outside .* index 1: x=2.0"):
        tin.interpolate([0.25, 2.0], [0.25, 2.0], strict=True)
    with pytest.raises(ValueError, match="outside"):
        tin.interpolate([5.0], [5.0], method="nearest", strict=True)


# ---------------------------------------------------------------- duplicates
DUP_ROWS = np.array(
    [
        [0, 0, 1.0],
        [1, 1, 4.0],
        [0, 0, 5.0],
        [1, 0, 2.0],
        [1, 1, 0.0],
        [0, 1, 3.0],
        [0, 0, -1.0],
    ]
)


@pytest.mark.parametrize(
    "policy, z00, z11",
    [
        ("first", 1.0, 4.0),
        ("last", -1.0, 0.0),
        ("lowest", -1.0, 0.0),
        ("highest", 5.0, 4.0),
        ("mean", 5.0 / 3.0, 2.0),
    ],
)
def test_duplicate_policies(policy, z00, z11):
    for tin in (
        TIN.from_points(DUP_ROWS, duplicate_policy=policy),
        TIN(triangulate(DUP_ROWS[:, :2]), DUP_ROWS[:, 2], duplicate_policy=policy),
    ):
        assert tin.duplicates_merged == 3
        assert tin.n_vertices == 4
        assert tin.duplicate_policy == policy
        assert sorted(tin.vertex_rows) == [0, 1, 3, 5]
        got = tin.interpolate([0.0, 1.0, 1.0, 0.0], [0.0, 1.0, 0.0, 1.0])
        np.testing.assert_allclose(got, [z00, z11, 2.0, 3.0])
        by_xy = {tuple(v[:2]): v[2] for v in tin.vertices}
        assert by_xy[(0.0, 0.0)] == pytest.approx(z00) and by_xy[(1.0, 1.0)] == pytest.approx(z11)


def test_resolve_duplicates_without_duplicates_is_identity():
    z = np.array([3.0, 1.0, 2.0])
    np.testing.assert_array_equal(resolve_duplicates(z, np.arange(3), "mean"), z)


# ---------------------------------------------------------------- errors and crs
def test_construction_errors_name_the_problem():
    with pytest.raises(ValueError, match=r"xyz must have shape \(n, 3\)"):
        TIN.from_points(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="duplicate_policy must be one of"):
        TIN.from_points(DUP_ROWS, duplicate_policy="median")
    bad = DUP_ROWS.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="z of row 3 is not finite"):
        TIN.from_points(bad)
    with pytest.raises(ValueError, match=r"z must have shape \(7,\)"):
        TIN(triangulate(DUP_ROWS[:, :2]), np.zeros(6))
    with pytest.raises(ValueError, match="not a coordinate reference system"):
        TIN.from_points(DUP_ROWS, crs="not a crs")
    with pytest.raises(ValueError, match="method must be one of"):
        TIN.from_points(DUP_ROWS).interpolate([0], [0], method="cubic")
    with pytest.raises(ValueError, match="per must be one of"):
        TIN.from_points(DUP_ROWS).slope(per="edge")
    with pytest.raises(ValueError, match="units must be one of"):
        TIN.from_points(DUP_ROWS).slope("radians")


def test_crs_accepts_pyproj_and_strings():
    import pyproj

    a = TIN.from_points(DUP_ROWS, crs="EPSG:2994")
    b = TIN.from_points(DUP_ROWS, crs=pyproj.CRS.from_epsg(2994))
    assert a.crs == b.crs and a.crs.to_epsg() == 2994
    assert "EPSG:2994" in repr(a)

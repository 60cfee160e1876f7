"""Triangulation.voronoi: the dual cells, checked against geometry and scipy."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

import tin
from tin.delaunay.voronoi import default_voronoi_bounds

UTM = np.array([500_000.0, 5_000_000.0])


def _cells(diagram):
    return [diagram.cell(i) for i in range(len(diagram))]


def _box_area(b):
    return (b.right - b.left) * (b.top - b.bottom)


def _neighbours(tri):
    out: dict[int, set[int]] = {}
    for a, b in tri.edges():
        out.setdefault(int(a), set()).add(int(b))
        out.setdefault(int(b), set()).add(int(a))
    return out


def _check_cells(tri, diagram, rtol=1e-9):
    """Every cell convex, CCW, holds its site; finite edges on a Delaunay bisector."""
    b = diagram.bounds
    scale = max(b.right - b.left, b.top - b.bottom)
    neighbours = _neighbours(tri)
    pts = tri.points
    for site, cell in zip(diagram.sites, _cells(diagram), strict=True):
        assert len(cell) >= 3
        c = cell - diagram.origin
        s = pts[site] - diagram.origin
        e = np.roll(c, -1, axis=0) - c
        assert (np.hypot(e[:, 0], e[:, 1]) > 0).all(), "zero-length edge"
        turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        assert (turn >= -1e-12 * scale**2).all(), "not convex / not CCW"
        to_site = (c[:, 0] - s[0]) * e[:, 1] - (c[:, 1] - s[1]) * e[:, 0]
        assert (to_site >= -1e-12 * scale**2).all(), "site outside its cell"
        for p, q in zip(cell, np.roll(cell, -1, axis=0), strict=True):
            on_box = any(
                abs(p[k] - v) <= 1e-12 * scale and abs(q[k] - v) <= 1e-12 * scale
                for k, v in ((0, b.left), (0, b.right), (1, b.bottom), (1, b.top))
            )
            if on_box:
                continue
            mid = 0.5 * (p + q) - diagram.origin
            ok = False
            for w in neighbours[int(site)]:
                wl = pts[w] - diagram.origin
                gap = abs(np.hypot(*(mid - s)) - np.hypot(*(mid - wl)))
                dirn = (q - p) @ (wl - s)
                if gap <= rtol * scale and abs(dirn) <= rtol * scale**2:
                    ok = True
                    break
            assert ok, f"edge {p}->{q} of site {site} is on no Delaunay bisector"
    areas = diagram.areas()
    assert areas.sum() == pytest.approx(_box_area(b), rel=rtol)
    assert (areas > 0).all()


@pytest.mark.parametrize("n, seed", [(50, 1), (2000, 2)])
def test_random_cells_are_valid(n, seed):
    pts = np.random.default_rng(seed).random((n, 2)) * 100
    tri = tin.triangulate(pts)
    diagram = tri.voronoi()
    assert len(diagram) == n and (np.sort(diagram.sites) == np.arange(n)).all()
    _check_cells(tri, diagram)


def test_default_bounds_grow_the_bbox_by_ten_percent():
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 20.0], [3.0, 4.0]])
    assert tuple(tin.triangulate(pts).voronoi().bounds) == (-1.0, -2.0, 11.0, 22.0)
    assert tuple(default_voronoi_bounds(pts)) == (-1.0, -2.0, 11.0, 22.0)


@pytest.mark.parametrize("offset", [np.zeros(2), UTM])
def test_finite_cells_equal_scipy(offset):
    scipy_spatial = pytest.importorskip("scipy.spatial")
    local = np.random.default_rng(7).random((3000, 2)) * 1000
    pts = local + offset
    diagram = tin.triangulate(pts).voronoi()
    ref = scipy_spatial.Voronoi(local)  # scipy on shifted coordinates
    b = diagram.bounds
    compared = 0
    for i in range(len(local)):
        region = ref.regions[ref.point_region[i]]
        if not region or -1 in region:
            continue
        verts = ref.vertices[region] + offset
        if not (
            (verts[:, 0] > b.left).all()
            and (verts[:, 0] < b.right).all()
            and (verts[:, 1] > b.bottom).all()
            and (verts[:, 1] < b.top).all()
        ):
            continue
        ours = diagram.site_cell(i)
        assert len(ours) == len(verts)
        # same vertex set (scipy's order is not ours): match every vertex to its nearest
        d = np.hypot(*(ours[:, None, :] - verts[None, :, :]).transpose(2, 0, 1))
        assert d.min(axis=1).max() <= 1e-7
        assert d.min(axis=0).max() <= 1e-7
        compared += 1
    assert compared > 2500


# Six points in the spirit of the seed's example P = {a, b, c, d, e, f} (the GRASS run,
# v.random npoints=6 seed=15, does not print its coordinates; these are integers so that
# the reference below is exact).
SIX = np.array([[2, 6], [5, 9], [9, 7], [6, 4], [10, 1], [3, 1]], dtype=np.float64)


def _exact_cell(points, i, box):
    """The cell of site ``i`` by brute force: the box cut by the bisector of ``i`` and
    every other point, in exact rational arithmetic (no triangulation involved)."""
    poly = [
        (Fraction(box[0]), Fraction(box[1])),
        (Fraction(box[2]), Fraction(box[1])),
        (Fraction(box[2]), Fraction(box[3])),
        (Fraction(box[0]), Fraction(box[3])),
    ]
    sx, sy = (Fraction(int(v)) for v in points[i])
    for j, (wx, wy) in enumerate(points):
        if j == i:
            continue
        wx, wy = Fraction(int(wx)), Fraction(int(wy))
        nx, ny = wx - sx, wy - sy
        mx, my = (sx + wx) / 2, (sy + wy) / 2

        def side(p, nx=nx, ny=ny, mx=mx, my=my):
            return (p[0] - mx) * nx + (p[1] - my) * ny

        out = []
        for k, p in enumerate(poly):
            q = poly[(k + 1) % len(poly)]
            sp, sq = side(p), side(q)
            if sp <= 0:
                out.append(p)
            if sp * sq < 0:
                f = sp / (sp - sq)
                out.append((p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1])))
        poly = out
    return np.array([[float(x), float(y)] for x, y in poly])


def test_six_point_example_matches_exact_geometry():
    tri = tin.triangulate(SIX)
    box = (0.0, -1.0, 12.0, 11.0)
    diagram = tri.voronoi(bounds=box)
    _check_cells(tri, diagram)
    for i in range(6):
        expected = _exact_cell(SIX, i, box)
        ours = diagram.site_cell(i)
        assert len(ours) == len(expected), i
        d = np.hypot(*(ours[:, None, :] - expected[None, :, :]).transpose(2, 0, 1))
        assert d.min(axis=1).max() <= 1e-12 and d.min(axis=0).max() <= 1e-12, i
    # only d = (6, 4) is enclosed by the others: its cell is the one bounded Voronoi cell,
    # whose vertices are the circumcentres of the four triangles around it
    assert set(np.flatnonzero(~np.isin(np.arange(6), tri.hull))) == {3}


@pytest.mark.parametrize("offset", [np.zeros(2), UTM])
def test_grid_cocircular_cells_are_unit_squares(offset):
    g = np.mgrid[0:12, 0:9].reshape(2, -1).T.astype(np.float64)
    tri = tin.triangulate(g + offset)
    diagram = tri.voronoi()
    _check_cells(tri, diagram)
    inner = (g[:, 0] > 0) & (g[:, 0] < 11) & (g[:, 1] > 0) & (g[:, 1] < 8)
    by_site = np.argsort(diagram.sites)
    counts = np.diff(diagram.offsets)[by_site]
    assert (counts[inner] == 4).all()  # the cocircular circumcentres collapse to 4 corners
    assert np.abs(diagram.areas()[by_site][inner] - 1.0).max() <= 1e-9
    for i in np.flatnonzero(inner)[:20]:
        cell = diagram.site_cell(i) - offset
        assert np.abs(np.abs(cell - g[i]) - 0.5).max() <= 1e-9


def test_duplicates_and_collinear_hull_runs():
    pts = np.array([[x, 0.0] for x in range(6)] + [[x, 3.0] for x in range(6)] + [[2.5, 1.5]])
    pts = np.concatenate([pts, pts[[0, 7, 12]]])  # three duplicate rows
    tri = tin.triangulate(pts)
    diagram = tri.voronoi()
    assert len(diagram) == 13 and (np.sort(diagram.sites) == np.arange(13)).all()
    with pytest.raises(KeyError):
        diagram.site_cell(13)  # a duplicate merged into row 0
    _check_cells(tri, diagram)


def test_user_bounds_and_errors():
    pts = np.random.default_rng(3).random((200, 2))
    tri = tin.triangulate(pts)
    diagram = tri.voronoi(bounds=(-5, -5, 6, 6))
    assert diagram.areas().sum() == pytest.approx(121.0, rel=1e-9)
    _check_cells(tri, diagram)
    # a box that misses some sites: their cells are empty, the rest tile the box
    part = tri.voronoi(bounds=(0.0, 0.0, 0.5, 0.5))
    assert part.areas().sum() == pytest.approx(0.25, rel=1e-9)
    assert (np.diff(part.offsets) == 0).any()
    for bad in [(1, 0, 0, 1), (0, 0, 1), (0, 0, np.inf, 1)]:
        with pytest.raises(ValueError, match="bounds"):
            tri.voronoi(bounds=bad)


def test_to_shapely():
    shapely = pytest.importorskip("shapely")
    pts = np.random.default_rng(4).random((100, 2))
    diagram = tin.triangulate(pts).voronoi()
    polygons = diagram.to_shapely()
    assert len(polygons) == 100
    assert np.allclose(shapely.area(polygons), diagram.areas())
    assert shapely.contains_xy(polygons, *diagram.site_xy.T).all()


def _circle(r2):
    """All integer points on the circle x^2 + y^2 = r2 (exactly cocircular)."""
    r = int(np.sqrt(r2))
    out = []
    for x in range(-r, r + 1):
        y = int(round(np.sqrt(r2 - x * x)))
        if y * y == r2 - x * x:
            out += [(x, y), (x, -y)] if y else [(x, y)]
    return np.array(out, dtype=np.float64)


@pytest.mark.parametrize("offset", [np.zeros(2), UTM])
def test_all_points_cocircular(offset):
    ring = _circle(65**2)  # 36 points, every triangle has the same circumcircle
    tri = tin.triangulate(ring + offset)
    diagram = tri.voronoi()
    _check_cells(tri, diagram)
    # every cell is a wedge from the centre: its vertices include the centre (0, 0)
    for i in range(len(diagram)):
        cell = diagram.cell(i) - offset
        assert np.hypot(*cell.T).min() <= 1e-9
    # with the centre added, its cell is the circumcentres of the triangles around it
    with_centre = np.concatenate([ring, [[0.0, 0.0]]]) + offset
    tri = tin.triangulate(with_centre)
    diagram = tri.voronoi()
    _check_cells(tri, diagram)
    centre_cell = diagram.site_cell(len(ring)) - offset
    assert len(centre_cell) == len(ring)  # one vertex per ring edge, none repeated
    # each vertex is the circumcentre of (centre, p, q) for consecutive ring points
    p = ring[np.argsort(np.arctan2(ring[:, 1], ring[:, 0]))]
    q = np.roll(p, -1, axis=0)
    det = 2 * (p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0])
    rr = 65.0**2  # |p|^2 == |q|^2
    expected = np.column_stack([rr * (q[:, 1] - p[:, 1]), rr * (p[:, 0] - q[:, 0])]) / det[:, None]
    d = np.hypot(*(centre_cell[:, None, :] - expected[None, :, :]).transpose(2, 0, 1))
    assert d.min(axis=1).max() < 1e-9 and d.min(axis=0).max() < 1e-9


def test_after_insert():
    rng = np.random.default_rng(9)
    tri = tin.triangulate(rng.random((300, 2)))
    tri.insert(rng.random((200, 2)))
    diagram = tri.voronoi()
    assert len(diagram) == 500
    _check_cells(tri, diagram)


def test_tin_voronoi_sites_are_vertices():
    rng = np.random.default_rng(10)
    xyz = rng.random((400, 3))
    surface = tin.TIN.from_points(np.concatenate([xyz, xyz[:5]]))
    diagram = surface.voronoi()
    assert sorted(diagram.sites) == list(range(surface.n_vertices))
    assert np.array_equal(diagram.site_xy, surface.vertices[diagram.sites, :2])
    assert diagram.areas().sum() == pytest.approx(
        (diagram.bounds.right - diagram.bounds.left) * (diagram.bounds.top - diagram.bounds.bottom)
    )

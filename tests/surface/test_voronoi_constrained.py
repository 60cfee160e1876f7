"""``TIN.voronoi`` of a constrained TIN: the ordinary Voronoi diagram of its vertices
(scipy.spatial.Voronoi as the reference), intersected with the TIN's domain when a
boundary or holes clip it (shapely for the reference clip)."""

from __future__ import annotations

import numpy as np
import pytest

from tin import TIN

shapely = pytest.importorskip("shapely")
spatial = pytest.importorskip("scipy.spatial")

BOX = (-20.0, -20.0, 120.0, 120.0)
BREAKLINE = np.array([[5.0, 50.0, 30.0], [95.0, 53.0, 30.0]])  # hard: far above the ground
# a boundary with a notch 0.4 wide reaching 45 into the square: cells straddle it
BOUNDARY = np.array(
    [[8, 8], [92, 8], [92, 92], [50.2, 92], [50.2, 47], [49.8, 47], [49.8, 92], [8, 92]],
    dtype=np.float64,
)
INSIDE = np.array([[12.0, 70.0, 30.0], [45.0, 75.0, 30.0]])  # a breakline within the domain
HOLE = np.array([[20, 20], [20, 30], [32, 30], [32, 20]], dtype=np.float64)


def points(n: int = 260, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 100.0, (n, 2))
    return np.column_stack([xy, 0.05 * xy[:, 0] + np.sin(xy[:, 1] / 9.0)])


def reference_cells(xy: np.ndarray, region) -> list:
    """scipy's Voronoi cell of each site intersected with ``region`` (None for the
    unbounded cells of hull sites: scipy gives them no polygon)."""
    vor = spatial.Voronoi(xy)
    out = []
    for i in range(xy.shape[0]):
        index = vor.regions[vor.point_region[i]]
        if not index or -1 in index:
            out.append(None)
            continue
        out.append(shapely.intersection(shapely.Polygon(vor.vertices[index]), region))
    return out


def cells_by_site(diagram) -> dict[int, object]:
    """The union of each site's entries (a clipped cell may be several)."""
    polygons = diagram.to_shapely()
    by_site: dict[int, list] = {}
    for site, polygon in zip(diagram.sites.tolist(), polygons, strict=True):
        by_site.setdefault(site, []).append(polygon)
    return {site: shapely.union_all(parts) for site, parts in by_site.items()}


def assert_matches(diagram, xy: np.ndarray, region) -> None:
    got = cells_by_site(diagram)
    assert sorted(got) == list(range(xy.shape[0]))  # every vertex has a cell
    compared = 0
    for site, ref in enumerate(reference_cells(xy, region)):
        if ref is None:
            continue
        cell = got[site]
        # a cell is exact up to rounding: its symmetric difference is a sliver
        sliver = shapely.area(shapely.symmetric_difference(cell, ref))
        assert sliver < 1e-9 * max(ref.area, 1.0), site
        compared += 1
    assert compared > 0.8 * xy.shape[0]
    # the cells tile the region: no overlap, no gap (hull sites' cells included)
    total = float(np.sum(shapely.area(diagram.to_shapely())))
    assert abs(total - region.area) < 1e-9 * region.area
    assert abs(shapely.union_all(diagram.to_shapely()).area - region.area) < 1e-9 * region.area


def test_breaklines_do_not_bend_the_cells():
    """The CDT of a breakline has non-Delaunay triangles: their circumcentres (the
    unconstrained recipe) would not be Voronoi vertices."""
    tin = TIN.from_points(points(), breaklines=[BREAKLINE])
    xy = tin.vertices[:, :2]
    assert tin.constrained and xy.shape[0] == 262  # the points and the line's two ends
    diagram = tin.voronoi(BOX)
    assert len(diagram) == xy.shape[0]  # not clipped: one convex cell per vertex
    assert_matches(diagram, xy, shapely.box(*BOX))
    np.testing.assert_array_equal(diagram.site_xy, xy[diagram.sites])


def test_a_clipped_tin_has_its_cells_clipped_to_its_domain():
    """Boundary with a narrow notch, and a hole: each cell is the ordinary cell of its
    vertex within the domain; cells across the notch come in parts."""
    tin = TIN.from_points(points(), boundary=BOUNDARY, holes=[HOLE], breaklines=[INSIDE])
    xy = tin.vertices[:, :2]
    region = shapely.difference(shapely.Polygon(BOUNDARY), shapely.Polygon(HOLE))
    diagram = tin.voronoi()
    assert_matches(diagram, xy, region)
    assert len(diagram) > xy.shape[0]  # some cells straddle the notch: several entries
    polygons = diagram.to_shapely()
    assert (
        shapely.is_valid(polygons).all()
        and shapely.is_ccw(shapely.get_exterior_ring(polygons)).all()
    )
    # areas() (shoelace) agrees with shapely, part by part
    np.testing.assert_allclose(diagram.areas(), shapely.area(polygons), rtol=1e-9, atol=1e-9)
    # every site lies in (the closure of) one of its own parts
    own = shapely.intersects(polygons, shapely.points(diagram.site_xy))
    assert set(diagram.sites[own].tolist()) == set(range(xy.shape[0]))


def test_a_lake_stays_in_the_domain():
    """A lake's triangles are kept (flat), so its cells are not cut out."""
    lake = np.array([[60.0, 60.0], [80.0, 60.0], [80.0, 80.0], [60.0, 80.0]])
    square = np.array([[8.0, 8.0], [92.0, 8.0], [92.0, 92.0], [8.0, 92.0]])  # inside the hull
    tin = TIN.from_points(points(), boundary=square, lakes=[lake])
    assert_matches(tin.voronoi(), tin.vertices[:, :2], shapely.Polygon(square))

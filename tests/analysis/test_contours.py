"""TIN.contours: isolines cut from the facets, stitched into polylines."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

import tin


def _disk(n, seed, radius=1.0):
    rng = np.random.default_rng(seed)
    r = radius * np.sqrt(rng.random(n))
    a = rng.random(n) * 2 * np.pi
    ring = np.linspace(0, 2 * np.pi, 200, endpoint=False)  # a round hull
    xy = np.column_stack([r * np.cos(a), r * np.sin(a)])
    return np.concatenate([xy, radius * np.column_stack([np.cos(ring), np.sin(ring)])])


def _check_on_edges(surface, contours):
    """Every vertex lies on the TIN edge it names, where the edge's z is the level."""
    v = surface.vertices
    a, b = contours.edges[:, 0], contours.edges[:, 1]
    level = np.repeat(contours.elevation, np.diff(contours.offsets))
    assert (v[a, 2] < level).all() and (v[b, 2] >= level).all()
    f = (level - v[a, 2]) / (v[b, 2] - v[a, 2])
    expected = v[a, :2] + f[:, None] * (v[b, :2] - v[a, :2])
    scale = np.abs(v[:, :2]).max()
    assert np.abs(contours.xy - expected).max() <= 1e-12 * scale
    edge_set = {tuple(sorted(e)) for e in surface.triangulation.edges()}
    rows = surface.vertex_rows
    assert all(tuple(sorted((rows[i], rows[j]))) in edge_set for i, j in contours.edges)
    z = surface.interpolate(contours.xy[:, 0], contours.xy[:, 1])
    inside = np.isfinite(z)  # a point on the hull may round to just outside it
    assert inside.mean() > 0.5
    assert np.abs(z - level)[inside].max() <= 1e-9 * max(1.0, np.abs(level).max())


def _segments(contours, i):
    line = contours.line(i)
    return {tuple(sorted((tuple(p), tuple(q)))) for p, q in zip(line[:-1], line[1:], strict=True)}


def test_cone_gives_closed_circles_that_converge():
    errors = []
    for n in (2_000, 20_000, 200_000):
        xy = _disk(n, seed=1, radius=1.0)
        surface = tin.TIN.from_points(np.column_stack([xy, np.hypot(xy[:, 0], xy[:, 1])]))
        contours = surface.contours(levels=[0.2, 0.4, 0.6, 0.8])
        _check_on_edges(surface, contours)
        assert list(contours.elevation) == [0.2, 0.4, 0.6, 0.8]
        assert contours.closed.all()
        for i in range(len(contours)):
            line = contours.line(i)
            assert (line[0] == line[-1]).all()
        # on the facets |p| <= level (the facets lie above the cone), the circle from inside
        radius = np.hypot(*contours.xy.T)
        level = np.repeat(contours.elevation, np.diff(contours.offsets))
        assert (radius <= level * (1 + 1e-12)).all()
        errors.append(np.abs(contours.lengths() / (2 * np.pi * contours.elevation) - 1).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 2e-4


def test_summit_lines_are_counter_clockwise_and_pits_clockwise():
    xy = _disk(3000, seed=2)
    r = np.hypot(xy[:, 0], xy[:, 1])
    for sign in (-1.0, 1.0):
        contours = tin.TIN.from_points(np.column_stack([xy, sign * r])).contours(0.25)
        assert contours.closed.any()
        for i in np.flatnonzero(contours.closed):
            x, y = contours.line(i).T
            area = 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1])
            assert np.sign(area) == -sign  # summit (z = -r): CCW, pit (z = r): CW


def test_plane_gives_one_straight_open_line_per_level():
    xy = np.random.default_rng(3).random((3000, 2)) * 100 + [500_000.0, 4_000_000.0]
    z = 0.3 * (xy[:, 0] - 500_000) - 0.2 * (xy[:, 1] - 4_000_000) + 7.0
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    contours = surface.contours(interval=5.0, base=1.0)
    _check_on_edges(surface, contours)
    assert not contours.closed.any()
    assert np.unique(contours.elevation).size == len(contours)  # one line per level
    for i in range(len(contours)):
        p = contours.line(i) - [500_000.0, 4_000_000.0]
        assert np.abs(0.3 * p[:, 0] - 0.2 * p[:, 1] + 7.0 - contours.elevation[i]).max() < 1e-9
        d = p[1:] - p[0]
        cross = d[:, 0] * (p[-1] - p[0])[1] - d[:, 1] * (p[-1] - p[0])[0]
        assert np.abs(cross).max() < 1e-7  # collinear: a straight line


def test_grid_vertices_exactly_on_levels():
    g = np.mgrid[0:11, 0:8].reshape(2, -1).T.astype(np.float64)
    surface = tin.TIN.from_points(np.column_stack([g, g[:, 0]]))  # z = x: columns on levels
    contours = surface.contours(interval=1.0)
    _check_on_edges(surface, contours)
    # level 0 is the minimum (nothing lies below it); levels 1..10 run along x = level
    assert list(contours.elevation) == list(range(1, 11))
    for i in range(len(contours)):
        line = contours.line(i)
        assert (line[:, 0] == contours.elevation[i]).all()
        assert len(_segments(contours, i)) == 7 == len(line) - 1  # each grid edge once
    assert contours.lengths() == pytest.approx(np.full(10, 7.0))


def test_diagonal_levels_through_vertices_have_no_duplicate_segments():
    g = np.mgrid[0:9, 0:9].reshape(2, -1).T.astype(np.float64)
    surface = tin.TIN.from_points(np.column_stack([g, g.sum(axis=1)]))  # z = x + y
    contours = surface.contours(levels=[3.0, 8.0, 12.5])
    _check_on_edges(surface, contours)
    assert sorted(contours.elevation) == [3.0, 8.0, 12.5]
    for i in range(len(contours)):
        level = contours.elevation[i]
        line = contours.line(i)
        assert np.abs(line.sum(axis=1) - level).max() < 1e-12
        assert len(_segments(contours, i)) == len(line) - 1  # no segment twice
        # the length of the line x + y = level across the square [0, 8]^2
        span = min(8.0, level) - max(0.0, level - 8)
        assert contours.lengths()[i] == pytest.approx(np.sqrt(2) * span)


def test_valley_on_a_level_gives_both_banks():
    g = np.mgrid[0:11, 0:5].reshape(2, -1).T.astype(np.float64)
    surface = tin.TIN.from_points(np.column_stack([g, np.abs(g[:, 0] - 5)]))
    contours = surface.contours(levels=[1.0])
    assert len(contours) == 2 and not contours.closed.any()
    assert sorted(float(contours.line(i)[0, 0]) for i in range(2)) == [4.0, 6.0]
    # a flat ridge exactly on a level: the boundary of the (thin) region above it, the
    # ridge once from each side, in opposite directions (documented)
    ridge = tin.TIN.from_points(np.column_stack([g, -np.abs(g[:, 0] - 5)])).contours(levels=[0.0])
    assert len(ridge) == 2 and (ridge.xy[:, 0] == 5.0).all()
    starts = sorted(float(ridge.line(i)[0, 1]) for i in range(2))
    assert starts == [0.0, 4.0]
    # a summit vertex exactly on a level gives no line (nothing above it but itself)
    xy = _disk(500, seed=7)
    xy = np.concatenate([[[0.0, 0.0]], xy])
    peak = tin.TIN.from_points(np.column_stack([xy, -np.hypot(xy[:, 0], xy[:, 1])]))
    assert len(peak.contours(levels=[0.0])) == 0
    assert len(peak.contours(levels=[-1e-9])) == 1


def test_max_edge_opens_lines_at_the_hole():
    xy = _disk(20_000, seed=4, radius=1.0)
    far = np.hypot(xy[:, 0] - 0.5, xy[:, 1]) > 0.2  # a hole the TIN bridges with long edges
    xy = xy[far]
    surface = tin.TIN.from_points(np.column_stack([xy, np.hypot(xy[:, 0], xy[:, 1])]))
    whole = surface.contours(levels=[0.5])
    assert len(whole) == 1 and whole.closed[0]
    cut = surface.contours(levels=[0.5], max_edge=0.05)
    _check_on_edges(surface, cut)
    assert len(cut) == 1 and not cut.closed[0]
    ends = cut.line(0)[[0, -1]]
    assert (np.abs(np.hypot(ends[:, 0] - 0.5, ends[:, 1]) - 0.2) < 0.03).all()
    assert cut.lengths()[0] < whole.lengths()[0]


def test_arguments():
    surface = tin.TIN.from_points(np.random.default_rng(5).random((100, 3)))
    with pytest.raises(ValueError, match="exactly one"):
        surface.contours()
    with pytest.raises(ValueError, match="exactly one"):
        surface.contours(0.1, levels=[0.5])
    with pytest.raises(ValueError, match="interval"):
        surface.contours(-1.0)
    with pytest.raises(ValueError, match="units of z"):
        surface.contours(1e-9)
    assert len(surface.contours(levels=[5.0])) == 0
    assert surface.contours(levels=[0.5, 0.5, 0.2]).levels.tolist() == [0.2, 0.5]


def test_to_shapely():
    shapely = pytest.importorskip("shapely")
    xy = _disk(1000, seed=6)
    contours = tin.TIN.from_points(np.column_stack([xy, xy[:, 0] ** 2])).contours(0.1)
    lines = contours.to_shapely()
    assert np.allclose(shapely.length(lines), contours.lengths())


@pytest.mark.skipif(shutil.which("gdal_contour") is None, reason="needs GDAL's gdal_contour")
def test_matches_gdal_contour_on_a_fine_dem(tmp_path):
    """gdal_contour on a 0.5 m DEM of the TIN draws the same lines: the Hausdorff distance
    between the two (away from the DEM's edge, where GDAL stops half a cell short) is
    within one cell."""
    spatial = pytest.importorskip("scipy.spatial")
    rng = np.random.default_rng(8)
    xy = rng.random((4000, 2)) * 200
    z = 10 * np.sin(xy[:, 0] / 20) * np.cos(xy[:, 1] / 30) + xy[:, 0] / 10
    surface = tin.TIN.from_points(np.column_stack([xy, z]))
    cell = 0.5
    surface.write_raster(tmp_path / "dem.tif", cell, nodata=-9999.0)
    out = tmp_path / "gdal.geojson"
    subprocess.run(
        ["gdal_contour", "-q", "-a", "elev", "-i", "4", "-snodata", "-9999", "-f", "GeoJSON",
         str(tmp_path / "dem.tif"), str(out)],
        check=True,
    )  # fmt: skip
    ref = json.loads(out.read_text())["features"]
    ours = surface.contours(interval=4.0)
    inner = _interior(surface, margin=3 * cell)
    compared = 0
    for level in np.unique(ours.elevation):
        mine = np.concatenate(
            [_dense(ours.line(i), cell / 4) for i in np.flatnonzero(ours.elevation == level)]
        )
        theirs = [np.array(f["geometry"]["coordinates"]) for f in ref]
        theirs = [
            _dense(c, cell / 4) for c, f in zip(theirs, ref, strict=True)
            if f["properties"]["elev"] == level
        ]  # fmt: skip
        assert theirs, f"gdal_contour has no line at {level}"
        theirs = np.concatenate(theirs)
        for a, b in ((mine, theirs), (theirs, mine)):
            a = a[inner(a)]
            distance, _ = spatial.cKDTree(b).query(a)
            assert distance.max() <= cell, (level, distance.max())
        compared += 1
    assert compared >= 5


def _dense(line, step):
    """Points along a polyline at most ``step`` apart (its vertices included)."""
    out = [line[:1]]
    for p, q in zip(line[:-1], line[1:], strict=True):
        k = max(1, int(np.ceil(np.hypot(*(q - p)) / step)))
        out.append(p + (q - p) * (np.arange(1, k + 1) / k)[:, None])
    return np.concatenate(out)


def _interior(surface, margin):
    """A test for points at least ``margin`` inside the TIN's bounding box."""
    lo = surface.vertices[:, :2].min(axis=0) + margin
    hi = surface.vertices[:, :2].max(axis=0) - margin
    hull = surface.triangulation.hull
    hull_xy = surface.triangulation.points[hull]

    def inside(p):
        ok = ((p > lo) & (p < hi)).all(axis=1)
        # and at least margin from every hull edge (the DEM has no data outside the hull)
        a, b = hull_xy, np.roll(hull_xy, -1, axis=0)
        d = b - a
        t = np.clip(((p[:, None, :] - a) * d).sum(-1) / (d * d).sum(-1), 0, 1)
        gap = np.hypot(*(p[:, None, :] - (a + t[..., None] * d)).transpose(2, 0, 1)).min(axis=1)
        return ok & (gap > margin)

    return inside

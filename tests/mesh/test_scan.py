"""The raster scan (:mod:`tin.mesh.scan`) against an independent reference in fractions.

The reference decides every (cell centre, triangle) pair from the exact rationals of
the float64 coordinates: the sign of each edge's orientation, the perturbation rule for
a centre exactly on an edge (moved by (+eps, +eps**2): inside when the edge's ``dy < 0``,
or ``dy == 0`` and ``dx > 0``, going CCW) and the hull-only rule (a centre on a hull
edge that the perturbation moves out of the hull). The owner of a centre is then the
triangle that holds it by the perturbation rule, else the first hull-only triangle in
triangle order, else none (-1); a triangle ``keep`` leaves out writes ``-2 - t`` and
NaN. Its value must be the facet plane's under the centre, the formula of
:func:`tin.mesh.gradients.facet_gradients` evaluated from the triangle's first vertex.

The meshes cover both regimes of the scan's traversal: fewer triangles than cells
(several centres per triangle) and more (most triangles cover none), with centres on
vertices, on edges and on the hull (lattice points and half-cell grids), and random
points at UTM-sized offsets.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from _bits import numba_threads

from tin.mesh import scan
from tin.mesh.gradients import facet_gradients
from tin.surface import TIN


def _orient(ax, ay, bx, by, cx, cy):  # type: ignore[no-untyped-def]
    """Exact sign of orient2d on the rationals of the floats."""
    ax, ay, bx, by, cx, cy = map(Fraction, (ax, ay, bx, by, cx, cy))
    det = (ax - cx) * (by - cy) - (ay - cy) * (bx - cx)
    return (det > 0) - (det < 0)


def _reference(mesh, keep, left, top, xres, yres, rows, cols):  # type: ignore[no-untyped-def]
    """(rows, cols) owner by the rules of the module notes, in fractions."""
    x, y = mesh.local_x, mesh.local_y
    tri, nbr = mesh.triangles, mesh.neighbors
    owner = np.full((rows, cols), -1, dtype=np.int64)
    hull_only = np.full((rows, cols), -1, dtype=np.int64)
    cxs = [left + (j + 0.5) * xres for j in range(cols)]  # the scan's centre formula
    cys = [top + (i + 0.5) * -yres for i in range(rows)]
    for t in range(tri.shape[0]):
        corners = [int(v) for v in tri[t]]
        bx0, bx1 = min(x[corners]), max(x[corners])
        by0, by1 = min(y[corners]), max(y[corners])
        for i, cy in enumerate(cys):
            if not by0 <= cy <= by1:
                continue
            for j, cx in enumerate(cxs):
                if not bx0 <= cx <= bx1:
                    continue
                inside, on_hull = True, False
                for k in range(3):
                    a, b = corners[(k + 1) % 3], corners[(k + 2) % 3]
                    s = _orient(x[a], y[a], x[b], y[b], cx, cy)
                    if s == 0:
                        dy, dx = Fraction(y[b]) - Fraction(y[a]), Fraction(x[b]) - Fraction(x[a])
                        if dy < 0 or (dy == 0 and dx > 0):
                            s = 1  # the perturbed centre is inside this edge
                        elif nbr[t, k] < 0:
                            on_hull = True
                            continue
                    if s <= 0:  # outside, or on an interior edge moved out by the rule
                        inside = False
                        break
                if not inside:
                    continue
                if not on_hull:
                    assert owner[i, j] == -1, "two triangles hold a perturbed centre"
                    owner[i, j] = t if keep[t] else -2 - t
                elif hull_only[i, j] == -1 and keep[t]:
                    hull_only[i, j] = t
    return np.where(owner != -1, owner, hull_only)


def _scan(mesh, keep, left, top, xres, yres, rows, cols, bands, plain=False):  # type: ignore[no-untyped-def]
    owner = np.full((rows, cols), 7, dtype=np.int32)  # the kernel writes every cell
    value = np.full((rows, cols), 7.0)
    scan.scan_window(
        mesh.local_x, mesh.local_y, mesh.local_z, mesh.triangles, mesh.neighbors, keep,
        left, top, xres, yres, 0, 0, owner, value, bands, plain=plain,
    )  # fmt: skip
    return owner, value


def _lattice(rng: np.random.Generator) -> np.ndarray:
    gx, gy = np.meshgrid(np.arange(9.0), np.arange(7.0))
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    return np.column_stack([xy, rng.uniform(0, 10, xy.shape[0])])


def _random(rng: np.random.Generator, n: int, offset: float) -> np.ndarray:
    xy = np.round(rng.uniform(0.0, 8.0, (n, 2)), 2) + offset  # 1 cm lattice: ties
    return np.column_stack([xy, rng.uniform(0, 10, n)])


CASES = {
    # name: (points, cell size, grid corner relative to the points' minimum)
    "lattice, centres on vertices and edges": (_lattice, 0.5, -0.25),
    "lattice, centres on cell corners": (_lattice, 1.0, -0.5),
    "lattice, one cell per 4 triangles": (_lattice, 2.0, -1.0),
    "random, more cells than triangles": (lambda r: _random(r, 40, 0.0), 0.25, -0.125),
    "random, more triangles than cells": (lambda r: _random(r, 600, 0.0), 0.5, -0.25),
    "random at UTM offsets, dense": (lambda r: _random(r, 600, 5e5), 0.37, -0.5),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("threads", [1, 0])
@pytest.mark.parametrize("plain", [False, True], ids=["layout", "plain"])
def test_scan_matches_the_fraction_reference(case: str, threads: int, plain: bool) -> None:
    make, res, shift = CASES[case]
    rng = np.random.default_rng(sorted(CASES).index(case))
    tin = TIN.from_points(make(rng))
    mesh = tin.mesh
    x, y = mesh.local_x, mesh.local_y
    left, top = float(x.min()) + shift, float(y.max()) - shift
    cols = int(np.ceil((x.max() - left) / res)) + 2
    rows = int(np.ceil((top - y.min()) / res)) + 2
    keep = np.ones(mesh.n_triangles, dtype=bool)
    keep[rng.random(mesh.n_triangles) < 0.1] = False  # some triangles left out
    ref = _reference(mesh, keep, left, top, res, res, rows, cols)
    with numba_threads(threads):
        owner, value = _scan(mesh, keep, left, top, res, res, rows, cols, 3, plain)
    np.testing.assert_array_equal(owner, ref)
    assert (ref >= 0).sum() > 10 and (ref < -1).sum() > 0
    # the facet plane from the triangle's first vertex, the one formula
    gx, gy = facet_gradients(x, y, mesh.local_z, mesh.triangles)
    i, j = np.nonzero(owner >= 0)
    t = owner[i, j]
    a = mesh.triangles[t, 0]
    cx = left + (j + 0.5) * res
    cy = top + (i + 0.5) * -res
    expected = mesh.local_z[a] + gx[t] * (cx - x[a]) + gy[t] * (cy - y[a])
    np.testing.assert_array_equal(value[i, j], expected)
    assert np.isnan(value[owner < 0]).all()


def test_scan_windows_equal_the_whole_grid() -> None:
    """A window's cells are the same bits as those cells of the whole grid, for windows
    that cut triangles anywhere (the kernel clips each triangle's candidate range)."""
    rng = np.random.default_rng(11)
    tin = TIN.from_points(_random(rng, 500, 0.0))
    mesh = tin.mesh
    keep = np.ones(mesh.n_triangles, dtype=bool)
    left, top, res, rows, cols = float(mesh.local_x.min()) - 0.3, 8.3, 0.3, 30, 31
    owner, value = _scan(mesh, keep, left, top, res, res, rows, cols, 2)
    for r0, c0, nr, nc in [(0, 0, 5, 7), (3, 11, 17, 1), (29, 30, 1, 1), (7, 2, 20, 29)]:
        wo = np.full((nr, nc), -1, dtype=np.int32)
        wv = np.full((nr, nc), np.nan)
        scan.scan_window(
            mesh.local_x, mesh.local_y, mesh.local_z, mesh.triangles, mesh.neighbors, keep,
            left, top, res, res, r0, c0, wo, wv, 2,
        )  # fmt: skip
        np.testing.assert_array_equal(wo, owner[r0 : r0 + nr, c0 : c0 + nc])
        np.testing.assert_array_equal(wv, value[r0 : r0 + nr, c0 : c0 + nc])


@pytest.mark.parametrize("method", ["linear", "natural", "laplace"])
def test_rasterize_same_bits_before_and_after_the_layout(method: str) -> None:
    """The first scan of a mesh makes its layout (:meth:`tin.mesh.LiftedMesh.scan_layout`),
    later ones reuse it; natural neighbours read it too. Every call gives the same bits,
    and the same as the kernels in the mesh's own order (``interpolate`` at the cell
    centres: natural neighbours by point location, linear by the facet plane)."""
    rng = np.random.default_rng(5)
    tin = TIN.from_points(_random(rng, 3000, 5e5))
    assert tin.mesh.scan_layout(make=False) is None
    runs = [tin.rasterize(0.13, method=method, max_edge=0.6).data for _ in range(3)]
    assert tin.mesh.scan_layout(make=False) is not None
    assert np.isfinite(runs[0]).mean() > 0.5 and np.isnan(runs[0]).any()
    for data in runs[1:]:
        np.testing.assert_array_equal(data.view(np.int64), runs[0].view(np.int64))
    r = tin.rasterize(0.13, method=method)
    xs, ys = r.cell_centers()
    cx, cy = np.meshgrid(xs, ys)
    inside = np.isfinite(r.data)
    direct = tin.interpolate(cx[inside], cy[inside], method)
    np.testing.assert_allclose(r.data[inside], direct, rtol=0, atol=1e-6)  # CRS vs local centres

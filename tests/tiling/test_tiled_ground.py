"""Tiled ground classification (:mod:`tin.tiling.ground`) against one global run.

The reference is :func:`tin.ground.classify` over all the points at once: with the
parameters the tiled run derived (spacing, seed cell, angle: what "one global run" with
those settings gives) and with its own defaults (what ``tin ground`` on the merged file
gives). Progressive TIN densification is not provably local, so the figures are measured
agreements with explicit tolerances (the measured values are in the comments; 2-core
machine, 2026-12-18).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import laspy
import numpy as np
import pyproj
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import make_lidar  # noqa: E402

from tin.ground import agreement, classify  # noqa: E402
from tin.io import read_las  # noqa: E402
from tin.tiling.ground import (  # noqa: E402
    EDGE,
    GroundTiled,
    _Layout,
    anchor,
    classify_tiled,
    lowest_per_cell,
    seed_angle,
)


def split_las(las: laspy.LasData, folder: Path, parts: int = 2) -> list[np.ndarray]:
    """Write ``las`` as ``parts x parts`` files cut at the quantiles of x and y (as a
    survey delivered in tiles); returns each file's mask of the original points."""
    folder.mkdir(parents=True, exist_ok=True)
    x, y = np.asarray(las.x), np.asarray(las.y)
    xs = np.quantile(x, np.linspace(0, 1, parts + 1)[1:-1])
    ys = np.quantile(y, np.linspace(0, 1, parts + 1)[1:-1])
    col, row = np.searchsorted(xs, x, side="right"), np.searchsorted(ys, y, side="right")
    masks = []
    for r in range(parts):
        for c in range(parts):
            mask = (col == c) & (row == r)
            out = laspy.LasData(las.header)
            out.points = las.points[mask]
            out.write(folder / f"tile_{r}_{c}.laz")
            masks.append(mask)
    return masks


def run_tiled(folder: Path, out: Path, masks: list[np.ndarray], **kw) -> tuple:
    """The tiled run over the files of ``folder`` and its classes in the order of the
    concatenated files (the order one global run over those files sees)."""
    inputs = tuple(sorted(folder.glob("*.laz")))
    out.mkdir(exist_ok=True)
    outputs = tuple(out / p.name for p in inputs)
    result = classify_tiled(GroundTiled(inputs, outputs, executor="serial", **kw))
    ground = np.concatenate([laspy.read(path).classification == 2 for path in outputs])
    return result, np.asarray(ground)


def survey_angle_by_hand(xyz: np.ndarray, cell: float) -> float:
    """The angle from the lowest point of each seed cell over all the points at once."""
    x0, y0 = xyz[:, 0].min(), xyz[:, 1].min()
    _, rows = lowest_per_cell(xyz, x0, y0, cell)
    return seed_angle(xyz[rows])


def concatenated(xyz: np.ndarray, masks: list[np.ndarray]) -> np.ndarray:
    """``xyz`` in the order of the split files: the input of one global run over them."""
    return xyz[np.concatenate([np.flatnonzero(m) for m in masks])]


@pytest.fixture(scope="module")
def autzen_tiles(sample_laz, tmp_path_factory):
    folder = tmp_path_factory.mktemp("autzen") / "in"
    return folder, split_las(laspy.read(sample_laz), folder)


def test_autzen_in_four_files_agrees_with_one_global_run(sample_laz, autzen_tiles, tmp_path):
    folder, masks = autzen_tiles
    result, tiled = run_tiled(folder, tmp_path / "out", masks, tile_size=300.0)
    assert result.tiles == 8 and result.points == 110_000
    cloud = read_las(sample_laz, classes="all", exclude_noise=False, exclude_withheld=False)
    ft = cloud.units.horizontal_factor
    xyz = concatenated(cloud.xyz, masks)
    same = classify(
        xyz, metres_per_unit=ft, spacing=result.spacing * ft, cell=result.cell * ft,
        max_angle=result.max_angle,
    ).ground  # fmt: skip
    default = classify(xyz, metres_per_unit=ft)
    # measured: 99.88 % with the tiled run's parameters, 99.04 % with the defaults (the
    # default seed cell is 131.2 ft, the tiled run's 136.2 ft: see below)
    assert (same == tiled).mean() >= 0.995
    assert (default.ground == tiled).mean() >= 0.985
    # the survey's spacing is the global estimate; the seed cell is rounded up to a whole
    # number of 8-spacing cells (131.2 ft -> 136.2 ft)
    assert result.spacing == pytest.approx(default.parameters.spacing, rel=1e-6)
    assert default.parameters.cell <= result.cell < default.parameters.cell + 8 * result.spacing
    assert result.buffer == pytest.approx(2 * result.cell)
    assert result.max_angle == survey_angle_by_hand(xyz, result.cell)


def test_synthetic_scene_in_tiles_agrees_with_one_global_run(tmp_path):
    xyz, truth = make_lidar.scene("mixed", side=160.0, seed=3)
    header = laspy.LasHeader(point_format=1, version="1.2")
    header.scales = np.array([0.01, 0.01, 0.01])
    header.offsets = np.floor(xyz.min(axis=0))
    header.add_crs(pyproj.CRS.from_epsg(32610))
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.classification = np.ones(len(xyz), np.uint8)
    masks = split_las(las, tmp_path / "in", parts=3)
    result, tiled = run_tiled(tmp_path / "in", tmp_path / "out", masks, tile_size=60.0)
    assert result.tiles == 9
    xyz = concatenated(np.column_stack([las.x, las.y, las.z]), masks)  # as stored (rounded)
    truth = concatenated(truth[:, None], masks)[:, 0]
    same = classify(
        xyz, spacing=result.spacing, cell=result.cell, max_angle=result.max_angle
    ).ground
    default = classify(xyz).ground
    # measured: 100.00 % with the tiled run's parameters, 99.14 % with the defaults
    assert (same == tiled).mean() >= 0.999
    assert (default == tiled).mean() >= 0.985
    # and as good as the global run against the known labels
    assert agreement(tiled, truth).kappa >= agreement(default, truth).kappa - 0.01


def test_a_buffer_wider_than_the_data_is_the_global_run(sample_laz, autzen_tiles, tmp_path):
    """Every tile then holds every point and its anchor is the global minimum: each tile
    is the global run with the same parameters, so the classes are equal, point for point
    (this checks the plumbing: codes, cores, the copy back into four files)."""
    folder, masks = autzen_tiles
    result, tiled = run_tiled(folder, tmp_path / "out", masks, tile_size=400.0, buffer=2000.0)
    assert result.tiles == 6 and result.buffer == 2000.0
    cloud = read_las(sample_laz, classes="all", exclude_noise=False, exclude_withheld=False)
    ft = cloud.units.horizontal_factor
    same = classify(
        concatenated(cloud.xyz, masks), metres_per_unit=ft, spacing=result.spacing * ft,
        cell=result.cell * ft, max_angle=result.max_angle,
    ).ground  # fmt: skip
    assert np.array_equal(same, tiled), f"{np.count_nonzero(same != tiled)} points differ"
    # the parameters do not depend on the tiles (cells across tiles, equal heights)
    xyz = concatenated(cloud.xyz, masks)
    assert result.max_angle == survey_angle_by_hand(xyz, result.cell)


def test_seed_angle_of_a_tilted_plane():
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 500, (200, 2))
    slope = math.radians(12.0)
    z = math.tan(slope) * xy[:, 0]
    assert seed_angle(np.column_stack([xy, z])) == pytest.approx(22.0, abs=1e-9)
    steep = np.column_stack([xy, 10 * xy[:, 1]])  # 84 degrees: capped
    assert seed_angle(steep) == 40.0
    assert seed_angle(np.column_stack([xy[:2], z[:2]])) == 10.0  # too few seeds


def test_lowest_per_cell_by_brute_force():
    rng = np.random.default_rng(2)
    xyz = rng.uniform(0, 10, (500, 3))
    keys, rows = lowest_per_cell(xyz, 0.0, 0.0, 2.5)
    for key, point in zip(keys, xyz[rows], strict=True):
        col, row = int(key & ((1 << 31) - 1)), int(key >> 31)
        inside = (np.floor(xyz[:, 0] / 2.5) == col) & (np.floor(xyz[:, 1] / 2.5) == row)
        assert point[2] == xyz[inside, 2].min()
    assert len(keys) == 16


@settings(max_examples=60, deadline=None)
@given(
    x=st.lists(st.floats(-100, 100), min_size=1, max_size=30),
    size=st.floats(0.5, 50),
    cols=st.integers(1, 6),
)
def test_every_point_has_one_core_that_holds_it(x, size, cols):
    """A point on a tile edge, or beyond the last tile (the header bounds), belongs to
    exactly one tile, and that tile's closed box grown by the buffer holds it when it
    lies in the layout's span."""
    layout = _Layout(-100.0, -100.0, size, cols, cols)
    xs = np.array(x + [-100.0 + k * size for k in range(cols + 1)])
    owner = layout.owner(xs, xs)
    assert ((owner >= 0) & (owner < cols * cols)).all()
    span = xs <= -100.0 + cols * size
    for t, v in zip(owner[span], xs[span], strict=True):
        left, bottom, right, top = layout.box(int(t), margin=EDGE)
        assert left <= v <= right and bottom <= v <= top


@given(left=st.floats(-1e4, 1e4), x0=st.floats(-1e4, 1e4), cell=st.floats(0.1, 100))
def test_anchor_is_on_the_global_lattice_below_the_box(left, x0, cell):
    ax, ay = anchor(left, left, x0, x0, cell)
    assert ax == ay and ax <= max(left, x0) + 1e-9 * abs(left) + 1e-9
    assert ax >= x0
    k = (ax - x0) / cell
    assert abs(k - round(k)) < 1e-6

"""tin.classify_ground: synthetic scenes with known labels, the Autzen sample, errors."""

from __future__ import annotations

import sys
from pathlib import Path

import laspy
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tin
from tin.ground import agreement, classify

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import make_lidar  # noqa: E402

# (scene, largest total error, smallest kappa): measured 2026-12-18 on side 120 m, seed 1
# (forest 5.7 % / 86.6 %, city 0.0 / 100, steep 0.1 / 99.8, outliers 0.9 / 98.1,
# mixed 0.0 / 100), each with a margin
SCENES = [
    ("forest", 0.08, 0.82),
    ("city", 0.01, 0.97),
    ("steep", 0.01, 0.97),
    ("outliers", 0.02, 0.95),
    ("mixed", 0.01, 0.97),
]


@pytest.mark.parametrize(("kind", "max_error", "min_kappa"), SCENES)
def test_synthetic_scene_against_known_labels(kind: str, max_error: float, min_kappa: float):
    xyz, truth = make_lidar.scene(kind, side=120.0, seed=1)
    score = agreement(tin.classify_ground(xyz), truth)
    assert score.total_error <= max_error, str(score)
    assert score.kappa >= min_kappa, str(score)


def test_low_outliers_rarely_become_ground():
    xyz, truth = make_lidar.scene("outliers", side=120.0, seed=1)
    result = classify(xyz)
    ground_z = _reference_surface(xyz[truth], xyz)
    deep = xyz[:, 2] < ground_z - 1.5  # the low outliers (2 to 40 m below)
    assert deep.sum() > 50
    # measured 2026-12-18: 28 of 427 (clusters next to each other defeat the tests)
    assert result.ground[deep].mean() <= 0.08, (result.ground[deep].sum(), deep.sum())
    assert result.outliers[deep].mean() >= 0.5  # measured 0.56: the rest are only left out


def _reference_surface(ground: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    return tin.TIN.from_points(ground).interpolate(xyz[:, 0], xyz[:, 1])


def autzen_reference(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xyz, provider ground, judged): the provider left about 55,000 points at ground
    level (within 1 ft of its ground TIN) in class 1, so those are not judged; every
    other point is, with class 2 as ground."""
    las = laspy.read(path)
    xyz = np.column_stack([las.x, las.y, las.z])
    truth = np.asarray(las.classification) == 2
    dz = xyz[:, 2] - _reference_surface(xyz[truth], xyz)
    return xyz, truth, truth | ~(np.abs(dz) <= 1.0)


def test_autzen_agrees_with_the_provider(sample_laz: Path):
    xyz, truth, judged = autzen_reference(sample_laz)
    cloud = tin.read_las(sample_laz, classes="all")
    ground = tin.classify_ground(cloud)  # feet: the cloud's unit converts the metres
    # measured 2026-12-18: total error 11.5 %, kappa 77.2 % on 54,458 judged points
    score = agreement(ground[judged], truth[judged])
    assert judged.sum() > 50_000
    assert score.total_error <= 0.14, str(score)
    assert score.kappa >= 0.72, str(score)
    assert score.type_i <= 0.04, str(score)  # the provider's ground is found


def test_a_point_cloud_in_feet_equals_the_array_with_its_unit(sample_laz: Path):
    cloud = tin.read_las(sample_laz, classes="all")
    assert cloud.units.horizontal_factor == pytest.approx(0.3048)
    a = tin.classify_ground(cloud)
    b = tin.classify_ground(cloud.xyz, metres_per_unit=0.3048)
    c = tin.classify_ground(cloud.xyz)  # taken as metres: other thresholds
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def _plane(n: int = 400) -> np.ndarray:
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 50, (n, 2))
    return np.column_stack([xy, 0.1 * xy[:, 0] + rng.normal(0, 0.02, n)])


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"cell": -1.0}, "cell must be a positive number"),
        ({"max_angle": 90.0}, "max_angle must be below 90"),
        ({"max_angle": 120}, "max_angle must be below 90"),
        ({"max_distance": 0}, "max_distance must be a positive number"),
        ({"tolerance": float("nan")}, "tolerance must be a finite number"),
        ({"spacing": "1"}, "spacing must be a number"),
        ({"max_iterations": 0}, "max_iterations must be a positive integer"),
        ({"max_angel": 10}, 'did you mean "max_angle"'),
        ({"method": "csf"}, "method must be one of"),
    ],
)
def test_bad_parameters_are_named(params: dict, message: str):
    with pytest.raises(ValueError, match=message):
        tin.classify_ground(_plane(), **params)


def test_degenerate_input_is_refused():
    with pytest.raises(tin.DegenerateInputError, match="at least 3 points"):
        tin.classify_ground(np.array([[0.0, 0, 0], [1, 0, 1]]))
    flat = _plane()
    flat[:, 2] = 7.0
    with pytest.raises(tin.DegenerateInputError, match="one height"):
        tin.classify_ground(flat)
    bad = _plane()
    bad[17, 1] = np.nan
    with pytest.raises(tin.DegenerateInputError, match="row 17"):
        tin.classify_ground(bad)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        tin.classify_ground(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="exclude"):
        tin.classify_ground(_plane(), exclude=np.zeros(3, bool))


def test_excluded_points_are_never_ground():
    xyz = _plane()
    exclude = np.zeros(len(xyz), bool)
    exclude[::5] = True
    ground = tin.classify_ground(xyz, exclude=exclude)
    assert not ground[exclude].any()
    assert ground[~exclude].mean() > 0.95  # a tilted plane is all ground


def test_a_tilted_plane_with_a_box_on_it():
    xyz = _plane(3000)
    on_box = (np.abs(xyz[:, 0] - 25) < 6) & (np.abs(xyz[:, 1] - 25) < 6)
    xyz[on_box, 2] += 8.0
    ground = tin.classify_ground(xyz)
    assert not ground[on_box].any()
    assert ground[~on_box].mean() > 0.98


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(3, 60),
    seed=st.integers(0, 2**16),
    grid=st.booleans(),
    scale=st.sampled_from([1e-3, 1.0, 1e4]),
)
def test_any_small_cloud_gives_a_mask_or_a_clear_error(n: int, seed: int, grid: bool, scale: float):
    rng = np.random.default_rng(seed)
    xy = rng.integers(0, 4, (n, 2)).astype(float) if grid else rng.random((n, 2))
    xyz = np.column_stack([xy * scale + 500_000.0, rng.random(n) * scale])
    try:
        ground = tin.classify_ground(xyz)
    except tin.DegenerateInputError:
        return  # collinear or all duplicates: refused with a message
    assert ground.shape == (n,) and ground.dtype == bool
    assert ground.any()  # the lowest point of a cloud is always ground


def test_agreement_scores_by_hand():
    truth = np.array([1, 1, 1, 1, 0, 0, 0, 0, 0, 0], bool)
    pred = np.array([1, 1, 1, 0, 1, 0, 0, 0, 0, 0], bool)
    s = agreement(pred, truth)
    assert (s.ground_as_ground, s.ground_as_other, s.other_as_ground) == (3, 1, 1)
    assert s.total_error == pytest.approx(0.2)
    assert s.type_i == pytest.approx(0.25) and s.type_ii == pytest.approx(1 / 6)
    # p_o = 0.8, p_e = (4 * 4 + 6 * 6) / 100 = 0.52
    assert s.kappa == pytest.approx((0.8 - 0.52) / 0.48)


def test_the_result_gives_cpu_seconds_per_step():
    result = classify(_plane(2000))
    assert list(result.stages) == [
        "isolated points",
        "candidates",
        "low outliers",
        "seeds",
        "densification and final pass",
        "result",
    ]
    assert all(v >= 0.0 for v in result.stages.values())
    assert result.iterations == len(result.rounds) and sum(result.rounds) > 0
    assert result.tin_points == result.seeds + sum(result.rounds)

"""Ground in pipelines: ``filter.ground`` and ``read.las`` with ``classes = "auto"`` on a
file without ground; ``tin dem`` on an unclassified copy of the sample, through a real
process, against the DEM of the provider's ground (rasterio reads both)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import laspy
import numpy as np
import pytest
import rasterio

ROOT = Path(__file__).resolve().parents[2]


def tin_cli(*args: object, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tin", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


@pytest.fixture(scope="module")
def unclassified(sample_laz: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The sample with every class set to 1 (nothing else changed)."""
    las = laspy.read(sample_laz)
    las.classification = np.ones(len(las.points), np.uint8)
    path = tmp_path_factory.mktemp("unclassified") / "unclassified.laz"
    las.write(path)
    return path


def test_dem_of_an_unclassified_file_matches_the_provider_ground_dem(
    unclassified: Path, sample_dem: Path, tmp_path: Path
):
    # the same command as data_samples/README.md's autzen_dem_10ft.tif, minus --classes 2
    done = tin_cli(
        "dem", unclassified, "dem.tif", "--resolution", "10", "--max-edge", "60", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert "no ground class in unclassified.laz: classified" in done.stdout.replace("\n", " ")
    assert "all classes are used" not in done.stderr
    with rasterio.open(tmp_path / "dem.tif") as a, rasterio.open(sample_dem) as b:
        assert a.transform == b.transform and a.shape == b.shape
        ours, theirs = a.read(1), b.read(1)
    both = ~np.isnan(ours) & ~np.isnan(theirs)
    assert both.sum() > 0.85 * (~np.isnan(theirs)).sum()
    diff = np.abs(ours[both] - theirs[both])
    # measured 2026-12-18: median 0.09 ft, 95th percentile 1.39 ft, 99th 3.1 ft
    assert np.median(diff) <= 0.25
    assert np.percentile(diff, 95) <= 2.0


PIPELINE = """
[pipeline]
output_dir = "out"
resolution = 10.0

[[stages]]
type = "read.las"
path = "{path}"
classes = "all"

[[stages]]
type = "filter.ground"
{options}

[[stages]]
type = "triangulate"

[[stages]]
type = "write.raster"
path = "dem.tif"
"""


def test_filter_ground_stage_keeps_the_ground(unclassified: Path, tmp_path: Path):
    (tmp_path / "p.toml").write_text(
        PIPELINE.format(path=unclassified.as_posix(), options="max_angle = 25.0")
    )
    done = tin_cli("run", "p.toml", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "filter.ground" in done.stdout and "ground: kept" in done.stdout
    with rasterio.open(tmp_path / "out" / "dem.tif") as r:
        assert np.isfinite(r.read(1)).mean() > 0.5


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ("max_angle = 95.0", 'key "max_angle": must be below 90 degrees'),
        ("cell = -2.0", 'key "cell": must be greater than 0'),
        ("max_angel = 5.0", 'did you mean "max_angle"'),
    ],
)
def test_filter_ground_options_are_checked(
    unclassified: Path, tmp_path: Path, options: str, message: str
):
    (tmp_path / "p.toml").write_text(PIPELINE.format(path=unclassified.as_posix(), options=options))
    done = tin_cli("run", "p.toml", cwd=tmp_path)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_stages_lists_filter_ground(tmp_path: Path):
    done = tin_cli("stages", "filter.ground", cwd=tmp_path)
    assert done.returncode == 0 and "max_angle" in done.stdout and "tolerance" in done.stdout

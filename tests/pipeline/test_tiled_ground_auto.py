"""``classes = "auto"`` in a tiled run: inputs without ground are classified first (in
tiles with a buffer, as ``tin ground`` does), so ``tin dem`` over a folder of
unclassified files makes a DEM close to the one from the provider's ground, and says so
in the summary (instead of leaving their area empty or using every class)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import laspy
import numpy as np
import rasterio

ROOT = Path(__file__).resolve().parents[2]
BOUNDS = ("636010", "848940", "637170", "849490")  # inside the sample (feet)


def tin_dem(*args: object) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = [sys.executable, "-m", "tin", "dem", *map(str, args)]
    return subprocess.run(argv, capture_output=True, text=True, timeout=600, env=env)


def halves(sample: Path, folder: Path, classes: int | None) -> None:
    """The sample as two files (west, east), all classes set to ``classes`` if given."""
    folder.mkdir()
    las = laspy.read(sample)
    x = np.asarray(las.x)
    west = x < np.median(x)
    for k, mask in enumerate([west, ~west]):
        out = laspy.LasData(las.header)
        out.points = las.points[mask]
        if classes is not None:
            out.classification = np.full(int(mask.sum()), classes, np.uint8)
        out.write(folder / f"half{k}.laz")


def test_a_tiled_dem_of_unclassified_files_classifies_their_ground(sample_laz, tmp_path):
    halves(sample_laz, tmp_path / "raw", classes=1)
    halves(sample_laz, tmp_path / "provider", classes=None)
    options = ("-r", "10", "--tile-size", "400", "--workers", "2", "--bounds", *BOUNDS)
    done = tin_dem(tmp_path / "raw", tmp_path / "raw.tif", *options)
    assert done.returncode == 0, done.stderr
    text = " ".join(done.stdout.split())  # the table wraps the summary
    assert text.count("no ground class in") == 2 and "points as ground" in text, text
    done = tin_dem(tmp_path / "provider", tmp_path / "provider.tif", *options)
    assert done.returncode == 0, done.stderr
    assert "no ground class" not in done.stdout
    with rasterio.open(tmp_path / "raw.tif") as a, rasterio.open(tmp_path / "provider.tif") as b:
        assert a.transform == b.transform and a.shape == b.shape
        ours, theirs = a.read(1, masked=True), b.read(1, masked=True)
    both = ~np.ma.getmaskarray(ours) & ~np.ma.getmaskarray(theirs)
    # measured: 82 % of the provider DEM's cells (max_edge auto leaves other gaps)
    assert both.sum() > 0.75 * (~np.ma.getmaskarray(theirs)).sum()
    diff = np.abs(ours.data[both].astype(float) - theirs.data[both])
    # measured (2026-12-18): median 0.089 ft, 95th percentile 1.27 ft
    assert np.median(diff) < 0.3 and np.percentile(diff, 95) < 3.0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # scratch removed

"""IDW at its limits (issue 16, items 6 and 7): any power, k above the point count, large
k, and a Ctrl-C or SIGTERM during a long IDW raster through the command line."""

from __future__ import annotations

import decimal
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import tin
from tin.cli import main
from tin.interpolate.idw import InverseDistance, idw


def _reference(xy, z, q, power, k=None):
    """IDW in 60-digit decimals over the k nearest (ranked by distance, then input row):
    no power can overflow or underflow there."""
    decimal.getcontext().prec = 60
    out = []
    for qx, qy in q:
        d2 = [(decimal.Decimal(px) - decimal.Decimal(qx)) ** 2
              + (decimal.Decimal(py) - decimal.Decimal(qy)) ** 2 for px, py in xy]  # fmt: skip
        order = sorted(range(len(d2)), key=lambda i: (d2[i], i))[:k]
        w = [d2[i] ** (-decimal.Decimal(power) / 2) for i in order]
        num = sum(wi * decimal.Decimal(z[i]) for wi, i in zip(w, order, strict=True))
        out.append(float(num / sum(w)))
    return np.array(out)


def _lattice(spacing=70.0, side=8, seed=0):
    """Points ``spacing`` m apart on a jittered lattice at UTM offsets, with z."""
    rng = np.random.default_rng(seed)
    g = np.mgrid[0:side, 0:side].reshape(2, -1).T * spacing
    xy = g + rng.uniform(-5, 5, g.shape) + (500_000.0, 4_000_000.0)
    return xy, 100 + rng.normal(0, 10, xy.shape[0])


@pytest.mark.parametrize("power", [200.0, 1000.0, 37.5])
@pytest.mark.parametrize("search", [dict(k=12), dict(), dict(radius=300.0)])
def test_any_power_matches_high_precision(power, search):
    """At 70 m, d**-200 underflows to 0 in float64 (today: 0/0 in the kernel, a
    SystemError); scaled by the nearest one's weight, it is the 60-digit value."""
    xy, z = _lattice()
    rng = np.random.default_rng(1)
    q = xy.min(axis=0) + rng.uniform(0, 490, (25, 2))
    got = idw(xy, z, q[:, 0], q[:, 1], power=power, **search)
    k = search.get("k")
    expected = _reference(xy, z, q, power, k)
    if "radius" in search:  # the reference over all points differs where far ones count
        inside = np.hypot(*(xy[None] - q[:, None]).transpose(2, 0, 1)) <= 300.0
        expected = np.array([
            _reference(xy[row], z[row], q[i : i + 1], power)[0] for i, row in enumerate(inside)
        ])  # fmt: skip
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_tin_interpolate_power_200():
    xy, z = _lattice()
    surface = tin.TIN.from_points(np.column_stack([xy, z]), crs="EPSG:32633")
    q = xy[27:30] + 20.0
    got = surface.interpolate(q[:, 0], q[:, 1], method="idw", idw_power=200)
    np.testing.assert_allclose(got, _reference(xy, z, q, 200.0, 12), rtol=1e-12)


def test_cli_dem_with_power_200(tmp_path, monkeypatch):
    rasterio = pytest.importorskip("rasterio")
    monkeypatch.chdir(tmp_path)
    xy, z = _lattice()
    np.savetxt("pts.xyz", np.column_stack([xy, z]), fmt="%.6f")
    code = main(["dem", "pts.xyz", "dem.tif", "-r", "10", "--method", "idw",
                 "--idw-power", "200", "--crs", "EPSG:32633", "-q"])  # fmt: skip
    assert code == 0
    with rasterio.open("dem.tif") as src:
        band = src.read(1, masked=True)
        rows, cols = np.nonzero(~band.mask)
        pick = np.linspace(0, rows.size - 1, 6).astype(int)
        cx, cy = src.xy(rows[pick], cols[pick])
        got = band[rows[pick], cols[pick]].astype(np.float64)
    xyz = np.loadtxt("pts.xyz")
    expected = _reference(xyz[:, :2], xyz[:, 2], np.column_stack([cx, cy]), 200.0, 12)
    np.testing.assert_allclose(got, expected, rtol=1e-6)  # float32 cells


def test_k_above_the_point_count_is_clamped_with_a_warning():
    xy, z = _lattice(side=5)
    tree = InverseDistance(xy, z)
    q = xy[:4] + 3.0
    with pytest.warns(tin.TinWarning, match=r"k = 1,000 is more than the 25 data points"):
        got = tree(q[:, 0], q[:, 1], k=1000)
    np.testing.assert_allclose(got, _reference(xy, z, q, 2.0), rtol=1e-12)


@pytest.mark.parametrize("k", [65, 300, 999])
def test_large_k_heap_equals_high_precision(k):
    """Above SORTED_MAX_K the k nearest are kept in a heap: the same selection (ties by
    input row) and the same values."""
    rng = np.random.default_rng(k)
    xy = np.round(rng.uniform(0, 100, (1500, 2)), 0)  # many equal distances
    z = rng.normal(0, 1, xy.shape[0])
    gx, gy = np.meshgrid(np.arange(0.5, 100, 12.0), np.arange(99.5, 0, -12.0))  # off the points
    got = idw(xy, z, gx.ravel(), gy.ravel(), k=k)
    expected = _reference(xy, z, np.column_stack([gx.ravel(), gy.ravel()]), 2.0, k)
    np.testing.assert_allclose(got, expected, rtol=1e-11)


# ---------------------------------------------------------------------------- interrupts
def _leftovers(folder: Path, keep: set[str]) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_long_idw_dem_stops_on_signal(sample_laz, tmp_path, signum):
    """``tin dem x.laz -r 1 --method idw --idw-k 100000`` runs for minutes in numba's
    IDW kernel; a signal 8 s in (the kernels cached, the points read) stops it within
    3 s with exit code 130 and no temporary file (today: ignored for a minute)."""
    # compile (and cache, for the subprocess) the kernels of this command first
    warm = tmp_path / "warm"
    warm.mkdir()
    xy, z = _lattice(side=6)
    np.savetxt(warm / "p.xyz", np.column_stack([xy, z]), fmt="%.3f")
    assert main(["dem", str(warm / "p.xyz"), str(warm / "d.tif"), "-r", "20", "--method",
                 "idw", "--idw-k", "100000", "-q", "--crs", "EPSG:32633"]) == 0  # fmt: skip
    work = tmp_path / "run"
    work.mkdir()
    command = [sys.executable, "-m", "tin", "dem", str(sample_laz), "out.tif", "-r", "1",
               "--method", "idw", "--idw-k", "100000", "-q"]  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(Path(tin.__file__).resolve().parents[1]))
    proc = subprocess.Popen(command, cwd=work, env=env, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(8.0)
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        sent = time.monotonic()
        proc.send_signal(signum)
        proc.wait(timeout=3.0)
        waited = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = proc.stderr.read() if proc.stderr else ""
    assert proc.returncode == 130, err
    assert waited < 3.0 and "interrupted" in err
    assert _leftovers(work, set()) == []


def test_cli_notes_the_clamped_k(tmp_path, capsys):
    xy, z = _lattice(side=6)
    np.savetxt(tmp_path / "p.xyz", np.column_stack([xy, z]), fmt="%.3f")
    code = main(["dem", str(tmp_path / "p.xyz"), str(tmp_path / "d.tif"), "-r", "20",
                 "--method", "idw", "--idw-k", "100000", "--crs", "EPSG:32633"])  # fmt: skip
    assert code == 0
    err = capsys.readouterr().err
    assert "k = 100,000 is more than the 36 data points" in " ".join(err.split())

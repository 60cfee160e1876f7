"""Ground classification: tin.classify_ground against CSF, same run, same data (issue 21).

Usage::

    python benchmarks/bench_ground.py [--side 250] [--seed 0] [--repeat 1]

Data: the labelled scenes of ``make_lidar.scene`` (forest, city, steep, outliers, mixed;
``--side`` m squares at 4 points/m^2) and the Autzen sample (data_samples/autzen_trim.laz,
feet; CSF gets it in metres). Autzen's reference is its provider class 2 against the
points more than 1 ft from the provider's ground TIN: the about 55,000 class-1 points
within 1 ft of it are ground-level points the provider left unclassified and are not
judged (the same rule as tests/ground/test_classify.py).

Peers: CSF (``cloth-simulation-filter``, Zhang et al. 2016) with its defaults and with
each of the parameter sets its documentation suggests (rigidness 3 for flat terrain, 2
for relief, 1 for steep slopes; cloth resolution 0.5 and 1 m; slope post-processing on;
the defaults are rigidness 3, resolution 1 m, threshold 0.5 m: one set tries 0.3 m);
its *best single set* is the one with the lowest mean total error over all scenes.

Scores (tin.ground.agreement): total error, Type I, Type II, Cohen's kappa; points/s is
the points of a scene over the wall time of one classification (the best of --repeat),
points/CPU s the same over its CPU time (``time.process_time``, the figure that holds on
a loaded machine),
on one thread (numba runs single-threaded here; CSF is built with OpenMP: OMP_NUM_THREADS
is set to 1 before it is imported).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import make_lidar  # noqa: E402

import tin  # noqa: E402
from tin.ground import agreement  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CSF_SETS = {
    "defaults": {},
    "flat r3 0.5": {"rigidness": 3, "cloth_resolution": 0.5, "bSloopSmooth": True},
    "relief r2 0.5": {"rigidness": 2, "cloth_resolution": 0.5, "bSloopSmooth": True},
    "steep r1 0.5": {"rigidness": 1, "cloth_resolution": 0.5, "bSloopSmooth": True},
    "flat r3 1.0 t0.3": {"rigidness": 3, "cloth_resolution": 1.0, "class_threshold": 0.3},
    "relief r2 1.0": {"rigidness": 2, "cloth_resolution": 1.0, "bSloopSmooth": True},
    "steep r1 1.0": {"rigidness": 1, "cloth_resolution": 1.0, "bSloopSmooth": True},
}


def scenes(side: float, seed: int) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """name -> (xyz, truth, judged, metres per unit)."""
    out = {}
    for kind in make_lidar.SCENES:
        xyz, truth = make_lidar.scene(kind, side=side, seed=seed)
        out[kind] = (xyz, truth, np.ones(len(xyz), bool), 1.0)
    import laspy

    las = laspy.read(ROOT / "data_samples" / "autzen_trim.laz")
    xyz = np.column_stack([las.x, las.y, las.z])
    truth = np.asarray(las.classification) == 2
    dz = xyz[:, 2] - tin.TIN.from_points(xyz[truth]).interpolate(xyz[:, 0], xyz[:, 1])
    out["autzen"] = (xyz, truth, truth | ~(np.abs(dz) <= 1.0), 0.3048)
    return out


def run_tin(xyz: np.ndarray, unit: float) -> np.ndarray:
    return tin.classify_ground(xyz, metres_per_unit=unit)


def run_csf(xyz: np.ndarray, unit: float, params: dict) -> np.ndarray:
    import CSF

    local = (xyz - xyz.min(axis=0)) * unit  # metres, small numbers
    csf = CSF.CSF()
    for name, value in params.items():
        setattr(csf.params, name, value)
    csf.setPointCloud(local)
    ground, other = CSF.VecInt(), CSF.VecInt()
    csf.do_filtering(ground, other, exportCloth=False)
    mask = np.zeros(len(xyz), bool)
    mask[np.asarray(ground, dtype=np.int64)] = True
    return mask


def timed(repeat: int, fn, *args) -> tuple[np.ndarray, float, float]:
    """The result, the best wall time and the best CPU time (``time.process_time``: on a
    loaded machine the wall time is mostly waiting for a core)."""
    best, cpu, result = np.inf, np.inf, None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        result = fn(*args)
        best = min(best, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
    return result, best, cpu


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--side", type=float, default=250.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args(argv)
    data = scenes(args.side, args.seed)
    run_tin(data["city"][0][:2000], 1.0)  # compile the kernels outside the timing
    rows: dict[str, dict[str, tuple]] = {"tin": {}}
    rows.update({f"CSF {k}": {} for k in CSF_SETS})
    for name, (xyz, truth, judged, unit) in data.items():
        mask, seconds, cpu = timed(args.repeat, run_tin, xyz, unit)
        score = agreement(mask[judged], truth[judged])
        rows["tin"][name] = (score, len(xyz) / seconds, len(xyz) / cpu)
        for key, params in CSF_SETS.items():
            mask, seconds, cpu = timed(args.repeat, run_csf, xyz, unit, params)
            score = agreement(mask[judged], truth[judged])
            rows[f"CSF {key}"][name] = (score, len(xyz) / seconds, len(xyz) / cpu)
        print(f"# {name}: {len(xyz):,} points, {int(judged.sum()):,} judged", flush=True)

    names = list(data)
    csf_mean = {k: np.mean([rows[k][n][0].total_error for n in names]) for k in rows if k != "tin"}
    best = min(csf_mean, key=csf_mean.get)
    print(
        f"\n{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}; side {args.side:g} m, "
        f"seed {args.seed}"
    )
    print(
        "\n| method | "
        + " | ".join(names)
        + " | mean TE | mean kappa | mean points/s | mean points/CPU s |"
    )
    print("| --- |" + " ---: |" * (len(names) + 4))
    for key, per in rows.items():
        cells = [f"{100 * per[n][0].total_error:.2f} / {100 * per[n][0].kappa:.1f}" for n in names]
        te = np.mean([per[n][0].total_error for n in names])
        kappa = np.mean([per[n][0].kappa for n in names])
        rate = np.mean([per[n][1] for n in names])
        cpu_rate = np.mean([per[n][2] for n in names])
        mark = " (best CSF)" if key == best else ""
        print(
            f"| {key}{mark} | "
            + " | ".join(cells)
            + f" | {100 * te:.2f} | {100 * kappa:.1f} | {rate:,.0f} | {cpu_rate:,.0f} |"
        )
    print("\ncells: total error % / kappa %")
    print("\n| method | scene | type I % | type II % |")
    print("| --- | --- | ---: | ---: |")
    for key in ("tin", f"{best}"):
        for n in names:
            s = rows[key][n][0]
            print(f"| {key} | {n} | {100 * s.type_i:.2f} | {100 * s.type_ii:.2f} |")
    for n in names:
        ratio = rows["tin"][n][2] / rows[best][n][2]
        print(f"{n}: tin {rows['tin'][n][2]:,.0f} points/CPU s, {ratio:.1f}x the best CSF set's")
    tin_te = np.mean([rows["tin"][n][0].total_error for n in names])
    print(f"\nratio: tin mean total error / best CSF set's = {tin_te / csf_mean[best]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``tin ground FOLDER OUTPUT`` (a tiled run) through a real process, read back with
laspy: one output per input, every dimension, VLR and EVLR unchanged but the class, the
classes those of one run over all the files, and the errors (exit 2, nothing written)."""

from __future__ import annotations

import sys
from pathlib import Path

import laspy
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import make_lidar  # noqa: E402
from _ground_cli import assert_only_classes_changed, run, write_attributed_las  # noqa: E402

from tin.ground import agreement  # noqa: E402


@pytest.fixture(scope="module")
def scene_folder(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, np.ndarray]]:
    """Three LAS 1.4 format 7 files side by side (a forest scene cut in strips): RGB, GPS
    time, an extra-bytes dimension, a VLR and an EVLR of their own, some noise and water
    points; the known ground labels of each file."""
    xyz, truth = make_lidar.scene("forest", side=90.0, seed=4)
    rng = np.random.default_rng(6)
    folder = tmp_path_factory.mktemp("ground_tiles") / "in"
    folder.mkdir()
    labels = {}
    for k in range(3):
        part = (xyz[:, 0] - xyz[:, 0].min()) // 30.0 == k
        classes = rng.choice([1, 2, 5], int(part.sum())).astype(np.uint8)
        write_attributed_las(
            folder / f"strip_{k}.laz",
            xyz[part],
            classes,
            rng,
            offsets=np.floor(xyz.min(axis=0)),
            noise_and_water=10,
            evlr=True,
        )
        labels[f"strip_{k}.laz"] = truth[part]
    return folder, labels


def test_a_folder_gives_one_file_per_input_with_only_the_class_changed(scene_folder, tmp_path):
    folder, labels = scene_folder
    out = tmp_path / "out"
    out.mkdir()
    done = run(folder, out, "--tile-size", "25", "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(labels)  # no temporary left
    total = sum(len(t) for t in labels.values())
    assert f"{total:,} points in" in done.stdout and "unclassified" in done.stdout
    assert "3 file(s) written to" in done.stdout and "tile(s) of 25" in done.stdout
    for name, truth in labels.items():
        before, after = assert_only_classes_changed(folder / name, out / name)
        special = np.isin(before, (7, 9, 18))
        assert np.array_equal(after[special], before[special])  # noise and water kept
        assert set(np.unique(after[~special])) <= {1, 2}
        score = agreement(after[~special] == 2, truth[~special])
        assert score.kappa > 0.9, f"{name}: {score}"


def test_tiled_classes_equal_one_run_over_the_merged_file(scene_folder, tmp_path):
    """A buffer wider than the data: each tile is one global run with the parameters the
    summary prints, so the merged file classified in memory with them agrees."""
    folder, _ = scene_folder
    out = tmp_path / "out"
    out.mkdir()
    done = run(folder, out, "--tile-size", "40", "--buffer", "500", "-q", "--executor", "local")
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""
    names = sorted(p.name for p in folder.iterdir())
    merged = laspy.read(folder / names[0])
    merged.points = laspy.ScaleAwarePointRecord(
        np.concatenate([laspy.read(folder / n).points.array for n in names]),
        merged.point_format, merged.header.scales, merged.header.offsets,
    )  # fmt: skip
    single = tmp_path / "merged.las"
    merged.write(single)
    reference = tmp_path / "merged_ground.las"
    done = run(single, reference, "-q")
    assert done.returncode == 0, done.stderr
    tiled = np.concatenate([laspy.read(out / n).classification for n in names])
    alone = np.asarray(laspy.read(reference).classification)
    # the in-memory run uses its own defaults (seed cell 40 m, not rounded up)
    assert (tiled == alone).mean() >= 0.98


def test_reclassify_in_a_tiled_run(scene_folder, tmp_path):
    folder, _ = scene_folder
    out = tmp_path / "out"
    out.mkdir()
    done = run(*sorted(folder.iterdir()), out, "--reclassify", "-q", "--workers", "1")
    assert done.returncode == 0, done.stderr
    for path in sorted(folder.iterdir()):
        _, after = assert_only_classes_changed(path, out / path.name)
        assert set(np.unique(after)) == {1, 2}


def test_output_folder_equal_to_input_folder_needs_overwrite(scene_folder, tmp_path):
    folder, labels = scene_folder
    copy = tmp_path / "in"
    copy.mkdir()
    for name in labels:
        (copy / name).write_bytes((folder / name).read_bytes())
    done = run(copy, copy)
    assert done.returncode == 2, done.stderr
    errors = [ln for ln in done.stderr.strip().splitlines() if not ln.startswith("compiling")]
    assert len(errors) == 1 and "--overwrite" in done.stderr
    for name in labels:
        assert (copy / name).read_bytes() == (folder / name).read_bytes()
    done = run(copy, copy, "--overwrite", "-q", "--tile-size", "45")
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in copy.iterdir()) == sorted(labels)
    for name in labels:
        assert_only_classes_changed(folder / name, copy / name)


def test_a_damaged_input_writes_nothing(scene_folder, tmp_path):
    folder, labels = scene_folder
    bad = tmp_path / "in"
    bad.mkdir()
    for name in labels:
        (bad / name).write_bytes((folder / name).read_bytes())
    data = (bad / "strip_2.laz").read_bytes()
    (bad / "strip_2.laz").write_bytes(data[: len(data) // 2])  # truncated points
    out = tmp_path / "out"
    out.mkdir()
    done = run(bad, out, "--workers", "1")
    assert done.returncode in (1, 2), done.stderr
    assert "strip_2.laz" in done.stderr
    assert list(out.iterdir()) == []  # no output, no temporary, no work folder


def test_a_failed_run_leaves_no_output_folder_it_made(scene_folder, tmp_path):
    """OUTPUT is made when missing; a run that fails (a damaged input, a setting found
    bad once the files are surveyed) left it behind empty, unlike tin dem."""
    folder, labels = scene_folder
    bad = tmp_path / "in"
    bad.mkdir()
    for name in labels:
        (bad / name).write_bytes((folder / name).read_bytes())
    data = (bad / "strip_1.laz").read_bytes()
    (bad / "strip_1.laz").write_bytes(data[: len(data) // 2])
    done = run(bad, tmp_path / "made" / "out", "--workers", "1")
    assert done.returncode in (1, 2) and "strip_1.laz" in done.stderr, done.stderr
    done = run(folder, tmp_path / "made" / "out", "--tile-size", "0")
    assert done.returncode == 2 and "tile_size must be a positive length" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]
    (tmp_path / "kept").mkdir()  # a folder that was there stays
    done = run(folder, tmp_path / "kept" / "new", "--tile-size", "0")
    assert done.returncode == 2 and list((tmp_path / "kept").iterdir()) == []


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--buffer", "-1"], "--buffer: expected a length >= 0"),
        (["--tile-size", "x"], "--tile-size: expected a length or auto"),
        (["--workers", "0"], "--workers must be 1 or more"),
        (["--scheduler", "tcp://h:1"], "--scheduler needs --executor dask"),
        (["--max-angle", "90"], "--max-angle: max_angle must be below 90"),
        (["--tile-size", "0"], "tile_size must be a positive length"),
    ],
)
def test_bad_tiled_options_exit_2(scene_folder, tmp_path, args, message):
    folder, _ = scene_folder
    out = tmp_path / "out"
    out.mkdir()
    done = run(folder, out, *args)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert list(out.iterdir()) == []


def test_tiled_targets_are_checked_first(scene_folder, tmp_path):
    folder, _ = scene_folder
    taken = tmp_path / "taken.txt"  # a missing folder is made; a file in the way is refused
    taken.write_text("")
    done = run(folder, taken)
    assert done.returncode == 2 and "several inputs need an output folder" in done.stderr
    done = run(folder / "strip_0.laz", tmp_path / "x.laz", "--buffer", "5")
    assert done.returncode == 2 and "--buffer is for tiled runs" in done.stderr
    other = tmp_path / "other"
    other.mkdir()
    (other / "strip_0.laz").write_bytes((folder / "strip_0.laz").read_bytes())
    out = tmp_path / "out"
    out.mkdir()
    done = run(folder / "strip_0.laz", other / "strip_0.laz", out)
    assert done.returncode == 2 and "would both be written to" in done.stderr
    assert list(out.iterdir()) == []

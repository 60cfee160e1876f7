"""``tin ground`` through a real process, read back with laspy: every dimension but the
classification is unchanged, the classes are 2 or 1 (noise and water kept), errors."""

from __future__ import annotations

import sys
from pathlib import Path

import laspy
import numpy as np
import pyproj
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import make_lidar  # noqa: E402
from _ground_cli import assert_only_classes_changed, run, write_attributed_las  # noqa: E402

from tin.ground import agreement  # noqa: E402


@pytest.fixture(scope="module")
def scene_laz(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    """A LAS 1.4 format 7 file (RGB, GPS time) with an extra-bytes dimension and a VLR of
    its own: the mixed scene, classes 6/5 for the non-ground, some noise and water."""
    xyz, truth = make_lidar.scene("mixed", side=80.0, seed=2)
    rng = np.random.default_rng(5)
    classes = np.where(truth, 2, rng.choice([1, 5, 6], len(xyz))).astype(np.uint8)
    path = tmp_path_factory.mktemp("ground") / "scene.laz"
    write_attributed_las(
        path,
        xyz,
        classes,
        rng,
        offsets=np.floor(xyz.min(axis=0)),
        noise_and_water=20,
        user_data=True,
    )
    return path, truth


def test_every_attribute_but_the_class_is_unchanged(scene_laz, tmp_path):
    src, truth = scene_laz
    out = tmp_path / "out.laz"
    done = run(src, out)
    assert done.returncode == 0, done.stderr
    assert "points in" in done.stdout and "ground" in done.stdout
    before, after = assert_only_classes_changed(src, out, bounds=False)
    special = np.isin(before, (7, 9, 18))
    assert np.array_equal(after[special], before[special])  # noise and water kept
    assert set(np.unique(after[~special])) <= {1, 2}
    score = agreement(after[~special] == 2, truth[~special])
    assert score.kappa > 0.9, str(score)
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_reclassify_classifies_noise_and_water(scene_laz, tmp_path):
    src, _ = scene_laz
    out = tmp_path / "out.las"
    done = run(src, out, "--reclassify", "--quiet")
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""
    _, after = assert_only_classes_changed(src, out, bounds=False)
    assert set(np.unique(after)) == {1, 2}


def test_autzen_format_3_round_trip(sample_laz, tmp_path):
    out = tmp_path / "autzen.laz"
    done = run(sample_laz, out)
    assert done.returncode == 0, done.stderr
    _, after = assert_only_classes_changed(sample_laz, out, bounds=False)
    assert 0.6 < (after == 2).mean() < 0.85  # about 77,000 points lie at ground level


def test_output_equal_to_input_needs_overwrite(scene_laz, tmp_path):
    src = tmp_path / "same.laz"
    src.write_bytes(scene_laz[0].read_bytes())
    done = run(src, src)
    assert done.returncode == 2 and "--overwrite" in done.stderr
    assert src.read_bytes() == scene_laz[0].read_bytes()
    done = run(src, src, "--overwrite", "-q")
    assert done.returncode == 0, done.stderr
    assert_only_classes_changed(scene_laz[0], src, bounds=False)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--max-angle", "95"], "--max-angle: max_angle must be below 90"),
        (["--cell", "-3"], "--cell: cell must be a positive number"),
    ],
)
def test_bad_options_exit_2_and_write_nothing(scene_laz, tmp_path, args, message):
    out = tmp_path / "out.laz"
    done = run(scene_laz[0], out, *args)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def test_bad_inputs_exit_2(tmp_path):
    text = tmp_path / "points.xyz"
    text.write_text("1 2 3\n")
    done = run(text, tmp_path / "out.laz")
    assert done.returncode == 2 and "reads .las or .laz" in done.stderr
    done = run(tmp_path / "missing.laz", tmp_path / "out.laz")
    assert done.returncode == 2 and "no such file" in done.stderr


def test_a_file_without_crs_warns_once_as_a_line_and_keeps_no_crs(tmp_path):
    """No raw Python warning (file:line: TinWarning) and no advice to "set the crs
    option", which tin ground does not have: one ``warning:`` line saying what the
    missing CRS means here (lengths in metres), and an output still without a CRS."""
    xyz, _ = make_lidar.scene("mixed", side=40.0, seed=3)
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = np.array([0.01, 0.01, 0.01])
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    src = tmp_path / "nocrs.las"
    las.write(src)
    done = run(src, tmp_path / "out.las")
    assert done.returncode == 0, done.stderr
    lines = [
        line
        for line in done.stderr.splitlines()
        if line.strip() and not line.startswith("compiling tin's kernels")
    ]
    assert lines == [f"warning: {src}: the header records no CRS; its units are taken as metres"]
    out = laspy.read(tmp_path / "out.las")
    assert out.header.parse_crs() is None
    assert set(np.unique(out.classification)) <= {1, 2}


def _small_laz(path: Path, seed: int) -> Path:
    xyz, _ = make_lidar.scene("mixed", side=40.0, seed=seed)
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = np.array([0.01, 0.01, 0.01])
    header.add_crs(pyproj.CRS.from_epsg(32610))
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    path.parent.mkdir(parents=True, exist_ok=True)
    las.write(path)
    return path


def test_outputs_in_a_missing_folder_are_written_there(tmp_path):
    """As docs/cli.md shows (``tin ground a.laz b.laz classified/``) and as tin dem does:
    a missing output folder is made, for one output file or for several inputs; before,
    one input classified every point and then failed, several were refused."""
    a, b = _small_laz(tmp_path / "a.laz", 4), _small_laz(tmp_path / "b.laz", 5)
    done = run(a, b, tmp_path / "classified")
    assert done.returncode == 0, done.stderr
    for src in (a, b):
        assert_only_classes_changed(src, tmp_path / "classified" / src.name, bounds=False)
    done = run(a, tmp_path / "deep" / "er" / "a.laz")
    assert done.returncode == 0, done.stderr
    assert_only_classes_changed(a, tmp_path / "deep" / "er" / "a.laz", bounds=False)


def test_two_inputs_of_one_name_are_refused_before_any_work(tmp_path):
    """x/a.laz and y/a.laz would both be written to out/a.laz, the second over the first."""
    a1, a2 = _small_laz(tmp_path / "x" / "a.laz", 4), _small_laz(tmp_path / "y" / "a.laz", 5)
    done = run(a1, a2, tmp_path / "out")
    assert done.returncode == 2, done.stderr
    assert (
        "\n".join(ln for ln in done.stderr.strip().splitlines() if not ln.startswith("compiling"))
        == f"error: {a2} and {a1} would both be written to {tmp_path / 'out' / 'a.laz'}"
    )
    assert not (tmp_path / "out").exists()


def test_an_empty_file_is_named(tmp_path, capsys):
    """A 0-point LAS: the message said "ground classification needs at least 3 points,
    got 0" without the file; now it names it, as `tin dem` does (exit 1, no output)."""
    from tin.cli import main

    empty = tmp_path / "empty.las"
    laspy.LasData(laspy.LasHeader(point_format=3, version="1.2")).write(empty)
    out = tmp_path / "out.las"
    assert main(["ground", str(empty), str(out), "-q"]) == 1
    err = capsys.readouterr().err
    assert err.splitlines() == [
        f"error: {empty}: holds no points; ground classification needs at least 3",
        "no outputs were written",
    ]
    assert not out.exists()


@pytest.mark.parametrize(
    ("xyz", "message"),
    [
        ([[0.0, 0.0, 1.0], [5.0, 0.0, 2.0]], "needs at least 3 points, got 2"),
        ([[0.0, 0.0, 7.0], [5.0, 0.0, 7.0], [0.0, 5.0, 7.0], [5.0, 5.0, 7.0]], "one height"),
    ],
    ids=["two-points", "flat"],
)
def test_points_that_cannot_be_classified_name_the_file(tmp_path, capsys, xyz, message):
    """Two points, or all at one height: the message did not say which file (only the
    0-point file was named)."""
    from tin.cli import main

    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = np.array([0.01, 0.01, 0.01])
    las = laspy.LasData(header)
    xyz = np.array(xyz)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    src = tmp_path / "few.las"
    las.write(src)
    out = tmp_path / "out.las"
    assert main(["ground", str(src), str(out), "-q"]) == 1
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and lines[0].startswith(f"error: {src}: ") and message in lines[0]
    assert not out.exists()

"""Many LAS/LAZ inputs (expand_inputs, survey, common_crs) and chunked reading
(iter_las_xyz equals read_las bit for bit)."""

import os
import pickle
from pathlib import Path

import numpy as np
import pytest
from test_io_las import grid_xyz, make_las

from tin.errors import ReadError, TinWarning
from tin.io.las import iter_las_xyz, read_las
from tin.io.points import ReadStats
from tin.io.sources import common_crs, expand_inputs, survey


def touch_las(folder: Path, name: str, n: int = 5, crs="EPSG:32610", seed: int = 0) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    return make_las(folder / name, grid_xyz(n, seed), crs=crs)


# ---------------------------------------------------------------------------- expand_inputs
def test_expand_file_list_glob_and_folder(tmp_path):
    a = touch_las(tmp_path, "b.las")
    b = touch_las(tmp_path, "a.LAZ")
    sub = touch_las(tmp_path / "sub", "c.laz")
    (tmp_path / "notes.txt").write_text("x")
    assert expand_inputs(a) == [a]
    assert expand_inputs(str(a)) == [a]
    assert expand_inputs([a, b]) == [a, b]  # a list keeps its order
    assert expand_inputs(tmp_path) == [b, a]  # a folder: sorted, not recursive, any case
    assert expand_inputs(str(tmp_path / "*")) == [b, a]  # non-LAS matches left out
    assert expand_inputs(str(tmp_path / "**" / "*.laz")) == [sub]  # case-sensitive glob
    assert expand_inputs(str(tmp_path / "**" / "*.la[sz]")) == [a, sub]
    assert expand_inputs(str(tmp_path / "?.las")) == [a]


def test_expand_removes_duplicates_first_kept(tmp_path):
    a = touch_las(tmp_path, "a.las")
    b = touch_las(tmp_path, "b.las")
    link = tmp_path / "link.las"
    os.symlink(a, link)
    assert expand_inputs([b, a, str(tmp_path / "*.las"), tmp_path / "." / "a.las"]) == [b, a]
    assert expand_inputs([link, a]) == [link]


@pytest.mark.parametrize(
    ("given", "message"),
    [
        ("*.laz", "no file matches the pattern"),
        ("*.txt", "matches 1 paths but no LAS/LAZ file"),
        ("empty", "the folder holds no LAS/LAZ files"),
        ("notes.txt", "not a LAS/LAZ file"),
        ("missing.las", "no such file"),
        ("a.lsa", "did you mean"),
    ],
)
def test_expand_errors_name_the_input(tmp_path, given, message):
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "readme.md").write_text("x")
    (tmp_path / "notes.txt").write_text("x")
    touch_las(tmp_path / "empty" / "deeper", "x.las")  # a sub-folder does not count
    if given == "a.lsa":
        touch_las(tmp_path, "a.las")
    target = tmp_path / given
    with pytest.raises(ReadError, match=message) as caught:
        expand_inputs([target])
    assert str(target) in str(caught.value)


def test_expand_nothing_given():
    with pytest.raises(ReadError, match="no input files"):
        expand_inputs([])


# ---------------------------------------------------------------------------- survey, CRS
def test_survey_reads_headers_and_pickles(tmp_path):
    path = touch_las(tmp_path, "a.laz", n=7)
    (info,) = survey([path])
    assert info.point_count == 7
    las = read_las(path, classes="all")
    assert info.bounds[:3] == pytest.approx(las.xyz.min(axis=0), abs=0.01)
    assert info.bounds[3:] == pytest.approx(las.xyz.max(axis=0), abs=0.01)
    assert info.crs.to_epsg() == 32610
    assert info.scales == (0.01, 0.01, 0.01)
    assert info.size == path.stat().st_size and info.mtime_ns == path.stat().st_mtime_ns
    assert pickle.loads(pickle.dumps(info)) == info
    with pytest.warns(TinWarning, match="replaces the file's CRS"):
        (other,) = survey([path], crs="EPSG:32611")
    assert other.crs.to_epsg() == 32611


def test_survey_checks_the_header_first(tmp_path):
    bad = tmp_path / "bad.las"
    bad.write_bytes(b"LASF" + b"\0" * 300)
    with pytest.raises(ReadError, match="bad.las: LAS version"):
        survey([bad])


def test_common_crs(tmp_path):
    files = [touch_las(tmp_path, f"{k}.laz") for k in "ab"]
    infos = survey(files)
    assert common_crs(infos).to_epsg() == 32610
    assert common_crs([]) is None


def test_mixed_crs_names_the_files_by_crs(tmp_path):
    files = [touch_las(tmp_path, "a.laz"), touch_las(tmp_path, "b.laz")]
    files.append(touch_las(tmp_path, "c.laz", crs="EPSG:32611"))
    with pytest.warns(TinWarning, match="no CRS"):
        files.append(touch_las(tmp_path, "d.laz", crs=None))
        infos = survey(files)
    with pytest.raises(ReadError) as caught:
        common_crs(infos)
    text = str(caught.value)
    assert "inputs do not share one CRS: EPSG:32610 (a.laz, b.laz) but EPSG:32611 (c.laz)" in text
    assert "no CRS (d.laz)" in text and "set crs to override" in text
    with pytest.warns(TinWarning, match="replaces the file's CRS"):
        overridden = survey(files, crs="EPSG:32610")
    assert common_crs(overridden).to_epsg() == 32610


# ---------------------------------------------------------------------------- iter_las_xyz
def streamed(path, **options):
    """What a streaming consumer keeps from iter_las_xyz (the documented rule)."""
    kept: list[np.ndarray] = []
    pending = True
    for xyz, tentative in iter_las_xyz(path, **options):
        assert xyz.dtype == np.float64 and xyz.shape[1] == 3
        if pending and not tentative:
            kept.clear()
            pending = False
        assert tentative == pending
        kept.append(xyz)
    return np.concatenate(kept)


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"classes": "all", "chunk_size": 7919},
        {"classes": [1, 2], "returns": "last", "chunk_size": 5000},
        {"returns": "first", "z_factor": 0.3048, "chunk_size": 3000},
        {"bbox": (636500, 849000, 637000, 849400), "z_range": (410, 450), "chunk_size": 20000},
        {"exclude_noise": False, "exclude_withheld": False, "chunk_size": 9999},
    ],
)
def test_chunks_equal_read_las_on_the_sample(sample_laz, options):
    ref = read_las(sample_laz, **options)
    stats = ReadStats(0)
    got = streamed(sample_laz, stats=stats, **options)
    assert got.tobytes() == ref.xyz.tobytes()
    assert stats == ref.stats


@pytest.mark.parametrize("point_format", [6, 7, 8])
def test_streaming_decodes_only_the_fields_it_reads(tmp_path, point_format):
    """LAZ 1.4 point formats compress each field apart; the stream decodes XY with the
    returns, Z, the classes and their flags only, and keeps exactly the points a full
    decode keeps, with every filter (every other field is random, so a missing layer
    would show)."""
    import laspy

    from tin.io.las import open_las

    n = 30_000
    rng = np.random.default_rng(point_format)
    returns = rng.integers(1, 4, n).astype(np.uint8)
    path = make_las(
        tmp_path / f"layers{point_format}.laz",
        grid_xyz(n, point_format),
        point_format=point_format,
        classification=rng.choice(np.array([1, 2, 2, 5, 7, 18], np.uint8), n),
        return_number=returns,
        number_of_returns=np.maximum(returns, rng.integers(1, 4, n)).astype(np.uint8),
        withheld=rng.random(n) < 0.1,
    )
    las = laspy.read(str(path))
    las.intensity = rng.integers(0, 65535, n)
    las.gps_time = rng.random(n) * 1e6
    las.point_source_id = rng.integers(0, 65535, n)
    las.user_data = rng.integers(0, 255, n)
    las.write(str(path))
    with open_las(path, xyz_only=True) as reader:  # the selection is really in use
        assert len(np.unique(reader.read_points(1000).intensity)) == 1  # not decoded
    every = {"classes": "all", "exclude_noise": False, "exclude_withheld": False}
    last = {"classes": [1, 2], "returns": "last", "chunk_size": 4096}
    for options in [{}, every, last, {"returns": "first", "chunk_size": 7000}]:
        ref = read_las(path, **options)
        stats = ReadStats(0)
        assert streamed(path, stats=stats, **options).tobytes() == ref.xyz.tobytes()
        assert stats == ref.stats


def synthetic(tmp_path, name, classes, seed=1):
    n = len(classes)
    rng = np.random.default_rng(seed)
    returns = rng.integers(1, 3, n).astype(np.uint8)
    return make_las(
        tmp_path / name,
        grid_xyz(n, seed),
        point_format=6,
        classification=np.asarray(classes, np.uint8),
        return_number=returns,
        number_of_returns=np.maximum(returns, rng.integers(1, 3, n)).astype(np.uint8),
        withheld=rng.random(n) < 0.05,
        crs="EPSG:32610",
    )


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_ground_appearing_late_drops_the_tentative_chunks(tmp_path, suffix):
    classes = np.r_[np.ones(950, int), np.full(50, 2), np.tile([1, 2, 7], 100)]
    path = synthetic(tmp_path, "late" + suffix, classes)
    for chunk_size in (1, 64, 950, 951, 10_000):
        ref = read_las(path, chunk_size=chunk_size)
        stats = ReadStats(0)
        pairs = list(iter_las_xyz(path, chunk_size=chunk_size, stats=stats))
        assert pairs[0][1] is (chunk_size <= 950)
        got = streamed(path, chunk_size=chunk_size)
        assert got.tobytes() == ref.xyz.tobytes()
        assert stats == ref.stats and "classes: ground" in stats.notes[0]


def test_file_without_ground_keeps_every_tentative_chunk(tmp_path):
    path = synthetic(tmp_path, "trees.laz", np.tile([1, 3, 5, 18], 250))
    with pytest.warns(TinWarning, match="no ground"):
        ref = read_las(path, chunk_size=100)
    stats = ReadStats(0)
    with pytest.warns(TinWarning, match="no ground"):
        pairs = list(iter_las_xyz(path, chunk_size=100, stats=stats))
    assert all(tentative for _, tentative in pairs)
    assert np.concatenate([xyz for xyz, _ in pairs]).tobytes() == ref.xyz.tobytes()
    assert stats == ref.stats and "classes: all" in stats.notes[0]


def test_options_are_checked_at_the_call(sample_laz):
    with pytest.raises(ValueError, match="returns"):
        iter_las_xyz(sample_laz, returns="second")
    with pytest.raises(ValueError, match="chunk_size"):
        iter_las_xyz(sample_laz, chunk_size=0)


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_truncated_file_raises_while_iterating(tmp_path, suffix):
    path = synthetic(tmp_path, "full" + suffix, np.full(5000, 2))
    cut = tmp_path / ("cut" + suffix)
    cut.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])
    chunks = iter_las_xyz(cut, chunk_size=500)
    with pytest.raises(ReadError, match=rf"cut\{suffix}: (truncated|corrupt or truncated)"):
        list(chunks)

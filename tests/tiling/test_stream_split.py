"""The streaming pass with large files cut into point ranges across workers: the store,
the summary (points, filters' statistics per file, ground choice, warnings, distinct XY)
and a tiled DEM are those of the pass with one task per file, bit for bit."""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import laspy
import numpy as np
import pyproj
import pytest
import rasterio
from _lidar import X0, Y0, surface

from tin.io.sources import survey
from tin.surface.bands import RasterSpec
from tin.tiling import stream
from tin.tiling.certify import convex_hull
from tin.tiling.run import RasterTarget, TiledRun, run_tiled
from tin.tiling.store import PointStore
from tin.tiling.stream import stream_to_store

CRS = pyproj.CRS.from_epsg(32610)
SIDE = 60.0  # m, each file's square


def lidar(path: Path, n: int, seed: int, i: int, *, ground_from: int = 0, ground=True) -> Path:
    """``n`` points over the ``i``-th square of a row, scan-ordered in strips (each range
    of the file a strip), with XY duplicates between the file's first and last strips,
    noise (class 7), withheld points and one to three returns; no ground before point
    ``ground_from`` (none at all without ``ground``)."""
    rng = np.random.default_rng(seed)
    x = np.round(X0 + SIDE * (i + rng.random(n)), 2)
    y = np.round(Y0 + SIDE * rng.random(n), 2)
    order = np.lexsort((x, np.floor((y - Y0) / 5.0)))
    x, y = x[order], y[order]
    twins = rng.choice(n // 4, 300, replace=False)  # the last strip repeats some XY
    x[n - 300 :], y[n - 300 :] = x[twins], y[twins]
    cls = np.where(rng.random(n) < 0.7, 2, 1).astype(np.uint8) if ground else np.ones(n, np.uint8)
    cls[:ground_from][cls[:ground_from] == 2] = 1
    z = np.round(surface(x, y) + np.where(cls == 1, 4.0, 0.0) + rng.random(n) * 0.1, 2)
    cls[rng.random(n) < 0.005] = 7
    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = np.full(3, 0.01)
    header.offsets = np.array([X0, Y0, 0.0])
    header.add_crs(CRS)
    las = laspy.LasData(header)
    las.x, las.y, las.z = x, y, z
    las.classification = cls
    returns = rng.integers(1, 4, n).astype(np.uint8)
    las.number_of_returns = returns
    las.return_number = np.minimum(rng.integers(1, 4, n), returns).astype(np.uint8)
    las.withheld = rng.random(n) < 0.005
    las.write(str(path))
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp("split")
    return [
        lidar(folder / "a.laz", 123_456, 1, 0, ground_from=60_000),  # range 0: no ground
        lidar(folder / "b.laz", 110_000, 2, 1),
        lidar(folder / "c.las", 45_000, 3, 2, ground=False),  # LAS, no ground at all
    ]


def hull(xy: np.ndarray) -> set[tuple[float, float]]:
    return {tuple(p) for p in xy[convex_hull(xy[:, 0], xy[:, 1])].tolist()}


def spy_ranges(monkeypatch) -> list[list[tuple[int, int]]]:
    """Record what :func:`point_ranges` gives the stream (the plan is made here)."""
    cuts: list[list[tuple[int, int]]] = []
    real = stream.point_ranges

    def recorded(*args, **kwargs):
        cuts.append(real(*args, **kwargs))
        return cuts[-1]

    monkeypatch.setattr(stream, "point_ranges", recorded)
    return cuts


def streamed(files, root: Path, options: dict, **kw):
    store = PointStore(root, X0 - 1.5, Y0 + 0.5, 7.5)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = stream_to_store(survey(files), store, reader_options=options, **kw)
    return store, summary, [(str(w.message), w.category) for w in caught]


OPTIONS = [
    {"chunk_size": 10_000},
    {"chunk_size": 10_000, "classes": [1, 2], "returns": "last", "z_range": (100.0, 130.0)},
    {"chunk_size": 7_000, "classes": "all", "exclude_noise": False},
]


@pytest.mark.parametrize("options", OPTIONS)
def test_ranges_stream_what_files_do(tmp_path, files, options, monkeypatch):
    cuts = spy_ranges(monkeypatch)
    one, want, warned = streamed(files, tmp_path / "one", options)
    assert cuts == []  # one worker: one task a file
    split, got, warned_split = streamed(
        files, tmp_path / "split", options, workers=2, range_points=30_000
    )
    step = options["chunk_size"]
    assert [[a for a, _ in c] for c in cuts[:2]] == [[0, 50_000, 100_000]] * 2  # LAZ chunks
    assert len(cuts[2]) == 2 and cuts[2][1][0] % step == 0  # LAS: on the reader's grid
    assert len(got.tasks) == 8 and [t.part for t in got.tasks] == list(range(8))
    assert all(t.pid > 0 and t.ended >= t.began for t in got.tasks)
    assert [(t.file, t.start, t.stop) for t in got.tasks] == [
        (k, a, b) for k, c in enumerate(cuts) for a, b in c
    ]
    # the summary, per file
    assert got.points == want.points > 0
    assert [s.points_in_file for s in got.stats] == [123_456, 110_000, 45_000]
    for mine, theirs in zip(got.stats, want.stats, strict=True):
        assert list(mine.removed.items()) == list(theirs.removed.items())  # counts, order
        assert (mine.notes, mine.ground_class) == (theirs.notes, theirs.ground_class)
    assert got.no_ground == want.no_ground
    assert warned_split == warned
    assert (got.data_box, got.z_min, got.z_max) == (want.data_box, want.z_min, want.z_max)
    assert hull(got.hull_candidates) == hull(want.hull_candidates)
    # the store: every bin's points in the same order (part, then append order), the
    # same distinct XY (max_edge="auto"), counted by the parts' writers or read again
    assert list(split.bins()) == list(one.bins())
    for a, b in zip(split.each_bin(), one.each_bin(), strict=True):
        assert a.tobytes() == b.tobytes()
    assert split.distinct_xy() == one.distinct_xy() == one.distinct_xy(lambda xyz: xyz[:, 0] > 0)
    assert split.boxes() == one.boxes()
    split.cleanup()
    one.cleanup()


def test_a_corrupt_range_skips_its_whole_file(tmp_path, files):
    bad = tmp_path / "c.las"
    raw = bytearray(files[2].read_bytes())
    offset = struct.unpack_from("<I", raw, 96)[0]
    struct.pack_into("<i", raw, offset + 41_234 * 30, 2**31 - 1)  # in the last range
    bad.write_bytes(bytes(raw))
    inputs = [*files[:2], bad]
    options = {"chunk_size": 10_000}
    one, want, _ = streamed(inputs, tmp_path / "one", options, on_error="skip")
    split, got, _ = streamed(
        inputs, tmp_path / "split", options, workers=2, range_points=20_000, on_error="skip"
    )
    assert len(got.tasks) > len(want.tasks) == 3
    assert got.failed == want.failed and "point 41,234" in want.failed[0][1]
    assert got.points == want.points
    parts = {p.name for p in split.root.glob("part_*")}
    assert parts and not parts & {split.part_dir(t.part).name for t in got.tasks if t.file == 2}
    for a, b in zip(split.each_bin(), one.each_bin(), strict=True):
        assert a.tobytes() == b.tobytes()
    split.cleanup()
    one.cleanup()


def dem(files, tmp_path: Path, name: str, workers: int) -> tuple[np.ndarray, object]:
    target = RasterTarget(tmp_path / f"{name}.tif", RasterSpec(), dtype="float64")
    settings = TiledRun(
        files, 1.0, tile_size=20.0, max_edge="auto", workers=workers, executor="serial",
        reader_options={"chunk_size": 10_000}, work_dir=tmp_path / f"{name}-work",
    )  # fmt: skip
    result = run_tiled(settings, [target])
    with rasterio.open(target.path) as src:
        return src.read(1), result


def test_a_split_run_writes_the_dem_of_an_unsplit_one(tmp_path, files, monkeypatch):
    cuts = spy_ranges(monkeypatch)
    whole, done = dem(files, tmp_path, "whole", workers=1)
    assert cuts == []
    monkeypatch.setattr(stream, "_MIN_RANGE", 20_000)  # cut these small files too
    split, split_done = dem(files, tmp_path, "split", workers=2)
    assert [len(c) for c in cuts] == [3, 3, 3]
    assert split.tobytes() == whole.tobytes()
    assert np.isfinite(whole).mean() > 0.5
    assert (split_done.points, split_done.no_ground) == (done.points, done.no_ground)
    assert done.no_ground == [files[2]]

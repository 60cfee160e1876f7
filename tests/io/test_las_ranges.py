"""Reading a LAS/LAZ file by point ranges (``point_ranges``, ``iter_las_xyz(points=...)``):
the ranges start at LAZ chunks, cover the file, and read back the whole file's points,
statistics and errors, bit for bit."""

from __future__ import annotations

import io as bytes_io
import struct
import warnings
from pathlib import Path

import laspy
import lazrs
import numpy as np
import pyproj
import pytest

from tin.errors import ReadError
from tin.io.las import iter_las_xyz, point_ranges, read_las
from tin.io.points import ReadStats

NO_GROUND = "a.laz: no ground (class 2) points in the file, so all classes are used"


def lidar(path: Path, n: int, seed: int = 0, *, ground_from: int = 0) -> Path:
    """Point format 6, classes 1/2 (no ground before ``ground_from``), 1 % noise (7),
    1 % withheld, one to three returns: every reader filter has points to remove."""
    rng = np.random.default_rng(seed)
    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = np.full(3, 0.01)
    header.offsets = np.zeros(3)
    header.add_crs(pyproj.CRS.from_epsg(32610))
    las = laspy.LasData(header)
    las.x = np.round(rng.random(n) * 200, 2)
    las.y = np.round(rng.random(n) * 200, 2)
    las.z = np.round(rng.random(n) * 30, 2)
    cls = np.where(rng.random(n) < 0.6, 2, 1).astype(np.uint8)
    cls[:ground_from][cls[:ground_from] == 2] = 1
    cls[rng.random(n) < 0.01] = 7
    las.classification = cls
    returns = rng.integers(1, 4, n).astype(np.uint8)
    las.number_of_returns = returns
    las.return_number = np.minimum(rng.integers(1, 4, n), returns).astype(np.uint8)
    las.withheld = rng.random(n) < 0.01
    las.write(str(path))
    return path


def variable_chunks(path: Path, source: Path, chunks: list[int]) -> Path:
    """``source`` (LAS) re-written as LAZ with variable-size chunks of ``chunks`` points."""
    data = source.read_bytes()
    header = laspy.LasHeader.read_from(bytes_io.BytesIO(data))
    size = header.point_format.size
    raw = data[header.offset_to_point_data :][: header.point_count * size]
    vlr = lazrs.LazVlr.new_for_compression(header.point_format.id, 0, True)
    header.vlrs.append(laspy.vlrs.known.LasZipVlr(vlr.record_data()))
    header.are_points_compressed = True
    with open(path, "wb") as out:
        header.write_to(out)
        compressor = lazrs.LasZipCompressor(out, vlr)
        at = 0
        for k, count in enumerate(chunks):
            if k:
                compressor.finish_current_chunk()
            compressor.compress_many(np.frombuffer(raw[at * size : (at + count) * size], np.uint8))
            at += count
        compressor.done()
    return path


@pytest.fixture(scope="module")
def laz(tmp_path_factory) -> Path:
    return lidar(tmp_path_factory.mktemp("ranges") / "a.laz", 123_456, ground_from=70_000)


def test_laz_ranges_start_at_its_chunks(laz):
    n = 123_456
    assert point_ranges(laz, 1) == [(0, n)]
    assert point_ranges(laz, 3, align=10_000) == [(0, 50_000), (50_000, 100_000), (100_000, n)]
    assert point_ranges(laz, 2, align=10_000) == [(0, 50_000), (50_000, n)]
    assert point_ranges(laz, 9, align=10_000) == [(0, 50_000), (50_000, 100_000), (100_000, n)]
    # starts on the reader's chunk grid are preferred: 100 000 is one, 50 000 is not
    assert point_ranges(laz, 3, align=100_000) == [(0, 100_000), (100_000, n)]
    # none is (the default 500 000): any chunk start
    assert point_ranges(laz, 3) == [(0, 50_000), (50_000, 100_000), (100_000, n)]
    with pytest.raises(ValueError, match="parts"):
        point_ranges(laz, 0)


def test_las_ranges_are_on_the_reader_grid(tmp_path):
    las = lidar(tmp_path / "a.las", 3_000)
    assert point_ranges(las, 4, align=1_000) == [(0, 1_000), (1_000, 2_000), (2_000, 3_000)]
    assert point_ranges(las, 2, align=700) == [(0, 1_400), (1_400, 3_000)]
    assert point_ranges(las, 2) == [(0, 3_000)]  # fewer points than one 500 000 step


def test_files_that_cannot_be_cut_are_one_range(tmp_path, laz):
    las = lidar(tmp_path / "a.las", 3_000)
    copc_like = variable_chunks(tmp_path / "v.laz", las, [700, 500, 1_000, 800])
    assert laspy.read(copc_like).points.array.tobytes() == laspy.read(las).points.array.tobytes()
    assert point_ranges(copc_like, 3, align=100) == [(0, 3_000)]  # lazrs 0.8 mis-seeks
    cut = tmp_path / "cut.laz"  # the chunk table (at the end) is gone
    cut.write_bytes(laz.read_bytes()[: laz.stat().st_size // 2])
    assert point_ranges(cut, 3, align=10_000) == [(0, 123_456)]
    small = lidar(tmp_path / "small.laz", 40_000)  # one LAZ chunk
    assert point_ranges(small, 4, align=10_000) == [(0, 40_000)]


OPTIONS = [
    {},
    {"classes": [1, 2], "returns": "last", "z_range": (2.0, 25.0)},
    {"classes": "all", "exclude_noise": False, "bbox": (10.0, 10.0, 150.0, 190.0)},
]


@pytest.mark.parametrize("options", OPTIONS)
def test_ranges_read_back_the_whole_file(laz, options):
    whole = ReadStats(0)
    chunks = list(iter_las_xyz(laz, stats=whole, chunk_size=7_000, **options))
    xyz = np.concatenate([c for c, tentative in chunks if not tentative])  # a has ground
    cloud = read_las(laz, chunk_size=7_000, **options)
    if options == {}:  # ground from point 70 000 on: the ranges before are tentative
        assert chunks[0][1] and not chunks[-1][1]
    assert xyz.tobytes() == cloud.xyz.tobytes()  # the reference: the in-memory reader
    parts, removed, seen = [], {}, []
    for start, stop in point_ranges(laz, 3, align=7_000):
        stats = ReadStats(0)
        progress = []
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            got = list(
                iter_las_xyz(laz, stats=stats, chunk_size=7_000, points=(start, stop),
                             progress=lambda d, t, seen=progress: seen.append((d, t)),
                             **options)
            )  # fmt: skip
        ground = any(not t for _, t in got)  # under "auto": ground in the range
        assert [NO_GROUND in str(w.message) for w in caught] == (
            [] if ground or options else [True]
        )
        assert progress[0] == (0, stop - start) and progress[-1] == (stop - start,) * 2
        assert stats.points_in_file == stop - start
        assert stats.points_kept == sum(len(c) for c, t in got if not ground or not t)
        parts += [c for c, t in got if not t]  # the file has ground: tentative goes
        seen.append(ground)
        for reason, count in stats.removed.items():
            removed[reason] = removed.get(reason, 0) + count
    if options == {}:
        assert seen == [False, True, True]  # range 0 (up to 50 000) has no ground
    else:
        assert removed == whole.removed and list(removed) == list(whole.removed)
    assert np.concatenate(parts).tobytes() == xyz.tobytes()


def test_a_range_reads_the_file_chunk_grid_and_errors(tmp_path):
    las = lidar(tmp_path / "a.las", 3_000)
    sizes = [len(c) for c, _ in iter_las_xyz(las, chunk_size=700, classes="all",
                                             exclude_noise=False, exclude_withheld=False,
                                             points=(1_000, 2_500))]  # fmt: skip
    assert sizes == [400, 700, 400]  # cut at 1 000, then the file's grid of 700
    raw = bytearray(las.read_bytes())
    offset = struct.unpack_from("<I", raw, 96)[0]
    struct.pack_into("<i", raw, offset + 2_345 * 30, 2**31 - 1)  # point 2 345's X
    las.write_bytes(bytes(raw))
    with pytest.raises(ReadError, match="point 2,345 lies outside") as whole:
        list(iter_las_xyz(las))
    with pytest.raises(ReadError) as ranged:
        list(iter_las_xyz(las, points=(2_000, 3_000)))
    assert str(ranged.value) == str(whole.value)
    assert len(list(iter_las_xyz(las, points=(0, 2_000)))) == 1  # the range before is fine
    with pytest.raises(ValueError, match="within the file's 3,000 points"):
        list(iter_las_xyz(las, points=(2_000, 3_001)))

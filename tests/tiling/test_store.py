"""The on-disk point store of tiled runs and the streaming pass that fills it."""

import json
import pickle
import shutil
import struct
import warnings

import laspy
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_io_las import make_las

from tin.errors import ReadError, TinWarning
from tin.io.las import read_las
from tin.io.sources import survey
from tin.tiling import stream
from tin.tiling._hull import _not_strictly_inside, hull_corners
from tin.tiling.store import POINT_BYTES, PointStore
from tin.tiling.stream import stream_to_store


def brute_box(xyz, left, bottom, right, top):
    x, y = xyz[:, 0], xyz[:, 1]
    return xyz[(x >= left) & (x <= right) & (y >= bottom) & (y <= top)]


def at_xy(xyz, x, y):
    return xyz[(xyz[:, 0] == x) & (xyz[:, 1] == y)]


def sorted_rows(xyz):
    return xyz[np.lexsort(xyz.T[::-1])]


# ---------------------------------------------------------------------------- PointStore
def test_bin_of_counts_rows_up_and_floors_negatives(tmp_path):
    store = PointStore(tmp_path / "s", 10.0, -5.0, 2.5)
    col, row = store.bin_of([10.0, 12.49, 12.5, 9.99, -100.0], [-5.0, -2.5, 0.0, -5.01, 1e300])
    assert col.tolist() == [0, 0, 1, -1, -44]
    assert row.tolist() == [0, 1, 2, -1, 2**62]
    assert col.dtype == np.int64
    with pytest.raises(ValueError):
        PointStore(tmp_path, 0, 0, 0.0)


# Coordinates on a quarter-unit lattice, so that many points fall on bin edges (bins of 1
# or 2.5 units) and on the box's edges (boxes on the same lattice).
lattice = st.integers(-40, 40).map(lambda k: k / 4)


@settings(max_examples=60, deadline=None)
@given(
    points=st.lists(st.tuples(lattice, lattice, st.integers(0, 9)), min_size=0, max_size=80),
    box=st.tuples(lattice, lattice, lattice, lattice),
    bin_size=st.sampled_from([1.0, 2.5, 7.0]),
    origin=st.tuples(st.sampled_from([0.0, -3.25, 1.5]), st.sampled_from([0.0, 2.75, -7.0])),
    split=st.integers(0, 80),
)
def test_read_box_equals_a_brute_force_filter(
    tmp_path_factory, points, box, bin_size, origin, split
):
    root = tmp_path_factory.mktemp("store") / "s"
    xyz = np.array(points, dtype=np.float64).reshape(-1, 3)
    store = PointStore(root, origin[0], origin[1], bin_size)
    with store.writer(0, buffer_bytes=10 * POINT_BYTES) as writer:  # many small flushes
        writer.append(xyz[:split])
        writer.append(xyz[split:])
    store.finalize()
    left, right = sorted(box[::2])
    bottom, top = sorted(box[1::2])
    got = store.read_box(left, bottom, right, top)
    want = brute_box(xyz, left, bottom, right, top)
    assert got.dtype == np.float64 and got.shape[1] == 3
    assert sorted_rows(got).tobytes() == sorted_rows(want).tobytes()
    for x, y, _ in points:  # XY duplicates (one bin) come back in append order
        assert at_xy(got, x, y).tobytes() == at_xy(want, x, y).tobytes()
    assert sum(n for *_, n in store.bins()) == len(xyz)
    store.cleanup()
    assert not root.exists()


def test_parts_read_in_part_order_and_index_totals(tmp_path):
    store = PointStore(tmp_path / "s", 0.0, 0.0, 10.0)
    with store.writer(1) as w:
        w.append(np.array([[1.0, 1.0, 10.0], [15.0, 1.0, 11.0]]))
    with store.writer(0) as w:
        w.append(np.array([[1.0, 1.0, 0.0], [-1.0, -1.0, 1.0]]))
        w.append(np.array([[1.0, 1.0, 2.0]]))
    store.finalize()
    assert store.read_box(0, 0, 5, 5)[:, 2].tolist() == [0.0, 2.0, 10.0]
    assert store.count(0, 0) == 3 and store.count(1, 0) == 1 and store.count(-1, -1) == 1
    assert store.count(7, 7) == 0
    assert list(store.bins()) == [(-1, -1, 1), (0, 0, 3), (1, 0, 1)]
    index = json.loads((store.root / "index.json").read_text())
    assert index["points"] == 5 and index["bytes"] == 5 * POINT_BYTES
    assert index["parts"] == 2 and index["bins"] == 3
    assert store.boxes()[(0, 0)] == (1.0, 1.0, 1.0, 1.0)
    assert store.nbytes() >= 5 * POINT_BYTES
    clone = pickle.loads(pickle.dumps(store))
    assert clone.read_box(-1e300, -1e300, 1e300, 1e300).shape == (5, 3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_parts_count_their_distinct_xy(tmp_path, seed):
    """Writers that count their part's distinct XY give the store's count without
    reading it again; XY repeated within a part (across flushes) and across parts (in
    the bins they share) count once: checked against numpy over every point."""
    rng = np.random.default_rng(seed)
    xyz = np.column_stack([rng.integers(0, 40, 3000) * 0.25, rng.integers(0, 30, 3000) * 0.5,
                           rng.random(3000)])  # fmt: skip
    counted = PointStore(tmp_path / "counted", 0.0, 0.0, 1.5)
    plain = PointStore(tmp_path / "plain", 0.0, 0.0, 1.5)
    cuts = np.sort(rng.integers(0, 3000, 2))
    for store, distinct in ((counted, True), (plain, False)):
        for part, rows in enumerate(np.split(xyz, cuts)):
            with store.writer(part, buffer_bytes=100 * POINT_BYTES, distinct=distinct) as w:
                for chunk in np.array_split(rows, 7):
                    w.append(chunk)
        store.finalize()
    want = len(np.unique(xyz[:, :2], axis=0))
    assert json.loads((counted.root / "index.json").read_text())["distinct"] == want
    assert json.loads((plain.root / "index.json").read_text())["distinct"] is None
    assert counted.distinct_xy() == plain.distinct_xy() == want
    assert counted.distinct_xy(lambda p: p[:, 2] < 2.0) == want  # keep reads the bins


def test_bin_boxes_hold_every_point_of_every_part(tmp_path):
    """Each bin's box is the bounding box of its points over all parts, tentative ones
    kept or discarded included (a larger box is still a box holding every point)."""
    store = PointStore(tmp_path / "s", 0.0, 0.0, 10.0)
    rng = np.random.default_rng(3)
    xyz = rng.uniform(-15, 25, (400, 3))
    with store.writer(0) as w:
        w.append(xyz[:150])
        w.append(np.array([[9.5, 9.5, 0.0]]), tentative=True)
        w.discard_tentative()
        w.append(xyz[150:250])
    with store.writer(1) as w:
        w.append(xyz[250:])
    store.finalize()
    boxes = store.boxes()
    assert set(boxes) == {(c, r) for c, r, _ in store.bins()}
    for (c, r), (left, bottom, right, top) in boxes.items():
        pts = store.read_region((np.inf, np.inf, -np.inf, -np.inf), [(c, r)])
        assert pts.shape[0] == store.count(c, r)
        expect = [pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max()]
        if (c, r) == (0, 0):  # the discarded tentative point widens its box only
            expect = [min(expect[0], 9.5), min(expect[1], 9.5), max(expect[2], 9.5),
                      max(expect[3], 9.5)]  # fmt: skip
        assert [left, bottom, right, top] == expect


def test_bins_without_a_record_have_no_box(tmp_path):
    """A part written before (without a box record), or by a writer that failed, gives
    its bins no box: certification then uses their squares."""
    store = PointStore(tmp_path / "s", 0.0, 0.0, 10.0)
    with store.writer(0) as w:
        w.append(np.array([[1.0, 1.0, 0.0], [21.0, 1.0, 0.0]]))
    (store.part_dir(0) / "boxes.npy").unlink()
    with store.writer(0) as w:  # the part's earlier points have no box: none is recorded
        w.append(np.array([[2.0, 2.0, 0.0]]))
    with pytest.raises(RuntimeError), store.writer(1) as w:
        w.append(np.array([[31.0, 1.0, 0.0]]))
        w.flush()
        raise RuntimeError("a read error")
    with store.writer(2) as w:
        w.append(np.array([[3.0, 3.0, 0.0], [4.0, 5.0, 0.0]]))
    store.finalize()
    assert store.boxes() == {}  # bin (0, 0) is in part 0 too; (2, 0) and (3, 0) unknown
    shutil.rmtree(store.part_dir(0))
    shutil.rmtree(store.part_dir(1))
    store.finalize()
    assert store.boxes() == {(0, 0): (3.0, 3.0, 4.0, 5.0)}


def test_tentative_points_are_discarded_or_committed(tmp_path):
    store = PointStore(tmp_path / "s", 0.0, 0.0, 1.0)
    with store.writer(0, buffer_bytes=POINT_BYTES) as w:  # the tentative points hit the disk
        w.append(np.array([[0.2, 0.9, 1.0], [3.5, 0.5, 1.0]]), tentative=True)
        w.discard_tentative()
        w.append(np.array([[0.5, 0.5, 2.0]]))
        assert w.points == 1
    with store.writer(1, buffer_bytes=POINT_BYTES) as w:  # never confirmed: kept at close
        w.append(np.array([[0.5, 0.4, 3.0]]), tentative=True)
    store.finalize()
    assert store.read_box(0, 0, 4, 1)[:, 2].tolist() == [2.0, 3.0]
    assert store.boxes() == {(0, 0): (0.5, 0.4, 0.5, 0.5)}  # the discarded points left out


def test_unclosed_writer_and_unfinalized_store_are_refused(tmp_path):
    store = PointStore(tmp_path / "s", 0.0, 0.0, 1.0)
    with pytest.raises(RuntimeError, match="not finalized"):
        store.count(0, 0)
    w = store.writer(0)
    w.append(np.zeros((1, 3)), tentative=True)
    w.flush()
    with pytest.raises(RuntimeError, match="not closed"):
        store.finalize()
    store.cleanup()
    store.cleanup()  # idempotent
    assert not store.root.exists()


@settings(max_examples=60, deadline=None)
@given(
    points=st.lists(st.tuples(lattice, lattice), min_size=1, max_size=60),
    line=st.booleans(),
)
def test_hull_corners_equal_the_full_hull(points, line):
    from tin.tiling.certify import convex_hull

    xy = np.array(points, dtype=np.float64)
    if line:  # a degenerate hull: every point on one line
        xy[:, 1] = 2 * xy[:, 0] - 1
    got = hull_corners(xy)
    full = convex_hull(xy[:, 0], xy[:, 1])
    if len(full) >= 3:
        assert {tuple(p) for p in got.tolist()} == {tuple(p) for p in xy[full].tolist()}
    else:
        lo, hi = xy[np.lexsort((xy[:, 1], xy[:, 0]))][[0, -1]]
        assert {tuple(p) for p in got.tolist()} == {tuple(lo), tuple(hi)}


def test_hull_prefilter_drops_the_interior_of_a_rectangle():
    # the corners of an axis-aligned grid are extreme in two directions each: the
    # octagon has zero-length edges, which must not make every point look outside
    gx, gy = np.meshgrid(np.arange(50.0), np.arange(30.0))
    x, y = gx.ravel(), gy.ravel()
    octagon = np.array([np.argmax(x), np.argmax(x + y), np.argmax(y), np.argmax(y - x)])
    octagon = np.r_[octagon, np.argmin(x), np.argmin(x + y), np.argmin(y), np.argmax(x - y)]
    left = _not_strictly_inside(x, y, octagon)
    assert left.sum() == 2 * (50 + 30) - 4  # the boundary only
    assert len(hull_corners(np.column_stack([x, y]))) == 4


# ---------------------------------------------------------------------------- the stream
def lidar(path, n, seed, *, ground_from=0, crs="EPSG:32610"):
    """A small file on a 0.5 m lattice (XY duplicates across files), ground after a while."""
    rng = np.random.default_rng(seed)
    xyz = np.column_stack(
        [rng.integers(0, 80, n) * 0.5 - 20, rng.integers(0, 80, n) * 0.5 - 20, rng.random(n) * 9]
    )
    xyz = np.round(xyz, 2)
    classes = np.where(rng.random(n) < 0.5, 2, 1).astype(np.uint8)
    classes[:ground_from] = 1
    return make_las(path, xyz, point_format=6, classification=classes, crs=crs)


@pytest.fixture
def three_files(tmp_path):
    return [
        lidar(tmp_path / "a.laz", 3000, 1, ground_from=2500),
        lidar(tmp_path / "b.laz", 2000, 2),
        lidar(tmp_path / "c.las", 1000, 3, ground_from=1000),  # no ground at all
    ]


@pytest.mark.parametrize("workers", [1, 2])
def test_stream_equals_read_las_file_by_file(tmp_path, three_files, workers):
    infos = survey(three_files)
    store = PointStore(tmp_path / "store", -3.0, 1.0, 7.5)
    done = []
    with warnings.catch_warnings():
        warnings.simplefilter("error", TinWarning)  # c.las has no ground: left out, silently
        summary = stream_to_store(
            infos,
            store,
            reader_options={"chunk_size": 700},
            workers=workers,
            progress=lambda d, t: done.append((d, t)),
        )
    # classes="auto" is decided for all the files: a and b have ground, so ground everywhere
    clouds = [read_las(p, chunk_size=700) for p in three_files[:2]]
    every = np.concatenate([c.xyz for c in clouds])
    assert summary.points == len(every)
    assert [s.removed for s in summary.stats[:2]] == [c.stats.removed for c in clouds]
    assert summary.no_ground == [three_files[2]]
    assert summary.stats[2].removed["not ground (class 2)"] == 1000
    assert summary.data_box == (*every[:, :2].min(axis=0), *every[:, :2].max(axis=0))
    assert (summary.z_min, summary.z_max) == (every[:, 2].min(), every[:, 2].max())
    assert summary.crs.to_epsg() == 32610
    assert summary.bytes_spilled >= summary.points * POINT_BYTES
    assert done[-1] == (6000, 6000)
    # the hull candidates hold every corner of the kept points' hull
    from tin.tiling.certify import convex_hull

    corners = every[convex_hull(every[:, 0], every[:, 1])][:, :2]
    candidates = {tuple(p) for p in summary.hull_candidates.tolist()}
    assert {tuple(p) for p in corners.tolist()} <= candidates
    # a box comes back as the points of the files, file by file (duplicates in file order)
    box = (-5.0, -5.0, 5.0, 5.0)
    got = store.read_box(*box)
    want = brute_box(every, *box)
    assert sorted_rows(got).tobytes() == sorted_rows(want).tobytes()
    for x, y in {(x, y) for x, y, _ in want.tolist()}:
        assert at_xy(got, x, y).tobytes() == at_xy(want, x, y).tobytes()
    store.cleanup()


def test_auto_classes_keep_every_class_when_no_file_has_ground(tmp_path, three_files):
    store = PointStore(tmp_path / "store", -3.0, 1.0, 7.5)
    with pytest.warns(TinWarning, match="c.las: no ground"):
        summary = stream_to_store(survey(three_files[2:]), store, reader_options={})
    assert summary.points == 1000 and summary.no_ground == []
    store.cleanup()


def test_a_failing_file_leaves_no_store(tmp_path, three_files, monkeypatch):
    infos = survey(three_files)
    store = PointStore(tmp_path / "store", 0.0, 0.0, 5.0)
    real = stream.iter_las_xyz

    def failing(path, **options):
        for k, chunk in enumerate(real(path, **options)):
            if path.name == "b.laz" and k == 2:
                raise ReadError(path, "corrupt point data (simulated)")
            yield chunk

    monkeypatch.setattr(stream, "iter_las_xyz", failing)
    with pytest.raises(ReadError, match="b.laz: corrupt"), warnings.catch_warnings():
        warnings.simplefilter("ignore", TinWarning)
        stream_to_store(infos, store, reader_options={"chunk_size": 300})
    assert not store.root.exists()


def test_a_corrupt_file_in_a_pool_leaves_no_store(tmp_path, three_files):
    bad = tmp_path / "bad.las"
    data = bytearray(three_files[2].read_bytes())
    header = laspy.read(three_files[2]).header
    last = header.offset_to_point_data + (header.point_count - 1) * 30  # format 6: 30 bytes
    data[last : last + 4] = struct.pack("<i", 2**30)  # an X far outside the header bounds
    bad.write_bytes(bytes(data))
    infos = survey([*three_files[:2], bad])
    store = PointStore(tmp_path / "store", 0.0, 0.0, 5.0)
    with pytest.raises(ReadError, match="bad.las: corrupt"), warnings.catch_warnings():
        warnings.simplefilter("ignore", TinWarning)
        stream_to_store(infos, store, reader_options={}, workers=2)
    assert not store.root.exists()


def test_stream_checks_its_arguments(tmp_path, three_files):
    infos = survey(three_files[:1])
    store = PointStore(tmp_path / "store", 0.0, 0.0, 5.0)
    with pytest.raises(TypeError, match="crs"):
        stream_to_store(infos, store, reader_options={"crs": "EPSG:4326"})
    with pytest.raises(ValueError, match="returns"):
        stream_to_store(infos, store, reader_options={"returns": "middle"})
    (store.root / "junk").mkdir(parents=True)
    with pytest.raises(FileExistsError):
        stream_to_store(infos, store, reader_options={})
    assert (store.root / "junk").exists()  # not ours to remove

"""LAS/LAZ reading (filters per chunk, CRS, units), writing and failure behaviour."""

from pathlib import Path

import laspy
import numpy as np
import pyproj
import pytest

from tin import io


def version_for(point_format: int) -> str:
    return "1.2" if point_format <= 3 else ("1.3" if point_format <= 5 else "1.4")


def make_las(
    path,
    xyz,
    *,
    point_format=3,
    classification=None,
    return_number=None,
    number_of_returns=None,
    withheld=None,
    crs=None,
    scale=0.01,
):
    """Write a small LAS/LAZ file with the given per-point values."""
    xyz = np.asarray(xyz, dtype=float)
    header = laspy.LasHeader(point_format=point_format, version=version_for(point_format))
    header.scales = np.full(3, scale)
    header.offsets = np.floor(xyz.min(axis=0))
    if crs is not None:
        header.add_crs(pyproj.CRS(crs))
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    n = len(xyz)
    las.classification = np.ones(n, np.uint8) if classification is None else classification
    las.return_number = np.ones(n, np.uint8) if return_number is None else return_number
    las.number_of_returns = np.ones(n, np.uint8) if number_of_returns is None else number_of_returns
    if withheld is not None:
        las.withheld = withheld
    las.write(str(path))
    return Path(path)


def grid_xyz(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [500_000 + rng.random(n) * 100, 4_000_000 + rng.random(n) * 100, 100 + rng.random(n) * 10]
    )


# ---------------------------------------------------------------------------- the sample
def test_sample_default_is_ground_with_crs_and_feet(sample_laz):
    cloud = io.read_las(sample_laz)
    assert len(cloud) == 26_107
    assert cloud.stats.points_in_file == 110_000
    assert cloud.stats.removed["not ground (class 2)"] == 83_893
    assert np.all(cloud.field("classification") == 2)
    assert cloud.crs.name == "NAD_1983_HARN_Lambert_Conformal_Conic"
    assert cloud.units.horizontal == "foot" and cloud.units.vertical == "foot"
    assert cloud.units.vertical_source == "assumed same as XY"
    assert cloud.units.mismatch() is None
    # ground points: y starts at 848935.85 and z ends at 434.06 (shared data README)
    assert cloud.y.min() == pytest.approx(848935.85) and cloud.z.max() == pytest.approx(434.06)


def test_sample_chunking_does_not_change_the_result(sample_laz):
    whole = io.read_las(sample_laz, chunk_size=200_000)
    pieces = io.read_las(sample_laz, chunk_size=7_919)
    np.testing.assert_array_equal(whole.xyz, pieces.xyz)
    assert whole.stats.removed == pieces.stats.removed


def test_sample_returns_and_all_classes(sample_laz):
    first = io.read_las(sample_laz, classes="all", returns="first")
    assert len(first) == 99_257
    last = io.read_las(sample_laz, classes="all", returns="last")
    assert np.all(last.field("return_number") == last.field("number_of_returns"))
    raw = laspy.read(str(sample_laz))
    assert len(last) == np.count_nonzero(raw.return_number == raw.number_of_returns)
    assert len(io.read_las(sample_laz, classes=[1])) == 83_893


def test_bbox_and_z_range_are_in_file_units_and_z_factor_applies_after(sample_laz):
    box = (636_200.0, 849_000.0, 636_600.0, 849_300.0)
    cloud = io.read_las(sample_laz, bbox=box, z_range=(410.0, 420.0), z_factor=0.3048)
    assert len(cloud) > 0
    assert np.all((cloud.x >= box[0]) & (cloud.x <= box[2]))
    assert np.all((cloud.y >= box[1]) & (cloud.y <= box[3]))
    assert np.all((cloud.z >= 410.0 * 0.3048 - 1e-9) & (cloud.z <= 420.0 * 0.3048 + 1e-9))
    assert cloud.stats.removed["outside bbox"] > 0 and cloud.stats.removed["outside z_range"] > 0
    assert cloud.stats.points_kept == len(cloud)


# ---------------------------------------------------------------------------- filters
def test_noise_withheld_and_returns_filters_count_what_they_remove(tmp_path):
    xyz = grid_xyz(10)
    cls = np.array([2, 2, 7, 18, 2, 2, 1, 2, 2, 2], np.uint8)
    withheld = np.array([0, 0, 0, 0, 1, 0, 0, 0, 0, 0], bool)
    rn = np.array([1, 1, 1, 1, 1, 2, 1, 1, 1, 2], np.uint8)
    nr = np.array([1, 1, 1, 1, 1, 2, 1, 2, 1, 3], np.uint8)
    path = make_las(
        tmp_path / "f.las",
        xyz,
        point_format=6,
        classification=cls,
        return_number=rn,
        number_of_returns=nr,
        withheld=withheld,
    )
    cloud = io.read_las(path, crs="EPSG:32610")
    assert cloud.stats.removed == {
        "noise (class 7, 18)": 2,
        "withheld": 1,
        "not ground (class 2)": 1,
    }
    np.testing.assert_allclose(cloud.xyz, xyz[[0, 1, 5, 7, 8, 9]], atol=0.005)
    first = io.read_las(path, returns="first", crs="EPSG:32610")
    np.testing.assert_allclose(first.xyz, xyz[[0, 1, 7, 8]], atol=0.005)
    last = io.read_las(path, returns="last", crs="EPSG:32610")
    np.testing.assert_allclose(last.xyz, xyz[[0, 1, 5, 8]], atol=0.005)
    kept = io.read_las(
        path, classes="all", exclude_noise=False, exclude_withheld=False, crs="EPSG:32610"
    )
    assert len(kept) == 10


def test_auto_classes_without_ground_keeps_all_and_warns(tmp_path):
    path = make_las(tmp_path / "noground.las", grid_xyz(20), crs="EPSG:32610")
    with pytest.warns(io.TinWarning, match="no ground"):
        cloud = io.read_las(path)
    assert len(cloud) == 20
    assert "classes: all" in cloud.stats.notes[0]


def test_auto_classes_with_ground_only_in_a_late_chunk(tmp_path):
    cls = np.ones(50, np.uint8)
    cls[45:] = 2
    xyz = grid_xyz(50)
    path = make_las(tmp_path / "late.las", xyz, classification=cls, crs="EPSG:32610")
    cloud = io.read_las(path, chunk_size=8)
    np.testing.assert_allclose(cloud.xyz, xyz[45:], atol=0.005)
    assert cloud.stats.removed["not ground (class 2)"] == 45


@pytest.mark.parametrize("point_format", range(11))
def test_every_point_format_reads(tmp_path, point_format):
    xyz = grid_xyz(30, seed=point_format)
    cls = np.where(np.arange(30) % 3 == 0, 2, 1).astype(np.uint8)
    path = make_las(
        tmp_path / f"pf{point_format}.laz",
        xyz,
        point_format=point_format,
        classification=cls,
        crs="EPSG:32610",
    )
    cloud = io.read_las(path)
    assert len(cloud) == 10
    np.testing.assert_allclose(cloud.xyz, xyz[cls == 2], atol=0.005)
    assert cloud.crs.to_epsg() == 32610


# ---------------------------------------------------------------------------- CRS and units
def test_no_crs_warns_and_crs_option_assigns(tmp_path):
    path = make_las(tmp_path / "nocrs.las", grid_xyz(5))
    with pytest.warns(io.TinWarning, match="no CRS"):
        cloud = io.read_las(path, classes="all")
    assert cloud.crs is None and cloud.units.horizontal is None
    assigned = io.read_las(path, classes="all", crs="EPSG:2994")
    assert assigned.crs.to_epsg() == 2994 and assigned.units.horizontal == "foot"


def test_geotiff_keys_without_wkt_give_the_crs(tmp_path):
    path = make_las(tmp_path / "geokeys.las", grid_xyz(5), point_format=3, crs="EPSG:32610")
    header = _header(path)
    assert "WktCoordinateSystemVlr" not in [type(v).__name__ for v in header.vlrs]
    assert io.read_las(path, classes="all").crs.to_epsg() == 32610


def test_vertical_unit_mismatch_is_reported_and_z_factor_fixes_it(tmp_path):
    # XY in international feet, Z in metres (NAVD88 height): slope needs z_factor 1/0.3048.
    path = make_las(tmp_path / "mixed.las", grid_xyz(5), point_format=6, crs="EPSG:2994+5703")
    with pytest.warns(io.TinWarning, match=r"z_factor = 3\.28084"):
        cloud = io.read_las(path, classes="all")
    assert cloud.units.vertical == "metre" and cloud.units.vertical_source == "vertical CRS"
    assert cloud.units.suggested_z_factor() == pytest.approx(1 / 0.3048)
    fixed = io.read_las(path, classes="all", z_factor=1 / 0.3048)
    assert fixed.units.mismatch() is None
    np.testing.assert_allclose(fixed.z, cloud.z / 0.3048)


# ---------------------------------------------------------------------------- failures
def test_missing_and_empty_files(tmp_path):
    with pytest.raises(io.ReadError, match="no such file"):
        io.read_las(tmp_path / "nope.las")
    empty = tmp_path / "empty.las"
    empty.write_bytes(b"")
    with pytest.raises(io.ReadError, match=r"empty.las: file is empty"):
        io.read_las(empty)


def test_not_a_las_file(tmp_path):
    fake = tmp_path / "fake.laz"
    fake.write_text("x,y,z\n1,2,3\n")
    with pytest.raises(io.ReadError, match=r"fake.laz: not a readable LAS/LAZ file"):
        io.read_las(fake)


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_truncated_file_names_file_and_problem(tmp_path, suffix):
    src = make_las(tmp_path / f"full{suffix}", grid_xyz(5000), crs="EPSG:32610")
    data = src.read_bytes()
    cut = tmp_path / f"cut{suffix}"
    cut.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(io.ReadError, match=rf"cut\{suffix}: (truncated|corrupt or truncated)"):
        io.read_las(cut, classes="all")


def test_corrupt_laz_chunk(tmp_path):
    src = make_las(tmp_path / "ok.laz", grid_xyz(20_000), crs="EPSG:32610")
    data = bytearray(src.read_bytes())
    header = _header(src)
    start = header.offset_to_point_data + 64
    data[start : start + 4096] = bytes(4096)
    bad = tmp_path / "bad.laz"
    bad.write_bytes(bytes(data))
    # lazrs decodes damaged bytes to garbage without failing; the bounds check catches it
    with pytest.raises(io.ReadError, match=r"bad.laz: corrupt .*point data"):
        io.read_las(bad, classes="all")
    with pytest.raises(io.ReadError, match=r"bad.laz: corrupt"):
        io.las_info(bad)


def test_stale_header_bounds_can_be_accepted(tmp_path):
    path = make_las(tmp_path / "stale.las", grid_xyz(10), crs="EPSG:32610")
    with open(path, "r+b") as f:  # shrink max x in the header (LAS 1.2 offset 179)
        f.seek(179)
        f.write(np.float64(500_050.0).tobytes())
    with pytest.raises(io.ReadError, match="outside the bounds"):
        io.read_las(path, classes="all")
    assert len(io.read_las(path, classes="all", check_bounds=False)) == 10


# ---------------------------------------------------------------------------- writing
def test_write_las_keeps_records_and_crs(tmp_path, sample_laz):
    cloud = io.read_las(sample_laz, bbox=(636_500, 849_100, 636_700, 849_300))
    out = io.write_las(cloud, tmp_path / "out.laz")
    again = io.read_las(out, classes="all")
    np.testing.assert_array_equal(again.xyz, cloud.xyz)
    np.testing.assert_array_equal(again.records, cloud.records)
    assert again.crs.equals(cloud.crs)
    assert _header(out).point_format.id == 3


def test_write_las_from_array_uses_format_6_with_crs(tmp_path):
    xyz = grid_xyz(100)
    cloud = io.from_array(xyz, crs="EPSG:32610")
    out = io.write_las(cloud, tmp_path / "arr.las")
    header = _header(out)
    assert header.point_format.id == 6 and str(header.version) == "1.4"
    again = io.read_las(out, classes="all")
    np.testing.assert_allclose(again.xyz, xyz, atol=0.0005)
    assert again.crs.to_epsg() == 32610


def test_las_info_histograms(sample_laz):
    info = io.las_info(sample_laz)
    assert info.points == 110_000
    assert info.classes == {1: 83_893, 2: 26_107}
    assert info.returns == {1: 99_257, 2: 9_021, 3: 1_623, 4: 99}
    assert info.units.horizontal == "foot"
    assert info.density(2) == pytest.approx(26_107 / info.area)


def _header(path):
    """The LAS header of ``path``, with the file closed again."""
    with laspy.open(str(path)) as reader:
        return reader.header

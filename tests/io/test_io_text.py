"""Text points: delimiter and header detection, column mapping, bad rows, numpy arrays."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tin import io

ROWS = np.array(
    [
        [636001.25, 848935.5, 406.26],
        [636010.0, 848940.75, 407.5],
        [636020.5, 848950.0, 410.0],
        [636030.0, 848960.25, 411.75],
    ]
)


def write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def table(delimiter, header=None, rows=ROWS, extra=False):
    lines = [] if header is None else [delimiter.join(header)]
    for r in rows:
        fields = [repr(float(v)) for v in r] + (["17"] if extra else [])
        lines.append(delimiter.join(fields))
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    "delimiter, name",
    [(",", "comma"), ("\t", "tab"), (";", "semicolon"), ("|", "pipe"), (" ", "whitespace")],
)
@pytest.mark.parametrize("header", [None, ["x", "y", "z"]])
def test_delimiters_and_header_are_detected(tmp_path, delimiter, name, header):
    path = write(tmp_path / "p.txt", table(delimiter, header))
    cloud = io.read_text(path)
    np.testing.assert_array_equal(cloud.xyz, ROWS)
    note = cloud.stats.notes[0]
    assert note.startswith(f"layout: {name}-delimited")
    assert ("no header" in note) == (header is None)


def test_whitespace_runs_comments_blank_lines_and_bom(tmp_path):
    text = (
        "\ufeff# exported by a scanner\n\n"
        + "\n".join("  " + "   ".join(repr(float(v)) for v in r) for r in ROWS)
        + "\n\n# end\n"
    )
    cloud = io.read_text(write(tmp_path / "p.xyz", text))
    np.testing.assert_array_equal(cloud.xyz, ROWS)


def test_columns_by_header_alias_name_and_index(tmp_path):
    header = ["intensity", "Northing", "Easting", "Elevation"]
    rows = np.column_stack([np.arange(4.0), ROWS[:, 1], ROWS[:, 0], ROWS[:, 2]])
    path = write(tmp_path / "p.csv", table(",", header, rows))
    np.testing.assert_array_equal(io.read_text(path).xyz, ROWS)
    by_name = io.read_text(path, columns={"x": "easting", "y": "northing", "z": "intensity"})
    np.testing.assert_array_equal(by_name.xyz[:, 2], np.arange(4.0))
    no_header = write(tmp_path / "q.csv", table(",", None, rows))
    by_index = io.read_text(no_header, columns={"x": 2, "y": 1, "z": 3})
    np.testing.assert_array_equal(by_index.xyz, ROWS)


def test_unknown_column_name_lists_the_header(tmp_path):
    path = write(tmp_path / "p.csv", table(",", ["a", "b", "c"]))
    with pytest.raises(
        io.ReadError, match=r"p.csv: no x column among the header names \(a, b, c\)"
    ):
        io.read_text(path)
    with pytest.raises(io.ReadError, match=r"columns.z = 'elev' is not a column"):
        io.read_text(path, columns={"x": "a", "y": "b", "z": "elev"})


@pytest.mark.parametrize(
    "bad_line, message",
    [
        ("636040.0,848970.0,abc", r"line 4: z \(z\) is not a number: 'abc'"),
        ("636040.0,848970.0", r"line 4: expected 3 fields, found 2"),
        ("636040.0,nan,412.0", r"line 4: y \(y\) is not finite: 'nan'"),
    ],
)
def test_bad_row_names_file_and_line(tmp_path, bad_line, message):
    lines = [
        "x,y,z",
        "636001.0,848935.0,406.0",
        "636010.0,848940.0,407.0",
        bad_line,
        "636035.0,848965.0,411.0",
    ]
    path = write(tmp_path / "bad.csv", "\n".join(lines) + "\n")
    with pytest.raises(io.ReadError, match=rf"bad.csv: {message}"):
        io.read_text(path)


def test_bad_row_far_into_the_file_is_found(tmp_path):
    rows = "\n".join(f"{i}.5 {i * 2}.25 {i % 7}.0" for i in range(5000))
    path = write(tmp_path / "long.xyz", rows + "\n1.0 2.0 3,5\n")
    with pytest.raises(
        io.ReadError, match=r"long.xyz: line 5001: z \(field 2\) is not a number: '3,5'"
    ):
        io.read_text(path)


def test_empty_header_only_and_binary_files(tmp_path):
    with pytest.raises(io.ReadError, match=r"e.xyz: file is empty"):
        io.read_text(write(tmp_path / "e.xyz", ""))
    with pytest.raises(io.ReadError, match=r"h.csv: no data rows"):
        io.read_text(write(tmp_path / "h.csv", "x,y,z\n# nothing here\n"))
    binary = tmp_path / "b.txt"
    binary.write_bytes(b"LASF\x00\x01\x02" * 20)
    with pytest.raises(io.ReadError, match=r"b.txt: binary data.*LAS reader"):
        io.read_text(binary)


def test_bbox_z_range_z_factor_and_crs(tmp_path):
    path = write(tmp_path / "p.csv", table(","))
    cloud = io.read_text(
        path,
        bbox=(636000, 848930, 636015, 848945),
        z_range=(406, 407),
        z_factor=2.0,
        crs="EPSG:2994",
    )
    np.testing.assert_array_equal(cloud.xyz, [[636001.25, 848935.5, 812.52]])
    assert cloud.stats.removed == {"outside bbox": 2, "outside z_range": 1}
    assert cloud.crs.to_epsg() == 2994 and cloud.units.horizontal == "foot"


@settings(max_examples=25, deadline=None)
@given(
    values=st.lists(
        st.tuples(*[st.floats(-1e7, 1e7, allow_nan=False, width=64)] * 3), min_size=1, max_size=30
    ),
    delimiter=st.sampled_from([",", "\t", ";", "|", " "]),
    header=st.booleans(),
)
def test_round_trip_any_values(tmp_path_factory, values, delimiter, header):
    rows = np.array(values, dtype=float)
    path = tmp_path_factory.mktemp("rt") / "p.txt"
    path.write_text(table(delimiter, ["x", "y", "z"] if header else None, rows))
    np.testing.assert_array_equal(io.read_text(path).xyz, rows)


# ---------------------------------------------------------------------------- arrays
def test_from_array_copies_checks_and_scales():
    xyz = ROWS.copy()
    cloud = io.from_array(xyz, crs="EPSG:2994", z_factor=0.5)
    xyz[0, 0] = 0.0
    assert cloud.x[0] == 636001.25 and cloud.z[0] == pytest.approx(203.13)
    assert cloud.crs.to_epsg() == 2994
    with pytest.raises(ValueError, match=r"row 1 is not finite"):
        io.from_array([[0, 0, 0], [1, np.inf, 0]])
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        io.from_array(np.zeros((3, 2)))


def test_read_dispatches_by_suffix(tmp_path):
    path = write(tmp_path / "p.xyz", table(" "))
    np.testing.assert_array_equal(io.read(path).xyz, ROWS)
    with pytest.raises(io.ReadError, match=r"unknown file type '.dat'"):
        io.read(tmp_path / "p.dat")
    (tmp_path / "tiles").mkdir()  # was "unknown file type ''"
    with pytest.raises(io.ReadError, match=r"tiles: is a folder, not a file; tin.read reads"):
        io.read(tmp_path / "tiles")


def test_every_reader_checks_the_input_file_the_same_way(tmp_path):
    (tmp_path / "points.xyz").write_text("0 0 1\n1 0 2\n0 1 3\n")
    (tmp_path / "folder.tif").mkdir()
    (tmp_path / "empty.laz").write_bytes(b"")
    with pytest.raises(io.ReadError, match=r'point.xyz: no such file; did you mean ".*points.xyz"'):
        io.read_text(tmp_path / "point.xyz")
    with pytest.raises(io.ReadError, match=r"folder.tif: is a folder, not a file"):
        io.read_raster_points(tmp_path / "folder.tif")
    with pytest.raises(io.ReadError, match=r"empty.laz: file is empty \(0 bytes\)"):
        io.las_info(tmp_path / "empty.laz")
    with pytest.raises(io.ReadError, match=r"nowhere/x.las: no such file$"):
        io.read_las(tmp_path / "nowhere" / "x.las")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        # x and y without z: was "cannot detect the layout ... (>= 3) of numeric fields"
        ("x,y\n1,2\n3,4\n5,6\n", "the lines hold 2 numeric fields (comma-delimited), not 3"),
        ("1 2\n3 4\n5 6\n", "the lines hold 2 numeric fields (whitespace-delimited), not 3"),
        # the command line has no option for these: say where they are set
        ("X_coord,Y_coord,H\n1,2,3\n4,5,6\n",
         "set columns = {x = ..., y = ..., z = ...} in a read.text stage of a pipeline file"),
        ("one two\nthree four five\n",
         "set delimiter (and header) in a read.text stage of a pipeline file (tin run)"),
    ],
    ids=["csv-without-z", "xyz-without-z", "unknown-names", "no-layout"],
)  # fmt: skip
def test_tin_dem_on_a_text_file_it_cannot_map_says_what_to_do(tmp_path, capsys, text, message):
    from tin.cli import main

    (tmp_path / "points.csv").write_text(text)
    assert main(["dem", str(tmp_path / "points.csv"), str(tmp_path / "dem.tif"), "-r", "1"]) == 1
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0] and "points.csv" in errors[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["points.csv"]


@pytest.mark.parametrize("sample", ["sample_laz", "sample_ground_csv", "sample_dem"])
@pytest.mark.parametrize(
    ("window", "message"),
    [
        ({"bbox": (637000, 849400, 636000, 848900)}, r"bbox must be .* with xmin <= xmax"),
        ({"bbox": (636000, 848900, np.nan, 849400)}, r"bbox must be 4 finite numbers"),
        ({"bbox": (636000, 848900, 637000)}, r"bbox must be 4 finite numbers"),
        ({"z_range": (430, 410)}, r"z_range must be \(zmin, zmax\) with zmin <= zmax"),
    ],
    ids=["bbox-inverted", "bbox-nan", "bbox-three", "z-range-inverted"],
)
def test_an_inverted_window_is_refused_by_every_reader(request, sample, window, message):
    """``tin.read(path, bbox=(xmax, ymax, xmin, ymin))`` returned no point without a word
    (a pipeline's read stage refuses it); the three readers now raise naming the key."""
    path = request.getfixturevalue(sample)
    with pytest.raises(ValueError, match=message):
        io.read(path, **window)
    kept = io.read(path, bbox=(636000, 848900, 636600, 849400), z_range=(400, 430))
    assert 0 < len(kept) and kept.xyz[:, 0].max() <= 636600 and kept.xyz[:, 2].max() <= 430


def test_the_z_factor_advice_names_the_flag_too(tmp_path, capsys, sample_ground_csv):
    """``tin dem`` on feet reprojected to metres warned "Set z_factor = 0.3048", a key
    the command line spells --z-factor; the advice gives both."""
    from tin.cli import main

    out = tmp_path / "dem.tif"
    args = ["dem", str(sample_ground_csv), str(out), "-r", "10", "-q"]
    assert main([*args, "--crs", "EPSG:2994", "--crs-out", "EPSG:32610"]) == 0
    warned = [line for line in capsys.readouterr().err.splitlines() if "z_factor" in line]
    assert len(warned) == 1 and "--z-factor 0.3048 on the command line" in warned[0]
    assert out.exists()


@pytest.mark.parametrize(
    ("fixture", "tiled"),
    [
        ("sample_ground_csv", False),
        ("sample_laz", False),
        ("sample_dem", False),
        ("sample_laz", True),
    ],
)
def test_a_z_factor_that_overflows_z_names_the_file(tmp_path, capsys, request, fixture, tiled):
    """``--z-factor 1e308`` turned z into inf, and the run ended in "internal error:
    ValueError" from the TIN; the reader now names the file and the factor."""
    from tin.cli import main

    source = request.getfixturevalue(fixture)
    out = tmp_path / "dem.tif"
    extra = ["--tile-size", "500", "--workers", "1"] if tiled else []
    rc = main(["dem", str(source), str(out), "-r", "10", "-q", "--z-factor", "1e308", *extra])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert f"{source}: z times z_factor 1e+308 is beyond the largest float" in err
    assert "internal error" not in err
    assert not out.exists()
    # Nothing half-written; a tiled run keeps its (resumable) work folder, as on Ctrl-C.
    assert [p.name for p in tmp_path.iterdir() if p.name != ".dem.tif.tin-work"] == []

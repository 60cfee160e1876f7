"""Hostile inputs to the readers, the filters, the pipeline and the command line (issue 8).

Each test builds a damaged or awkward input (a corrupt LAS header, a huge sparse GeoTIFF,
a Ctrl-C at a bad moment, ...) and checks for a fast, clear error instead of a hang, a
silent loss of data, a traceback or a replaced file.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from tin import io
from tin.cli import main
from tin.errors import ReadError

_REPO = Path(__file__).resolve().parents[2]


def _env() -> dict[str, str]:
    """The environment for a ``python -m tin`` child that imports this checkout's tin."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(_REPO), env.get("PYTHONPATH")]))
    return env


def _tin_process(*args: object, timeout: float = 120, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tin", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=_env(),
        **kwargs,
    )


def _patched_copy(source: Path, target: Path, offset: int, fmt: str, value: object) -> Path:
    """A copy of ``source`` with ``struct.pack(fmt, value)`` written at byte ``offset``."""
    data = bytearray(source.read_bytes())
    struct.pack_into(fmt, data, offset, value)
    target.write_bytes(bytes(data))
    return target


def _small_las(path: Path, n: int = 50, version: str = "1.2", point_format: int = 3) -> Path:
    import laspy

    header = laspy.LasHeader(point_format=point_format, version=version)
    header.scales = np.array([0.01, 0.01, 0.01])
    header.offsets = np.array([500_000.0, 4_000_000.0, 0.0])
    las = laspy.LasData(header)
    rng = np.random.default_rng(5)
    las.x = 500_000 + rng.random(n) * 100
    las.y = 4_000_000 + rng.random(n) * 100
    las.z = rng.random(n) * 10
    las.classification = np.full(n, 2, dtype=np.uint8)
    las.write(str(path))
    return path


# ---------------------------------------------------------------------------- 5. VLR count
def test_corrupt_vlr_count_fails_fast_instead_of_hanging(sample_laz, tmp_path):
    bad = _patched_copy(sample_laz, tmp_path / "vlr.laz", 100, "<I", 4294967289)
    # In a child process with a timeout: a hang fails the test instead of blocking it.
    for command in (("info", bad), ("dem", bad, tmp_path / "dem.tif", "-r", "10")):
        done = _tin_process(*command, timeout=60)
        assert done.returncode == 1, done.stderr
        assert "number of VLRs 4294967289 cannot fit" in done.stderr
        assert "point data starts at byte 2144" in done.stderr
        assert "Traceback" not in done.stderr
    assert not (tmp_path / "dem.tif").exists()


@pytest.mark.parametrize(
    ("offset", "fmt", "value", "expected"),
    [
        (96, "<I", 10**9, "offset to point data 1000000000 is past the end of the file"),
        (94, "<H", 100, "header size 100 is impossible"),
        (105, "<H", 10, "point data record length 10 is too short"),
        (24, "<B", 2, "LAS version 2.2 is not one tin reads"),
    ],
)
def test_other_impossible_header_fields_are_named(
    sample_laz, tmp_path, offset, fmt, value, expected
):
    bad = _patched_copy(sample_laz, tmp_path / "bad.laz", offset, fmt, value)
    with pytest.raises(ReadError, match=expected):
        io.read_las(bad)


def test_uncompressed_las_shorter_than_its_point_count(tmp_path):
    good = _small_las(tmp_path / "good.las")
    bad = _patched_copy(good, tmp_path / "bad.las", 107, "<I", 4_000_000_000)
    with pytest.raises(ReadError, match=r"declares 4,000,000,000 points of 34 bytes"):
        io.read_las(bad)
    assert len(io.read_las(good, crs="EPSG:32610")) == 50


def test_las14_evlr_count_past_the_end(tmp_path):
    good = _small_las(tmp_path / "good.las", version="1.4", point_format=6)
    bad = _patched_copy(good, tmp_path / "bad.las", 243, "<I", 10**6)
    with pytest.raises(ReadError, match="number of EVLRs 1000000"):
        io.read_las(bad)
    assert len(io.read_las(good, crs="EPSG:32610")) == 50


# ---------------------------------------------------------------------------- 6. scales
@pytest.mark.parametrize(
    ("offset", "value", "axis"),
    [(131, float("nan"), "x"), (139, 0.0, "y"), (147, 0.0, "z"), (147, float("inf"), "z")],
)
def test_nan_or_zero_scale_is_refused_without_numpy_warnings(
    sample_laz, tmp_path, offset, value, axis
):
    bad = _patched_copy(sample_laz, tmp_path / "scale.laz", offset, "<d", value)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "no numpy warnings before the error"
        with pytest.raises(ReadError, match=f"{axis} scale .* is not a usable scale factor"):
            io.read_las(bad)
        with pytest.raises(ReadError, match=f"{axis} scale"):
            io.las_info(bad)


def test_nan_scale_makes_tin_info_fail(sample_laz, tmp_path, capsys):
    bad = _patched_copy(sample_laz, tmp_path / "scale.laz", 131, "<d", float("nan"))
    assert main(["info", str(bad)]) == 1
    assert "x scale nan" in capsys.readouterr().err


# ---------------------------------------------------------------------------- 12. messages
def test_bad_point_format_byte_says_what_the_number_is(sample_laz, tmp_path):
    bad = _patched_copy(sample_laz, tmp_path / "pf.laz", 104, "<B", 60)
    with pytest.raises(ReadError, match=r"point data format 60 is not one LAS defines \(0-10\)"):
        io.read_las(bad)


# ---------------------------------------------------------------------------- 7. big rasters
def _sparse_geotiff(path: Path, size: int = 60_000) -> Path:
    """A ``size`` x ``size`` float32 GeoTIFF (13.4 GiB in memory at 60,000) of which only
    one 512 x 512 block, of value 5, was written; the file is about 100 kB."""
    import rasterio
    from rasterio.transform import from_origin
    from rasterio.windows import Window

    profile = dict(
        driver="GTiff",
        width=size,
        height=size,
        count=1,
        dtype="float32",
        crs="EPSG:32610",
        transform=from_origin(500_000.0, 4_000_000.0, 1.0, 1.0),
        nodata=-9999.0,
        tiled=True,
        blockxsize=512,
        blockysize=512,
        compress="deflate",
        SPARSE_OK=True,
    )
    with rasterio.open(path, "w", **profile) as dst:
        block = np.full((512, 512), 5.0, dtype="float32")
        block[0, 0] = 7.0
        dst.write(block, 1, window=Window(1024, 2048, 512, 512))
    return path


_MEASURE = """
import json, resource, sys
from tin.cli import main
from tin import io
code = main(["info", sys.argv[1], "--json"])
cloud = io.read_raster_points(sys.argv[1])
x0, y0 = cloud.xyz[:, :2].min(axis=0)
print(json.dumps({"code": code, "points": len(cloud), "corner": [x0, y0],
                  "z": [cloud.xyz[:, 2].min(), cloud.xyz[:, 2].max()],
                  "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def _limit_address_space() -> None:  # in the child: a regression fails, it cannot swamp the box
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, 4 * 2**30))


def test_info_and_points_of_a_huge_sparse_geotiff_keep_memory_low(tmp_path):
    import json

    tif = _sparse_geotiff(tmp_path / "sparse.tif")
    done = subprocess.run(
        [sys.executable, "-c", _MEASURE, str(tif)],
        capture_output=True,
        text=True,
        timeout=300,
        env=_env(),
        preexec_fn=_limit_address_space,
    )
    assert done.returncode == 0, done.stderr
    *info, last = done.stdout.strip().splitlines()
    measured = json.loads(last)
    assert measured["code"] == 0 and "MemoryError" not in done.stderr, done.stderr
    facts = json.loads("\n".join(info))
    assert facts["valid_cells"] == facts["points"] == 512 * 512 == measured["points"]
    assert facts["bounds"]["z"] == [5.0, 7.0] and measured["z"] == [5.0, 7.0]
    assert measured["corner"] == [500_000 + 1024.5, 4_000_000 - 2048 - 511.5]
    assert measured["maxrss_mb"] < 2048


def test_points_beyond_memory_are_a_clear_error(tmp_path, monkeypatch, write_geotiff):
    from tin.io import raster_points

    data = np.arange(40 * 30, dtype=np.float32).reshape(40, 30)
    data[3, 4] = -9999.0
    tif = write_geotiff(tmp_path / "dem.tif", data)
    one_pass = io.read_raster_points(tif)
    monkeypatch.setattr(raster_points, "_KEEP_IN_ONE_PASS", 0)  # count first, then fill
    two_pass = io.read_raster_points(tif)
    assert len(two_pass) == 40 * 30 - 1 and np.array_equal(one_pass.xyz, two_pass.xyz)

    monkeypatch.setattr(raster_points, "available_memory", lambda: 10_000)
    with pytest.raises(
        ReadError, match=r"1,199 valid cells: .* need 28,776 bytes .* only 9\.8 KiB"
    ):
        io.read_raster_points(tif)

    real_empty = np.empty

    def empty(shape, *args, **kwargs):  # the allocation of the points fails, as a huge one would
        if shape == (40 * 30 - 1, 3):
            raise MemoryError
        return real_empty(shape, *args, **kwargs)

    monkeypatch.setattr(raster_points, "available_memory", lambda: None)
    monkeypatch.setattr(np, "empty", empty)
    with pytest.raises(ReadError, match=r"1,199 valid cells: .* more memory than can be alloc"):
        io.read_raster_points(tif)


# ---------------------------------------------------------------------------- 10. lost values
def _utm_points(n: int = 10_000) -> np.ndarray:
    rng = np.random.default_rng(1)
    return np.column_stack(
        [500_000 + rng.random(n) * 1000, 4_000_000 + rng.random(n) * 1000, rng.random(n)]
    )


def test_thin_grid_refuses_a_cell_below_the_coordinates_precision():
    from tin import filters

    xyz = _utm_points()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "invalid value encountered in cast"
        with pytest.raises(ValueError, match=r"cell_size 1e-14 is too small for these coord"):
            filters.thin_grid(xyz, 1e-14)
        # the finest cell still accepted keeps every (distinct) point, as it should
        assert filters.thin_grid(xyz, 1e-9).kept == 10_000
        assert filters.thin_grid(xyz, 1000.0).kept == 1


def test_thin_grid_cells_do_not_collide_across_a_huge_grid():
    from tin import filters

    # a key ix * (max iy + 1) + iy would be 2**32 * 2**32 = 2**64, wrapping to the 0 of
    # the first point's cell
    xyz = np.array([[0.0, 0.0, 1.0], [2.0**32, 0.0, 2.0], [0.0, 2.0**32 - 1, 3.0]])
    assert filters.thin_grid(xyz, 1.0).kept == 3


@pytest.mark.parametrize("call", ["from_array", "thin_grid", "radius_outliers"])
def test_complex_points_are_refused_not_silently_made_real(call):
    from tin import filters

    xyz = _utm_points(20) + 1j
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning
        with pytest.raises(ValueError, match="must be real numbers"):
            if call == "from_array":
                io.from_array(xyz)
            elif call == "thin_grid":
                filters.thin_grid(xyz, 1.0)
            else:
                filters.radius_outliers(xyz, 1.0)


def test_filters_refuse_non_finite_points():
    from tin import filters

    xyz = _utm_points(20)
    xyz[7, 1] = np.nan
    with pytest.raises(ValueError, match="points row 7 is not finite"):
        filters.thin_grid(xyz, 1.0)


# ---------------------------------------------------------------------------- 12. messages
@pytest.mark.parametrize("text", ["1_000", "１２"])
def test_csv_number_python_accepts_but_numpy_does_not_names_line_and_field(tmp_path, text):
    csv = tmp_path / "pts.csv"
    csv.write_text(f"x,y,z\n1,2,3\n4,5,6\n{text},2,3\n7,8,9\n", encoding="utf-8")
    with pytest.raises(ReadError, match=rf"line 4: x \(x\) is not a number: '{text}'"):
        io.read_text(csv)


@pytest.mark.parametrize("suffix", ["", ".laz", ".tif", ".csv"])
def test_info_on_a_folder_says_the_same_whatever_its_name(tmp_path, capsys, suffix):
    folder = tmp_path / f"adir{suffix}"
    folder.mkdir()
    assert main(["info", str(folder)]) == 1
    assert f"{folder}: is a folder, not a file" in capsys.readouterr().err
    # tin dem reads a folder of LAS/LAZ files (a tiled run): an empty one says so.
    assert main(["dem", str(folder), str(tmp_path / "o.tif"), "-r", "1"]) == 2
    assert f"{folder}: the folder holds no LAS/LAZ files" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["gone.laz", "gone.tif", "gone.csv", "gone.gpkg"])
def test_info_on_a_missing_file_exits_2_as_the_other_commands(tmp_path, name):
    """A wrong name is an argument error (exit 2, as ``tin dem`` and ``tin ground``
    give), not a failure while running (1)."""
    done = _tin_process("info", tmp_path / name)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == f"error: {tmp_path / name}: no such file"
    assert done.stdout == ""


def test_an_empty_las_file_is_named_as_empty_not_blamed_on_the_filters(tmp_path):
    """A LAS file of 0 points: the message says the file is empty, instead of asking
    to check classes, returns, bbox and filters that removed nothing."""
    import laspy

    empty = tmp_path / "empty.las"
    laspy.LasData(laspy.LasHeader(point_format=3, version="1.2")).write(empty)
    assert laspy.read(empty).header.point_count == 0
    done = _tin_process(
        "dem", empty, tmp_path / "dem.tif", "-r", "1", "--crs", "EPSG:32633", timeout=600
    )
    assert done.returncode == 1, done.stderr
    assert "stage 2 (triangulate): empty.las holds no points; a TIN needs at least 3" in done.stderr
    assert "check classes" not in done.stderr and "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.las"]


# ---------------------------------------------------------------------------- 13. outputs
def test_read_only_output_is_refused_before_any_work_unless_overwrite(laz_project, capsys):
    out = laz_project / "out"
    out.mkdir()
    dem = out / "dem.tif"
    dem.write_bytes(b"protected")
    dem.chmod(0o444)  # refused even for root, who could write it anyway
    code = main(["run", str(laz_project / "p.toml")])
    err = capsys.readouterr().err
    assert code == 2 and "dem.tif exists and is read-only" in err and "dem" in err
    assert "overwrite = true" in err and "--overwrite" in err
    assert dem.read_bytes() == b"protected" and sorted(p.name for p in out.iterdir()) == ["dem.tif"]
    assert main(["run", str(laz_project / "p.toml"), "--quiet", "--overwrite"]) == 0
    assert dem.read_bytes()[:2] in (b"II", b"MM")
    dem.chmod(0o444)
    toml = laz_project / "p.toml"
    toml.write_text(toml.read_text().replace("[pipeline]", "[pipeline]\noverwrite = true"))
    assert main(["run", str(toml), "--quiet"]) == 0


def test_dem_overwrite_flag(laz_project, capsys, monkeypatch):
    monkeypatch.chdir(laz_project)
    (laz_project / "d.tif").write_bytes(b"protected")
    (laz_project / "d.tif").chmod(0o444)
    args = ["dem", "sample.laz", "d.tif", "-r", "20", "--quiet"]
    assert main(args) == 2 and "d.tif exists and is read-only" in capsys.readouterr().err
    assert (laz_project / "d.tif").read_bytes() == b"protected"
    assert main([*args, "--overwrite"]) == 0
    assert (laz_project / "d.tif").read_bytes()[:2] in (b"II", b"MM")


def test_symlinked_output_is_written_through_and_stays_a_link(laz_project):
    elsewhere = laz_project / "store"
    elsewhere.mkdir()
    real = elsewhere / "kept-dem.tif"
    real.write_bytes(b"old")
    out = laz_project / "out"
    out.mkdir()
    (out / "dem.tif").symlink_to(real)
    assert main(["run", str(laz_project / "p.toml"), "--quiet"]) == 0
    assert (out / "dem.tif").is_symlink() and os.readlink(out / "dem.tif") == str(real)
    assert real.read_bytes()[:2] in (b"II", b"MM")
    assert sorted(p.name for p in elsewhere.iterdir()) == ["kept-dem.tif"]  # no temp left
    assert sorted(p.name for p in out.iterdir()) == ["dem.tif", "look.png", "tin.obj"]


def test_link_to_the_input_counts_as_the_input(laz_project, capsys):
    out = laz_project / "out"
    out.mkdir()
    (out / "dem.tif").symlink_to(laz_project / "sample.laz")
    before = (laz_project / "sample.laz").read_bytes()
    assert main(["run", str(laz_project / "p.toml")]) == 2
    assert "is the input of stage 1" in capsys.readouterr().err
    assert (laz_project / "sample.laz").read_bytes() == before


# ---------------------------------------------------------------------------- 8. Ctrl-C
# A real `python -m tin` child gets a real SIGINT at a chosen moment: a sitecustomize
# module (first on the child's PYTHONPATH) raises it with signal.raise_signal when a given
# module is first imported, or right after the first rename of a staged output.
_SITECUSTOMIZE = """
import os, signal, sys

_imports = [name for name in os.environ.get("TIN_TEST_SIGINT_AT_IMPORT", "").split(",") if name]


class _InterruptOnImport:
    def find_spec(self, name, path=None, target=None):
        if _imports and name == _imports[0]:
            _imports.pop(0)
            signal.raise_signal(signal.SIGINT)
        return None


sys.meta_path.insert(0, _InterruptOnImport())

if os.environ.get("TIN_TEST_SIGINT_AFTER_RENAME"):
    _replace = os.replace
    _armed = [True]

    def _replace_then_interrupt(src, dst, *args, **kwargs):
        _replace(src, dst, *args, **kwargs)
        if _armed and ".tin-" in os.fspath(src) and ".tin-" not in os.fspath(dst):
            _armed.clear()  # a commit rename (not a writer's own), once
            signal.raise_signal(signal.SIGINT)

    os.replace = _replace_then_interrupt
"""

# A stand-in for open3d whose initialisation is interrupted, reported the way pybind11
# reports it: ImportError("initialization failed") raised from the KeyboardInterrupt.
_FAKE_OPEN3D = """
import signal
try:
    signal.raise_signal(signal.SIGINT)
except KeyboardInterrupt as exc:
    raise ImportError("initialization failed") from exc
"""


def _interrupted_run(
    tmp_path: Path, args: list[object], command: list[str] | None = None, **env: str
) -> subprocess.CompletedProcess:
    hooks = tmp_path / "hooks"
    hooks.mkdir(exist_ok=True)
    (hooks / "sitecustomize.py").write_text(_SITECUSTOMIZE)
    child_env = _env()
    child_env["PYTHONPATH"] = os.pathsep.join([str(hooks), child_env["PYTHONPATH"]])
    child_env.update(env)
    return subprocess.run(
        [*(command or [sys.executable, "-m", "tin"]), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        env=child_env,
    )


def _assert_interrupted(done: subprocess.CompletedProcess) -> None:
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr and "initialization failed" not in done.stderr
    lines = [
        line
        for line in done.stderr.splitlines()
        if line.strip() and not line.startswith("compiling tin's kernels")
    ]
    assert lines == [
        "error: interrupted; no outputs were written and earlier outputs are untouched"
    ], done.stderr


def _listing(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())} if folder.exists() else {}


def test_ctrl_c_while_the_parser_imports_numpy(laz_project):
    done = _interrupted_run(
        laz_project, ["run", laz_project / "p.toml"], TIN_TEST_SIGINT_AT_IMPORT="numpy"
    )
    _assert_interrupted(done)
    assert not (laz_project / "out").exists()


@pytest.mark.parametrize("how", ["python -m tin", "tin script"])
def test_ctrl_c_while_tin_cli_is_imported(laz_project, how):
    """The installed script imported tin.cli before any handler (a traceback); both ways
    of starting tin now install the early handler first."""
    script = Path(sys.executable).with_name("tin")
    if how == "tin script" and not script.exists():
        pytest.skip("no installed tin script next to this Python")
    command = [str(script)] if how == "tin script" else None
    done = _interrupted_run(
        laz_project,
        ["run", laz_project / "p.toml"],
        command=command,
        TIN_TEST_SIGINT_AT_IMPORT="tin.cli",
    )
    _assert_interrupted(done)
    assert not (laz_project / "out").exists()


def test_a_second_ctrl_c_during_the_clean_up_is_ignored(laz_project):
    # the first while laspy is imported (in the read stage), the second while the error
    # message is being printed (rich is imported for it)
    done = _interrupted_run(
        laz_project,
        ["run", laz_project / "p.toml", "--quiet"],
        TIN_TEST_SIGINT_AT_IMPORT="laspy,rich",
    )
    _assert_interrupted(done)
    assert not (laz_project / "out").exists()


def test_ctrl_c_while_open3d_initialises_is_an_interruption(laz_project, small_pipeline_toml):
    fake = laz_project / "hooks" / "open3d"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text(_FAKE_OPEN3D)
    toml = laz_project / "p.toml"
    toml.write_text(
        small_pipeline_toml.replace(
            '[[stages]]\ntype = "triangulate"',
            '[[stages]]\ntype = "filter.statistical"\n\n[[stages]]\ntype = "triangulate"',
        )
    )
    done = _interrupted_run(laz_project, ["run", toml, "--quiet"])
    _assert_interrupted(done)
    assert not (laz_project / "out").exists()


def test_ctrl_c_during_the_final_renames_puts_every_earlier_output_back(laz_project):
    out = laz_project / "out"
    out.mkdir()
    for name in ("dem.tif", "tin.obj", "look.png"):
        (out / name).write_bytes(f"earlier {name}".encode())
    before = _listing(out)
    done = _interrupted_run(
        laz_project, ["run", laz_project / "p.toml", "--quiet"], TIN_TEST_SIGINT_AFTER_RENAME="1"
    )
    _assert_interrupted(done)
    assert _listing(out) == before  # same names (no temporary file left), same bytes


def test_ctrl_c_during_the_final_renames_of_new_outputs_leaves_none(laz_project):
    done = _interrupted_run(
        laz_project, ["run", laz_project / "p.toml", "--quiet"], TIN_TEST_SIGINT_AFTER_RENAME="1"
    )
    _assert_interrupted(done)
    assert not (laz_project / "out").exists()


def test_help_stays_light_and_works_with_the_handler():
    done = _tin_process("--help")
    assert done.returncode == 0 and "run" in done.stdout
    code = (
        "import sys; from tin.cli import main; main(['--help'])\n"
        "print(sorted(m for m in ('laspy', 'rasterio', 'numba', 'open3d') if m in sys.modules))"
    )
    loaded = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=_env()
    )
    assert loaded.stdout.strip().splitlines()[-1] == "[]"


def test_filters_keep_an_interrupted_open3d_import_an_interrupt(tmp_path, monkeypatch):
    from tin import filters

    fake = tmp_path / "open3d"
    fake.mkdir()
    (fake / "__init__.py").write_text(
        'raise ImportError("initialization failed") from KeyboardInterrupt()\n'
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "open3d", raising=False)
    with pytest.raises(KeyboardInterrupt):
        filters.statistical_outliers(_utm_points(50), neighbors=5)
    monkeypatch.delitem(sys.modules, "open3d", raising=False)


def test_info_on_an_empty_las_shows_no_bounds_rather_than_zeros(tmp_path, capsys):
    """A 0-point LAS has 0 .. 0 in its header bounds (laspy writes them so): `tin info`
    printed "x 0.00 .. 0.00 ...", as if the points were at the origin."""
    import laspy

    empty = tmp_path / "empty.las"
    laspy.LasData(laspy.LasHeader(point_format=3, version="1.2")).write(empty)
    assert list(laspy.open(empty).header.maxs) == [0.0, 0.0, 0.0]
    assert main(["info", str(empty)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(None, 1)[1] for line in lines if line.startswith("bounds")] == [
        "none: the file holds no points"
    ]
    assert main(["info", str(empty), "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["points"] == 0 and facts["bounds"] is None


@pytest.mark.parametrize("nodata", [float("nan"), -9999.0])
def test_an_all_nodata_geotiff_is_named_not_blamed_on_classes(
    tmp_path, capsys, write_geotiff, nodata
):
    """A GeoTIFF whose every cell is nodata: the message said "check classes, returns,
    bbox, z_range and the filters", which a raster has none of."""
    dem = write_geotiff(tmp_path / "blank.tif", np.full((4, 5), nodata), nodata=nodata)
    out = tmp_path / "dem.tif"
    assert main(["dem", str(dem), str(out), "-r", "2", "-q"]) == 1
    err = capsys.readouterr().err
    assert "blank.tif: 0 of its 20 cells hold data, the others are nodata" in err
    assert "check classes" not in err and "Traceback" not in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["blank.tif"]

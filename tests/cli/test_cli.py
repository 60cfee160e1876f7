"""The `tin` command line: run, info, dem, stages; exit codes and error output."""

import json
import subprocess
import sys

import numpy as np
import pytest
import rasterio

from tin.cli import main
from tin.pipeline import stages as stage_impl


def tin(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_run_prints_a_summary(laz_project, capsys):
    code, out, err = tin(capsys, "run", laz_project / "p.toml")
    assert code == 0, err
    assert "points in 110,000" in out and "triangles" in out and "duplicates merged" in out
    for name in ("dem.tif", "tin.obj", "look.png"):
        assert name in out and (laz_project / "out" / name).is_file()
    assert "kB" in out and "done in" in out
    assert "1  read.las" in out and "3  dem" in out
    assert "Traceback" not in err


def test_quiet_and_dry_run(laz_project, capsys):
    code, out, err = tin(
        capsys, "run", laz_project / "p.toml", "--dry-run", "--set", "dem.resolution=5"
    )
    assert code == 0 and "resolution=5" in out and "nothing was read or written" in out
    assert not (laz_project / "out").exists()
    code, out, err = tin(capsys, "run", laz_project / "p.toml", "--quiet")
    assert code == 0 and out == "" and (laz_project / "out" / "dem.tif").is_file()


def test_bad_configuration_exits_2_with_every_problem(laz_project, capsys):
    code, out, err = tin(
        capsys,
        "run",
        laz_project / "p.toml",
        "--set",
        "dem.resolutoin=5",
        "--set",
        "mesh.path=tin.stl",
        "--set",
        "nope",
    )
    assert code == 2
    assert "3 problems in the configuration" in err
    assert 'did you mean "resolution"?' in err and "'tin.stl' must end in .ply or .obj" in err
    assert "expected STAGE.KEY=VALUE" in err and "nothing was read or written" in err
    assert "Traceback" not in err and not (laz_project / "out").exists()


@pytest.mark.parametrize(
    "args",
    [["run"], ["dem", "a.laz", "b.tif"], ["frobnicate"], ["dem", "a.laz", "b.tif", "-r", "x"]],
)
def test_bad_arguments_exit_2(capsys, args):
    code, out, err = tin(capsys, *args)
    assert code == 2 and "usage:" in err


@pytest.mark.parametrize(
    "reader, name, make, message",
    [
        (
            "read.las",
            "cut.laz",
            lambda p, laz, tif: p.write_bytes(laz.read_bytes()[:300_000]),
            "truncated",
        ),
        ("read.las", "empty.las", lambda p, laz, tif: p.write_bytes(b""), "file is empty"),
        (
            "read.text",
            "bad.csv",
            lambda p, laz, tif: p.write_text("x,y,z\n0,0,1\n1,0,2\n0,1,x3\n"),
            "line 4: z (z) is not a number: 'x3'",
        ),
        (
            "read.raster",
            "nocrs.tif",
            lambda p, laz, tif: tif(p, np.arange(16.0).reshape(4, 4), crs=None),
            "has no CRS; set the crs option",
        ),
    ],
)
def test_failure_while_running_exits_1_without_traceback(
    tmp_path, capsys, sample_laz, write_geotiff, reader, name, make, message
):
    make(tmp_path / name, sample_laz, write_geotiff)
    (tmp_path / "p.toml").write_text(f"""
[[stages]]
type = "{reader}"
path = "{name}"

[[stages]]
type = "triangulate"

[[stages]]
type = "write.mesh"
path = "out/tin.ply"
""")
    code, out, err = tin(capsys, "run", tmp_path / "p.toml")
    assert code == 1
    assert f"{name}: " in err and message in err and "no outputs were written" in err
    assert "Traceback" not in err and not (tmp_path / "out").exists()
    code, out, err = tin(capsys, "run", tmp_path / "p.toml", "--debug")
    assert code == 1 and "Traceback" in err


def test_stage_failure_names_the_pipeline_file(laz_project, capsys):
    code, out, err = tin(capsys, "run", laz_project / "p.toml", "--set", "read.las.z_range=[0, 1]")
    assert code == 1 and "p.toml: stage 2 (triangulate): only 0 point(s) left" in err


def test_interrupt_exits_130_and_writes_nothing(laz_project, capsys, monkeypatch):
    def interrupted(stage, state):
        raise KeyboardInterrupt

    monkeypatch.setattr(stage_impl, "write_mesh_stage", interrupted)
    code, out, err = tin(capsys, "run", laz_project / "p.toml")
    assert code == 130 and "interrupted" in err and "Traceback" not in err
    assert not (laz_project / "out").exists()


def test_warnings_are_shown(laz_project, capsys):
    code, out, err = tin(
        capsys,
        "run",
        laz_project / "p.toml",
        "--set",
        "read.las.classes=[1]",
        "--set",
        "read.las.crs=EPSG:32610",
        "--quiet",
    )
    assert code == 0 and "warning:" in err and "replaces the file's CRS" in err


def test_info_text_and_json(capsys, sample_laz):
    code, out, err = tin(capsys, "info", sample_laz)
    assert code == 0
    assert "110,000" in out and "2 ground: 26,107 (23.7%)" in out and "return 4: 99" in out
    assert "NAD_1983_HARN_Lambert_Conformal_Conic" in out and "XY foot, Z foot" in out
    assert "points / ft²" in out
    code, out, err = tin(capsys, "info", sample_laz, "--json")
    facts = json.loads(out)
    assert facts["points"] == 110_000 and facts["classes"] == {"1": 83_893, "2": 26_107}
    assert facts["units"]["horizontal"] == "foot" and facts["point_format"] == 3
    assert facts["bounds"]["x"] == pytest.approx([636001.76, 637179.22])
    assert facts["ground_density"] == pytest.approx(0.0394, rel=0.01)


def test_info_raster_and_text(capsys, sample_dem, sample_ground_csv):
    code, out, err = tin(capsys, "info", sample_dem, "--json")
    facts = json.loads(out)
    assert code == 0 and facts["width"] == 118 and facts["valid_cells"] > 0
    code, out, err = tin(capsys, "info", sample_ground_csv, "--json")
    facts = json.loads(out)
    assert code == 0 and facts["points"] == 9_395 and facts["layout"].startswith("comma")


def test_info_errors(tmp_path, capsys):
    (tmp_path / "empty.laz").write_bytes(b"")
    code, out, err = tin(capsys, "info", tmp_path / "empty.laz")
    assert code == 1 and "empty.laz: file is empty" in err and "Traceback" not in err
    code, out, err = tin(capsys, "info", tmp_path / "x.dat")
    assert code == 2 and "unknown file type" in err


def test_dem_shortcut(laz_project, capsys, monkeypatch):
    monkeypatch.chdir(laz_project)
    code, out, err = tin(
        capsys,
        "dem",
        "sample.laz",
        "slope.tif",
        "--resolution",
        "20",
        "--band",
        "slope",
        "--max-edge",
        "60",
        "--quiet",
    )
    assert code == 0, err
    with rasterio.open(laz_project / "slope.tif") as src:
        assert src.res == (20.0, 20.0) and src.crs is not None
        data = src.read(1)
        assert np.nanmax(data) < 90
    code, out, err = tin(capsys, "dem", "sample.laz", "x.tif", "-r", "20", "--dtype", "int16")
    assert code == 2 and "is nan, which int16 cannot hold" in err
    (laz_project / "pts.csv").write_text("x,y,z\n0,0,1\n10,0,2\n0,10,3\n")
    code, out, err = tin(capsys, "dem", "pts.csv", "p.tif", "-r", "1", "--classes", "2")
    assert code == 2 and "not an option of read.text" in err


def test_stages_lists_every_type(capsys):
    from tin.pipeline import STAGES

    code, out, err = tin(capsys, "stages")
    assert code == 0 and all(t in out for t in STAGES)
    code, out, err = tin(capsys, "stages", "write.rastr")
    assert code == 2 and 'did you mean "write.raster"?' in err


def test_python_dash_m_and_exit_codes_through_a_real_process(
    laz_project, sample_laz, small_pipeline_toml
):
    ok = subprocess.run(
        [sys.executable, "-m", "tin", "info", sample_laz, "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert ok.returncode == 0 and json.loads(ok.stdout)["points"] == 110_000
    (laz_project / "bad.toml").write_text(
        small_pipeline_toml.replace('type = "triangulate"', 'type = "triangle"')
    )
    bad = subprocess.run(
        [sys.executable, "-m", "tin", "run", laz_project / "bad.toml"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and 'did you mean "triangulate"?' in bad.stderr
    assert "Traceback" not in bad.stderr


def test_old_option_keys_are_refused(laz_project, capsys):
    code, out, err = tin(
        capsys, "run", laz_project / "p.toml", "--dry-run", "--set", "triangulate.duplicates=mean"
    )
    assert code == 2 and 'key "duplicates"' in err


def test_max_edge_argument_takes_a_length_auto_or_none():
    import argparse

    from tin.cli.main import max_edge_arg

    assert max_edge_arg("20") == 20.0
    assert max_edge_arg("auto") == "auto" and max_edge_arg("None") == "none"
    with pytest.raises(argparse.ArgumentTypeError, match="auto or none"):
        max_edge_arg("far")


def test_a_reader_that_leaves_early_ends_the_command_quietly(sample_laz):
    """``tin info --json FILE | head -1``: the pipe closes before tin writes. tin stops
    with 141 (128 + SIGPIPE, as a command killed by it) and no error or traceback."""
    from pathlib import Path

    env = {"PYTHONPATH": str(Path(__file__).parents[2]), "PATH": "/usr/bin:/bin"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "tin", "info", str(sample_laz), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader is gone before tin has written anything
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert err == ""

"""The ``simplify`` stage: up-front validation (key and value in the message), its place
in the pipeline, what a tiled run refuses, and, through ``tin run`` in a real process with
the outputs read back by rasterio and trimesh, which writers see the simplified TIN."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import rasterio
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

import tin
from tin.pipeline import ConfigError, pipeline_from_dict, run_pipeline

REPO = Path(__file__).resolve().parents[2]


def stages(csv: Path, *middle: dict, writers: list[dict] | None = None) -> list[dict]:
    return [
        {"type": "read.text", "path": str(csv)},
        {"type": "triangulate"},
        *middle,
        *(writers or [{"type": "write.mesh", "path": "m.ply"}]),
    ]


def problems(tmp_path: Path, data: dict) -> list[str]:
    with pytest.raises(ConfigError) as caught:
        pipeline_from_dict(data, base_dir=tmp_path, source="p.toml")
    return [str(p) for p in caught.value.problems]


@pytest.mark.parametrize(
    ("options", "key", "text"),
    [
        ({"max_error": 0}, "max_error", "must be greater than 0, got 0"),
        ({"max_error": -1.5}, "max_error", "must be greater than 0, got -1.5"),
        ({"max_error": math.nan}, "max_error", "must be a number, not nan"),
        ({"max_error": "0.1"}, "max_error", "must be a number, got a string '0.1'"),
        ({"max_triangles": 0}, "max_triangles", "must be at least 1, got 0"),
        ({"max_vertices": 2.5}, "max_vertices", "must be an integer, got a number 2.5"),
        ({"max_error": 1, "apply_to": "rasters"}, "apply_to", "must be one of 'mesh', 'all'"),
        ({}, "max_error", "needs max_error, max_triangles or max_vertices"),
        ({"max_eror": 1}, "max_eror", 'did you mean "max_error"?'),
    ],
)
def test_bad_options_are_refused_up_front_with_key_and_value(
    tmp_path, sample_ground_csv, options, key, text
):
    data = {"stages": stages(sample_ground_csv, {"type": "simplify", **options})}
    found = problems(tmp_path, data)
    assert any(f'stage 3 (simplify): key "{key}": ' in p and text in p for p in found), found


def test_simplify_goes_after_triangulate_and_before_the_writers(tmp_path, sample_ground_csv):
    read, tri, write = stages(sample_ground_csv)
    simplify = {"type": "simplify", "max_error": 0.1}
    found = problems(tmp_path, {"stages": [read, simplify, tri, write]})
    assert any("stage 2 (simplify)" in p and "needs a TIN" in p for p in found), found
    found = problems(tmp_path, {"stages": [read, tri, write, simplify]})
    assert any("simplify must come before the writers" in p for p in found), found
    found = problems(tmp_path, {"stages": [read, tri, simplify, dict(simplify), write]})
    assert any("already simplified by stage 3" in p for p in found), found


def _tiled(laz: Path, simplify: dict, *writers: dict, **tri: object) -> dict:
    return {
        "pipeline": {"tile_size": 500.0},
        "stages": [
            {"type": "read.las", "path": str(laz)},
            {"type": "triangulate", **tri},
            {"type": "simplify", **simplify},
            *writers,
        ],
    }


_TILE_MESH = {"type": "write.mesh", "path": "mesh/tin_{tile}.ply"}


@pytest.mark.parametrize(
    ("simplify", "writers", "expected"),
    [
        ({"max_error": 0.1, "max_triangles": 100}, [_TILE_MESH],
         'key "max_triangles": max_triangles is not available in a tiled run (each tile is '
         "simplified to max_error on its own); give max_error only, or run in memory"),
        ({"max_vertices": 100}, [_TILE_MESH],
         'key "max_error": a tiled run simplifies each tile to max_error: give it'),
        ({"max_error": 0.1, "apply_to": "all"}, [_TILE_MESH],
         'key "apply_to": "all" is not available in a tiled run (its rasters come from the '
         'full TIN); use "mesh", or run in memory'),
        ({"max_error": 0.1}, [{"type": "write.raster", "path": "dem.tif", "resolution": 5.0}],
         'key "type": a tiled run simplifies its tile meshes: add a write.mesh stage '
         '(e.g. path = "mesh/tin_{tile}.ply"), or remove simplify'),
    ],
)  # fmt: skip
def test_what_a_tiled_simplify_refuses_up_front(tmp_path, sample_laz, simplify, writers, expected):
    found = problems(tmp_path, _tiled(sample_laz, simplify, *writers))
    assert any(p.startswith("p.toml: stage 3 (simplify): ") and p.endswith(expected)
               for p in found), found  # fmt: skip
    if "max_vertices" in simplify:  # and the count limit itself
        assert any('key "max_vertices": max_vertices is not available' in p for p in found)


def test_a_tiled_simplify_with_constraints_is_accepted(tmp_path, sample_laz):
    """Simplified tile meshes with breaklines (refused before) pass the checks: the
    pipeline is tiled, with the breaklines and the max_error of its tile meshes."""
    lines = REPO / "data_samples" / "autzen_breaklines.gpkg"
    data = _tiled(sample_laz, {"max_error": 0.1}, _TILE_MESH, breaklines=str(lines))
    pipeline = pipeline_from_dict(data, base_dir=tmp_path, source="p.toml")
    assert pipeline.tiled


def test_simplify_after_a_constrained_triangulate_keeps_the_breaklines(tmp_path, sample_dem):
    """A DEM read as it is would go to the grid kernel, which knows no constraints: with
    breaklines the stage simplifies the constrained TIN instead. The PLY read back with
    trimesh is the in-process TIN.simplify of the constrained TIN (same vertices), and
    every breakline vertex is a vertex of it."""
    from tin.io import read_lines

    breaklines = REPO / "data_samples" / "autzen_breaklines.gpkg"
    data = {
        "pipeline": {"output_dir": str(tmp_path)},
        "stages": [
            {"type": "read.raster", "path": str(sample_dem)},
            {"type": "triangulate", "breaklines": str(breaklines)},
            {"type": "simplify", "max_error": 1.0},
            {"type": "write.mesh", "path": "m.ply"},
        ],
    }
    result = run_pipeline(pipeline_from_dict(data, base_dir=tmp_path, source="p.toml"))
    mesh = trimesh.load(tmp_path / "m.ply", process=False)
    with rasterio.open(sample_dem) as src:
        band = src.read(1, masked=True)
        rows, cols = np.nonzero(~np.ma.getmaskarray(band))
        x, y = src.xy(rows, cols)
        xyz = np.column_stack([x, y, band.data[rows, cols]]).astype(np.float64)
    full = tin.TIN.from_points(xyz, breaklines=str(breaklines), crs="EPSG:2994")
    small = full.simplify(1.0)
    assert result.max_error == small.max_error <= 1.0
    assert len(mesh.vertices) == small.n_vertices and len(mesh.faces) == small.n_triangles
    got = {tuple(p) for p in np.round(np.asarray(mesh.vertices)[:, :2], 3).tolist()}
    assert got == {tuple(p) for p in np.round(small.vertices[:, :2], 3).tolist()}
    lines = read_lines(breaklines, crs="EPSG:2994")
    ends = np.vstack([line.coords[:, :2] for line in lines])
    assert all(tuple(p) in got for p in np.round(ends, 3).tolist())


def test_apply_to_all_warns_about_max_edge_auto(tmp_path, sample_ground_csv):
    from tin.errors import ConfigWarning

    writers = [{"type": "write.raster", "path": "dem.tif", "resolution": 10.0}]
    simplify = {"type": "simplify", "max_error": 0.5, "apply_to": "all"}
    data = {"stages": stages(sample_ground_csv, simplify, writers=writers)}
    with pytest.warns(ConfigWarning, match='stage 4 \\(write.raster\\): key "max_edge"'):
        pipeline_from_dict(data, base_dir=tmp_path, source="p.toml")
    simplify["apply_to"] = "mesh"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pipeline_from_dict(data, base_dir=tmp_path, source="p.toml")


def test_stages_command_documents_simplify():
    done = subprocess.run(
        [sys.executable, "-m", "tin", "stages", "simplify"],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
    )
    assert done.returncode == 0
    for key in ("max_error", "max_triangles", "max_vertices", "apply_to"):
        assert key in done.stdout


def _run(tmp_path: Path, name: str, csv: Path, simplify: str) -> Path:
    out = tmp_path / name
    toml = f"""
[pipeline]
output_dir = "{out}"
resolution = 10.0
max_edge = "none"

[[stages]]
type = "read.text"
path = "{csv}"

[[stages]]
type = "triangulate"
{simplify}
[[stages]]
type = "write.mesh"
path = "mesh.ply"

[[stages]]
type = "write.raster"
path = "dem.tif"
"""
    config = tmp_path / f"{name}.toml"
    config.write_text(toml)
    done = subprocess.run(
        [sys.executable, "-m", "tin", "run", config, "-q"],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
    )
    assert done.returncode == 0, done.stderr
    return out


def test_apply_to_mesh_keeps_the_full_tins_raster_and_all_does_not(tmp_path, sample_ground_csv):
    full = _run(tmp_path, "full", sample_ground_csv, "")
    stage = '[[stages]]\ntype = "simplify"\nmax_error = 0.5\n'
    mesh_only = _run(tmp_path, "mesh", sample_ground_csv, stage)
    everywhere = _run(tmp_path, "all", sample_ground_csv, stage + 'apply_to = "all"\n')

    def raster(folder: Path) -> np.ndarray:
        with rasterio.open(folder / "dem.tif") as src:
            return src.read(1)

    def vertices(folder: Path) -> int:
        return len(trimesh.load(folder / "mesh.ply", process=False).vertices)

    reference = raster(full)
    np.testing.assert_array_equal(raster(mesh_only), reference)
    simplified = raster(everywhere)
    both = ~np.isnan(reference)
    np.testing.assert_array_equal(np.isnan(simplified), ~both)  # one hull, no max_edge
    difference = np.abs(simplified[both] - reference[both])
    assert difference.max() > 0.01  # a different surface ...
    # ... which is the simplified TIN's (the bound holds at the vertices, not between)
    xyz = np.loadtxt(sample_ground_csv, delimiter=",", skiprows=1)
    small = tin.TIN.from_points(xyz).simplify(0.5)
    with rasterio.open(everywhere / "dem.tif") as src:
        expected = small.rasterize(10.0, max_edge=None, bounds=tuple(src.bounds)).data
    np.testing.assert_allclose(simplified, expected.astype(np.float32), rtol=0, atol=1e-3)
    assert vertices(full) == 9_395
    assert vertices(mesh_only) == vertices(everywhere) < 9_395 / 2


@settings(max_examples=60, deadline=None)
@given(
    value=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-10, 10),
        st.text(max_size=4),
        st.booleans(),
        st.lists(st.floats(), max_size=2),
    )
)
def test_any_max_error_is_accepted_only_when_positive_and_finite(tmp_path_factory, value):
    csv = REPO / "data_samples" / "autzen_ground.csv"
    data = {"stages": stages(csv, {"type": "simplify", "max_error": value})}
    good = (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and value > 0
    )
    base = tmp_path_factory.getbasetemp()
    if good:
        pipe = pipeline_from_dict(data, base_dir=base, source="p.toml")
        assert pipe.stages[2].options["max_error"] == float(value)
    else:
        found = problems(base, data)
        assert len(found) == 1 and 'key "max_error": ' in found[0], found


def test_a_count_below_the_hulls_stops_the_run_as_a_config_error(tmp_path, sample_ground_csv):
    simplify = {"type": "simplify", "max_error": 0.1, "max_vertices": 3}
    data = {
        "pipeline": {"output_dir": str(tmp_path / "out")},
        "stages": stages(sample_ground_csv, simplify),
    }
    pipe = pipeline_from_dict(data, base_dir=tmp_path, source="p.toml")
    with pytest.raises(ConfigError) as caught:
        run_pipeline(pipe)
    (problem,) = caught.value.problems
    assert problem.key == "max_vertices" and problem.stage == "stage 3 (simplify)"
    assert "the smallest possible max_vertices is 21" in problem.message
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []

"""Validation of a whole pipeline before any work starts.

:func:`build_pipeline` checks the document's structure, applies ``--set`` overrides,
checks every stage's type, keys and values, the order of stages, that inputs exist and
that outputs can be written. It collects every problem and raises one
:class:`~tin.pipeline.errors.ConfigError` holding them all, naming file, stage and key,
with a "did you mean" for near misses. Settings that are valid but have no effect (the
``idw_*`` options with another method, tiled-run settings in a run that is not tiled)
raise a :class:`~tin.errors.ConfigWarning` each. Nothing is read or written: checks
that need the machine (free space, the scheduler, the work folder) are
:mod:`tin.pipeline.preflight`'s. The one exception: the vector files of a triangulate
stage's breaklines, boundary, holes and lakes are read here, every feature checked
(:mod:`tin.pipeline.constraints`), before any point is read.
"""

from __future__ import annotations

import importlib.util
import math
import os
import warnings
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

from tin._files import input_file_problem, link_target, user_writable
from tin.errors import ConfigWarning
from tin.io.las import NOISE_CLASSES
from tin.pipeline.config import Document, Override
from tin.pipeline.constraints import CONSTRAINT_KEYS, check_sources, points_crs
from tin.pipeline.errors import ConfigError, Problem
from tin.pipeline.model import Pipeline, Stage
from tin.pipeline.spec import INHERITED, PIPELINE_OPTIONS, REQUIRED, STAGES, StageSpec
from tin.raster.grid import is_whole_cells
from tin.suggest import closest, did_you_mean

__all__ = ["build_pipeline"]


class _Collector:
    def __init__(self, source: str):
        self.source = source
        self.problems: list[Problem] = []
        self.warnings: list[Problem] = []  # valid settings without effect: warned when valid

    def add(self, stage: str | None, key: str | None, message: str) -> None:
        self.problems.append(Problem(self.source, stage, key, message))

    def warn(self, stage: str | None, key: str | None, message: str) -> None:
        self.warnings.append(Problem(self.source, stage, key, message))


def build_pipeline(
    doc: Document, overrides: Iterable[Override] = (), *, cwd: Path | None = None
) -> Pipeline:
    """Validate ``doc`` with ``overrides`` applied; return the :class:`Pipeline` or raise."""
    cwd = Path.cwd() if cwd is None else Path(cwd)
    out = _Collector(doc.source)
    for key in doc.extra_keys:
        out.add(
            None,
            key,
            "unknown top-level key (a pipeline has [pipeline] and [[stages]])"
            + did_you_mean(key, ("pipeline", "stages")),
        )
    settings = _structure_settings(doc, out)
    raw_stages = _structure_stages(doc, out)
    _apply_overrides(doc, settings, raw_stages, list(overrides), out)
    given = set(settings)
    settings = _check_settings(doc, settings, cwd, out)
    stages = [_check_stage(doc, i, raw, settings, cwd, out) for i, raw in enumerate(raw_stages)]
    known = [s for s in stages if s is not None]
    _check_names(known, out)
    if len(known) == len(stages) and stages:  # order is only meaningful with every type known
        _check_order(known, out)
    _check_files(known, out, overwrite=bool(settings.get("overwrite")))
    settings["tiled"] = _is_tiled(known, settings)
    if settings["tiled"]:
        _check_tiled(known, out)
    else:
        _check_constraints(known, out)
    _check_tiled_settings(settings, given, known, out)
    _check_layouts(known, out, tiled=settings["tiled"])
    if out.problems:
        raise ConfigError(out.problems)
    for problem in out.warnings:
        warnings.warn(ConfigWarning(problem), stacklevel=2)
    return Pipeline(source=doc.source, base_dir=doc.base_dir, settings=settings, stages=known)


# ---------------------------------------------------------------------------- structure
def _structure_settings(doc: Document, out: _Collector) -> dict:
    if not isinstance(doc.settings, dict):
        out.add("[pipeline]", None, f"must be a table, got {doc.settings!r}")
        return {}
    return dict(doc.settings)


def _structure_stages(doc: Document, out: _Collector) -> list[dict]:
    stages = doc.stages
    if not isinstance(stages, list):
        out.add(None, "stages", "must be an array of tables ([[stages]])")
        return []
    if not stages:
        out.add(
            None,
            "stages",
            "the pipeline has no stages; add [[stages]] tables "
            "(read -> filters -> triangulate -> writers)",
        )
    result: list[dict] = []
    for i, raw in enumerate(stages, start=1):
        if not isinstance(raw, dict):
            out.add(f"stage {i}", None, f"must be a table with a type, got {raw!r}")
            result.append({})
        else:
            result.append(dict(raw))
    return result


def _stage_ref(raw: dict) -> str | None:
    name = raw.get("name")
    if isinstance(name, str) and name:
        return name
    kind = raw.get("type")
    return kind if isinstance(kind, str) else None


def _apply_overrides(
    doc: Document,
    settings: dict,
    raw_stages: list[dict],
    overrides: list[Override],
    out: _Collector,
) -> None:
    refs = [_stage_ref(raw) for raw in raw_stages]
    for ov in overrides:
        where = f"--set {ov.text}"
        if ov.ref == "pipeline":
            settings[ov.key] = ov.value
            doc.from_cli.add((None, ov.key))
            continue
        if ov.ref.isdigit():
            index = int(ov.ref) - 1
            if not 0 <= index < len(raw_stages):
                out.add(
                    where,
                    None,
                    f"there is no stage {ov.ref} (the pipeline has {len(raw_stages)} stages)",
                )
                continue
        else:
            matches = [i for i, r in enumerate(refs) if r == ov.ref]
            if not matches:
                by_type = [i for i, raw in enumerate(raw_stages) if raw.get("type") == ov.ref]
                matches = by_type
            if not matches:
                names = [r for r in refs if r] + ["pipeline"]
                out.add(
                    where,
                    None,
                    f"no stage is called {ov.ref!r} (stages: "
                    f"{', '.join(r for r in refs if r)})" + did_you_mean(ov.ref, names),
                )
                continue
            if len(matches) > 1:
                out.add(
                    where,
                    None,
                    f"{len(matches)} stages match {ov.ref!r}; use the stage "
                    f"name or number ({', '.join(str(i + 1) for i in matches)})",
                )
                continue
            index = matches[0]
        raw_stages[index][ov.key] = ov.value
        doc.from_cli.add((index, ov.key))


def _resolve(value: str, base: Path) -> Path:
    path = Path(value).expanduser()
    return Path(os.path.abspath(path if path.is_absolute() else base / path))


def _note(doc: Document, index: int | None, key: str) -> str:
    return " (set with --set)" if (index, key) in doc.from_cli else ""


# ---------------------------------------------------------------------------- settings
def _check_settings(doc: Document, settings: dict, cwd: Path, out: _Collector) -> dict:
    where = "[pipeline]"
    result = {}
    for key, value in settings.items():
        if key not in PIPELINE_OPTIONS:
            out.add(
                where,
                key,
                "unknown setting" + _note(doc, None, key) + did_you_mean(key, PIPELINE_OPTIONS),
            )
            continue
        checked, problem = PIPELINE_OPTIONS[key].check(value)
        if problem:
            out.add(where, key, problem + _note(doc, None, key))
        else:
            result[key] = checked
    for key, opt in PIPELINE_OPTIONS.items():
        result.setdefault(key, opt.default)
    base = cwd if (None, "output_dir") in doc.from_cli else doc.base_dir
    result["output_dir"] = _resolve(result["output_dir"], base)
    return result


# ---------------------------------------------------------------------------- stages
def _check_stage(
    doc: Document, i: int, raw: dict, settings: dict, cwd: Path, out: _Collector
) -> Stage | None:
    number = i + 1
    kind = raw.get("type")
    name = raw.get("name")
    label = f'stage {number} "{name}"' if isinstance(name, str) and name else f"stage {number}"
    if kind is None:
        if raw:
            out.add(label, "type", "missing: every stage needs a type, one of " + ", ".join(STAGES))
        return None
    if not isinstance(kind, str) or kind not in STAGES:
        out.add(
            label,
            "type",
            f"unknown stage type {kind!r}"
            + _note(doc, i, "type")
            + (did_you_mean(kind, STAGES) if isinstance(kind, str) else "")
            + f" (types: {', '.join(STAGES)})",
        )
        return None
    spec = STAGES[kind]
    label = f"{label} ({kind})"
    options, bad = _check_given(doc, i, label, spec, raw, out)
    _fill_defaults(label, spec, options, bad, settings, out)
    _resolve_paths(doc, i, spec, options, settings, cwd)
    given = {k for k in raw if k in spec.options}
    _check_combinations(label, kind, options, given, out)
    return Stage(number=number, type=kind, spec=spec, options=options)


def _check_given(
    doc: Document, i: int, label: str, spec: StageSpec, raw: dict, out: _Collector
) -> tuple[dict[str, Any], set[str]]:
    """The checked values of the keys given on the stage, and the keys that failed."""
    options: dict[str, Any] = {}
    bad: set[str] = set()
    for key, value in raw.items():
        if key == "type":
            continue
        if key not in spec.options:
            out.add(
                label,
                key,
                f"not an option of {spec.type}" + _note(doc, i, key) + _key_hint(key, spec),
            )
            continue
        checked, problem = spec.options[key].check(value)
        if problem:
            out.add(label, key, problem + _note(doc, i, key))
            bad.add(key)
        else:
            options[key] = checked
    return options, bad


def _fill_defaults(
    label: str, spec: StageSpec, options: dict, bad: set[str], settings: dict, out: _Collector
) -> None:
    """Give every option not set a value: its default, the [pipeline] setting, or a problem."""
    for key, opt in spec.options.items():
        if key in options:
            continue
        if key in bad:  # already reported; keep a harmless value so later checks can run
            options[key] = None if opt.default in (REQUIRED, INHERITED) else opt.default
            continue
        if opt.default is REQUIRED:
            out.add(label, key, f"missing: {spec.type} needs {key} ({opt.help})")
        elif opt.default is INHERITED:
            inherited = settings.get(key)
            if inherited is None and key == "resolution":
                out.add(label, key, "missing: set resolution on this stage or in [pipeline]")
            options[key] = inherited
        else:
            options[key] = opt.default


def _key_hint(key: str, spec: StageSpec) -> str:
    near = closest(key, spec.options)
    if near:
        return f'; did you mean "{near}"?'
    owners = [t for t, s in STAGES.items() if key in s.options and key != "name"]
    if owners:
        return f" (it is an option of {', '.join(owners)})"
    return f" (options: {', '.join(k for k in spec.options)})"


def _resolve_paths(
    doc: Document, i: int, spec: StageSpec, options: dict, settings: dict, cwd: Path
) -> None:
    for key, opt in spec.options.items():
        value = options.get(key)
        if opt.path is None or not isinstance(value, str | list | tuple):
            continue
        if opt.path == "vectors" and isinstance(value, tuple):
            base = cwd if (i, key) in doc.from_cli else doc.base_dir
            options[key] = tuple(replace(v, path=_resolve(v.path, base)) for v in value)
        elif opt.path == "input" and isinstance(value, str | list):
            base = cwd if (i, key) in doc.from_cli else doc.base_dir
            if isinstance(value, list):
                options[key] = [_resolve(v, base) for v in value]
            else:
                options[key] = _resolve(value, base)
        elif isinstance(value, str):
            options[key] = _resolve(value, settings["output_dir"])


def _check_combinations(
    label: str, kind: str, options: dict, given: set[str], out: _Collector
) -> None:
    requires = STAGES[kind].requires
    if requires is not None and importlib.util.find_spec(requires) is None:
        out.add(
            label,
            "type",
            f"{kind} needs {requires}, which is not installed "
            "(pip install 'tin[filters]'; on Debian also apt-get install libusb-1.0-0)",
        )
    if kind == "read.las":
        wanted = options.get("classes")
        if isinstance(wanted, tuple) and options.get("exclude_noise") is True:
            noise = sorted(set(wanted) & set(NOISE_CLASSES))
            if noise:
                out.add(
                    label,
                    "classes",
                    f"keeps noise class {noise} but exclude_noise is "
                    "true; set exclude_noise = false to keep noise points",
                )
    if kind == "simplify" and all(options.get(k) is None for k in _SIMPLIFY_LIMITS):
        if not given & set(_SIMPLIFY_LIMITS):  # a bad value is reported already
            out.add(
                label,
                "max_error",
                "missing: simplify needs max_error, max_triangles or max_vertices",
            )
    if kind == "write.png" and isinstance(options.get("cmap"), str):
        from matplotlib import colormaps

        if options["cmap"] not in colormaps:
            out.add(
                label,
                "cmap",
                f"{options['cmap']!r} is not a matplotlib colour map"
                + did_you_mean(options["cmap"], list(colormaps)),
            )
    if kind == "write.raster":
        method = options.get("method")
        for key in sorted(k for k in given if k.startswith("idw_")):
            if method != "idw" and isinstance(method, str):
                out.warn(
                    label, key, f'applies to method "idw" only; ignored with method "{method}"'
                )
        band = options.get("band")
        for key in sorted(given & set(_BAND_OPTIONS)):
            if isinstance(band, str) and band not in _BAND_OPTIONS[key]:
                names = [f'"{b}"' for b in _BAND_OPTIONS[key]]
                bands = (
                    f"band {names[0]}"
                    if len(names) == 1
                    else (f"bands {', '.join(names[:-1])} and {names[-1]}")
                )
                out.warn(label, key, f'applies to {bands} only; ignored with band "{band}"')
        dtype = options.get("dtype", "float32")
        nodata = options.get("nodata")
        if isinstance(dtype, str) and not dtype.startswith("float") and isinstance(nodata, float):
            if math.isnan(nodata):
                out.add(
                    label,
                    "nodata",
                    f"is nan, which {dtype} cannot hold; set an integer "
                    "nodata such as -9999 (or 0 for unsigned types)",
                )
            elif not nodata.is_integer():
                out.add(label, "nodata", f"{nodata:g} is not an integer, which {dtype} needs")
            elif (span := _integer_range(dtype)) and not span[0] <= nodata <= span[1]:
                out.add(
                    label,
                    "nodata",
                    f"{nodata:g} is beyond the range of {dtype} ({span[0]} to {span[1]})",
                )
        bounds, res = options.get("bounds"), options.get("resolution")
        if isinstance(bounds, tuple) and isinstance(res, float):
            for what, span in (("width", bounds[2] - bounds[0]), ("height", bounds[3] - bounds[1])):
                cells = span / res
                if not is_whole_cells(cells):
                    out.add(
                        label,
                        "bounds",
                        f"{what} {span:g} is not a whole number of cells "
                        f"of resolution {res:g} ({cells:.4f} cells)",
                    )


_SIMPLIFY_LIMITS = ("max_error", "max_triangles", "max_vertices")


# ---------------------------------------------------------------------------- pipeline
# write.raster options that only some bands read: set for another band, they do nothing
_BAND_OPTIONS = {
    "units": ("slope",),
    "azimuth": ("hillshade",),
    "altitude": ("hillshade",),
    "slope_method": ("slope", "aspect", "hillshade"),
}


def _integer_range(dtype: str) -> tuple[int, int] | None:
    """The smallest and largest value of an integer sample type (``"uint8"``...), else
    ``None``: a nodata outside it could not be written once the raster is computed."""
    import numpy as np

    try:
        info = np.iinfo(dtype)
    except (TypeError, ValueError):
        return None
    return int(info.min), int(info.max)


def _check_names(stages: list[Stage], out: _Collector) -> None:
    seen: dict[str, Stage] = {}
    for stage in stages:
        name = stage.name
        if name is not None:
            if name == "pipeline":
                out.add(stage.label, "name", '"pipeline" is reserved for the [pipeline] settings')
            elif name.isdigit():
                out.add(
                    stage.label, "name", "must not be a number (numbers refer to stage positions)"
                )
            elif name in STAGES and name != stage.type:
                out.add(stage.label, "name", f"{name!r} is a stage type; choose another name")
            if name in seen:
                out.add(
                    stage.label,
                    "name",
                    f"stages {seen[name].number} and {stage.number} "
                    f"are both called {name!r}; names must be unique",
                )
            seen.setdefault(name, stage)


def _check_order(stages: list[Stage], out: _Collector) -> None:
    readers = [s for s in stages if s.category == "read"]
    if not readers:
        out.add(
            None, "stages", "the pipeline has no read stage (read.las, read.text or read.raster)"
        )
    elif stages[0].category != "read":
        out.add(stages[0].label, "type", "the first stage must be a read stage")
    for extra in readers[1:]:
        out.add(
            extra.label,
            "type",
            f"a pipeline reads one input; stage {readers[0].number} already reads",
        )
    tri = [s for s in stages if s.category == "triangulate"]
    for extra in tri[1:]:
        out.add(
            extra.label, "type", f"the points are already triangulated by stage {tri[0].number}"
        )
    tri_at = tri[0].number if tri else None
    for stage in stages:
        if stage.category == "filter" and tri_at is not None and stage.number > tri_at:
            out.add(stage.label, "type", f"filters must come before triangulate (stage {tri_at})")
        if stage.spec.needs == "tin" and (tri_at is None or stage.number < tri_at):
            out.add(stage.label, "type", "needs a TIN: put a triangulate stage before it")
    _check_simplify_order(stages, out)
    if not any(s.category == "write" for s in stages):
        out.add(
            None,
            "stages",
            "the pipeline writes nothing; add a write.* stage "
            "(write.raster, write.mesh, write.las, write.png)",
        )


def _check_simplify_order(stages: list[Stage], out: _Collector) -> None:
    """One simplify stage at most, after triangulate (its ``needs``) and before every
    writer of the TIN (which TIN a writer sees must not depend on where it stands)."""
    simplify = [s for s in stages if s.type == "simplify"]
    for extra in simplify[1:]:
        out.add(extra.label, "type", f"the TIN is already simplified by stage {simplify[0].number}")
    if not simplify:
        return
    first = simplify[0]
    if first.options.get("apply_to") == "all":
        for writer in stages:
            if writer.number > first.number and writer.options.get("max_edge") == "auto":
                out.warn(
                    writer.label,
                    "max_edge",
                    '"auto" is 10 x the mean spacing of the simplified TIN\'s vertices, '
                    "which its large flat triangles exceed (they become nodata); with "
                    'simplify apply_to = "all" set max_edge to a length or "none"',
                )
    early = [s for s in stages if s.spec.needs == "tin" and s.category == "write"]
    early = [s for s in early if s.number < first.number]
    if early:
        out.add(
            first.label,
            "type",
            "simplify must come before the writers of the TIN (right after triangulate); "
            f"{early[0].label} comes before it",
        )


def is_multi_input(value: Any) -> bool:
    """Whether a reader's ``path`` names several files: a list, a glob or a folder."""
    if isinstance(value, list):
        return True
    return isinstance(value, Path) and (any(c in str(value) for c in "*?[") or value.is_dir())


def _is_tiled(stages: list[Stage], settings: dict) -> bool:
    """A run is tiled when ``tile_size`` is set or its LAS reader reads several files."""
    if settings.get("tile_size") is not None:
        return True
    return any(s.type == "read.las" and is_multi_input(s.options.get("path")) for s in stages)


_TILED_STAGES = ("read.las", "triangulate", "simplify", "write.raster", "write.mesh", "write.png")
_ONE_GRID = ("resolution", "bounds", "max_edge")  # write.raster options a tiled run shares


def _check_tiled(stages: list[Stage], out: _Collector) -> None:
    """A tiled run reads LAS/LAZ files, triangulates and writes rasters on one grid."""
    rasters = [s for s in stages if s.type in ("write.raster", "write.png")]
    for stage in stages:
        if stage.type == "simplify":
            _check_tiled_simplify(stage, stages, out)
        elif stage.type not in _TILED_STAGES:
            out.add(
                stage.label,
                "type",
                f"{stage.type} is not available in a tiled run (a tiled run has the stages "
                f"{', '.join(_TILED_STAGES)}); remove tile_size and read one file to use it",
            )
    for stage in stages:
        if stage.type == "read.las" and stage.options.get("crs_out") is not None:
            out.add(
                stage.label,
                "crs_out",
                "reprojection is not available in a tiled run; reproject the files first "
                "(e.g. with pdal translate or las2las)",
            )
    for stage in rasters:
        method = stage.options.get("method", "linear")
        if method in ("nearest", "idw"):
            out.add(
                stage.label,
                "method",
                f"method = {method!r} is not available in a tiled run yet (tiles certify "
                "the facets and natural neighbours only); use linear, natural or laplace, "
                "or remove tile_size to run in memory",
            )
    meshes = [s for s in stages if s.type == "write.mesh"]
    for stage in meshes:
        path = stage.options.get("path")
        if isinstance(path, Path) and ("{tile}" not in path.name or path.suffix.lower() != ".ply"):
            out.add(
                stage.label,
                "path",
                "a tiled run writes one PLY per tile: the name needs {tile}, e.g. "
                '"mesh/tin_{tile}.ply"',
            )
    for stage in meshes[1:]:
        out.add(stage.label, "type", "a tiled run writes one set of tile meshes")
    if not rasters and not meshes:
        out.add(None, "stages", "a tiled run writes rasters: add a write.raster stage")
    for stage in rasters[1:]:
        for key in _ONE_GRID:
            if stage.options.get(key) != rasters[0].options.get(key):
                out.add(
                    stage.label,
                    key,
                    f"the rasters of a tiled run share one grid: {key} differs from "
                    f"{rasters[0].label} ({stage.options.get(key)!r} vs "
                    f"{rasters[0].options.get(key)!r})",
                )


def _check_tiled_simplify(stage: Stage, stages: list[Stage], out: _Collector) -> None:
    """A tiled run simplifies its tile meshes, each to ``max_error`` (seams shared by the
    neighbours, :mod:`tin.tiling.seams`): it needs write.mesh and max_error, and takes
    neither count limits nor ``apply_to = "all"`` (its rasters come from the full TIN)."""
    o = stage.options
    if not any(s.type == "write.mesh" for s in stages):
        out.add(
            stage.label,
            "type",
            "a tiled run simplifies its tile meshes: add a write.mesh stage "
            '(e.g. path = "mesh/tin_{tile}.ply"), or remove simplify',
        )
    if o.get("max_error") is None and not any(o.get(k) is not None for k in _SIMPLIFY_LIMITS):
        return  # reported already: simplify needs one of them
    if o.get("max_error") is None:
        out.add(stage.label, "max_error", "a tiled run simplifies each tile to max_error: give it")
    for key in ("max_triangles", "max_vertices"):
        if o.get(key) is not None:
            out.add(
                stage.label,
                key,
                f"{key} is not available in a tiled run (each tile is simplified to "
                "max_error on its own); give max_error only, or run in memory",
            )
    if o.get("apply_to") == "all":
        out.add(
            stage.label,
            "apply_to",
            '"all" is not available in a tiled run (its rasters come from the full TIN); '
            'use "mesh", or run in memory',
        )


_TILED_ONLY = ("buffer", "workers", "executor", "scheduler", "on_error", "work_dir")


def _check_tiled_settings(
    settings: dict, given: set[str], stages: list[Stage], out: _Collector
) -> None:
    """The [pipeline] settings of tiled runs: each ignored (a warning) when the run is
    not tiled; a scheduler needs the Dask executor; a tile holds whole cells."""
    where = "[pipeline]"
    if not settings["tiled"]:
        for key in (k for k in _TILED_ONLY if k in given):
            out.warn(
                where,
                key,
                "applies to tiled runs only (set tile_size, or read several files); "
                "ignored in this run",
            )
    if settings.get("scheduler") is not None and settings.get("executor") != "dask":
        out.add(
            where,
            "scheduler",
            f'needs the Dask executor (executor = "dask", --executor dask); executor is '
            f"{settings.get('executor')!r}",
        )
    size = settings.get("tile_size")
    rasters = [s for s in stages if s.type in ("write.raster", "write.png")]
    res = rasters[0].options.get("resolution") if rasters else None
    if not settings["tiled"] or not isinstance(size, float) or not isinstance(res, float):
        return
    cells = size / res
    if cells < 1 and not is_whole_cells(cells):
        out.add(
            where,
            "tile_size",
            f"{size:g} is smaller than one cell of the rasters (resolution {res:g}); "
            "a tile is a whole number of cells",
        )
    elif not is_whole_cells(cells):
        lower, upper = math.floor(cells) * res, math.ceil(cells) * res
        out.add(
            where,
            "tile_size",
            f"{size:g} is not a whole number of cells of resolution {res:g} "
            f"({cells:.4g} cells); use {lower:g} or {upper:g}",
        )


def _check_layouts(stages: list[Stage], out: _Collector, *, tiled: bool) -> None:
    """``layout = "tiles"`` is a tiled run's, and writes a .vrt; a .vrt needs it."""
    for stage in stages:
        if stage.type != "write.raster" or not isinstance(stage.options.get("path"), Path):
            continue
        vrt = stage.options["path"].suffix.lower() == ".vrt"
        tiles = stage.options.get("layout") == "tiles"
        if tiles and not tiled:
            out.add(stage.label, "layout", '"tiles" needs a tiled run (set tile_size)')
        elif tiles != vrt:
            out.add(
                stage.label,
                "path",
                'layout = "tiles" writes a .vrt (with a GeoTIFF per tile beside it); '
                "a mosaic is a .tif",
            )


def _check_constraints(stages: list[Stage], out: _Collector) -> None:
    """The vector files of the triangulate stage's constraint keys: each read (in the
    points' CRS when known before reading), every problem under the stage and key."""
    reader = next((s for s in stages if s.category == "read"), None)
    for stage in stages:
        if stage.type != "triangulate":
            continue
        given = [k for k in CONSTRAINT_KEYS if stage.options.get(k)]
        if not given:
            continue
        for writer in stages:
            method = writer.options.get("method") if writer.type == "write.raster" else None
            if isinstance(method, str) and method != "linear":
                out.add(
                    writer.label,
                    "method",
                    f"method = {method!r} is not available with {', '.join(given)} (a "
                    'constrained TIN is interpolated along its facets): use "linear"',
                )
        crs = points_crs(reader) if reader is not None else None
        for key in given:
            for problem in check_sources(key, stage.options[key], crs):
                out.add(stage.label, key, problem)


def _check_inputs(stage: Stage, key: str, value: Any, out: _Collector) -> list[Path]:
    """The files a reader's ``path`` names (several for a list, glob or folder), each
    problem reported under the stage and key."""
    if not is_multi_input(value):
        return [value]
    from tin.errors import ReadError
    from tin.io.sources import expand_inputs

    try:
        return expand_inputs(value)
    except ReadError as exc:
        out.add(stage.label, key, str(exc))
        return []


def _check_files(stages: list[Stage], out: _Collector, *, overwrite: bool = False) -> None:
    inputs: dict[Path, Stage] = {}
    for stage in stages:
        for key, opt in stage.spec.options.items():
            value: Any = stage.options.get(key)
            if opt.path == "input" and stage.type == "read.las" and is_multi_input(value):
                for each in _check_inputs(stage, key, value, out):
                    inputs[_real(each)] = stage
                continue
            path = value
            if opt.path is None or not isinstance(path, Path):
                continue
            if opt.suffixes and path.suffix.lower() not in opt.suffixes:
                out.add(stage.label, key, f"{path.name!r} must end in {' or '.join(opt.suffixes)}")
            if opt.path == "input":
                problem = input_file_problem(path)
                if problem:
                    out.add(stage.label, key, f"input file {path}: {problem}")
                inputs[_real(path)] = stage
    written: dict[Path, Stage] = {}
    for stage in stages:
        if stage.category != "write" or not isinstance(stage.options.get("path"), Path):
            continue
        path = stage.options["path"]
        target = _real(path)  # a link is written through: what matters is its target
        problem = _output_problem(path, link_target(path), overwrite)
        if problem:
            out.add(stage.label, "path", problem)
        if target in written:
            out.add(stage.label, "path", f"{path} is also written by {written[target].label}")
        written.setdefault(target, stage)
        if target in inputs:
            out.add(
                stage.label,
                "path",
                f"{path} is the input of {inputs[target].label}; it would be overwritten",
            )


def _real(path: Path) -> Path:
    """``path`` with symbolic links resolved (the file a write would replace)."""
    return Path(os.path.realpath(path))


def _output_problem(path: Path, target: Path, overwrite: bool) -> str | None:
    """What stops ``path`` (whose links lead to ``target``) from being written, or None."""
    if target.is_dir():
        return f"output {path} is a folder"
    if target.exists() and not overwrite and not user_writable(target):
        return (
            f"output {path} exists and is read-only; set overwrite = true in [pipeline] "
            "(--overwrite on the command line) to replace it"
        )
    folder = target.parent
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        return f"cannot create output folder {folder}: {existing} is a file"
    if not os.access(existing, os.W_OK | os.X_OK):
        if existing == folder:
            return f"output folder {folder} is not writable"
        return f"cannot create output folder {folder}: {existing} is not writable"
    return None

"""What each stage type does when it runs.

Each function is named by the ``runner`` of its stage type's
:class:`~tin.pipeline.spec.StageSpec`. It takes the validated
:class:`~tin.pipeline.model.Stage` and the :class:`RunState` (points, TIN, staged
outputs, progress) and returns a one-line summary for the report. Writers never write a
final path: they write the temporary path the
:class:`~tin.pipeline.outputs.OutputStaging` gives them.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tin import filters, io
from tin.pipeline.constraints import read_constraints
from tin.pipeline.errors import PipelineError
from tin.pipeline.model import Stage
from tin.pipeline.outputs import OutputStaging
from tin.progress import Progress
from tin.surface.bands import RasterSpec
from tin.units import abbreviate

if TYPE_CHECKING:
    from tin.raster import Raster
    from tin.surface import TIN

__all__ = ["RunState"]

GROUND_OPTIONS = ("cell", "max_angle", "max_distance", "tolerance")
WATER_CLASSES = (9,)  # never ground; noise (7, 18) is dropped by the reader already
NO_GROUND_WARNING = "no ground (class 2) points in the file"


@dataclass
class RunState:
    """What the stages of one run share: the points, the TIN, counts and staged outputs."""

    staging: OutputStaging
    progress: Progress
    cloud: io.PointCloud | None = None
    tin: TIN | None = None
    rasters_total: int = 0  # in-memory rasters (write.png's two); write.raster counts rows
    advance_raster: Callable[[], None] | None = None
    counts: dict[str, int] = field(default_factory=dict)
    outputs: list[tuple[Stage, Path]] = field(default_factory=list)
    after_commit: list[Callable[[], None]] = field(default_factory=list)  # once outputs are final
    # The first stage that needs slope, aspect or hillshade, as (label, band): a
    # geographic CRS is refused right after reading, not after triangulating.
    needs_gradient: tuple[str, str] | None = None
    source: str = "<pipeline>"  # the pipeline file, for messages
    # Stages whose raster size the preflight estimated from the headers (the others are
    # checked against the free space once their grid is known).
    estimated: set[int] = field(default_factory=set)
    # The simplified TIN of a simplify stage: what write.mesh writes (apply_to = "mesh";
    # with "all" it replaces ``tin`` too), and the bound certified for it.
    mesh_tin: TIN | None = None
    max_error: float | None = None
    # A read.raster that read the file as it is (band 1, no bbox, z_range, z_factor or
    # reprojection): its path and CRS option, so simplify can run the grid kernel.
    raster_source: tuple[Path, Any] | None = None

    @property
    def points(self) -> io.PointCloud:
        """The points read so far (validation puts a read stage first)."""
        if self.cloud is None:
            raise RuntimeError("no points yet: a read stage must run first")
        return self.cloud

    @property
    def surface(self) -> TIN:
        """The TIN (validation puts triangulate before every stage that needs it)."""
        if self.tin is None:
            raise RuntimeError("no TIN yet: a triangulate stage must run first")
        return self.tin


# ---------------------------------------------------------------------------- readers
def _reader_kwargs(stage: Stage, names: tuple[str, ...]) -> dict[str, Any]:
    return {k: stage.options[k] for k in names if stage.options.get(k) is not None}


def read_las_stage(stage: Stage, state: RunState) -> str:
    o = stage.options
    kwargs = _reader_kwargs(stage, ("bbox", "z_range", "crs", "crs_out", "z_factor", "chunk_size"))
    classes = o["classes"] if isinstance(o["classes"], str) else list(o["classes"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cloud = io.read_las(
            o["path"],
            classes=classes,
            returns=o["returns"],
            exclude_noise=o["exclude_noise"],
            exclude_withheld=o["exclude_withheld"],
            check_bounds=o["check_bounds"],
            progress=state.progress.callback("reading"),
            **kwargs,
        )
    no_ground = classes == "auto" and cloud.stats.ground_class is False
    for w in caught:  # "all classes are used" is not true when we classify
        if not (no_ground and NO_GROUND_WARNING in str(w.message)):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if not no_ground:
        return _after_read(cloud, state)
    text = _after_read(cloud, state)
    return f"{text}; {_classify_read(cloud, state)}"


def _classify_read(cloud: io.PointCloud, state: RunState) -> str:
    """``classes = "auto"`` on a file without ground: keep the ground tin finds."""
    from tin.ground import classify

    water = np.isin(cloud.field("classification"), WATER_CLASSES)
    try:
        result = classify(cloud, exclude=water, progress=state.progress.callback("ground"))
    except ValueError as exc:
        raise PipelineError(f"read.las ({Path(cloud.source).name})", str(exc)) from None
    kept = int(np.count_nonzero(result.ground))
    note = (
        f"no ground class in {Path(cloud.source).name}: classified {kept:,} of "
        f"{len(cloud):,} points as ground"
    )
    cloud.stats.notes[:] = [n for n in cloud.stats.notes if not n.startswith("classes:")]
    cloud.stats.notes.append(note)
    state.cloud = cloud.take(np.flatnonzero(result.ground))
    state.counts["points_read"] = kept
    return note


def ground_stage(stage: Stage, state: RunState) -> str:
    from tin.ground import classify

    cloud = state.points
    params = {k: stage.options[k] for k in GROUND_OPTIONS if stage.options.get(k) is not None}
    try:
        result = classify(cloud, progress=state.progress.callback("ground"), **params)
    except ValueError as exc:
        raise PipelineError(stage.label, str(exc)) from None
    kept = np.flatnonzero(result.ground)
    state.cloud = cloud.take(kept)
    state.counts[f"removed:{stage.number}"] = len(cloud) - kept.size
    return (
        f"ground: kept {kept.size:,} of {len(cloud):,} points, removed {len(cloud) - kept.size:,}"
    )


def read_text_stage(stage: Stage, state: RunState) -> str:
    o = stage.options
    delimiter = None if o["delimiter"] == " " else o["delimiter"]
    cloud = io.read_text(
        o["path"],
        delimiter=delimiter,
        header=o["header"],
        columns=o["columns"],
        comment=o["comment"] or None,
        progress=state.progress.callback("reading"),
        **_reader_kwargs(stage, ("bbox", "z_range", "crs", "crs_out", "z_factor")),
    )
    return _after_read(cloud, state)


def read_raster_stage(stage: Stage, state: RunState) -> str:
    o = stage.options
    cloud = io.read_raster_points(
        o["path"],
        band_index=o["band_index"],
        progress=state.progress.callback("reading"),
        **_reader_kwargs(stage, ("bbox", "z_range", "crs", "crs_out", "z_factor")),
    )
    as_is = o["band_index"] == 1 and o["z_factor"] == 1.0
    as_is = as_is and all(o.get(k) is None for k in ("bbox", "z_range", "crs_out"))
    state.raster_source = (o["path"], o.get("crs")) if as_is else None
    return _after_read(cloud, state)


def _after_read(cloud: io.PointCloud, state: RunState) -> str:
    if state.needs_gradient is not None:
        from tin.errors import UnitsError
        from tin.units import require_projected_points

        label, band = state.needs_gradient
        try:
            require_projected_points(cloud.crs, band, cloud.xyz[:, :2])
        except UnitsError as exc:
            raise PipelineError(label, str(exc)) from None
    state.cloud = cloud
    stats = cloud.stats
    state.counts["points_in"] = stats.points_in_file
    state.counts["points_read"] = len(cloud)
    removed = [f"{name} {count:,}" for name, count in stats.removed.items() if count]
    text = f"{stats.points_in_file:,} in {Path(cloud.source).name}, kept {len(cloud):,}"
    if removed:
        text += f" (removed: {', '.join(removed)})"
    return text


# ---------------------------------------------------------------------------- filters
def _filter(
    run: Callable[..., filters.FilterResult], stage: Stage, state: RunState, **kwargs: Any
) -> str:
    cloud = state.points
    try:
        result = run(cloud.xyz, **kwargs)
    except ImportError as exc:
        raise PipelineError(stage.label, str(exc)) from None  # names open3d and tin[filters]
    state.cloud = filters.apply(cloud, result)
    state.counts[f"removed:{stage.number}"] = result.removed
    return str(result)


def thin_stage(stage: Stage, state: RunState) -> str:
    o = stage.options
    return _filter(
        filters.thin_grid, stage, state, cell_size=o["cell_size"], mode=o["mode"], seed=o["seed"]
    )


def statistical_stage(stage: Stage, state: RunState) -> str:
    o = stage.options
    return _filter(
        filters.statistical_outliers,
        stage,
        state,
        neighbors=o["neighbors"],
        std_ratio=o["std_ratio"],
    )


def radius_stage(stage: Stage, state: RunState) -> str:
    o = stage.options
    return _filter(
        filters.radius_outliers, stage, state, radius=o["radius"], min_points=o["min_points"]
    )


def voxel_stage(stage: Stage, state: RunState) -> str:
    return _filter(filters.voxel_downsample, stage, state, voxel_size=stage.options["voxel_size"])


# ---------------------------------------------------------------------------- TIN
def triangulate_stage(stage: Stage, state: RunState) -> str:
    from tin.errors import DegenerateInputError
    from tin.surface import TIN

    cloud = state.points
    if len(cloud) < 3:
        name = Path(cloud.source).name
        if state.counts.get("points_in") == 0:  # not the filters: the file is empty
            raise PipelineError(stage.label, f"{name} holds no points; a TIN needs at least 3")
        cells = state.counts.get("points_in", 0)
        nodata = cloud.stats.removed.get("nodata cells", 0) if cloud.stats else 0
        if nodata and cells - nodata < 3:  # a raster of (nearly) nothing but nodata
            raise PipelineError(
                stage.label,
                f"{name}: {cells - nodata:,} of its {cells:,} cells hold data, the others "
                "are nodata; a TIN needs at least 3 (is the nodata value right?)",
            )
        raise PipelineError(
            stage.label,
            f"only {len(cloud)} point(s) left after reading and "
            "filtering; a TIN needs at least 3 (check classes, returns, bbox, "
            "z_range and the filters)",
        )
    policy = stage.options["duplicate_policy"]
    constraints = read_constraints(stage.options, cloud.crs)
    try:  # a bar of the points inserted so far
        tin = TIN.from_points(
            cloud,
            duplicate_policy=policy,
            progress=state.progress.callback("triangulating"),
            **constraints,
        )
    except DegenerateInputError as exc:
        raise PipelineError(stage.label, f"cannot triangulate the points: {exc}") from None
    except ValueError as exc:
        if not any(v is not None for v in constraints.values()):
            raise
        # a feature the points cannot hold (a vertex outside their hull, conflicting
        # heights): the message names the key, layer and feature
        raise PipelineError(stage.label, str(exc)) from None
    state.tin = tin
    state.counts.update(
        points_kept=len(cloud),
        duplicates=tin.duplicates_merged,
        vertices=tin.n_vertices,
        triangles=tin.n_triangles,
    )
    return (
        f"{tin.n_vertices:,} vertices, {tin.n_triangles:,} triangles, "
        f"{tin.duplicates_merged:,} duplicates merged ({policy})"
    )


def simplify_stage(stage: Stage, state: RunState) -> str:
    """``TIN.simplify`` of the TIN (or ``TIN.from_raster(max_error=)``, the grid kernel,
    for a raster read as it is: the same bound, certified at every valid cell, which are
    the full TIN's vertices; not for a constrained TIN, whose constrained vertices and
    edges :meth:`TIN.simplify` keeps). Without ``max_error`` only the count limits stop it
    (the smallest positive bound). A count below the hull's is a ConfigError (exit 2)."""
    from tin.pipeline.errors import ConfigError, Problem
    from tin.surface import TIN

    o = stage.options
    full = state.surface
    error = o["max_error"] if o["max_error"] is not None else float(np.finfo(float).tiny)
    limits = {"max_triangles": o["max_triangles"], "max_vertices": o["max_vertices"]}
    grid = None if full.constrained else state.raster_source  # constraints: not on a grid
    try:
        if grid is not None:
            path, crs = grid
            small = TIN.from_raster(path, error, crs=crs, **limits)
        else:
            small = full.simplify(error, **limits)
    except ValueError as exc:
        text = str(exc)
        key = next((k for k in limits if text.startswith(k)), "max_error")
        raise ConfigError([Problem(state.source, stage.label, key, text)]) from None
    state.mesh_tin = small
    state.max_error = small.max_error
    if o["apply_to"] == "all":
        state.tin = small
    state.counts.update(mesh_vertices=small.n_vertices, mesh_triangles=small.n_triangles)
    record = small.simplification
    assert record is not None
    stopped = "" if record.stopped_by == "max_error" else f", stopped by {record.stopped_by}"
    return (
        f"{small.n_vertices:,} of {full.n_vertices:,} vertices, {small.n_triangles:,} "
        f"triangles, max error {record.max_error:.6g}{stopped}"
        + (" (grid kernel)" if grid is not None else "")
        + ("" if o["apply_to"] == "mesh" else "; every writer uses it")
    )


# ---------------------------------------------------------------------------- writers
def _rasterize(stage: Stage, state: RunState, band: str, **kwargs: Any) -> Raster:
    o = stage.options
    if state.advance_raster is None:
        state.advance_raster = state.progress.task("rasterizing", max(state.rasters_total, 1))
    try:
        raster = state.surface.rasterize(
            o["resolution"],
            band=band,
            max_edge=_max_edge(o.get("max_edge"), state),
            bounds=_grid_bounds(o.get("bounds"), o["resolution"], state),
            **kwargs,
        )
    except ValueError as exc:
        raise PipelineError(stage.label, str(exc)) from None
    state.advance_raster()
    return raster


def _grid_bounds(
    bounds: tuple[float, float, float, float] | None, resolution: float, state: RunState
) -> tuple[float, float, float, float] | None:
    """The output grid of a raster writer: its ``bounds`` option if set; else, for points
    that are the cell centres of a raster (read.raster), that raster's grid at
    ``resolution`` (:meth:`tin.io.SourceGrid.aligned_bounds`: the same cells at the same
    resolution); else None (the TIN's box, aligned to the resolution)."""
    grid = state.cloud.grid if state.cloud is not None else None
    if bounds is not None or grid is None:
        return bounds
    return grid.aligned_bounds(resolution, resolution)


def _max_edge(value: float | str | None, state: RunState) -> float | None:
    """The ``max_edge`` option as a length (CRS units) or None (no limit): ``"auto"`` is
    :meth:`tin.TIN.auto_max_edge`, 10 mean point spacings."""
    return state.surface.max_edge_length(RasterSpec(max_edge=value))


def _limit(value: float | str | None, state: RunState) -> str:
    """The summary's note of ``max_edge``: empty unless it is ``"auto"``."""
    if value != "auto":
        return ""
    length = _max_edge(value, state)
    return f" (max_edge auto: {_length(length, state)})" if length is not None else ""


def _length(value: float, state: RunState) -> str:
    unit = state.points.units.horizontal if state.cloud is not None else None
    return f"{value:g} {abbreviate(unit)}" if unit else f"{value:g}"


def _with_data(share: float) -> str:
    """``share`` (the percentage of cells with data, 0 to 100) as the summary says it:
    whole percents, except that only a full raster says 100 % and only an empty one 0 %
    (99.83 % says "99.8%", 0.02 % says "0.1%"; one decimal at each end)."""
    if math.isnan(share):
        return "?% with data"
    if share >= 100.0:
        text = "100"
    elif share <= 0.0:
        text = "0"
    elif share >= 99.5:
        text = f"{math.floor(share * 10.0) / 10.0:.1f}"  # 99.96 -> 99.9, never 100
    elif share < 0.5:
        text = f"{math.ceil(share * 10.0) / 10.0:.1f}"  # 0.02 -> 0.1, never 0
    else:
        text = f"{share:.0f}"
    return f"{text}% with data"


def _coverage(raster: Raster) -> str:
    rows, cols = raster.shape
    share = 100.0 * float(raster.valid.mean()) if rows and cols else 0.0
    return f"{cols} x {rows} cells, {_with_data(share)}"


def write_raster_stage(stage: Stage, state: RunState) -> str:
    """Rasterize straight into the staged GeoTIFF, in blocks of rows
    (:meth:`tin.TIN.write_raster`): the run never holds the whole raster. Its bar counts
    the rows written."""
    o = stage.options
    _check_space(stage, state)
    tmp = state.staging.temp_path(o["path"])
    rows_done = state.progress.callback(f"rasterizing {o['path'].name} (rows)")
    try:
        state.surface.write_raster(
            tmp,
            o["resolution"],
            bounds=_grid_bounds(o["bounds"], o["resolution"], state),
            dtype=o["dtype"],
            cog=o["cog"],
            progress=rows_done,
            spec=RasterSpec.from_mapping(o),
        )
    except ValueError as exc:
        raise PipelineError(stage.label, str(exc)) from None
    state.outputs.append((stage, o["path"]))
    return (
        f"{o['band']}{_method(o['method'])} at {_length(o['resolution'], state)}"
        f"{_limit(o.get('max_edge'), state)}: "
        f"{_file_coverage(tmp)} -> {o['path'].name}"
    )


def _check_space(stage: Stage, state: RunState) -> None:
    """The grid is known now: its cells must fit in the free space (ConfigError), and a
    grid the preflight could not estimate gets its cells-per-point warning here."""
    from tin.pipeline.preflight import check_raster_space

    res = stage.options["resolution"]
    bounds = _grid_bounds(stage.options["bounds"], res, state)
    try:
        grid = state.surface.grid(res, bounds)
    except ValueError:
        return  # write_raster names the problem
    rows, cols = max(1, grid.rows), max(1, grid.cols)
    points = len(state.cloud) if state.cloud is not None else None
    warn = stage.number not in state.estimated
    check_raster_space(stage, state.source, rows, cols, points, warn=warn)


def _method(method: str) -> str:
    return "" if method == "linear" else f" ({method})"


def _file_coverage(path: Path) -> str:
    """:func:`_coverage` of a written GeoTIFF, from its size and valid-cell statistics."""
    import rasterio

    with rasterio.open(path) as src:
        share = float(src.tags(1).get("STATISTICS_VALID_PERCENT", "nan"))
        return f"{src.width} x {src.height} cells, {_with_data(share)}"


def write_mesh_stage(stage: Stage, state: RunState) -> str:
    o = stage.options
    offset = None if o["offset"] == "none" else o["offset"]
    tmp = state.staging.temp_path(o["path"])
    mesh = state.mesh_tin if state.mesh_tin is not None else state.surface
    mesh.export(tmp, offset=offset)
    state.outputs.append((stage, o["path"]))
    return f"{mesh.n_triangles:,} triangles, {mesh.n_vertices:,} vertices -> {o['path'].name}"


def write_las_stage(stage: Stage, state: RunState) -> str:
    o = stage.options
    tmp = state.staging.temp_path(o["path"])
    try:
        io.write_las(state.points, tmp)
    except ValueError as exc:
        raise PipelineError(stage.label, str(exc)) from None
    state.outputs.append((stage, o["path"]))
    return f"{len(state.points):,} points -> {o['path'].name}"


def write_png_stage(stage: Stage, state: RunState) -> str:
    from tin.raster.plot import render_quicklook

    o = stage.options
    shade = _rasterize(stage, state, "hillshade", nodata=math.nan)
    slope = _rasterize(stage, state, "slope", nodata=math.nan, units="degrees")
    cloud = state.points
    title = o["title"] if o["title"] is not None else Path(cloud.source).name
    tmp = state.staging.temp_path(o["path"])
    render_quicklook(
        shade,
        slope,
        tmp,
        title=title,
        slope_max=o["slope_max"],
        cmap=o["cmap"],
        dpi=o["dpi"],
        unit=cloud.units.horizontal,
        crs_name=cloud.crs.name if cloud.crs is not None else None,
    )
    state.outputs.append((stage, o["path"]))
    return (
        f"hillshade + slope at {_length(o['resolution'], state)}"
        f"{_limit(o.get('max_edge'), state)}: {_coverage(shade)} -> {o['path'].name}"
    )


# ---------------------------------------------------------------------------- vectors
def write_voronoi_stage(stage: Stage, state: RunState) -> str:
    """The Voronoi cells of the TIN's vertices (:func:`tin.analysis.vector.write_tin_voronoi`)."""
    from tin.analysis.vector import layer_name, write_tin_voronoi

    o = stage.options
    tmp = state.staging.temp_path(o["path"])
    try:
        _, diagram = write_tin_voronoi(
            state.surface, tmp, bounds=o["bounds"], layer=layer_name(o["path"])
        )
    except (ValueError, ImportError) as exc:
        raise PipelineError(stage.label, str(exc)) from None
    state.outputs.append((stage, o["path"]))
    return f"{len(diagram):,} Voronoi cells -> {o['path'].name}"


def write_contours_stage(stage: Stage, state: RunState) -> str:
    """Contour lines of the TIN (:func:`tin.analysis.vector.write_tin_contours`)."""
    from tin.analysis.vector import layer_name, write_tin_contours

    o = stage.options
    tmp = state.staging.temp_path(o["path"])
    try:
        _, contours = write_tin_contours(
            state.surface,
            tmp,
            interval=o["interval"],
            base=o["base"],
            max_edge=_max_edge(o.get("max_edge"), state),
            layer=layer_name(o["path"]),  # not the temporary file's
        )
    except (ValueError, ImportError) as exc:
        raise PipelineError(stage.label, str(exc)) from None
    state.outputs.append((stage, o["path"]))
    return (
        f"{len(contours):,} contour lines every {o['interval']:g} "
        f"({int(contours.closed.sum()):,} closed) -> {o['path'].name}"
    )

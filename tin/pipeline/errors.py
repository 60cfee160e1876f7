"""Errors of pipelines: :class:`ConfigError` (bad configuration, exit 2) and
:class:`PipelineError` (a stage failed while running, exit 1). Both live in
:mod:`tin.errors`, under :class:`tin.TinError`; this module names them for the pipeline."""

from tin.errors import ConfigError, PipelineError, Problem

__all__ = ["ConfigError", "PipelineError", "Problem"]

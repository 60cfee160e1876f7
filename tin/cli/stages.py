"""``tin stages [TYPE]``: the stage types and their options, from :mod:`tin.pipeline.spec`."""

from __future__ import annotations

import argparse
import json
import math
from typing import TYPE_CHECKING

from tin.cli import console
from tin.cli.exits import EXIT_CONFIG, EXIT_OK, Failure

if TYPE_CHECKING:
    from tin.pipeline.spec import Option

__all__ = ["cmd_stages"]


def cmd_stages(args: argparse.Namespace) -> int:
    """``tin stages [TYPE]``: print every stage type (or one) with its options."""
    from tin.pipeline.spec import PIPELINE_OPTIONS, STAGES
    from tin.suggest import did_you_mean

    out = console.stdout()
    wanted = args.type
    if wanted and wanted not in STAGES and wanted != "pipeline":
        raise Failure(EXIT_CONFIG, f"unknown stage type {wanted!r}" + did_you_mean(wanted, STAGES))
    items = [("pipeline", "[pipeline] settings", PIPELINE_OPTIONS)]
    items += [(t, s.help, s.options) for t, s in STAGES.items()]
    for kind, help_text, options in items:
        if wanted and kind != wanted:
            continue
        out.print(f"[bold]{kind}[/]  {console.escape(help_text)}")
        for key, opt in options.items():
            out.print(
                f"    {key:<17} {console.escape(opt.describe_type())}; "
                f"{console.escape(_default_text(opt))}. {console.escape(opt.help)}"
            )
        out.print()
    return EXIT_OK


def _default_text(opt: Option) -> str:
    """``required``, ``default from [pipeline]``, ``optional`` or ``default <json>``."""
    from tin.pipeline.spec import INHERITED, REQUIRED

    if opt.default is REQUIRED:
        return "required"
    if opt.default is INHERITED:
        return "default from [pipeline]"
    if opt.default is None:
        return "optional"
    if isinstance(opt.default, float) and math.isnan(opt.default):
        return "default nan"
    return f"default {json.dumps(opt.default)}"

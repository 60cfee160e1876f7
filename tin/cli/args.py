"""Argument types shared by the subcommands (argparse ``type=`` functions)."""

from __future__ import annotations

import argparse

__all__ = ["classes_arg", "max_edge_arg"]


def max_edge_arg(text: str) -> float | str:
    """``--max-edge``: a length (CRS units), ``auto`` or ``none``."""
    if text.strip().lower() in ("auto", "none"):
        return text.strip().lower()
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a length, auto or none (e.g. --max-edge 20)"
        ) from None


def classes_arg(text: str) -> str | list[int]:
    """``--classes``: ``auto``, ``all`` or comma-separated LAS class codes."""
    if text in ("auto", "all"):
        return text
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected auto, all or comma-separated class codes like 2,9"
        ) from None

"""The ``tin`` command line: ``tin run``, ``tin dem``, ``tin info``, ``tin stages``."""

from tin.cli.main import build_parser, main

__all__ = ["build_parser", "main"]

"""``python -m tin`` and the installed ``tin`` command (``tin.__main__:run``).

A Ctrl-C before :func:`tin.cli.main` has installed its own handling (while ``tin.cli``
is imported) ends the process at once with the usual message and exit code 130: nothing
has been read or written yet. The handler is installed before anything heavy is imported,
for ``python -m tin`` and the console script alike.
"""

import os
import signal
import sys
from types import FrameType


def _interrupted_early(signum: int, frame: FrameType | None) -> None:
    os.write(2, b"error: interrupted; no outputs were written and earlier outputs are untouched\n")
    os._exit(130)


def run() -> int:
    """Install the early Ctrl-C handler, then import and run the command line."""
    signal.signal(signal.SIGINT, _interrupted_early)
    if sys.argv[1:] == ["--version"]:  # what argparse prints, without building the parser
        from tin._version import __version__

        print(f"tin {__version__}")
        return 0
    from tin.cli import main  # after the handler, on purpose

    return main()


if __name__ == "__main__":
    sys.exit(run())

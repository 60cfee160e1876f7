"""``python -m tin``: the same as the ``tin`` command.

A Ctrl-C before :func:`tin.cli.main` has installed its own handling (while ``tin.cli``
is imported) ends the process at once with the usual message and exit code 130: nothing
has been read or written yet.
"""

import os
import signal
import sys
from types import FrameType


def _interrupted_early(signum: int, frame: FrameType | None) -> None:
    os.write(2, b"error: interrupted; no outputs were written and earlier outputs are untouched\n")
    os._exit(130)


signal.signal(signal.SIGINT, _interrupted_early)

from tin.cli import main  # noqa: E402  (after the handler, on purpose)

sys.exit(main())

"""``python -m tin``: the same as the ``tin`` command."""

import sys

from tin.cli import main

sys.exit(main())

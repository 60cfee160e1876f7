"""Test-session set-up.

numba's on-disk cache is keyed by each function's own source file, so a kernel compiled
against an older version of a function in *another* module (say tin/predicates.py) would
be reused after that module changed. The tests therefore compile into a cache folder named
after a hash of every tin source file: an edit anywhere in tin means a fresh cache.
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1] / "tin"


def _source_hash() -> str:
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


if "NUMBA_CACHE_DIR" not in os.environ and "numba" not in sys.modules:
    os.environ["NUMBA_CACHE_DIR"] = os.path.join(
        tempfile.gettempdir(), "tin-numba-cache", _source_hash()
    )

"""IDW and the raster scan give the same bits as the code before issue 19's second speed
pass (the cell-ordered IDW sweep), on the cases of ``_reference_sweep.py``.

``data/reference_sweep.npz`` holds the outputs of main at aa77afc. A kNN search ranks
the same neighbours by (distance, input index) and sums them nearest first, so any
exact search gives the same bits: the comparison is bit for bit (NaN where the
reference has NaN), on numba's threads and on one.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from _bits import mismatch, numba_threads

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference_sweep import DATA, cases  # noqa: E402

REFERENCE = np.load(DATA)
CASES = list(cases())


def test_reference_covers_every_case():
    keys = {key for key, _ in CASES}
    assert keys == set(REFERENCE.files) - {"__commit__"}
    assert str(REFERENCE["__commit__"]).startswith("aa77afc")


@pytest.mark.parametrize("threads", [0, 1])
def test_same_bits_as_before(threads):
    bad = []
    with numba_threads(threads):
        for key, compute in CASES:
            why = mismatch(compute(), REFERENCE[key])
            if why:
                bad.append(f"{key}: {why}")
    assert not bad, "\n".join(bad)


def test_mismatch_detects_a_change():
    ref = REFERENCE["lidar/raster0/idw0"]
    changed = ref.copy()
    k = int(np.flatnonzero(~np.isnan(ref.ravel()))[0])
    changed.ravel()[k] = np.nextafter(changed.ravel()[k], np.inf)
    assert mismatch(ref, ref) is None
    assert mismatch(changed, ref) is not None
    owner = REFERENCE["grid/scan0_all/owner"]
    moved = owner.copy()
    moved.ravel()[0] += 1
    assert mismatch(moved, owner) is not None

"""natural, laplace and idw give the same bits as the code before issue 19's speed work.

``data/reference.npz`` holds the outputs of main at 05b5154 (before the cell-ordered
kernels) on the cases of ``_reference.py``: random points on a 1 cm lattice with
duplicates, the integer grid whose cell centres fall on vertices, edges and cocircular
square centres, and the Autzen ground sample; rasters (whole grids and windows) and
scattered points; IDW with k = 1, 5, 8, 12, 100 and radius-only, powers 1.5 to 3, and
the direct tree in a random query order. The faster kernels rank the same neighbours
and sum the same terms in the same order, so the comparison is bit for bit (NaN where
the reference has NaN), on numba's threads and on one.

One exception, found while saving the reference: IDW with a radius and no ``k``
(``idw5``) sums its points in the order of the block of queries they were gathered
for, and blocks follow the slices of :func:`tin._slices.in_slices`, which are sized by
time. Its last bits varied from run to run on main (seen: up to 2.8e-13 on values
near 400), so those cases are compared to a relative 1e-12 instead. Since issue 19's
second pass the order is that of columns on a global lattice, the same in every run
(``test_idw.py::test_same_bits_whatever_the_split``), but not the reference's order.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from _bits import mismatch, numba_threads

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import DATA, cases  # noqa: E402

REFERENCE = np.load(DATA)
ORDER_DEPENDENT = ("/idw5",)  # radius only: summation order follows the time-sized slices
RELATIVE = 1e-12
CASES = list(cases())


def _close(ours: np.ndarray, ref: np.ndarray) -> bool:
    """NaN at the same places, other values within ``RELATIVE`` of the reference."""
    ours = np.asarray(ours, dtype=np.float64)
    nan = np.isnan(ref)
    if ours.shape != ref.shape or not (np.isnan(ours) == nan).all():
        return False
    return bool((np.abs(ours[~nan] - ref[~nan]) <= RELATIVE * np.abs(ref[~nan])).all())


def test_reference_covers_every_case():
    keys = {key for key, _ in CASES}
    assert keys == set(REFERENCE.files) - {"__commit__"}
    assert len(keys) > 80
    assert str(REFERENCE["__commit__"]).startswith("05b5154")


@pytest.mark.parametrize("threads", [0, 1])
def test_same_bits_as_before(threads):
    bad = []
    with numba_threads(threads):
        for key, compute in CASES:
            ours = compute()
            if key.endswith(ORDER_DEPENDENT) and _close(ours, REFERENCE[key]):
                continue
            why = mismatch(ours, REFERENCE[key])
            if why:
                bad.append(f"{key}: {why}")
    assert not bad, "\n".join(bad)


def test_same_bits_detects_a_change():
    ref = REFERENCE["random/raster0/natural"]
    changed = ref.copy()
    k = int(np.flatnonzero(~np.isnan(ref.ravel()))[0])
    changed.ravel()[k] = np.nextafter(changed.ravel()[k], np.inf)
    assert mismatch(ref, ref) is None
    assert mismatch(changed, ref) is not None
    moved = ref.copy()
    moved.ravel()[k] = np.nan
    assert mismatch(moved, ref) is not None
    assert _close(ref * (1 + 1e-13), ref)
    assert not _close(ref * (1 + 1e-11), ref)

"""Bit-for-bit comparison with saved reference outputs (``tests/interpolate/_reference*.py``
and their tests): saving the outputs of a commit, comparing to them, and running on a
given number of numba threads."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numba
import numpy as np


def save_reference(path: Path, cases: Iterable[tuple[str, Callable[[], object]]]) -> None:
    """Write the output of every ``(key, compute)`` case to the ``.npz`` file ``path``,
    with the commit of the code (``git rev-parse HEAD``) under ``__commit__``."""
    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True
    ).stdout.strip()
    arrays = {key: np.asarray(compute()) for key, compute in cases}
    path.parent.mkdir(exist_ok=True)
    np.savez_compressed(path, __commit__=np.array(commit), **arrays)
    print(f"{len(arrays)} arrays from {commit} into {path}", file=sys.stderr)


def mismatch(ours: np.ndarray, ref: np.ndarray) -> str | None:
    """None for the same shape, NaN places and float64 (or integer) bits; else why."""
    ours = np.asarray(ours)
    if ours.shape != ref.shape:
        return f"shape {ours.shape} != {ref.shape}"
    if ref.dtype.kind != "f":
        bad = int((ours != ref).sum())
        return f"{bad} values differ" if bad else None
    ours = ours.astype(np.float64)
    nan = np.isnan(ref)
    if not (np.isnan(ours) == nan).all():
        return f"{int((np.isnan(ours) != nan).sum())} NaN mismatches"
    differ = ours[~nan].view(np.int64) != ref[~nan].view(np.int64)
    if differ.any():
        worst = float(np.abs(ours[~nan] - ref[~nan]).max())
        return f"{int(differ.sum())} values differ, max |diff| {worst:.3g}"
    return None


@contextmanager
def numba_threads(threads: int) -> Iterator[None]:
    """Run the block on ``threads`` numba threads (0: every thread numba has), then
    restore the number set before."""
    saved = numba.get_num_threads()
    numba.set_num_threads(threads or numba.config.NUMBA_NUM_THREADS)
    try:
        yield
    finally:
        numba.set_num_threads(saved)

"""The z of a vertex that several input rows share: the duplicate policies.

A triangulation merges input rows with the same XY into one vertex (the first row of the
group is kept, :attr:`tin.Triangulation.duplicates`); :func:`resolve_duplicates` picks
the z that vertex takes.
"""

from __future__ import annotations

import numpy as np

from tin.surface.bands import DUPLICATE_POLICIES

__all__ = ["DUPLICATE_POLICIES", "check_policy", "resolve_duplicates"]


def check_policy(policy: object) -> str:
    """``policy`` if it is one of :data:`DUPLICATE_POLICIES` (``ValueError`` otherwise)."""
    if policy not in DUPLICATE_POLICIES:
        raise ValueError(f"duplicate_policy must be one of {DUPLICATE_POLICIES}, got {policy!r}")
    return str(policy)


def resolve_duplicates(z: np.ndarray, duplicates: np.ndarray, policy: str) -> np.ndarray:
    """z kept for each input row, given ``duplicates[i]`` = the row kept for row ``i``.

    Only the rows that keep a group (``duplicates[i] == i``) matter in the result; their z
    is chosen from the group by ``policy`` (``first``/``last`` by input order, ``lowest``,
    ``highest``, ``mean``).
    """
    check_policy(policy)
    rows = np.arange(z.shape[0])
    merged = duplicates != rows
    out = z.copy()
    if not merged.any():
        return out
    in_group = merged.copy()
    in_group[duplicates[merged]] = True
    members = np.flatnonzero(in_group)
    members = members[np.argsort(duplicates[members], kind="stable")]  # by group, row order
    keeper = duplicates[members]
    starts = np.flatnonzero(np.r_[True, keeper[1:] != keeper[:-1]])
    values = z[members]
    if policy == "first":
        chosen = values[starts]
    elif policy == "last":
        chosen = values[np.r_[starts[1:], len(members)] - 1]
    elif policy == "lowest":
        chosen = np.minimum.reduceat(values, starts)
    elif policy == "highest":
        chosen = np.maximum.reduceat(values, starts)
    else:
        chosen = np.add.reduceat(values, starts) / np.diff(np.r_[starts, len(members)])
    out[keeper[starts]] = chosen
    return out

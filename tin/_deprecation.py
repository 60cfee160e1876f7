"""Old names that still work for this release, with a :class:`DeprecationWarning`."""

from __future__ import annotations

import warnings
from typing import TypeVar

__all__ = ["UNSET", "renamed_keyword", "warn_renamed"]

T = TypeVar("T")


class _Unset:
    """The default of a deprecated keyword: tells "not given" apart from any value."""

    def __repr__(self) -> str:
        return "<unset>"


UNSET: _Unset = _Unset()


def warn_renamed(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Warn that ``old`` is now called ``new`` (removed in the next release)."""
    warnings.warn(
        f"{old} is deprecated and will be removed in the next release; use {new}",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


def renamed_keyword(old: str, old_value: object, new: str, new_value: T) -> T:
    """The value of keyword ``new``, or of its deprecated spelling ``old`` if that was given.

    ``old_value`` is :data:`UNSET` when the caller did not pass ``old``. If the caller
    passed ``old``, its value is used (and warned about): ``new`` cannot tell a value the
    caller gave from its default.
    """
    if old_value is UNSET:
        return new_value
    warn_renamed(f"the keyword {old}=", f"{new}=", stacklevel=4)
    return old_value  # type: ignore[return-value]

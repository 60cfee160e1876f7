"""The ISPRS filter-test scores of a ground classification (Sithole & Vosselman 2004).

Type I errors are ground points called non-ground (as a share of the true ground), Type II
errors non-ground points called ground (as a share of the true non-ground), the total
error the share of all points misclassified, and Cohen's kappa the agreement beyond
chance: ``(p_o - p_e) / (1 - p_e)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Agreement", "agreement"]


@dataclass(frozen=True)
class Agreement:
    """Scores as fractions (0 to 1) and the four counts."""

    total_error: float
    type_i: float
    type_ii: float
    kappa: float
    ground_as_ground: int
    ground_as_other: int
    other_as_ground: int
    other_as_other: int

    def __str__(self) -> str:
        return (
            f"total error {100 * self.total_error:.2f} %, type I {100 * self.type_i:.2f} %, "
            f"type II {100 * self.type_ii:.2f} %, kappa {100 * self.kappa:.1f} %"
        )


def agreement(predicted: ArrayLike, truth: ArrayLike) -> Agreement:
    """Scores of the ground mask ``predicted`` against the true mask ``truth`` (same
    shape, bool)."""
    p = np.asarray(predicted, dtype=bool).ravel()
    t = np.asarray(truth, dtype=bool).ravel()
    if p.shape != t.shape or p.size == 0:
        raise ValueError(
            f"predicted and truth must be non-empty and alike, got {p.shape}, {t.shape}"
        )
    a = int(np.count_nonzero(p & t))
    b = int(np.count_nonzero(~p & t))
    c = int(np.count_nonzero(p & ~t))
    d = int(np.count_nonzero(~p & ~t))
    n = a + b + c + d
    observed = (a + d) / n
    chance = ((a + b) * (a + c) + (c + d) * (b + d)) / (n * n)
    kappa = 1.0 if chance == 1.0 else (observed - chance) / (1.0 - chance)
    return Agreement(
        total_error=(b + c) / n,
        type_i=b / (a + b) if a + b else 0.0,
        type_ii=c / (c + d) if c + d else 0.0,
        kappa=kappa,
        ground_as_ground=a,
        ground_as_other=b,
        other_as_ground=c,
        other_as_other=d,
    )

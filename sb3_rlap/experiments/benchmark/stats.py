"""Mean (std) over seeds and the paper's two-sided Welch t-test marks (its Tables 1 and 2).

The mark is written from the reference's side (RLAP-MOP in the paper): ``+`` the reference is
significantly better than the other algorithm, ``-`` significantly worse, ``=`` no significant
difference at the level ``alpha``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

ALPHA = 0.05


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (``ddof=1``, as the paper's tables: 0.98 (0.045) is
    four 1s and a 0.9); NaN values are left out; std is NaN for one value, both are for none."""
    array = np.asarray(values, dtype=float)
    array = array[~np.isnan(array)]
    if array.size == 0:
        return math.nan, math.nan
    return float(array.mean()), float(array.std(ddof=1)) if array.size > 1 else math.nan


def welch(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """Two-sided Welch t-test of ``mean(a) == mean(b)``: ``(t, p)``, ``t > 0`` when ``a`` is larger.

    NaN values are left out. With fewer than two values on a side the test is undefined (NaN, NaN).
    When both sides are constant, scipy gives NaN; here equal constants give ``(0, 1)`` and
    different ones ``(+-inf, 0)``: no spread and different means is the clearest difference there is.
    """
    x, y = (np.asarray(v, dtype=float) for v in (a, b))
    x, y = x[~np.isnan(x)], y[~np.isnan(y)]
    if x.size < 2 or y.size < 2:
        return math.nan, math.nan
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        diff = x[0] - y[0]
        return (0.0, 1.0) if diff == 0 else (math.copysign(math.inf, diff), 0.0)
    result = stats.ttest_ind(x, y, equal_var=False)
    return float(result.statistic), float(result.pvalue)


def mark(t: float, p: float, alpha: float = ALPHA) -> str:
    """``+`` / ``-`` / ``=`` for the reference (``t`` from ``welch(reference, other)``); ``""`` if undefined."""
    if math.isnan(p):
        return ""
    if p < alpha:
        return "+" if t > 0 else "-"
    return "="


def cohens_d(a: Sequence[float], b: Sequence[float]) -> float:
    """Cohen's d of ``a`` over ``b``: the difference of means over the root mean of the two sample
    variances (NaN left out; NaN when undefined, 0 for equal constants)."""
    x, y = (np.asarray(v, dtype=float) for v in (a, b))
    x, y = x[~np.isnan(x)], y[~np.isnan(y)]
    if x.size < 2 or y.size < 2:
        return math.nan
    pooled = math.sqrt((x.var(ddof=1) + y.var(ddof=1)) / 2.0)
    diff = float(x.mean() - y.mean())
    if pooled == 0:
        return 0.0 if diff == 0 else math.copysign(math.inf, diff)
    return diff / pooled


@dataclass(frozen=True)
class Comparison:
    """A Welch test of the reference against another algorithm on one metric, and the effect size."""

    t: float
    p: float
    mark: str
    d: float


def compare(
    reference: Sequence[float], other: Sequence[float], alpha: float = ALPHA, higher_is_better: bool = True
) -> Comparison:
    """Test ``reference`` against ``other`` and mark the result from the reference's side (for a metric where
    lower is better, such as failures, ``+`` still means the reference is better). ``d`` is Cohen's d of the
    reference over the other, in the metric's own direction."""
    t, p = welch(reference, other)
    return Comparison(t, p, mark(t if higher_is_better else -t, p, alpha), cohens_d(reference, other))

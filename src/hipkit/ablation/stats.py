"""The statistics of a results table: mean, sample std, and the p-value of a row's delta against the reference row.

- Several seeds per row: Welch's t-test (unequal variances, Welch-Satterthwaite degrees of freedom, two-sided).
- One run per row: a paired bootstrap over test files. Each resample draws the test files with replacement; the
  SAME draw scores the row and the reference row, and the metric is recomputed from the drawn files (not averaged
  over them). p = 2 · the share of resampled deltas on the other side of 0 from the observed delta (ties at 0 count
  on both sides), at most 1. The draws come from ``numpy.random.default_rng(BOOTSTRAP_SEED)``, so a table is
  reproducible and every row is resampled with the same draws.
"""
from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.stats

ALPHA = 0.05  # a delta with p < ALPHA is "resolved"
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0
WELCH, BOOTSTRAP = "welch", "bootstrap"


@dataclass(frozen=True)
class PValue:
    """The outcome of one test: ``p`` (None when undefined, ``reason`` says why) and the test's name."""

    test: str  # WELCH or BOOTSTRAP
    p: float | None
    reason: str | None = None
    resamples: int | None = None  # bootstrap: the draws on which both rows' metric was defined

    @property
    def resolved(self) -> bool:
        return self.p is not None and bool(self.p < ALPHA)


def mean(values: Sequence[float]) -> float | None:
    return statistics.fmean(values) if values else None


def sample_std(values: Sequence[float]) -> float | None:
    """Standard deviation with n − 1 in the denominator; None below 2 values."""
    return statistics.stdev(values) if len(values) > 1 else None


def welch(row: Sequence[float], reference: Sequence[float]) -> PValue:
    """Two-sided Welch's t-test of mean(row) − mean(reference).

    t = Δ / √(s²_a/n_a + s²_b/n_b), Welch-Satterthwaite ν = (s²_a/n_a + s²_b/n_b)² / Σ (s²/n)² / (n − 1),
    p = 2 · P(T_ν > |t|).
    Undefined (p None) below 2 values on either side (no variance estimate) and when both sides have zero
    variance (t = 0/0 or ±∞ with ν = 0/0).
    """
    if len(row) < 2 or len(reference) < 2:
        return PValue(WELCH, None,
                      f"Welch's t-test needs 2 or more seeds on both sides, got {len(row)} and {len(reference)}")
    n_a, n_b = len(row), len(reference)
    var_a, var_b = statistics.variance(row) / n_a, statistics.variance(reference) / n_b
    if var_a == 0 and var_b == 0:
        return PValue(WELCH, None, "zero variance over the seeds of both rows: Welch's t is undefined")
    t = (statistics.fmean(row) - statistics.fmean(reference)) / math.sqrt(var_a + var_b)
    df = (var_a + var_b) ** 2 / (var_a ** 2 / (n_a - 1) + var_b ** 2 / (n_b - 1))
    return PValue(WELCH, float(2 * scipy.stats.t.sf(abs(t), df)))


def resample_indices(files: int, resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """(resamples, files) int64: each row is one draw of ``files`` file indices with replacement."""
    if files < 1:
        raise ValueError(f"a bootstrap needs at least one file, got {files}")
    return np.random.default_rng(seed).integers(0, files, size=(resamples, files))


def bootstrap_values(statistic: Callable[[np.ndarray], float], draws: np.ndarray) -> np.ndarray:
    """(resamples,) float64: ``statistic(indices (files,))`` per draw; NaN where it raises ValueError (e.g. a
    draw of files that give the metric no data)."""
    values = np.empty(len(draws))
    for i, indices in enumerate(draws):
        try:
            values[i] = statistic(indices)
        except ValueError:
            values[i] = math.nan
    return values


def paired_bootstrap(row: np.ndarray, reference: np.ndarray, observed: float) -> PValue:
    """Two-sided p of the ``observed`` delta from the row's and the reference's values on the same draws (R,).

    Draws where either value is undefined (NaN) are left out (``resamples`` counts the rest); p is None when none
    is left, and 1 when the observed delta is 0.
    """
    deltas = np.asarray(row, np.float64) - np.asarray(reference, np.float64)
    deltas = deltas[~np.isnan(deltas)]
    if len(deltas) == 0:
        return PValue(BOOTSTRAP, None, "the metric is undefined on every resample")
    if observed == 0:
        return PValue(BOOTSTRAP, 1.0, resamples=len(deltas))
    other_side = np.count_nonzero(deltas <= 0) if observed > 0 else np.count_nonzero(deltas >= 0)
    return PValue(BOOTSTRAP, min(1.0, 2 * int(other_side) / len(deltas)), resamples=len(deltas))

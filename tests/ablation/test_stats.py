"""The table's statistics: mean, sample std, Welch's t-test against scipy, the paired bootstrap on known cases."""
import math

import numpy as np
import pytest
import scipy.stats

from hipkit.ablation import stats

A = [101.2, 99.8, 103.5, 100.1]
B = [96.0, 97.9, 95.1]


def test_mean_and_sample_std():
    assert stats.mean([1.0, 2.0, 6.0]) == 3.0 and stats.mean([]) is None
    assert math.isclose(stats.sample_std([1.0, 2.0, 6.0]), math.sqrt(7.0))  # Σ(x − 3)² = 14, / (n − 1)
    assert stats.sample_std([5.0]) is None


@pytest.mark.filterwarnings("ignore:Precision loss")  # scipy's warning on the constant side
def test_welch_equals_scipy():
    result = stats.welch(A, B)
    assert result.test == stats.WELCH and result.reason is None
    assert result.p == pytest.approx(scipy.stats.ttest_ind(A, B, equal_var=False).pvalue, rel=1e-12)
    # by hand: Δ = 101.15 − 96.333 = 4.8167, s²/n = 2.8167/4 + 2.0433/3 = 1.38528, t = 4.0924, ν = 4.8308
    assert result.p == pytest.approx(2 * scipy.stats.t.sf(4.0924, 4.8308), rel=1e-4)
    assert result.resolved
    one_constant = stats.welch([2.0, 2.0, 2.0], [1.0, 2.5, 3.1])  # only one side varies: still defined
    assert one_constant.p == pytest.approx(scipy.stats.ttest_ind([2.0] * 3, [1.0, 2.5, 3.1], equal_var=False).pvalue)
    assert not stats.welch([1.0, 2.0], [1.1, 2.1]).resolved


def test_welch_is_undefined_without_a_variance():
    few = stats.welch([1.0], [1.0, 2.0])
    assert few.p is None and "2 or more seeds on both sides, got 1 and 2" in few.reason and not few.resolved
    flat = stats.welch([3.0, 3.0], [2.0, 2.0])
    assert flat.p is None and "zero variance" in flat.reason


def test_resamples_are_seeded_draws_with_replacement():
    draws = stats.resample_indices(8)
    assert draws.shape == (stats.BOOTSTRAP_RESAMPLES, 8) and draws.min() == 0 and draws.max() == 7
    assert np.array_equal(draws, stats.resample_indices(8))
    assert not np.array_equal(draws, stats.resample_indices(8, seed=1))
    assert any(len(set(row)) < 8 for row in draws)  # files repeat
    with pytest.raises(ValueError, match="at least one file"):
        stats.resample_indices(0)


def test_p_is_twice_the_share_on_the_other_side_of_zero():
    row, reference = np.array([3.0, 2.0, -1.0, 0.0, 4.0, 1.0, 5.0, -2.0, 2.0, 3.0]), np.zeros(10)
    assert stats.paired_bootstrap(row, reference, observed=1.5).p == pytest.approx(2 * 3 / 10)  # −1, 0, −2
    assert stats.paired_bootstrap(-row, reference, observed=-1.5).p == pytest.approx(0.6)
    assert stats.paired_bootstrap(row, reference, observed=-1.5).p == 1.0  # capped
    undefined = stats.paired_bootstrap(np.array([np.nan, 1.0, 2.0]), np.array([0.0, np.nan, 0.0]), observed=1.0)
    assert undefined.p == 0.0 and undefined.resamples == 1  # only the third draw is defined on both sides
    nothing = stats.paired_bootstrap(np.array([np.nan]), np.array([0.0]), observed=1.0)
    assert nothing.p is None and "undefined on every resample" in nothing.reason


def _files_mean(values: np.ndarray):
    return lambda indices: float(values[indices].mean())


def test_paired_bootstrap_of_identical_rows_gives_p_1():
    values = np.array([10.0, 14.0, 7.0, 12.0, 9.0, 15.0])
    draws = stats.resample_indices(len(values))
    same = stats.bootstrap_values(_files_mean(values), draws)
    result = stats.paired_bootstrap(same, same.copy(), observed=0.0)
    assert result.p == 1.0 and result.test == stats.BOOTSTRAP and result.resamples == stats.BOOTSTRAP_RESAMPLES


def test_paired_bootstrap_resolves_a_shift_that_the_file_spread_would_hide():
    """Every file 0.5 lower: the files differ by far more than that, but the pairing removes their spread."""
    reference = np.array([10.0, 14.0, 7.0, 12.0, 9.0, 15.0])
    row = reference - 0.5 + np.array([0.05, -0.05, 0.02, -0.02, 0.0, 0.01])
    draws = stats.resample_indices(len(reference))
    paired = stats.paired_bootstrap(stats.bootstrap_values(_files_mean(row), draws),
                                    stats.bootstrap_values(_files_mean(reference), draws), observed=-0.4983)
    assert paired.p == 0.0 and paired.resolved
    assert type(paired.p) is float and type(paired.resolved) is bool  # written to results.json as they are
    unpaired = stats.bootstrap_values(_files_mean(reference), stats.resample_indices(len(reference), seed=1))
    other_draws = stats.paired_bootstrap(stats.bootstrap_values(_files_mean(row), draws), unpaired, observed=-0.4983)
    assert other_draws.p > 0.3  # independent draws of the two rows: the shift drowns in the spread


def test_a_statistic_that_fails_on_a_draw_is_nan_there():
    def needs_file_0(indices):
        if 0 not in indices:
            raise ValueError("no data")
        return 1.0

    values = stats.bootstrap_values(needs_file_0, np.array([[0, 1], [1, 1]]))
    assert values[0] == 1.0 and math.isnan(values[1])

"""The claims' statistics: Spearman's rank correlation with ties, against scipy's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import spearmanr

from impact_bringup.job.claims import _rank_correlation, _ranks


def test_ranks_without_ties_are_the_order() -> None:
    np.testing.assert_array_equal(_ranks(np.array([3.0, 1.0, 2.0])), [2.0, 0.0, 1.0])


def test_near_equal_values_are_ties_at_their_average_rank() -> None:
    values = np.array([0.5, 0.2, 0.5 * (1 + 1e-13), 0.1])
    np.testing.assert_array_equal(_ranks(values), [2.5, 1.0, 2.5, 0.0])


def test_rank_correlation_matches_scipy_with_exact_ties() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.integers(0, 6, 30).astype(float)  # many exact ties
        y = x + rng.normal(0, 2, 30)
        assert _rank_correlation(x, y) == pytest.approx(spearmanr(x, y).statistic, abs=1e-12)


def test_the_order_within_a_near_tie_does_not_matter() -> None:
    x = np.array([1.0, 2.0, 3.0, 4.0])
    y = np.array([0.3, 0.7, 0.7 * (1 + 1e-14), 0.1])
    swapped = np.array([0.3, 0.7 * (1 + 1e-14), 0.7, 0.1])
    assert _rank_correlation(x, y) == _rank_correlation(x, swapped)

"""Policy functions: hand values, tie splitting, sampling frequencies, ρ and φ̄."""

from __future__ import annotations

import numpy as np
import pytest

from formation.learners import (
    epsilon_greedy_probabilities,
    expected_features,
    greedy_probabilities,
    importance_ratio,
    max_ties,
    sample_epsilon_greedy,
)


def test_greedy_splits_ties_evenly() -> None:
    np.testing.assert_array_equal(greedy_probabilities([1.0, 3.0, 3.0, 0.0]), [0, 0.5, 0.5, 0])
    np.testing.assert_array_equal(greedy_probabilities([2.0, 2.0, 2.0, 2.0]), [0.25] * 4)
    np.testing.assert_array_equal(greedy_probabilities([-1.0, -3.0]), [1, 0])


def test_epsilon_greedy_probabilities_by_hand() -> None:
    # ε = 0.2, 4 actions, tie on 1 and 2: 0.05 everywhere + 0.4 on each tied action
    probs = epsilon_greedy_probabilities([1.0, 3.0, 3.0, 0.0], 0.2)
    np.testing.assert_allclose(probs, [0.05, 0.45, 0.45, 0.05])
    assert probs.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="epsilon"):
        epsilon_greedy_probabilities([1.0], 1.5)


def test_importance_ratio() -> None:
    q = [0.0, 1.0, 0.5]
    b = epsilon_greedy_probabilities(q, 0.3)  # [0.1, 0.8, 0.1]
    pi = greedy_probabilities(q)
    assert importance_ratio(pi, b, 1) == pytest.approx(1 / 0.8)
    assert importance_ratio(pi, b, 0) == 0.0
    with pytest.raises(ValueError, match="could not have been taken"):
        importance_ratio(pi, [0.0, 1.0, 0.0], 0)


def test_expected_features_sparse() -> None:
    idx, val = expected_features([2], [0.0, 0.5, 0.5], 3)
    assert idx.tolist() == [7, 8] and val.tolist() == [0.5, 0.5]
    idx, val = expected_features([0, 4], [0.25, 0.75], 2)  # two active state rows (offset tilings)
    assert idx.tolist() == [0, 1, 8, 9] and val.tolist() == [0.25, 0.75, 0.25, 0.75]
    # matches the dense definition Σ_a π(a) φ(S', a)
    dense = np.zeros(10)
    for a, p in enumerate([0.25, 0.75]):
        dense[[0 * 2 + a, 4 * 2 + a]] += p
    reconstructed = np.zeros(10)
    reconstructed[idx] = val
    np.testing.assert_array_equal(reconstructed, dense)


def test_max_ties() -> None:
    assert max_ties([1.0, 5.0, 2.0]) == (5.0, [1])
    assert max_ties([5.0, 1.0, 5.0]) == (5.0, [0, 2])


@pytest.mark.parametrize(("q", "epsilon"), [([0.0, 2.0, 1.0, 2.0, -1.0], 0.3), ([1.0, 0.0, 0.0], 0.0)])
def test_sampling_follows_epsilon_greedy_probabilities(q: list[float], epsilon: float) -> None:
    rng = np.random.default_rng(5)
    draws = 40000
    counts = np.bincount([sample_epsilon_greedy(q, epsilon, rng) for _ in range(draws)], minlength=len(q))
    expected = epsilon_greedy_probabilities(q, epsilon)
    # binomial standard deviation <= 0.0025 at 40000 draws: 0.012 is about five sigma
    np.testing.assert_allclose(counts / draws, expected, atol=0.012)

"""Policies: tie rules, behaviour probabilities match the sampler, rho and phi_bar by hand."""

from __future__ import annotations

import random
from collections import Counter

import pytest

from embedded.policy import (
    behaviour_probability,
    choose_action,
    expected_features,
    greedy_action,
    importance_ratio,
    target_features,
    target_probabilities,
)


def test_greedy_ties_go_to_the_lowest_index() -> None:
    assert greedy_action([0.0, 2.0, 1.0, 2.0]) == 1
    assert greedy_action((5.0,)) == 0
    assert choose_action([0.0, 2.0, 1.0, 2.0], 0.0, random.Random(0)) == 1


def test_target_splits_ties_evenly() -> None:
    assert target_probabilities([0.0, 2.0, 1.0, 2.0], "greedy", 0.3) == [0.0, 0.5, 0.0, 0.5]
    eg = target_probabilities([0.0, 2.0, 1.0, 2.0], "epsilon-greedy", 0.2)
    assert eg == pytest.approx([0.05, 0.05 + 0.4, 0.05, 0.05 + 0.4])
    assert sum(eg) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        target_probabilities([1.0], "softmax", 0.1)


def test_behaviour_probability_matches_the_sampler() -> None:
    q = [0.0, 3.0, 1.0, 3.0, -1.0]
    eps = 0.3
    probs = [behaviour_probability(q, eps, a) for a in range(5)]
    assert sum(probs) == pytest.approx(1.0)
    assert probs == pytest.approx([0.06, 0.76, 0.06, 0.06, 0.06])
    rng = random.Random(5)
    n = 40000
    counts = Counter(choose_action(q, eps, rng) for _ in range(n))
    for a in range(5):
        p = probs[a]
        assert abs(counts[a] / n - p) < 5 * (p * (1 - p) / n) ** 0.5


def test_importance_ratio_by_hand() -> None:
    q = [0.0, 1.0, 0.5]
    eps = 0.3
    greedy_b = 1 - eps + eps / 3
    assert importance_ratio(q, 1, eps, "greedy") == pytest.approx(1 / greedy_b)
    assert importance_ratio(q, 0, eps, "greedy") == 0.0
    assert importance_ratio(q, 0, eps, "epsilon-greedy") == pytest.approx(1.0)
    # tie between 0 and 1: the sampler takes 0, the target splits 1/2 - 1/2
    tied = [1.0, 1.0, 0.0]
    assert importance_ratio(tied, 0, eps, "greedy") == pytest.approx(0.5 / greedy_b)
    assert importance_ratio(tied, 1, eps, "greedy") == pytest.approx(0.5 / (eps / 3))


def test_expected_features() -> None:
    assert expected_features(4, 3, [0.0, 0.5, 0.5]) == {13: 0.5, 14: 0.5}
    assert expected_features(0, 2, [1.0, 0.0]) == {0: 1.0}


@pytest.mark.parametrize("target", ["greedy", "epsilon-greedy"])
def test_fast_paths_equal_the_definitions(target: str) -> None:
    rng = random.Random(8)
    for _ in range(2000):
        q = [float(rng.randrange(4)) for _ in range(9)]  # many ties
        eps = rng.choice([0.0, 0.1, 0.5])
        pi = target_probabilities(q, target, eps)
        for a in range(9):
            b = behaviour_probability(q, eps, a)
            if b > 0:
                assert importance_ratio(q, a, eps, target) == pi[a] / b
        assert target_features(q, 3, target, eps) == expected_features(3, 9, pi)


def test_behaviour_and_target_epsilons_can_differ() -> None:
    q = [0.0, 1.0, 0.5]
    # behaviour eps 0.3 takes the greedy action 1 with 0.8; an eps 0.6-greedy target gives it 0.6
    assert importance_ratio(q, 1, 0.3, "epsilon-greedy", 0.6) == pytest.approx(0.6 / 0.8)
    assert importance_ratio(q, 0, 0.3, "epsilon-greedy", 0.6) == pytest.approx(0.2 / 0.1)
    assert importance_ratio(q, 0, 0.3, "greedy", 0.6) == 0.0

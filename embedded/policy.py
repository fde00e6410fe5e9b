"""Action choice and the off-policy quantities rho and phi_bar, on plain lists of action values.

* The *action* taken: greedy with ties broken by the lowest index; epsilon-greedy explores
  uniformly with probability epsilon (a `random.Random` is passed in).
* The behaviour probability is that of this very rule: `b(a) = eps/n + (1 - eps) [a == a*]`,
  `a*` the lowest-index maximum.
* The target policy pi splits ties evenly (as `formation.learners` does): greedy
  `pi(a) = 1/k` on the k maxima; epsilon-greedy `pi(a) = eps/n + (1 - eps) * greedy(a)`.
* `rho = pi(A|S) / b(A|S)`; `phi_bar = sum_a pi(a|S') phi(S', a)` as a sparse dict.
"""

from __future__ import annotations

import random
from typing import Dict, List, Optional, Sequence

TARGETS = ("greedy", "epsilon-greedy")
"""Target policies a weights file may name."""


def greedy_action(q: Sequence[float]) -> int:
    """Index of the largest value; ties go to the lowest index."""
    values = q if isinstance(q, list) else list(q)
    return values.index(max(values))


def choose_action(q: Sequence[float], epsilon: float, rng: random.Random) -> int:
    """Epsilon-greedy: uniform over all actions with probability `epsilon`, else `greedy_action`."""
    if epsilon > 0.0 and rng.random() < epsilon:
        return rng.randrange(len(q))
    return greedy_action(q)


def behaviour_probability(q: Sequence[float], epsilon: float, action: int) -> float:
    """b(action) of `choose_action`: `eps/n + (1 - eps) [action == greedy_action(q)]`."""
    p = epsilon / len(q)
    if action == greedy_action(q):
        p += 1.0 - epsilon
    return p


def target_probabilities(q: Sequence[float], target: str, epsilon: float) -> List[float]:
    """pi(.|S): greedy with ties split evenly, or epsilon-greedy around that."""
    best = max(q)
    k = 0
    for v in q:
        if v == best:
            k += 1
    share = 1.0 / k
    greedy = [share if v == best else 0.0 for v in q]
    if target == "greedy":
        return greedy
    if target == "epsilon-greedy":
        base = epsilon / len(q)
        return [base + (1.0 - epsilon) * g for g in greedy]
    raise ValueError("unknown target policy %r (known: %s)" % (target, ", ".join(TARGETS)))


def importance_ratio(
    q: Sequence[float], action: int, epsilon: float, target: str, target_epsilon: Optional[float] = None
) -> float:
    """rho = pi(action|S) / b(action|S) for the values `q` of S (no list built for a greedy target).

    `epsilon` is the behaviour's; `target_epsilon` that of an epsilon-greedy target (default: the same).
    """
    values = q if isinstance(q, list) else list(q)
    best = max(values)
    if target == "greedy":
        if values[action] != best:
            return 0.0
        pi = 1.0 / values.count(best)
    else:
        pi = target_probabilities(values, target, epsilon if target_epsilon is None else target_epsilon)[action]
    b = epsilon / len(values)
    if action == values.index(best):
        b += 1.0 - epsilon
    return pi / b


def expected_features(state: int, n_actions: int, pi: Sequence[float]) -> Dict[int, float]:
    """phi_bar of one-hot features: `{state * n_actions + a: pi[a]}` for every `pi[a] > 0`."""
    base = state * n_actions
    return {base + a: p for a, p in enumerate(pi) if p > 0.0}


def target_features(q: Sequence[float], state: int, target: str, epsilon: float) -> Dict[int, float]:
    """phi_bar = sum_a pi(a|S') phi(S', a) for the values `q` of S' (fast path for a greedy target)."""
    values = q if isinstance(q, list) else list(q)
    n = len(values)
    if target == "greedy":
        best = max(values)
        k = values.count(best)
        base = state * n
        if k == 1:
            return {base + values.index(best): 1.0}
        share = 1.0 / k
        return {base + a: share for a, v in enumerate(values) if v == best}
    return expected_features(state, n, target_probabilities(values, target, epsilon))

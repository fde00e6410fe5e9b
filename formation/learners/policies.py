"""Policies over a vector of action values: pure functions, randomness passed in.

* behaviour: ε-greedy (ties of the greedy part split evenly);
* target: greedy with ties split evenly, or ε-greedy;
* ρ = π(A|S) / b(A|S);
* φ̄ = Σ_a π(a|S') φ(S', a) as a sparse `(indices, values)` vector for one-hot features.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def greedy_probabilities(q: ArrayLike) -> NDArray[np.float64]:
    """π(a) = 1/k on the k actions tied at max Q, 0 elsewhere."""
    values = np.asarray(q, dtype=np.float64)
    ties = values == values.max()
    return ties / np.count_nonzero(ties)


def epsilon_greedy_probabilities(q: ArrayLike, epsilon: float) -> NDArray[np.float64]:
    """b(a) = ε/|A| + (1 − ε) · greedy(a)."""
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"epsilon must be in [0, 1], got {epsilon}")
    greedy = greedy_probabilities(q)
    return epsilon / greedy.size + (1.0 - epsilon) * greedy


def importance_ratio(target: ArrayLike, behaviour: ArrayLike, action: int) -> float:
    """ρ = π(A|S) / b(A|S) for the action taken (b(A|S) must be > 0)."""
    b = float(np.asarray(behaviour)[action])
    if not b > 0.0:
        raise ValueError(f"behaviour probability of action {action} is {b}: it could not have been taken")
    return float(np.asarray(target)[action]) / b


def expected_features(
    state_indices: ArrayLike, target: ArrayLike, n_actions: int
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """φ̄ = Σ_a π(a|S') φ(S', a) for one-hot features `s * n_actions + a` of the active state rows.

    `state_indices` are the active state indices of S' (one per tiling, each feature value 1);
    only actions with π(a|S') > 0 appear. Returns sparse `(indices, values)`.
    """
    rows = np.asarray(state_indices, dtype=np.intp).reshape(-1)
    pi = np.asarray(target, dtype=np.float64)
    actions = np.flatnonzero(pi)
    indices = (rows[:, None] * n_actions + actions[None, :]).reshape(-1)
    values = np.tile(pi[actions], rows.size)
    return indices, values


def max_ties(q: list[float]) -> tuple[float, list[int]]:
    """(max Q, indices of all actions tied at it) of a Python list (fast scalar path)."""
    best = max(q)
    if q.count(best) == 1:
        return best, [q.index(best)]
    return best, [a for a, v in enumerate(q) if v == best]


def sample_epsilon_greedy(q: list[float], epsilon: float, rng: np.random.Generator) -> int:
    """Draw an action from `epsilon_greedy_probabilities(q, epsilon)`.

    One `rng.random()` decides exploration; a second picks uniformly among all actions
    (exploring) or among the tied greedy actions (only drawn when there is a tie).
    """
    n = len(q)
    if rng.random() < epsilon:
        return min(int(rng.random() * n), n - 1)
    _, ties = max_ties(q)
    if len(ties) == 1:
        return ties[0]
    return ties[min(int(rng.random() * len(ties)), len(ties) - 1)]

"""GQ(λ) reduces to Watkins' Q(λ) (η = 0, ρ ∈ {0, 1}) and converges on small MDPs with known Q."""

from __future__ import annotations

import numpy as np
import pytest

from formation.learners import (
    GQLambda,
    epsilon_greedy_probabilities,
    expected_features,
    greedy_probabilities,
    importance_ratio,
)


def test_eta_zero_rho_binary_is_watkins_q_lambda() -> None:
    """Watkins' Q(λ), accumulating traces (Sutton & Barto 1998, Fig. 7.14), written independently."""
    rng = np.random.default_rng(7)
    n_states, n_actions, alpha, gamma, lam = 6, 3, 0.1, 0.9, 0.7
    next_state = rng.integers(n_states, size=(n_states, n_actions))
    reward = rng.normal(size=(n_states, n_actions))
    q0 = rng.normal(size=(n_states, n_actions))  # continuous values: greedy actions are unique

    # Watkins' Q(λ) on tables
    q, e = q0.copy(), np.zeros_like(q0)
    gq = GQLambda(n_states * n_actions, alpha, eta=0.0, theta=q0.reshape(-1))
    s = 0
    a = int(rng.integers(n_actions))
    exploratory_cuts = 0
    for _ in range(2000):
        s2 = next_state[s, a]
        a2 = int(rng.integers(n_actions))  # uniform random behaviour
        # -- GQ(λ): ρ_t = 1 if A_t is greedy in S_t else 0 (RLPark's UnknownPolicy trick)
        theta_rows = gq.theta.reshape(n_states, n_actions)
        rho = 1.0 if a == int(np.argmax(theta_rows[s])) else 0.0
        exploratory_cuts += rho == 0.0
        phi = ([s * n_actions + a], [1.0])
        phi_bar = ([s2 * n_actions + int(np.argmax(theta_rows[s2]))], [1.0])
        gq.learn(phi, phi_bar, lam, gamma, reward[s, a], rho)
        # -- Watkins: δ, e(s,a) += 1, Q += αδe, then e *= γλ if A' greedy else e = 0
        a_star = int(np.argmax(q[s2]))
        delta = reward[s, a] + gamma * q[s2, a_star] - q[s, a]
        e[s, a] += 1.0
        q += alpha * delta * e
        greedy_next = a2 == int(np.argmax(q[s2]))
        e = gamma * lam * e if greedy_next else np.zeros_like(e)
        # GQ's cut comes with the next call (ρ_{t+1}); compare traces after applying it
        np.testing.assert_allclose(gq.theta, q.reshape(-1), rtol=0, atol=1e-12)
        gq_trace = gq.traces() * (1.0 if greedy_next else 0.0)
        np.testing.assert_allclose(gq_trace, e.reshape(-1), rtol=0, atol=1e-12)
        assert not gq.w.any()
        s, a = s2, a2
    assert exploratory_cuts > 100


# Two-state loop: action 0 stays, action 1 switches state; rewards r(s, a) below, γ = 0.9.
LOOP_NEXT = np.array([[0, 1], [1, 0]])
LOOP_REWARD = np.array([[0.0, 1.0], [2.0, 0.0]])
GAMMA = 0.9


def loop_q_star() -> np.ndarray:
    """By hand: staying in state 1 forever is optimal, V*(1) = 2 / (1 − γ) = 20;
    Q*(0, switch) = 1 + γ·20 = 19 = V*(0); Q*(0, stay) = γ·19 = 17.1; Q*(1, switch) = γ·19 = 17.1."""
    v1 = 2.0 / (1.0 - GAMMA)
    v0 = 1.0 + GAMMA * v1
    return np.array([[GAMMA * v0, v0], [v1, GAMMA * v0]])


def run_gq(target_policy, behaviour_policy, lam: float, steps: int, seed: int) -> np.ndarray:
    """Learn on the loop with one-hot features, the library's policy functions and GQLambda."""
    rng = np.random.default_rng(seed)
    n_actions = 2
    gq = GQLambda(4, alpha=0.5, eta=1.0)
    s = 0
    for _ in range(steps):
        q = gq.theta.reshape(2, n_actions)
        b = behaviour_policy(q[s])
        a = int(rng.choice(n_actions, p=b))
        rho = importance_ratio(target_policy(q[s]), b, a)
        s2 = int(LOOP_NEXT[s, a])
        phi_bar = expected_features([s2], target_policy(q[s2]), n_actions)
        gq.learn(([s * n_actions + a], [1.0]), phi_bar, lam, GAMMA, LOOP_REWARD[s, a], rho)
        s = s2
    return gq.theta.reshape(2, n_actions)


@pytest.mark.parametrize("lam", [0.0, 0.6])
def test_off_policy_greedy_target_converges_to_q_star(lam: float) -> None:
    """ε = 0.5 behaviour, greedy target (Greedy-GQ(λ)); tolerance 1e-3 on every Q entry."""
    q = run_gq(
        target_policy=greedy_probabilities,
        behaviour_policy=lambda q_s: epsilon_greedy_probabilities(q_s, 0.5),
        lam=lam,
        steps=15000,
        seed=1,
    )
    np.testing.assert_allclose(q, loop_q_star(), atol=1e-3)


def test_on_policy_evaluation_converges_to_q_pi() -> None:
    """π = b = a fixed stochastic policy; Q^π solves Q = R + γ P Π Q (a 4x4 linear system here)."""
    pi = np.array([[0.3, 0.7], [0.6, 0.4]])  # π(a | s)
    transition = np.zeros((4, 4))  # (s, a) -> (s', a') with probability π(a' | s')
    for s in range(2):
        for a in range(2):
            s2 = LOOP_NEXT[s, a]
            transition[s * 2 + a, s2 * 2 : s2 * 2 + 2] = pi[s2]
    q_pi = np.linalg.solve(np.eye(4) - GAMMA * transition, LOOP_REWARD.reshape(-1)).reshape(2, 2)
    rng = np.random.default_rng(3)
    gq = GQLambda(4, alpha=0.2, eta=1.0)
    s = 0
    for _ in range(10000):
        a = int(rng.choice(2, p=pi[s]))
        s2 = int(LOOP_NEXT[s, a])
        rho = importance_ratio(pi[s], pi[s], a)
        assert rho == 1.0
        gq.learn(([s * 2 + a], [1.0]), expected_features([s2], pi[s2], 2), 0.5, GAMMA, LOOP_REWARD[s, a], rho)
        s = s2
    np.testing.assert_allclose(gq.theta.reshape(2, 2), q_pi, atol=1e-3)

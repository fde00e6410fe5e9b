"""GQAgent: encoding, acting, one transition against GQLambda + policy functions, save/load."""

from __future__ import annotations

import numpy as np
import pytest

from formation.learners import (
    PROFILES,
    AgentConfig,
    GQAgent,
    GQLambda,
    epsilon_greedy_probabilities,
    expected_features,
    greedy_probabilities,
    importance_ratio,
)


def random_agent(profile: str = "embedded", seed: int = 0, **config: float) -> GQAgent:
    rng = np.random.default_rng(seed)
    n = PROFILES[profile].n_features
    return GQAgent(profile, AgentConfig(**config), theta=rng.normal(size=n))


def test_state_encoding_and_q_values() -> None:
    agent = random_agent("full")
    coder = PROFILES["full"].state_coder()
    s = coder.index(0.012, -0.3)
    assert agent.state_index((0.012, -0.3)) == s == agent.state_index(np.array([0.012, -0.3]))
    assert agent.state_index(s) == s
    np.testing.assert_array_equal(agent.q_values(s), agent.learner.theta[s * 49 : (s + 1) * 49])
    assert agent.greedy_action((0.012, -0.3)) == int(np.argmax(agent.q_values(s)))
    assert agent.wheel_speeds(24) == PROFILES["full"].wheel_speeds(24)
    with pytest.raises(IndexError):
        agent.state_index(81)


def test_greedy_action_ties_go_to_lowest_index() -> None:
    agent = GQAgent("embedded")
    assert agent.greedy_action(3) == 0
    agent.learner.theta[3 * 9 + 4] = 1.0
    agent.learner.theta[3 * 9 + 7] = 1.0
    assert agent.greedy_action(3) == 4


def test_act_frequencies_match_behaviour_policy() -> None:
    agent = random_agent("embedded", epsilon=0.3)
    rng = np.random.default_rng(11)
    counts = np.bincount([agent.act(7, rng) for _ in range(30000)], minlength=9)
    expected = epsilon_greedy_probabilities(agent.q_values(7), 0.3)
    np.testing.assert_allclose(counts / 30000, expected, atol=0.012)


@pytest.mark.parametrize("target_epsilon", [0.0, 0.2])
def test_learn_equals_gq_lambda_with_policy_functions(target_epsilon: float) -> None:
    """The agent's transition equals GQLambda fed with ρ and φ̄ from the pure policy functions."""
    cfg = dict(alpha=0.1, eta=0.5, gamma=0.9, lam=0.7, epsilon=0.2, target_epsilon=target_epsilon)
    agent = random_agent("embedded", seed=2, **cfg)
    reference = GQLambda(225, 0.1, 0.5, theta=agent.learner.theta)
    def target(q: np.ndarray, eps: float) -> np.ndarray:
        return epsilon_greedy_probabilities(q, eps) if eps else greedy_probabilities(q)

    rng = np.random.default_rng(4)
    state = (0.01, 0.2)
    ties_seen = False
    for step in range(400):
        s = agent.state_index(state)
        if step == 50:  # a two-way tie in this state's row exercises tie splitting later
            agent.learner.theta[s * 9 : s * 9 + 2] = 10.0
            reference.theta[s * 9 : s * 9 + 2] = 10.0
        action = agent.act(s, rng)
        next_state = (rng.uniform(-0.08, 0.08), rng.uniform(-2, 2))
        s2 = agent.state_index(next_state)
        reward = rng.normal()
        terminal = rng.random() < 0.05
        q, q2 = reference.theta.reshape(25, 9)[s], reference.theta.reshape(25, 9)[s2]
        ties_seen |= np.count_nonzero(q2 == q2.max()) > 1
        b = epsilon_greedy_probabilities(q, 0.2)
        rho = importance_ratio(target(q, target_epsilon), b, action)
        phi_bar = expected_features([s2], target(q2, target_epsilon), 9)
        gamma = 0.0 if terminal else 0.9
        delta_ref = reference.learn(([s * 9 + action], [1.0]), phi_bar, 0.7, gamma, reward, rho)
        if terminal:
            reference.reset_traces()
        delta = agent.learn(state, action, reward, next_state, terminal=terminal)
        assert delta == pytest.approx(delta_ref, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(agent.learner.theta, reference.theta, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(agent.learner.w, reference.w, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(agent.learner.traces(), reference.traces(), rtol=1e-12, atol=1e-12)
        state = next_state
    assert ties_seen


def test_terminal_transition_uses_gamma_zero_and_resets_traces() -> None:
    agent = GQAgent("embedded", AgentConfig(alpha=0.5, epsilon=0.0))
    agent.learner.theta[4 * 9 + 2] = 1.0  # Q(4, 2) = 1 is greedy
    agent.learn(0, 0, 0.0, 1)  # leaves a trace
    assert agent.learner.n_active_traces == 1
    # terminal: δ = R − Q(S, A) = 3 − 1 = 2, ignoring S' = None
    delta = agent.observe(4, 2, 3.0, None, terminal=True)
    assert delta == 2.0
    assert agent.learner.theta[4 * 9 + 2] == 1.0 + 0.5 * 2.0
    assert agent.learner.n_active_traces == 0
    agent.learn(0, 0, 0.0, 1, gamma=0.5, lam=1.0)
    agent.reset_episode()
    assert agent.learner.n_active_traces == 0


def test_behaviour_probability_zero_is_rejected() -> None:
    agent = GQAgent("embedded", AgentConfig(epsilon=0.0))
    agent.learner.theta[0] = 1.0
    with pytest.raises(ValueError, match="behaviour probability 0"):
        agent.learn(0, 3, 0.0, 1)


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="epsilon"):
        AgentConfig(epsilon=1.5)
    with pytest.raises(ValueError, match=">= 0"):
        AgentConfig(alpha=-1.0)


def test_save_load_round_trip(tmp_path) -> None:
    agent = random_agent("full", seed=9, alpha=0.05, eta=2.0, epsilon=0.15, lam=0.6)
    rng = np.random.default_rng(1)
    for _ in range(50):
        agent.learn(int(rng.integers(81)), int(rng.integers(49)), rng.normal(), int(rng.integers(81)))
    path = tmp_path / "agent.npz"
    agent.save(path)
    loaded = GQAgent.load(path)
    assert loaded.profile == agent.profile and loaded.config == agent.config
    np.testing.assert_array_equal(loaded.learner.theta, agent.learner.theta)
    np.testing.assert_array_equal(loaded.learner.w, agent.learner.w)
    for s in range(81):
        np.testing.assert_array_equal(loaded.q_values(s), agent.q_values(s))
        assert loaded.greedy_action(s) == agent.greedy_action(s)
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    assert [agent.act(s % 81, rng_a) for s in range(300)] == [loaded.act(s % 81, rng_b) for s in range(300)]


def rewrite(path, **changes) -> None:
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update(changes)
    with open(path, "wb") as handle:
        np.savez(handle, **arrays)


def test_load_rejects_wrong_version_shape_edges_and_foreign_files(tmp_path) -> None:
    path = tmp_path / "agent.npz"
    GQAgent("embedded").save(path)
    rewrite(path, format_version=np.array(2))
    with pytest.raises(ValueError, match="format version 2, this code reads version 1"):
        GQAgent.load(path)
    GQAgent("embedded").save(path)
    rewrite(path, theta=np.zeros(224))
    with pytest.raises(ValueError, match=r"theta has shape \(224,\).*needs \(225,\)"):
        GQAgent.load(path)
    GQAgent("embedded").save(path)
    rewrite(path, state_angle_edges=np.linspace(-1, 1, 6))
    with pytest.raises(ValueError, match="state_angle_edges do not match"):
        GQAgent.load(path)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="not a formation.learners.GQAgent file"):
        GQAgent.load(tmp_path / "other.npz")

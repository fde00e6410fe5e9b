"""`formation.learners.kernels` against an independent reference: the first implementation of
`GQLambda.learn_sparse` (a dict of traces in insertion order, kept here verbatim), and the
compiled kernels against their interpreted form."""

import numpy as np
import pytest

from formation import jit
from formation.learners import AgentConfig, GQAgent
from formation.learners import kernels
from formation.learners.gq_lambda import GQLambda
from formation.learners.policies import sample_epsilon_greedy


class DictGQ:
    """GQ(λ) with a dict of traces: `GQLambda.learn_sparse` as first written (issue 3)."""

    def __init__(self, n, alpha, eta, threshold):
        self.theta, self.w, self.e = np.zeros(n), np.zeros(n), {}
        self.alpha, self.eta, self.threshold = alpha, eta, threshold

    def learn(self, phi, phi_bar, lam, gamma, reward, rho, interest):
        theta, w, e = self.theta, self.w, self.e
        delta = reward + gamma * sum(theta[i] * v for i, v in phi_bar) - sum(theta[i] * v for i, v in phi)
        a_delta, b_delta, decay = self.alpha * delta, self.alpha * self.eta * delta, gamma * lam
        if rho == 0.0:
            e.clear()
        phi_old = [e.pop(i, 0.0) for i, _ in phi]
        w_e, dropped = 0.0, []
        for i, v in e.items():
            v *= rho
            w_e += w[i] * v
            theta[i] += a_delta * v
            w[i] += b_delta * v
            v *= decay
            e[i] = v
            if -self.threshold <= v <= self.threshold:
                dropped.append(i)
        w_phi = 0.0
        for (i, v), old in zip(phi, phi_old):
            x = rho * old + interest * v
            w_e += w[i] * x
            w_phi += w[i] * v
            theta[i] += a_delta * x
            w[i] += b_delta * x
            x *= decay
            e[i] = x
            if -self.threshold <= x <= self.threshold:
                dropped.append(i)
        correction = self.alpha * gamma * (1.0 - lam) * w_e
        if correction != 0.0:
            for i, v in phi_bar:
                theta[i] -= correction * v
        w_correction = self.alpha * self.eta * w_phi
        if w_correction != 0.0:
            for i, v in phi:
                w[i] -= w_correction * v
        if dropped:
            if decay == 0.0:
                e.clear()
            else:
                for i in dropped:
                    del e[i]
        return delta


def _random_step(rng, n):
    """A sparse transition with overlapping φ / φ̄ / trace indices, ρ ∈ {0, 1, 2.5}, some γλ = 0."""
    phi_idx = rng.choice(n, size=int(rng.integers(1, 4)), replace=False)
    bar_idx = rng.choice(n, size=int(rng.integers(0, 4)), replace=False)
    lam = float(rng.choice([0.0, 0.5, 0.9]))
    gamma = float(rng.choice([0.0, 0.9, 0.99]))
    return (list(zip(phi_idx.tolist(), rng.uniform(0.2, 1.5, phi_idx.size).tolist())),
            list(zip(bar_idx.tolist(), rng.uniform(0.0, 1.0, bar_idx.size).tolist())),
            lam, gamma, float(rng.normal()), float(rng.choice([0.0, 1.0, 1.0, 2.5])), float(rng.choice([1.0, 0.5])))


@pytest.mark.parametrize("threshold", [0.0, 0.05])
def test_gq_update_equals_the_dict_implementation(threshold):
    n = 40
    rng = np.random.default_rng(3)
    learner, reference = GQLambda(n, 0.1, 0.3, trace_threshold=threshold), DictGQ(n, 0.1, 0.3, threshold)
    for _ in range(3000):
        phi, phi_bar, lam, gamma, reward, rho, interest = _random_step(rng, n)
        d_ref = reference.learn(phi, phi_bar, lam, gamma, reward, rho, interest)
        d = learner.learn_sparse([i for i, _ in phi], [v for _, v in phi], [i for i, _ in phi_bar],
                                 [v for _, v in phi_bar], lam, gamma, reward, rho, interest)
        assert d == d_ref
        assert learner.n_active_traces == len(reference.e)
    assert np.array_equal(learner.theta, reference.theta)
    assert np.array_equal(learner.w, reference.w)
    dense = np.zeros(n)
    dense[list(reference.e)] = list(reference.e.values())
    assert np.array_equal(learner.traces(), dense)


def test_traces_storage_round_trip_and_reset():
    learner = GQLambda(10, 0.1, 0.0)
    dense = np.array([0.0, 0.5, 0.0, -0.25, 0, 0, 0, 0, 1.0, 0.0])
    learner.set_traces(dense)
    assert learner.n_active_traces == 3
    assert np.array_equal(learner.traces(), dense)
    learner.reset_traces()
    assert learner.n_active_traces == 0 and not learner.traces().any()
    with pytest.raises(ValueError, match="shape"):
        learner.set_traces(np.zeros(3))


def test_act_first_and_act_index_draw_what_sample_epsilon_greedy_draws():
    agent = GQAgent("embedded", AgentConfig(epsilon=0.4))
    theta = agent.learner.theta
    theta[:] = np.random.default_rng(0).integers(0, 3, theta.size)  # many ties
    plain, fast = np.random.default_rng(1), np.random.default_rng(1)
    for step in range(4000):
        s = step % agent.n_states
        assert agent.act_index(s, fast) == sample_epsilon_greedy(agent._row(s).tolist(), 0.4, plain)
    assert plain.random() == fast.random()


def test_greedy_ties_by_hand():
    ties = np.empty(4, np.int64)
    theta = np.array([9.0, 1.0, 3.0, 1.0, 3.0, 9.0])
    assert kernels.greedy_ties(theta, 1, 4, ties) == 2 and ties[:2].tolist() == [1, 3]  # θ[2], θ[4]
    assert kernels.greedy_ties(theta, 0, 2, ties) == 1 and ties[0] == 0


def test_learn_index_rejects_an_action_the_behaviour_policy_never_takes():
    agent = GQAgent("embedded", AgentConfig(epsilon=0.0))
    agent.learner.theta[3] = 1.0  # state 0: action 3 is the only greedy one
    with pytest.raises(ValueError, match="behaviour probability 0"):
        agent.learn_index(0, 1, 0.0, 2, False)


@pytest.mark.skipif(not jit.ENABLED, reason="numba not installed: the kernels are the interpreted ones")
def test_compiled_learn_one_hot_equals_the_interpreted_one():
    config = AgentConfig(epsilon=0.2, target_epsilon=0.05, eta=0.4)
    compiled, interpreted = GQAgent("embedded", config), GQAgent("embedded", config)
    slow = jit.interpreted(kernels.learn_one_hot)
    rng = np.random.default_rng(7)
    for _ in range(1500):
        s, a, s_next = int(rng.integers(25)), int(rng.integers(9)), int(rng.integers(25))
        reward, terminal = float(rng.normal()), bool(rng.random() < 0.1)
        d1 = compiled.learn_index(s, a, reward, s_next, terminal)
        d2 = slow(*interpreted.learner.kernel_arrays(), s, a, reward, s_next, terminal, 9, 0.1, 0.4,
                  config.lam, config.gamma, 0.2, 0.05, 0.0, interpreted._ties, interpreted._values)
        assert d1 == d2
    assert np.array_equal(compiled.learner.theta, interpreted.learner.theta)
    assert np.array_equal(compiled.learner.traces(), interpreted.learner.traces())

"""The tiled GQ(lambda) agent: values, behaviour/target probabilities, updates by hand, weights file."""

import numpy as np
import pytest

from buzzwire.agent import N_ACTIONS, TiledGQAgent
from buzzwire.tiling import FeatureTiler

SIZES = (9, 9, 21, 11)


class ScriptedRandom:
    """Stands in for numpy's Generator: returns the given uniforms in order."""

    def __init__(self, *values):
        self.values = list(values)

    def random(self):
        return self.values.pop(0)


def make(tiling="joint_pairs", **kw):
    args = dict(alpha=0.4, eta=0.0, gamma=0.9, lam=0.5)
    args.update(kw)
    return TiledGQAgent(FeatureTiler.named(tiling, SIZES), tiling_name=tiling, **args)


def test_q_values_sum_the_active_rows():
    agent = make()
    agent.learner.theta = np.random.default_rng(1).normal(size=agent.learner.n_features)
    rows = agent.tiler.rows((4, 2, 10, 5))
    dense = np.zeros(agent.learner.n_features)
    for a in range(N_ACTIONS):
        phi = np.zeros_like(dense)
        phi[[r * N_ACTIONS + a for r in rows]] = 1.0
        dense[a] = agent.learner.theta @ phi
    assert agent.q_values(rows) == pytest.approx(dense[:N_ACTIONS], abs=1e-12)
    q = agent.q_values(rows)
    assert agent.greedy_action(rows) == int(np.argmax(q))


def test_initial_q_and_alpha_are_shared_over_the_tilings():
    agent = make(initial_q=100.0)  # 4 tilings
    assert agent.q_values(agent.tiler.rows((0, 0, 0, 0))) == pytest.approx([100.0] * N_ACTIONS)
    assert agent.learner.alpha == pytest.approx(0.1)
    agent.set_step_size(0.2)
    assert agent.learner.alpha == pytest.approx(0.05)


def test_act_rho_greedy_exploring_and_ties():
    agent = make()
    q = [0.0] * N_ACTIONS
    q[5] = 1.0
    eps = 0.2
    # exploit: the greedy action, rho = pi / b = 1 / (eps / 27 + 1 - eps)
    action, rho = agent.act(q, eps, ScriptedRandom(0.5))
    assert action == 5 and rho == pytest.approx(1.0 / (eps / 27 + 1 - eps))
    # explore onto a non-greedy action (uniform 0.99 -> action 26): rho = 0
    action, rho = agent.act(q, eps, ScriptedRandom(0.1, 0.99))
    assert action == 26 and rho == 0.0
    # two tied maxima: the second uniform picks one, pi = 1/2, b = eps/27 + (1 - eps)/2
    q[7] = 1.0
    action, rho = agent.act(q, eps, ScriptedRandom(0.5, 0.75))
    assert action == 7 and rho == pytest.approx(0.5 / (eps / 27 + (1 - eps) / 2))


def test_expected_next_splits_ties_and_handles_an_epsilon_target():
    agent = make()
    rows = [3, 1250]
    q = [0.0] * N_ACTIONS
    q[2] = q[9] = 4.0
    indices, values = agent.expected_next(rows, q)
    assert sorted(zip(indices, values)) == sorted(
        [(3 * 27 + 2, 0.5), (3 * 27 + 9, 0.5), (1250 * 27 + 2, 0.5), (1250 * 27 + 9, 0.5)]
    )
    soft = make(target_epsilon=0.3)
    indices, values = soft.expected_next([3], q)
    assert indices == [3 * 27 + a for a in range(27)]
    assert values[2] == pytest.approx(0.3 / 27 + 0.7 / 2) and values[0] == pytest.approx(0.3 / 27)
    assert sum(values) == pytest.approx(1.0)


def test_two_updates_by_hand():
    agent = make(tiling="joint")  # one tiling: alpha 0.4, gamma 0.9, lambda 0.5, eta 0
    s, s2 = agent.tiler.rows((4, 4, 0, 5)), agent.tiler.rows((4, 5, 0, 5))
    # step 1: s --a=16--> s2, r = -100, rho = 1. delta = -100; e = phi; theta[s,16] = 0.4 * -100 = -40
    # (all Q(s2) are 0 and tied, so phi_bar spreads 1/27 over s2 and contributes 0)
    agent.learn(s, 16, -100.0, 1.0, s2, agent.q_values(s2))
    theta = agent.learner.theta.reshape(-1, 27)
    assert theta[s[0], 16] == pytest.approx(-40.0)
    # trace after the step: gamma * lambda * 1 = 0.45 on (s, 16)
    # step 2: s2 --a=3--> finish, r = 2000, rho = 1. delta = 2000 - 0 = 2000;
    # e = 1 * 0.45 on (s,16) + 1 on (s2,3); theta += 0.4 * 2000 * e
    agent.learn(s2, 3, 2000.0, 1.0, None, None)
    assert theta[s2[0], 3] == pytest.approx(800.0)
    assert theta[s[0], 16] == pytest.approx(-40.0 + 0.4 * 2000 * 0.45)
    assert np.count_nonzero(theta) == 2


def test_weights_file_round_trip_and_errors(tmp_path):
    agent = make(target_epsilon=0.1)
    agent.learner.theta = np.random.default_rng(2).normal(size=agent.learner.n_features)
    agent.learner.w = np.random.default_rng(3).normal(size=agent.learner.n_features)
    path = tmp_path / "weights.npz"
    agent.save(path, scenario='{"a": 1}')
    loaded, extra = TiledGQAgent.load(path)
    assert extra == {"scenario": '{"a": 1}'}
    assert loaded.tiler == agent.tiler and loaded.tiling_name == "joint_pairs"
    assert np.array_equal(loaded.learner.theta, agent.learner.theta)
    assert np.array_equal(loaded.learner.w, agent.learner.w)
    assert (loaded.gamma, loaded.lam, loaded.target_epsilon) == (0.9, 0.5, 0.1)
    assert loaded.learner.alpha == pytest.approx(agent.learner.alpha)
    data = dict(np.load(path))
    data["format_version"] = np.array(2)
    np.savez(tmp_path / "v2.npz", **data)
    with pytest.raises(ValueError, match="format version 2, this code reads version 1"):
        TiledGQAgent.load(tmp_path / "v2.npz")
    np.savez(tmp_path / "other.npz", theta=np.zeros(3))
    with pytest.raises(ValueError, match="not a buzzwire.TiledGQAgent"):
        TiledGQAgent.load(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a weights file"):
        TiledGQAgent.load(tmp_path / "junk.npz")


def test_excluded_noop_is_never_taken_nor_expected():
    agent = make(excluded_actions=(13,), target_epsilon=0.2)
    assert len(agent.actions) == 26 and 13 not in agent.actions
    q = [0.0] * N_ACTIONS
    q[13] = 50.0  # even a large stored value does not make it greedy
    agent.learner.theta.reshape(-1, 27)[agent.tiler.rows((4, 4, 0, 5))[0], 13] = 50.0
    rows = agent.tiler.rows((4, 4, 0, 5))
    values = agent.q_values(rows)
    assert values[13] == float("-inf") and agent.greedy_action(rows) != 13
    # exploring: uniform over the 26 allowed actions; 12.5 / 26 -> index 12 -> action 12, 13.5/26 -> action 14
    assert agent.act(values, 1.0, ScriptedRandom(0.0, 12.5 / 26))[0] == 12
    assert agent.act(values, 1.0, ScriptedRandom(0.0, 13.5 / 26))[0] == 14
    # all 26 allowed actions tie at 0: the target pi = 0.2 / 26 + 0.8 / 26, behaviour likewise: rho = 1
    _, rho = agent.act(values, 0.5, ScriptedRandom(0.9, 0.0))
    assert rho == pytest.approx(1.0)
    indices, probs = agent.expected_next(rows, values)
    assert rows[0] * 27 + 13 not in indices and sum(probs) == pytest.approx(len(rows))
    with pytest.raises(ValueError, match="excluded_actions"):
        make(excluded_actions=(27,))


def test_excluded_actions_survive_the_weights_file(tmp_path):
    agent = make(excluded_actions=(13,))
    agent.save(tmp_path / "w.npz")
    loaded, _ = TiledGQAgent.load(tmp_path / "w.npz")
    assert loaded.excluded_actions == (13,) and loaded.actions == agent.actions


def test_hit_memory_adds_one_row_per_action_after_a_hit_only():
    agent = make(tiling="joint", hit_memory=True)  # joint: 10 * 10 * 12 = 1200 rows, then 27 memory rows
    assert agent.tiler.n_rows == 1200 and agent.learner.n_features == (1200 + 27) * 27
    obs = np.zeros(50, dtype=np.int8)
    obs[[4, 9 + 4, 18 + 10, 39 + 5]] = 1  # d_BD 4, d_AC 4, theta 10, phi 5
    base = agent.rows(obs)
    assert base == [(4 * 10 + 4) * 12 + 5]
    assert agent.rows(obs, hit_action=None) == base
    assert agent.rows(obs, hit_action=15) == [*base, 1200 + 15]
    assert make(tiling="joint").rows(obs, hit_action=15) == base  # without hit_memory the argument is ignored


def test_hit_memory_update_by_hand():
    agent = make(tiling="joint", hit_memory=True)  # one tiling: alpha 0.4 for each active feature
    s = agent.tiler.rows((4, 4, 0, 5))
    after = [*s, 1200 + 15]  # the same observation after action 15 hit (prev_pos: the pose is unchanged)
    # step 1: s --15--> hit, r = -100, rho = 1, next Q all 0 (tied): delta = -100; theta[s, 15] = -40
    agent.learn(s, 15, -100.0, 1.0, after, agent.q_values(after))
    theta = agent.learner.theta.reshape(-1, 27)
    assert theta[s[0], 15] == pytest.approx(-40.0)
    # step 2: after --15--> hit again, r = -100, rho = 1; Q(after, .) = theta[s] + theta[memory 15]:
    # Q(after, 15) = -40, all others 0 (tied greedy, 26 of them): phi_bar value 0.
    # delta = -100 - (-40) = -60; trace e = 0.45 on (s, 15) + 1 on (s, 15) + 1 on (memory 15, 15)
    q_after = agent.q_values(after)
    assert q_after[15] == pytest.approx(-40.0) and max(q_after) == 0.0
    agent.learn(after, 15, -100.0, 1.0, after, q_after)
    assert theta[s[0], 15] == pytest.approx(-40.0 + 0.4 * -60.0 * 1.45)
    assert theta[1200 + 15, 15] == pytest.approx(0.4 * -60.0)
    assert np.count_nonzero(theta) == 2


def test_hit_memory_survives_the_weights_file_and_old_files_load_without_it(tmp_path):
    agent = make(tiling="joint", hit_memory=True)
    agent.learner.theta[:] = np.random.default_rng(4).normal(size=agent.learner.n_features)
    agent.save(tmp_path / "w.npz")
    loaded, _ = TiledGQAgent.load(tmp_path / "w.npz")
    assert loaded.hit_memory and np.array_equal(loaded.learner.theta, agent.learner.theta)
    plain = make(tiling="joint")
    plain.save(tmp_path / "plain.npz")
    data = dict(np.load(tmp_path / "plain.npz"))
    del data["hit_memory"]  # a file written before the key existed
    np.savez(tmp_path / "old.npz", **data)
    assert not TiledGQAgent.load(tmp_path / "old.npz")[0].hit_memory


def test_hit_memory_rows_start_at_zero_so_initial_q_is_kept_after_a_hit():
    agent = make(tiling="joint_pairs", hit_memory=True, initial_q=100.0)  # 4 tilings: 25 each
    rows = agent.tiler.rows((4, 4, 0, 5))
    assert agent.q_values([*rows, agent.tiler.n_rows + 3]) == pytest.approx([100.0] * N_ACTIONS)

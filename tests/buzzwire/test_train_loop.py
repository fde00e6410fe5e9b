"""The training loop: time-outs, determinism for a seed, validation and selection wire sets."""

import numpy as np
import pytest

from buzzwire.scenario import Scenario
from buzzwire.train import TrainingLog, make_agent, make_env, selection_score, selection_set, train_steps, validation_set
from buzzwire.wires import VALIDATION_SEED, validation_wires


def scenario(**run):
    return Scenario.model_validate(
        {"env": {"amp_max": 20.0, "eval_episodes": 100, "percent_sine": 0.75},
         "learner": {"epsilon_decay_steps": 300},
         "run": {"steps": 1000, "validation_interval": 400, "validation_episodes": 4, "selection_episodes": 3, **run}}
    )


def run(sc):
    env = make_env(sc)
    agent = make_agent(sc, env.config.feature_sizes)
    log, calls = TrainingLog(), []
    train_steps(env, agent, sc, np.random.default_rng(sc.run.seed), on_interval=lambda s, e: calls.append((s, e)), log=log)
    return agent, log, calls


def test_time_outs_cut_episodes_and_intervals_fire_at_the_end_too():
    # the finish is 100 away and a step moves at most 1: no 10-step episode can finish,
    # so 1000 steps are exactly 100 time-outs of 10 steps
    sc = scenario(max_episode_steps=10)
    _, log, calls = run(sc)
    assert len(log.window) == 100 and {r.length for r in log.window} == {10}
    assert not any(r.finished for r in log.window)
    assert calls == [(400, sc.learner.epsilon(399)), (800, sc.learner.epsilon(799)), (1000, sc.learner.epsilon(999))]


def test_same_seed_same_weights_other_seed_other_weights():
    a, _, _ = run(scenario(seed=3))
    b, _, _ = run(scenario(seed=3))
    c, _, _ = run(scenario(seed=4))
    assert np.array_equal(a.learner.theta, b.learner.theta) and np.any(a.learner.theta != 0)
    assert not np.array_equal(a.learner.theta, c.learner.theta)


def test_validation_and_selection_sets_are_distinct_seeded_sets():
    sc = scenario()
    expected = validation_wires(4, VALIDATION_SEED, amp_max=20.0, percent_sine=0.75)
    assert all(np.array_equal(w, e) for w, e in zip(validation_set(sc), expected, strict=True))
    chosen = selection_set(sc)
    assert len(chosen) == 3
    assert all(np.array_equal(w, e) for w, e in zip(chosen, validation_wires(3, VALIDATION_SEED + 1, amp_max=20.0, percent_sine=0.75), strict=True))
    assert not np.array_equal(chosen[0], expected[0])


def test_selection_score_orders_finishes_then_hits_then_return():
    def s(finished, with_hits, mean_return):
        return {"finished": finished, "episodes_with_hits": with_hits, "mean_return": mean_return}
    ranked = sorted([s(90, 0, 1800.0), s(91, 5, -300.0), s(90, 2, 1900.0), s(90, 0, 1700.0)], key=selection_score, reverse=True)
    assert ranked == [s(91, 5, -300.0), s(90, 0, 1800.0), s(90, 0, 1700.0), s(90, 2, 1900.0)]


def test_exclude_backward_leaves_the_17_forward_and_sideways_moves():
    from buzzwire.actions import action_signs
    from buzzwire.train import BACKWARD_ACTIONS, DIAGONAL_ACTIONS, NOOP_ACTION, excluded_actions

    # Table C.4: a = 9 i_w + 3 i_u + i_theta; i_u = 0 is -u
    assert BACKWARD_ACTIONS == (0, 1, 2, 9, 10, 11, 18, 19, 20)
    assert [a for a in range(27) if action_signs(a)[0] == -1] == list(BACKWARD_ACTIONS)
    assert excluded_actions(True, False) == (NOOP_ACTION,) and excluded_actions(False, False) == ()
    # combined translations: i_w and i_u both in {0, 2}
    assert DIAGONAL_ACTIONS == (0, 1, 2, 6, 7, 8, 18, 19, 20, 24, 25, 26)
    assert [a for a in range(27) if 0 not in action_signs(a)[:2]] == list(DIAGONAL_ACTIONS)
    # all three: forward, sideways and turning on the spot, 11 actions
    kept = [a for a in range(27) if a not in excluded_actions(True, True, True)]
    assert kept == [3, 4, 5, 12, 14, 15, 16, 17, 21, 22, 23]
    assert {action_signs(a)[:2] for a in kept} == {(0, -1), (0, 0), (1, 0), (0, 1)}
    # turning translations: a translation (u or w) and a turn in one move
    from buzzwire.train import TURNING_TRANSLATIONS

    assert list(TURNING_TRANSLATIONS) == [
        a for a in range(27) if action_signs(a)[2] != 0 and action_signs(a)[:2] != (0, 0)
    ] and len(TURNING_TRANSLATIONS) == 16
    pure = [a for a in range(27) if a not in excluded_actions(True, True, True, True)]
    assert pure == [4, 12, 14, 16, 22]  # -w, turn -, turn +, +u, +w: one component each
    assert all(sum(v != 0 for v in action_signs(a)) == 1 for a in pure)
    sc = scenario(seed=2)
    sc = sc.model_copy(update={"learner": sc.learner.model_copy(update={"exclude_backward": True})})
    agent = make_agent(sc, make_env(sc).config.feature_sizes)
    assert agent.actions == [3, 4, 5, 6, 7, 8, 12, 14, 15, 16, 17, 21, 22, 23, 24, 25, 26]
    taken = []
    act = agent.act

    def recording_act(*args):
        action, rho = act(*args)
        taken.append(action)
        return action, rho

    agent.act = recording_act
    train_steps(make_env(sc), agent, sc, np.random.default_rng(2), on_interval=lambda s, e: None, log=TrainingLog())
    assert len(taken) == 1000 and set(taken) <= set(agent.actions) and len(set(taken)) == 17  # epsilon 1 -> 0.05: all tried


def test_hit_memory_row_follows_exactly_the_steps_that_hit():
    sc = scenario(seed=5)
    sc = sc.model_copy(update={"learner": sc.learner.model_copy(update={"hit_memory": True})})
    env = make_env(sc)
    agent = make_agent(sc, env.config.feature_sizes)
    assert agent.hit_memory
    steps = []  # (action, hit) of every step, and the rows the learner saw next
    step, learn = env.step, agent.learn

    def recording_step(action):
        out = step(action)
        steps.append([action, out[4]["hit"], out[2]])
        return out

    def recording_learn(rows, action, reward, rho, next_rows, next_q):
        steps[-1].append(next_rows)
        return learn(rows, action, reward, rho, next_rows, next_q)

    env.step, agent.learn = recording_step, recording_learn
    train_steps(env, agent, sc, np.random.default_rng(5), on_interval=lambda s, e: None, log=TrainingLog())
    n_rows = agent.tiler.n_rows
    hits = 0
    for action, hit, finished, next_rows in steps:
        if finished:
            assert next_rows is None
            continue
        memory = [r - n_rows for r in next_rows if r >= n_rows]
        assert memory == ([action] if hit else [])
        hits += hit
    assert hits > 10  # epsilon 1 at the start: plenty of hits to check


def test_hit_reward_replaces_the_env_hit_reward_in_the_learner_only():
    sc = scenario(seed=6)
    sc = sc.model_copy(update={"learner": sc.learner.model_copy(update={"hit_reward": -2500.0})})
    env = make_env(sc)
    agent = make_agent(sc, env.config.feature_sizes)
    seen = []  # (env reward, hit, learned reward) of every step
    step, learn = env.step, agent.learn

    def recording_step(action):
        out = step(action)
        seen.append([out[1], out[4]["hit"]])
        return out

    def recording_learn(rows, action, reward, rho, next_rows, next_q):
        seen[-1].append(reward)
        return learn(rows, action, reward, rho, next_rows, next_q)

    env.step, agent.learn = recording_step, recording_learn
    log = TrainingLog()
    train_steps(env, agent, sc, np.random.default_rng(6), on_interval=lambda s, e: None, log=log)
    hits = [(r, learned) for r, hit, learned in seen if hit]
    assert len(hits) > 10 and {r for r, _ in hits} == {-100.0} and {x for _, x in hits} == {-2500.0}
    assert all(learned == r for r, hit, learned in seen if not hit)
    # the logged returns are the env's: the episodes' totals add up the env rewards
    assert sum(e.episode_return for e in log.window) == sum(r for r, _, _ in seen[: sum(e.length for e in log.window)])


def test_hit_terminal_ends_the_learners_episode_at_each_hit_but_not_the_envs():
    sc = scenario(seed=7, max_episode_steps=50)
    sc = sc.model_copy(update={"learner": sc.learner.model_copy(update={"hit_terminal": True})})
    env = make_env(sc)
    agent = make_agent(sc, env.config.feature_sizes)
    events = []  # ("step", hit, finished) / ("learn", bootstraps) / ("reset",) in call order
    step, learn, reset = env.step, agent.learn, agent.reset_episode

    def recording_step(action):
        out = step(action)
        events.append(("step", out[4]["hit"], out[2]))
        return out

    def recording_learn(rows, action, reward, rho, next_rows, next_q):
        events.append(("learn", next_rows is not None))
        return learn(rows, action, reward, rho, next_rows, next_q)

    def recording_reset():
        events.append(("reset",))
        reset()

    env.step, agent.learn, agent.reset_episode = recording_step, recording_learn, recording_reset
    log = TrainingLog()
    train_steps(env, agent, sc, np.random.default_rng(7), on_interval=lambda s, e: None, log=log)
    steps = [i for i, e in enumerate(events) if e[0] == "step"]
    hits = 0
    for i in steps:
        _, hit, finished = events[i]
        assert events[i + 1] == ("learn", not (hit or finished))  # a hit learns like the finish: no bootstrap
        if hit and not finished:
            assert events[i + 2] == ("reset",)  # ... and clears the traces
            hits += 1
    assert hits > 10
    # the env's episodes go on through the hits: 1000 steps are exactly 20 time-outs of 50 steps
    assert [r.length for r in log.window] == [50] * 20 and sum(r.hits for r in log.window) == hits


def test_action_gap_lowers_the_learned_reward_by_the_actions_shortfall():
    sc = scenario(seed=4)
    sc = sc.model_copy(update={"learner": sc.learner.model_copy(update={"action_gap": 0.5})})
    env = make_env(sc)
    agent = make_agent(sc, env.config.feature_sizes)
    seen = []  # (env reward, learned reward, max_b Q(s, b) - Q(s, a) before the update) of every step
    step, learn = env.step, agent.learn

    def recording_step(action):
        out = step(action)
        seen.append([out[1]])
        return out

    def recording_learn(rows, action, reward, rho, next_rows, next_q):
        q = agent.q_values(rows)  # theta before this update
        seen[-1] += [reward, max(q) - q[action]]
        return learn(rows, action, reward, rho, next_rows, next_q)

    env.step, agent.learn = recording_step, recording_learn
    train_steps(env, agent, sc, np.random.default_rng(4), on_interval=lambda s, e: None, log=TrainingLog())
    assert all(learned == pytest.approx(r - 0.5 * shortfall) for r, learned, shortfall in seen)
    assert sum(shortfall > 1.0 for _, _, shortfall in seen) > 50  # exploring moves that fall short of the greedy one
    assert sum(shortfall == 0.0 for _, _, shortfall in seen) > 50  # greedy moves: the env's reward as it is


def test_action_gap_with_the_shield_keeps_theta_finite():
    sc = scenario(seed=4)
    update = {"action_gap": 0.5, "shield": 0.1, "tiling": "singles_joint_pairs", "epsilon_end": 1.0}  # explore throughout
    sc = sc.model_copy(update={"learner": sc.learner.model_copy(update=update)})
    env = make_env(sc)
    agent = make_agent(sc, env.config.feature_sizes)
    act, hidden = agent.act, []

    def recording_act(q, epsilon, rng):
        action, rho = act(q, epsilon, rng)
        hidden.append(q[action] == -np.inf)  # an exploring move the shield hides from the greedy choice
        return action, rho

    agent.act = recording_act
    train_steps(env, agent, sc, np.random.default_rng(4), on_interval=lambda s, e: None, log=TrainingLog())
    assert sum(hidden) > 5 and np.isfinite(agent.learner.theta).all()  # such moves learn without the gap term

"""The training loop: time-outs, determinism for a seed, validation and selection wire sets."""

import numpy as np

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

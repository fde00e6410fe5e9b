"""Iterate averaging of theta: the running mean by hand, and in the training loop."""

import numpy as np
import pytest

from buzzwire.averaging import IterateAverage
from buzzwire.scenario import Scenario
from buzzwire.train import TrainingLog, evaluated_theta, make_agent, make_average, make_env, train, train_steps


def test_uniform_mean_from_the_start_step():
    average = IterateAverage(start=2)
    average.update(1, np.array([100.0, 100.0]))  # before the start: ignored
    assert average.value is None and average.count == 0
    first = np.array([1.0, 2.0])
    average.update(2, first)
    first[:] = 0.0  # the average holds its own copy
    average.update(3, np.array([3.0, 6.0]))
    assert average.value == pytest.approx([2.0, 4.0])
    average.update(4, np.array([5.0, 10.0]))
    assert average.value == pytest.approx([3.0, 6.0]) and average.count == 3  # (1 + 3 + 5) / 3


def test_finite_horizon_is_uniform_then_exponential():
    average = IterateAverage(start=0, horizon=2)
    for step, x in enumerate((0.0, 2.0, 4.0, 6.0)):
        average.update(step, np.array([x]))
    # 0 -> (0 + 2) / 2 = 1 -> 1 + (4 - 1) / 2 = 2.5 -> 2.5 + (6 - 2.5) / 2 = 4.25
    assert average.value == pytest.approx([4.25])


def test_bad_arguments():
    with pytest.raises(ValueError, match="start"):
        IterateAverage(-1)
    with pytest.raises(ValueError, match="horizon"):
        IterateAverage(0, horizon=0)


def scenario(**learner):
    return Scenario.model_validate(
        {"env": {"amp_max": 20.0, "eval_episodes": 100, "percent_sine": 0.75},
         "learner": {"epsilon_decay_steps": 300, **learner},
         "run": {"steps": 600, "validation_interval": 600, "validation_episodes": 2, "keep_best": False, "recorded_episodes": 0}}
    )


def test_training_loop_averages_the_iterates_and_learns_the_raw_theta():
    sc = scenario(average_start=450)
    env = make_env(sc)
    agent = make_agent(sc, env.config.feature_sizes)
    average = make_average(sc)
    iterates = []
    learn = agent.learn

    def recording_learn(*args):
        delta = learn(*args)
        iterates.append(agent.learner.theta.copy())
        return delta

    agent.learn = recording_learn
    train_steps(env, agent, sc, np.random.default_rng(0), on_interval=lambda s, e: None, log=TrainingLog(), average=average)
    assert len(iterates) == 600 and average.count == 151  # steps 450 ... 600
    assert average.value == pytest.approx(np.mean(iterates[449:], axis=0))
    assert evaluated_theta(agent, average) is average.value
    # the same run without averaging learns the same raw theta
    plain = scenario()
    other = make_agent(plain, env.config.feature_sizes)
    assert make_average(plain) is None and evaluated_theta(other, None) is other.learner.theta
    train_steps(make_env(plain), other, plain, np.random.default_rng(0), on_interval=lambda s, e: None, log=TrainingLog())
    assert np.array_equal(other.learner.theta, agent.learner.theta)


def test_train_saves_and_validates_the_average(tmp_path):
    from buzzwire.agent import TiledGQAgent

    sc = scenario(average_start=300, average_horizon=100)
    metrics = train(sc, tmp_path, progress=False)
    env = make_env(sc)
    agent = make_agent(sc, env.config.feature_sizes)
    average = make_average(sc)
    train_steps(env, agent, sc, np.random.default_rng(0), on_interval=lambda s, e: None, log=TrainingLog(), average=average)
    saved, _ = TiledGQAgent.load(tmp_path / "weights.npz")
    assert np.array_equal(saved.learner.theta, average.value)
    assert not np.array_equal(saved.learner.theta, agent.learner.theta)
    assert metrics["averaged_from_step"] == 300 and metrics["kept_step"] == 600

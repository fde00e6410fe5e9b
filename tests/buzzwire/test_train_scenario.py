"""Buzz-wire scenario files: the shipped ones load, errors point at file:line, env keywords stay in step."""

import inspect
import math
from dataclasses import asdict
from pathlib import Path
from typing import get_args

import pytest

from buzzwire.config import BuzzWireConfig
from buzzwire.env import BuzzWireEnv
from buzzwire.scenario import ConfigError, EnvSection, LearnerSection, TilingName, load_scenario
from buzzwire.tiling import TILINGS

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def write(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


def test_env_section_has_every_env_keyword_with_its_default():
    keywords = {n: p.default for n, p in inspect.signature(BuzzWireEnv).parameters.items() if n != "render_mode"}
    assert EnvSection().model_dump() == keywords == asdict(BuzzWireConfig())


@pytest.mark.parametrize("policy, progress", [("a", 2000.0), ("b", 0.0)])
def test_shipped_policy_scenarios_use_the_appendix_d_settings(policy, progress):
    scenario = load_scenario(SCENARIOS / f"buzzwire-policy-{policy}.yaml")
    env = scenario.env
    assert (env.amp_max, env.eval_episodes, env.percent_sine) == (20.0, 100, 0.75)
    assert (env.reward_finish, env.reward_hit, env.reward_progress) == (2000.0, -100.0, progress)
    assert env.theta_step == math.pi / 18
    assert scenario.run.steps <= 500_000
    assert scenario.n_validation == 100
    assert env.roi_end == "extended"  # the one env setting beyond App. D (docs/buzzwire.md)


def test_policy_a_is_policy_b_with_the_progress_reward():
    a = load_scenario(SCENARIOS / "buzzwire-policy-a.yaml")
    b = load_scenario(SCENARIOS / "buzzwire-policy-b.yaml")
    assert a.learner == b.learner and a.run == b.run
    assert a.env.model_copy(update={"reward_progress": 0.0}) == b.env


def test_unknown_key_is_an_error_with_its_line(tmp_path):
    path = write(tmp_path, "env:\n  amp_max: 20\n  amp_maxx: 3\n")
    with pytest.raises(ConfigError, match=r"s\.yaml:3:3: env\.amp_maxx: unknown key"):
        load_scenario(path)


def test_env_check_failure_points_at_the_env_section(tmp_path):
    path = write(tmp_path, "learner:\n  lam: 0.5\nenv:\n  percent_sine: 1.5\n")
    with pytest.raises(ConfigError, match=r"s\.yaml:4:3: env: percent_sine must be in \[0, 1\]"):
        load_scenario(path)


def test_bad_values_are_errors_with_their_lines(tmp_path):
    path = write(tmp_path, "learner:\n  tiling: cubes\n  gamma: 1.5\nrun:\n  steps: 0\n")
    with pytest.raises(ConfigError) as error:
        load_scenario(path)
    text = str(error.value)
    assert "s.yaml:5:10: run.steps: Input should be greater than or equal to 1" in text
    assert "s.yaml:3:10: learner.gamma: Input should be less than or equal to 1" in text
    assert "s.yaml:2:11: learner.tiling: Input should be 'concat', 'joint', 'joint_theta', 'joint_pairs', 'concat_joint_pairs' or 'singles_joint_pairs'" in text


def test_tiling_names_are_the_tilers():
    assert set(get_args(TilingName)) == set(TILINGS)


def test_average_horizon_needs_average_start(tmp_path):
    with pytest.raises(ConfigError, match=r"s\.yaml:2:3: learner: .*average_horizon needs average_start"):
        load_scenario(write(tmp_path, "learner:\n  average_horizon: 1000\n"))
    learner = LearnerSection(average_start=0, average_horizon=1000)
    assert (learner.average_start, learner.average_horizon) == (0, 1000)


def test_image_observation_is_refused(tmp_path):
    with pytest.raises(ConfigError, match=r"s\.yaml:2:16: env\.observation"):
        load_scenario(write(tmp_path, "env:\n  observation: image\n"))


def test_schedules_are_linear_then_constant():
    learner = LearnerSection(epsilon_start=1.0, epsilon_end=0.1, epsilon_decay_steps=100, alpha=0.2, alpha_end=0.1, alpha_decay_steps=10)
    assert [learner.epsilon(s) for s in (0, 50, 100, 1000)] == pytest.approx([1.0, 0.55, 0.1, 0.1])
    assert [learner.step_size(s) for s in (0, 5, 10, 99)] == pytest.approx([0.2, 0.15, 0.1, 0.1])
    assert LearnerSection(alpha=0.3).step_size(10**6) == 0.3

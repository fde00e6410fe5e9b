"""The formation env against PettingZoo's conformance tests and our own multi-step seed test."""

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, render_test
from pettingzoo.utils import parallel_to_aec

from formation.env import FormationEnv, parallel_env
from formation.scenario import Scenario

SMALL = Scenario().with_overrides({"followers.count": 2})


def test_parallel_api():
    parallel_api_test(parallel_env(scenario=SMALL), num_cycles=200)


def test_aec_api_through_conversion():
    api_test(parallel_to_aec(parallel_env(scenario=SMALL, max_cycles=100)), num_cycles=100)


def test_render_through_conversion():
    # render_test builds env_fn(render_mode="human") only to read metadata; we have no window mode
    def make(render_mode=None):
        return parallel_to_aec(FormationEnv(SMALL, render_mode=None if render_mode == "human" else render_mode, max_cycles=20))

    render_test(make)


def test_rgb_frame_shows_robots_and_active_cones():
    env = FormationEnv(SMALL, render_mode="rgb_array")
    env.reset(seed=1)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (400, 400, 3)
    leader_red = np.all(frame == [200, 40, 40], axis=-1).sum()
    assert leader_red > 50  # the leader disc
    cone_tint = (frame[..., 0] > 200) & (frame[..., 1] < 200) & (frame[..., 1] > 100)
    assert env.readings[1:].min() < np.inf and cone_tint.sum() > 100  # followers see the robot ahead


def _rollout(seed: int, steps: int = 300):
    env = FormationEnv(SMALL)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace = []
    for _ in range(steps):
        actions = {agent: rng.uniform(-1, 1, 2).astype(np.float32) for agent in env.agents}
        obs, rewards, _, _, infos = env.step(actions)
        trace.append((np.concatenate([obs[a] for a in env.agents]), [rewards[a] for a in env.agents], env.poses.copy()))
    return trace


def test_same_seed_same_multistep_rollout_and_different_seed_differs():
    first, again, other = _rollout(3), _rollout(3), _rollout(4)
    for (o1, r1, p1), (o2, r2, p2) in zip(first, again):
        assert np.array_equal(o1, o2) and r1 == r2 and np.array_equal(p1, p2)
    assert not np.array_equal(first[-1][2], other[-1][2])


def test_observation_units_and_infos():
    env = FormationEnv(SMALL)
    obs, infos = env.reset(seed=0)
    assert env.observation_space("follower_1").contains(obs["follower_1"])
    info = infos["follower_1"]
    # a follower starts at the optimal distance behind its predecessor, on the track
    assert abs(info["distance_error"]) < 0.005 and not info["lost"] and info["in_band"]
    assert set(info) >= {"state", "distance_error", "angular_error", "estimated_distance_error", "estimated_angular_error", "lost", "episode_end"}
    # the front sensors see the robot ahead: readings below the range
    assert obs["follower_1"][[0, 7]].max() < env.range_m


def test_follower_driving_away_is_declared_lost_and_replaced():
    env = FormationEnv(SMALL)
    env.reset(seed=0)
    ends = []
    for _ in range(env.lost_after_steps + 60):
        _, rewards, _, _, infos = env.step({"follower_1": np.array([-1.0, -1.0], np.float32), "follower_2": np.zeros(2, np.float32)})
        ends.append(infos["follower_1"]["episode_end"])
        if infos["follower_1"]["declared_lost"]:
            assert rewards["follower_1"] <= -env.scenario.reward.lost + env.scenario.reward.optimal_cell
            assert abs(env.true_errors[0, 0]) < 0.01  # re-placed at the optimal distance
            break
    assert any(ends)


def test_absolute_state_source_uses_ground_truth():
    env = FormationEnv(SMALL.with_overrides({"state.source": "absolute"}))
    env.reset(seed=2)
    env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert np.array_equal(env.state, env.true_errors)


def test_bad_render_mode_is_rejected():
    with pytest.raises(ValueError, match="render_mode"):
        FormationEnv(SMALL, render_mode="human")

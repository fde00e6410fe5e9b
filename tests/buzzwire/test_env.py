"""BuzzWireEnv: registration, check_env, rewards, reset modes, determinism, user wires."""

import dataclasses
import inspect
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import buzzwire  # noqa: F401  (registers the ids)
from buzzwire.config import BuzzWireConfig
from buzzwire.env import BuzzWireEnv
from buzzwire.wires import four_left_corners, validation_wires

IDS = [f"buzzwire/BuzzWire-v{k}" for k in range(4)]
STRAIGHT = np.column_stack((np.linspace(0.0, 100.0, 1001), np.zeros(1001)))  # 0.1 apart, i_goal = 1000
FORWARD, LEFT, STAY = 16, 22, 13  # +u, +w, nothing (Table C.4)

TABLE_C3 = dict(
    amp_max=10, diameter=10, distance_roi=5, eval_episodes=None, goal=100, length=1, n_checkpoints=1,
    n_ele_wall=1000, n_ele_wire=1000, n_enc_angle=11, n_enc_circle=21, n_enc_line=9, n_waves_max=2,
    obs_ele_h=32, obs_ele_w=32, obs_pixel_size_h=1, obs_pixel_size_w=1, percent_sine=0.5,
    reset_mode="prev_pos", reward_checkpoint=0, reward_finish=1000, reward_hit=-100, reward_progress=0,
    seed=None, thickness=1, theta_step=math.pi / 36, wire_set="switched", x_step=1, y_step=1,
)


def make(id_, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # gymnasium: "v0 is out of date, use v3"
        return gym.make(id_, **kwargs)


def straight_env(pose, **kwargs):
    env = BuzzWireEnv(**kwargs)
    obs, info = env.reset(options={"wire": STRAIGHT, "pose": pose})
    return env, obs, info


def test_constructor_keywords_are_table_c3_with_its_defaults():
    params = inspect.signature(BuzzWireEnv).parameters
    for name, default in TABLE_C3.items():
        assert params[name].default == default, name
    assert params["frame"].default == "local" and params["observation"].default == "features"
    # the env's signature and the config dataclass stay in step
    config_fields = {f.name: f.default for f in dataclasses.fields(BuzzWireConfig)}
    assert config_fields == {name: p.default for name, p in params.items() if name != "render_mode"}


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("render_mode", ["rgb_array", "full_view"])
def test_check_env_passes_on_every_id(env_id, render_mode):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # anything check_env complains about fails the test, except:
        # the image variants' pose Box is unbounded in x, y on purpose (user wires can be anywhere)
        warnings.filterwarnings("ignore", message=".*Box observation space (minimum|maximum) value is")
        check_env(make(env_id, render_mode=render_mode).unwrapped)


def test_registered_variants_follow_table_c2():
    expected = {0: ("global", "image"), 1: ("global", "features"), 2: ("local", "image"), 3: ("local", "features")}
    for k, (frame, observation) in expected.items():
        env = make(IDS[k])
        assert (env.unwrapped.config.frame, env.unwrapped.config.observation) == (frame, observation)
        assert env.spec.max_episode_steps == 400


def test_make_with_policy_keywords_and_the_400_step_limit():
    env = make("buzzwire/BuzzWire-v3", amp_max=20, reward_progress=0)
    assert env.unwrapped.config.amp_max == 20 and env.unwrapped.config.reward_progress == 0
    env.reset(seed=0)
    for step in range(1, 401):
        _, _, terminated, truncated, _ = env.step(STAY)
        assert not terminated
        assert truncated == (step == 400)


def test_spaces():
    env = BuzzWireEnv()
    assert env.action_space.n == 27 and env.observation_space.n == 50
    obs, info = env.reset(seed=1)
    assert obs in env.observation_space and set(info) >= {"loop_pose", "hit", "progress_index", "finished"}
    image_env = BuzzWireEnv(observation="image", obs_ele_h=20, obs_ele_w=24)
    obs, _ = image_env.reset(seed=1)
    assert obs["image"].shape == (20, 24, 3) and obs["image"].dtype == np.uint8
    assert obs["pose"] == pytest.approx(np.array(image_env.pose))


def test_starting_pose_is_the_origin_with_the_wire_heading():
    wire = np.array([[0.0, 0.0], [3.0, 4.0], [6.0, 8.0], [40.0, 50.0]])
    env = BuzzWireEnv()
    _, info = env.reset(options={"wire": wire})
    assert info["loop_pose"] == pytest.approx((0.0, 0.0, math.atan2(4.0, 3.0)))
    assert np.array_equal(env.wire, wire)


def test_user_wire_is_validated():
    env = BuzzWireEnv()
    with pytest.raises(ValueError, match="origin"):
        env.reset(options={"wire": STRAIGHT + 1.0})
    with pytest.raises(ValueError, match="shape"):
        env.reset(options={"wire": np.zeros((5, 3))})
    with pytest.raises(ValueError, match="hits"):
        env.reset(options={"wire": STRAIGHT, "pose": (50.0, 4.5, 0.0)})
    hairpin = np.array([(0.0, 0.0), (2.0, 0.0), (2.0, 4.5), (0.0, 4.5)])  # comes back past the loop's edge
    with pytest.raises(ValueError, match="comes back into the loop near its start"):
        env.reset(options={"wire": hairpin})


def test_hit_with_prev_pos_stays_and_costs_reward_hit():
    env, _, _ = straight_env((50.0, 3.5, 0.0))  # right corners 1.5 above the wire
    _, reward, terminated, _, info = env.step(LEFT)  # +w: right corners at -0.5: hit
    assert info["hit"] and reward == -100.0 and not terminated
    assert info["loop_pose"] == (50.0, 3.5, 0.0)
    _, reward, _, _, info = env.step(FORWARD)  # a free move afterwards
    assert not info["hit"] and reward == 0.0 and info["loop_pose"] == pytest.approx((51.0, 3.5, 0.0))


def test_end_walls_are_hit():
    # start wall at x = -(t/2 + r + 1.5 x_step) = -3: one step back is free, the second hits
    env, _, _ = straight_env((0.0, 0.0, 0.0))
    _, _, _, _, info = env.step(10)  # -u to x = -1: back corners at -1.5, 1.5 from the wall
    assert not info["hit"] and info["loop_pose"] == pytest.approx((-1.0, 0.0, 0.0))
    _, _, _, _, info = env.step(10)  # x = -2: back corners at -2.5, 0.5 from the wall
    assert info["hit"] and info["loop_pose"] == pytest.approx((-1.0, 0.0, 0.0))
    # end wall at x = 103: the loop can reach x = 101 but not 102
    env, _, _ = straight_env((101.0, 0.0, 0.0))
    _, _, _, _, info = env.step(FORWARD)
    assert info["hit"]


def test_progress_reward_is_eq_4_6():
    env, _, info = straight_env((50.0, 0.0, 0.0), reward_progress=2000.0)
    assert info["progress_index"] == 500
    _, reward, _, _, info = env.step(FORWARD)
    assert info["progress_index"] == 510 and reward == pytest.approx(2000.0 / 1001 * 10)
    _, reward, _, _, _ = env.step(10)  # back again
    assert reward == pytest.approx(-2000.0 / 1001 * 10)


def test_finish_reward_and_termination():
    env, _, _ = straight_env((98.0, 0.0, 0.0))
    _, reward, terminated, _, info = env.step(FORWARD)
    assert (reward, terminated, info["progress_index"]) == (0.0, False, 990)
    _, reward, terminated, _, info = env.step(FORWARD)
    assert reward == 1000.0 and terminated and info["finished"] and info["progress_index"] == 1000


def test_checkpoint_reward_once_and_checkpoint_reset():
    # one checkpoint at round(1000 / 2) = index 500 (x = 50); reached first at x = 50
    env, _, _ = straight_env((46.0, 0.0, 0.0), reward_checkpoint=7.0, reset_mode="checkpoint", y_step=1.5)
    rewards = [env.step(FORWARD)[1] for _ in range(5)]  # x = 47 ... 51
    assert rewards == [0.0, 0.0, 0.0, 7.0, 0.0]
    for _ in range(2):
        _, reward, _, _, info = env.step(LEFT)  # y = 1.5, 3.0: free
        assert not info["hit"]
    _, reward, _, _, info = env.step(LEFT)  # y = 4.5: hit -> back to the checkpoint pose (50, 0, 0)
    assert info["hit"] and info["loop_pose"] == pytest.approx((50.0, 0.0, 0.0)) and reward == -100.0
    env.step(FORWARD)
    _, reward, _, _, info = env.step(10)  # back over the checkpoint: no second reward
    assert reward == 0.0 and info["checkpoints_reached"] == 1


def test_reset_mode_start_returns_to_the_start_and_loses_progress():
    env, _, _ = straight_env((40.0, 3.5, 0.0), reset_mode="start", reward_progress=1001.0)
    env.step(FORWARD)
    env.step(FORWARD)
    _, reward, _, _, info = env.step(LEFT)
    assert info["hit"] and info["loop_pose"] == (40.0, 3.5, 0.0)
    assert reward == pytest.approx(-100.0 - 20.0)  # progress 420 -> 400 at 1001 / 1001 per index


def test_checkpoint_mode_without_checkpoint_returns_to_the_start():
    env, _, _ = straight_env((10.0, 3.5, 0.0), reset_mode="checkpoint")
    env.step(FORWARD)
    _, _, _, _, info = env.step(LEFT)
    assert info["hit"] and info["loop_pose"] == (10.0, 3.5, 0.0)


def test_global_frame_moves_along_x_whatever_the_heading():
    env, _, _ = straight_env((50.0, 0.0, 0.4), frame="global")
    _, _, _, _, info = env.step(FORWARD)
    assert info["loop_pose"] == pytest.approx((51.0, 0.0, 0.4))
    env, _, _ = straight_env((50.0, 0.0, 0.4))
    _, _, _, _, info = env.step(FORWARD)
    assert info["loop_pose"] == pytest.approx((50.0 + math.cos(0.4), math.sin(0.4), 0.4))


def rollout(env, seed, n_steps=300):
    rng = np.random.default_rng(123)
    obs, info = env.reset(seed=seed)
    trace = [(obs.tobytes(), info["loop_pose"], env.unwrapped.wire.tobytes())]
    for _ in range(n_steps):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(27)))
        trace.append((obs.tobytes(), reward, info["loop_pose"], info["hit"], info["progress_index"]))
        if terminated or truncated:
            obs, info = env.reset()
            trace.append((obs.tobytes(), env.unwrapped.wire.tobytes()))
    return trace


def wires_after_reset(env, seed, n):
    env.reset(seed=seed)
    wires = [env.unwrapped.wire.copy()]
    for _ in range(n - 1):
        env.reset()
        wires.append(env.unwrapped.wire.copy())
    return wires


def test_same_seed_same_rollout_and_wires():
    a, b = make(IDS[3]), make(IDS[3])
    assert rollout(a, 7) == rollout(b, 7)
    first, second = wires_after_reset(a, 11, 4), wires_after_reset(b, 11, 4)
    assert all(np.array_equal(x, y) for x, y in zip(first, second, strict=True))
    assert not np.array_equal(wires_after_reset(a, 12, 1)[0], first[0])
    assert not np.array_equal(first[0], first[1])  # a fresh wire every episode


def test_seed_parameter_fixes_a_single_wire():
    env = BuzzWireEnv(seed=3)
    wires = wires_after_reset(env, 0, 2) + wires_after_reset(env, 1, 2)
    assert all(np.array_equal(w, wires[0]) for w in wires)
    assert not np.array_equal(wires_after_reset(BuzzWireEnv(seed=4), 0, 1)[0], wires[0])


def test_eval_episodes_cycle_through_the_validation_set():
    env = BuzzWireEnv(eval_episodes=3, amp_max=20.0, percent_sine=0.75)
    expected = validation_wires(3, amp_max=20.0, percent_sine=0.75, goal=100.0, n_points=1000, n_waves_max=2.0)
    seen = []
    for k in range(4):
        env.reset(seed=0 if k == 0 else None)
        seen.append(env.wire.copy())
    assert all(np.array_equal(w, e) for w, e in zip(seen, expected + expected[:1], strict=True))
    env.reset(seed=5)  # a seeded reset restarts the cycle
    assert np.array_equal(env.wire, expected[0])


def test_named_wire_set():
    env = BuzzWireEnv(wire_set="four_left_corners")
    env.reset(seed=0)
    assert np.array_equal(env.wire, four_left_corners())


def test_invalid_arguments_are_rejected():
    for bad in (dict(reset_mode="restart"), dict(frame="polar"), dict(wire_set="spiral"), dict(diameter=0.0)):
        with pytest.raises(ValueError):
            BuzzWireEnv(**bad)
    with pytest.raises(RuntimeError):
        BuzzWireEnv().step(0)


def test_render_modes_return_uint8_images():
    env = BuzzWireEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (256, 256, 3) and frame.dtype == np.uint8
    full = BuzzWireEnv(render_mode="full_view")
    full.reset(seed=0)
    view = full.render()
    assert view.dtype == np.uint8 and view.ndim == 3 and max(view.shape[:2]) >= 512
    assert BuzzWireEnv().render() is None


def test_config_derived_values():
    cfg = BuzzWireEnv().config
    assert cfg.corner_reach == pytest.approx(math.hypot(5.0, 0.5))
    assert cfg.wall_gap == pytest.approx(0.5 + 1.0 + 1.5)
    assert cfg.wall_half_length == pytest.approx(11.0)
    assert cfg.feature_sizes == (9, 9, 21, 11) and cfg.n_features == 50


def test_read_only_state_after_reset():
    env, _, info = straight_env((20.0, 0.0, 0.0))
    assert env.goal_index == info["goal_index"] == 1000
    assert env.walls.shape == (1000, 2)
    assert env.corners()[1] == pytest.approx((20.5, 5.0))  # B, front-left

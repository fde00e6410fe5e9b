"""The Trainer's compiled step (`formation.fused`) gives the modular path's run bit for bit (issue 7)."""

import json
import math

import numpy as np
import pytest

from formation import jit
from formation.fused import DrawBlock, FusedLoop
from formation.learners import GQLambda
from formation.physics.leader import Leader, LeaderConfig
from formation.physics.track import Circle, circle_offsets_into
from formation.run import Trainer
from formation.scenario import Scenario

# small, with many episode ends (tight band, short loss time) and checkpoints inside the run
BUSY = Scenario().with_overrides({
    "followers.count": 3, "run.steps": 10**6, "run.log_interval": 100, "run.checkpoint_interval": 700,
    "run.window": 500, "run.stabilisation_window": 200, "run.record_interval": 0, "followers.lost_after_s": 0.5,
})


def _run(scenario, tmp_path, name, *, fused, steps, monkeypatch):
    monkeypatch.setenv("FORMATION_FUSED", "1" if fused else "0")
    trainer = Trainer(scenario, tmp_path / name, record=False)
    trainer.start()
    assert (FusedLoop.unsupported(trainer) is None) == fused
    trainer.train(steps, progress=False, finish=False)
    return trainer


def _assert_same_run(a, b):
    for agent in a.agents:
        la, lb = a.agents[agent].learner, b.agents[agent].learner
        assert np.array_equal(la.theta, lb.theta)
        assert np.array_equal(la.w, lb.w)
        assert np.array_equal(la.traces(), lb.traces())
    for name in ("poses", "readings", "reward", "true_errors", "estimated_errors", "state", "in_band", "lost",
                 "sensed", "declared_lost", "episode_end", "collided", "_unseen", "_last_angle"):
        assert np.array_equal(getattr(a.env, name), getattr(b.env, name)), name
    assert a.env.state_index == b.env.state_index and a.env.true_index == b.env.true_index
    assert a.state_index == b.state_index and a.true_index == b.true_index
    assert a.env.get_state()[0] == b.env.get_state()[0]  # generator, cycles, leader memory
    assert a.rng.bit_generator.state == b.rng.bit_generator.state
    assert a.metrics.summary(wall_time_s=1.0) == b.metrics.summary(wall_time_s=1.0)


def test_fused_run_equals_the_modular_run_with_episode_ends_and_checkpoints(tmp_path, monkeypatch):
    fused = _run(BUSY, tmp_path, "fused", fused=True, steps=2500, monkeypatch=monkeypatch)
    modular = _run(BUSY, tmp_path, "modular", fused=False, steps=2500, monkeypatch=monkeypatch)
    _assert_same_run(fused, modular)
    summary = fused.metrics.summary(wall_time_s=1.0)
    assert sum(f["losses"] + f["collisions"] for f in summary["followers"].values()) >= 5  # re-placements ran
    state = [json.loads((t.out_dir / "checkpoint" / "state.json").read_text()) for t in (fused, modular)]
    state[0].pop("wall_time_s"), state[1].pop("wall_time_s")
    assert state[0] == state[1] and state[0]["step"] == 2100


def test_a_fused_run_continues_after_train_returns_and_after_a_resume(tmp_path, monkeypatch):
    whole = _run(BUSY, tmp_path, "whole", fused=True, steps=1500, monkeypatch=monkeypatch)
    parts = _run(BUSY, tmp_path, "parts", fused=True, steps=600, monkeypatch=monkeypatch)
    monkeypatch.setenv("FORMATION_FUSED", "0")
    parts.train(1000, progress=False, finish=False)  # the modular path picks up from the fused one
    monkeypatch.setenv("FORMATION_FUSED", "1")
    parts.train(1500, progress=False, finish=False)
    _assert_same_run(whole, parts)
    resumed = Trainer.resume(tmp_path / "whole", record=False)  # from its checkpoint at 1400
    resumed.train(1500, progress=False, finish=False)
    _assert_same_run(whole, resumed)


@pytest.mark.parametrize("override, reason", [
    ({"faults.wheels.noise_sigma_m_s": 0.01}, "faults are injected"),
    ({"sensors.noise.sigma_m": 0.002}, "sensor noise is on"),
    ({"world.track.kind": "ellipse", "world.track.minor_radius": 0.4}, "the track is a Ellipse, not a circle"),
])
def test_scenarios_the_fused_step_does_not_cover_train_the_modular_way(tmp_path, override, reason):
    trainer = Trainer(BUSY.with_overrides(override), tmp_path, record=False)
    trainer.start()
    assert FusedLoop.unsupported(trainer) == reason
    trainer.train(200, progress=False, finish=False)
    assert trainer.step_count == 200
    with pytest.raises(ValueError, match=reason):
        FusedLoop(trainer, np.zeros((49, 2)))


def _same_state(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same_state(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


@pytest.mark.parametrize("method", ["random", "standard_normal"])
@pytest.mark.parametrize("bit_generator", [np.random.PCG64, np.random.MT19937])
def test_draw_block_uses_and_leaves_the_generator_like_one_call_per_value(method, bit_generator):
    blocked, plain = np.random.Generator(bit_generator(3)), np.random.Generator(bit_generator(3))
    block = DrawBlock(blocked, method, size=16)
    used = []
    for n in (3, 1, 5, 16, 2, 7, 0):
        block.reserve(n)
        p = int(block.position[0])
        used += block.values[p : p + n].tolist()
        block.position[0] = p + n
    block.sync()
    assert used == [getattr(plain, method)() for _ in used]
    assert _same_state(blocked.bit_generator.state, plain.bit_generator.state)
    block.sync()  # idempotent
    assert blocked.random() == plain.random()


def _command_reference(leader, readings, normal):
    """Leader.command as first written in plain Python (before it called `leader_wheels`)."""
    cfg = leader.config
    mean = cfg.mean_speed_m_s
    speed = mean + (leader.speed_m_s - mean) * leader._decay + leader._kick * normal
    leader.speed_m_s = speed = min(max(speed, cfg.min_speed_m_s), cfg.max_speed_m_s)
    left, centre, right = readings
    if left + centre + right < cfg.lost_threshold:
        omega = leader._last_side * cfg.lost_turn_rate_rad_s
    else:
        total = left + centre + right
        y_line = cfg.sensor_spacing_m * (left - right) / total if total > 0 else 0.0
        if y_line != 0.0:
            leader._last_side = math.copysign(1.0, y_line)
        omega = speed * 2.0 * y_line / (cfg.lookahead_m**2 + y_line**2)
    half = omega * cfg.axle_m / 2.0
    v_left, v_right = speed - half, speed + half
    peak = max(abs(v_left), abs(v_right))
    if peak > cfg.max_wheel_speed_m_s:
        scale = cfg.max_wheel_speed_m_s / peak
        v_left, v_right = v_left * scale, v_right * scale
    return v_left, v_right


@pytest.mark.parametrize("config", [LeaderConfig(), LeaderConfig(min_speed_m_s=0.1, max_speed_m_s=0.125)])
def test_leader_command_equals_its_plain_python_form(config):
    draws = np.random.default_rng(11)
    compiled, reference = Leader(config), Leader(config)
    compiled.reset(np.random.default_rng(2))
    reference.reset(np.random.default_rng(2))
    for k in range(5000):
        readings = draws.uniform(0.0, 1.0, 3) * (0.02 if k % 9 == 0 else 1.0)  # some lost-line steps
        if k % 13 == 0:
            readings[0] = readings[2]  # y_line = 0
        normal = float(np.random.default_rng([5, k]).standard_normal())
        rng_k = np.random.default_rng([5, k])
        assert compiled.command(readings, rng_k) == _command_reference(reference, readings.tolist(), normal)
        assert compiled.get_state() == reference.get_state()


@pytest.mark.parametrize("compiled", [True, False])
def test_circle_offsets_kernel_equals_the_track_method(compiled):
    circle = Circle(radius=0.7, centre=(0.1, -0.2))
    points = np.random.default_rng(4).uniform(-1.0, 1.0, (20000, 2))
    out = np.empty(20000)
    (circle_offsets_into if compiled else jit.interpreted(circle_offsets_into))(points, circle.radius, *circle.centre, out)
    assert np.array_equal(out, circle.lateral_offset(points))


def test_move_into_copies_the_storage_and_keeps_using_it():
    learner = GQLambda(6, alpha=0.1, eta=0.0)
    learner.learn(((1,), (1.0,)), ((2,), (1.0,)), 0.5, 0.9, 1.0, 1.0)
    before = learner.theta.copy(), learner.traces()
    rows = np.zeros((2, 6)), np.zeros((2, 6)), np.zeros((2, 6)), np.zeros((2, 6), np.int64), np.zeros((2, 1), np.int64)
    learner.move_into(*(a[1] for a in rows))
    assert np.array_equal(rows[0][1], before[0]) and np.array_equal(rows[2][1], before[1])
    assert rows[4][1, 0] == learner.n_active_traces == 1
    learner.learn(((3,), (1.0,)), ((2,), (1.0,)), 0.5, 0.9, 1.0, 1.0)
    assert np.array_equal(rows[0][1], learner.theta) and rows[0][1, 3] != 0.0
    assert not rows[0][0].any()  # the other row is untouched
    with pytest.raises(ValueError, match="C-contiguous float64"):
        learner.move_into(np.zeros(6, np.float32), *(a[0] for a in rows[1:]))


def test_quiet_steps_stop_before_every_step_the_loop_acts_on(tmp_path):
    trainer = Trainer(BUSY.with_overrides({"run.log_interval": 50, "run.checkpoint_interval": 250}), tmp_path,
                      record=False)
    expected = {0: 49, 49: 0, 50: 49, 240: 9, 249: 0, 250: 49, 2450: 49, 2490: 9, 2499: 0}
    for step, quiet in expected.items():
        trainer.step_count = step
        assert trainer._quiet_steps(total=2500) == quiet, step
    trainer.step_count = 10
    assert trainer._quiet_steps(total=15) == 4  # the run's end comes first
    recording = Trainer(BUSY.with_overrides({"run.log_interval": 50, "run.record_interval": 30}), tmp_path / "rec",
                        record=False)
    recording.recorder = object()  # only its presence matters here
    recording.step_count = 0
    assert recording._quiet_steps(total=2500) == 29  # the recording at step 30 comes first

"""`formation robustness`: the evaluation loop against an independent rollout, the table, the files."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from formation.cli import main
from formation.env import FormationEnv
from formation.metrics import block_mask
from formation.robustness import (
    FAULTS, evaluate, fault_scenarios, format_table, load_run, parse_faults, parse_levels, robustness_table, table_csv,
)
from formation.run import Trainer
from formation.scenario import Scenario

TINY = Scenario().with_overrides({
    "name": "tiny", "followers.count": 2, "run.steps": 600, "run.log_interval": 100, "run.checkpoint_interval": 0,
    "run.window": 300, "run.stabilisation_window": 100, "run.record_interval": 0,
})


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robust") / "run"
    trainer = Trainer(TINY, folder, record=False)
    trainer.start()
    trainer.train(progress=False)
    return folder


def _reference_rollout(scenario, agents, steps, seed):
    """Greedy rollout written from the env's infos only (no MetricsTracker)."""
    env = FormationEnv(scenario)
    _, infos = env.reset(seed=seed)
    profile = scenario.profile()
    coder = profile.state_coder()
    mask = block_mask(profile.n_distance, profile.n_angle).ravel()
    speeds = np.array([profile.wheel_speeds(a) for a in range(profile.n_actions)]) / profile.max_wheel_speed_m_s
    in_block = sensed_block = in_band = losses = 0
    for _ in range(steps):
        actions, true_cells, sensed_cells = {}, [], []
        for agent_id, agent in agents.items():
            info = infos[agent_id]
            sensed = coder.index(*info["state"])
            true_cells.append(coder.index(info["distance_error"], info["angular_error"]))
            sensed_cells.append(sensed)
            actions[agent_id] = speeds[agent.greedy_action(sensed)]
        _, _, _, _, infos = env.step(actions)
        in_block += sum(mask[c] for c in true_cells)
        sensed_block += sum(mask[c] for c in sensed_cells)
        in_band += sum(infos[a]["in_band"] for a in agents)
        losses += sum(infos[a]["declared_lost"] for a in agents)
    n = steps * len(agents)
    return {"share_3x3": sensed_block / n, "share_3x3_true": in_block / n, "time_in_band": in_band / n, "losses": losses}


@pytest.mark.parametrize("overrides", [{}, {"faults.latency_steps": 2, "faults.ir_sigma_m": 0.01}], ids=["clean", "faulty"])
def test_evaluate_matches_an_independent_greedy_rollout(run_dir, overrides):
    scenario, agents = load_run(run_dir)
    scenario = scenario.with_overrides(overrides) if overrides else scenario
    got = evaluate(scenario, agents, steps=250, seed=5)
    expected = _reference_rollout(scenario, agents, 250, 5)
    for key, value in expected.items():
        assert got[key] == pytest.approx(value, abs=1e-12), key


def test_greedy_evaluation_leaves_the_weights_alone(run_dir):
    scenario, agents = load_run(run_dir)
    before = {k: a.learner.theta.copy() for k, a in agents.items()}
    evaluate(scenario, agents, steps=50, seed=1)
    assert all(np.array_equal(before[k], agents[k].learner.theta) for k in agents)


def test_parsing_and_level_overrides():
    assert parse_faults(None) == list(FAULTS)
    assert parse_faults("latency, ir_noise,latency") == ["latency", "ir_noise"]
    assert parse_levels(["latency=0,2", "ir_noise=0.005"]) == {"latency": (0.0, 2.0), "ir_noise": (0.005,)}
    assert FAULTS["dead_sensor"].overrides(7) == {"faults.sensor.index": 7, "faults.sensor.mode": "dead"}
    rows = fault_scenarios(TINY, ["latency", "stuck_sensor"], {"latency": (3,), "stuck_sensor": (1,)})
    assert [(name, level) for name, level, _ in rows] == [("none", 0.0), ("latency", 3.0), ("stuck_sensor", 1.0)]
    assert rows[1][2].faults.latency_steps == 3 and rows[2][2].faults.sensor.mode == "stuck"
    assert not rows[0][2].faults.enabled


def test_command_writes_csv_and_png_and_level_zero_repeats_the_baseline(run_dir, capsys):
    code = main(["robustness", str(run_dir), "--faults", "latency,dead_sensor", "--levels", "latency=0,2", "dead_sensor=7",
                 "--steps", "80"])
    assert code == 0
    out = capsys.readouterr().out
    assert "3x3 true" in out and "wrote" in out
    with open(run_dir / "robustness.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["fault"], float(r["level"])) for r in rows] == [("none", 0), ("latency", 0), ("latency", 2), ("dead_sensor", 7)]
    metrics = ("share_3x3", "share_3x3_true", "time_in_band", "losses", "collisions")
    assert all(rows[0][m] == rows[1][m] for m in metrics)
    scenario, agents = load_run(run_dir)
    direct = evaluate(scenario.with_overrides({"faults.latency_steps": 2}), agents, steps=80, seed=scenario.run.seed + 1)
    assert float(rows[2]["share_3x3_true"]) == pytest.approx(direct["share_3x3_true"], abs=1e-6)
    assert (run_dir / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_learning_columns_and_recovery_rule(run_dir):
    scenario, agents = load_run(run_dir)
    rows = robustness_table(scenario, agents, ["latency"], {"latency": (0, 3)}, steps=60, seed=2, learn_steps=60)
    baseline = rows[0]["learned_share_3x3_true"]  # the same learning budget without faults
    for row in rows:
        assert row["recovered"] == (row["learned_share_3x3_true"] >= baseline - 0.05)
    assert rows[1]["learned_share_3x3_true"] == rows[0]["learned_share_3x3_true"]
    text = table_csv(rows)
    assert text.splitlines()[0].endswith("learned_losses,recovered")
    assert "recovered" in format_table(rows)

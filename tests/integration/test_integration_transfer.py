"""Projection of a full-profile value function onto 5x5/3x3, and loading initial weights."""

from __future__ import annotations

import numpy as np
import pytest

from embedded.document import default_document
from formation.learners import AgentConfig, GQAgent, PROFILES
from formation.scenario import Scenario
from formation.transfer import init_weights, overlap_fractions, project_agent, project_theta, target_profile

FULL, EMBEDDED = PROFILES["full"], PROFILES["embedded"]


def test_overlap_fractions_by_hand() -> None:
    np.testing.assert_allclose(overlap_fractions(np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0])), [[1.0], [1.0]])
    np.testing.assert_allclose(overlap_fractions(np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0, 3.0])),
                               [[1.0, 0.0], [0.5, 0.5]])


def brute_force(fine, coarse, theta, visits):
    """Loop-by-loop reference of the documented weighted mean (no kron, no matrix products)."""
    def overlap(lo, hi, clo, chi):
        return max(0.0, min(hi, chi) - max(lo, clo)) / (hi - lo)

    fd, fa = fine.state_coder().first.edges, fine.state_coder().second.edges
    cd, ca = coarse.state_coder().first.edges, coarse.state_coder().second.edges
    fw, cw = fine.action_coder().first.edges, coarse.action_coder().first.edges
    q = theta.reshape(fine.n_states, fine.n_actions)
    out = np.zeros(coarse.n_features)
    for I in range(coarse.n_distance):
        for J in range(coarse.n_angle):
            weights = {}
            for i in range(fine.n_distance):
                for j in range(fine.n_angle):
                    area = overlap(fd[i], fd[i + 1], cd[I], cd[I + 1]) * overlap(fa[j], fa[j + 1], ca[J], ca[J + 1])
                    if area > 0:
                        weights[i * fine.n_angle + j] = area
            visited = {s: a * visits[s] for s, a in weights.items() if visits[s] > 0}
            weights = visited or weights
            for L in range(coarse.n_wheel):
                for R in range(coarse.n_wheel):
                    num = den = 0.0
                    for s, ws in weights.items():
                        for l in range(fine.n_wheel):
                            for r in range(fine.n_wheel):
                                va = overlap(fw[l], fw[l + 1], cw[L], cw[L + 1]) * overlap(fw[r], fw[r + 1], cw[R], cw[R + 1])
                                num += ws * va * q[s, l * fine.n_wheel + r]
                                den += ws * va
                    out[(I * coarse.n_angle + J) * coarse.n_actions + L * coarse.n_wheel + R] = num / den
    return out


def test_projection_equals_brute_force_reference() -> None:
    rng = np.random.default_rng(4)
    theta = rng.normal(size=FULL.n_features)
    visits = np.where(rng.random(FULL.n_states) < 0.6, rng.integers(1, 1000, FULL.n_states), 0).astype(float)
    visits[:9] = 0.0  # a whole corner unvisited: the area-weight fallback
    np.testing.assert_allclose(project_theta(FULL, EMBEDDED, theta, visits), brute_force(FULL, EMBEDDED, theta, visits),
                               rtol=1e-12, atol=1e-12)


def test_projection_properties() -> None:
    # a constant Q stays constant; the same profile maps to itself; a single visited fine tile wins
    const = np.full(FULL.n_features, 2.5)
    np.testing.assert_allclose(project_theta(FULL, EMBEDDED, const), 2.5)
    theta = np.random.default_rng(1).normal(size=FULL.n_features)
    np.testing.assert_allclose(project_theta(FULL, FULL, theta, np.ones(FULL.n_states)), theta, atol=1e-12)
    visits = np.zeros(FULL.n_states)
    centre = 4 * 9 + 4  # the optimal fine cell lies inside the optimal coarse cell (2, 2)
    visits[centre] = 1.0
    q = np.zeros(FULL.n_features)
    q[centre * 49 : centre * 49 + 49] = 7.0
    coarse = project_theta(FULL, EMBEDDED, q, visits).reshape(25, 9)
    np.testing.assert_allclose(coarse[12], 7.0)
    with pytest.raises(ValueError):
        project_theta(FULL, EMBEDDED, q, np.ones(3))


def test_project_agent_and_target_profile() -> None:
    scenario = Scenario().with_overrides({"state.angle_finest_deg": 8.0})
    coarse = target_profile(scenario)
    assert (coarse.n_distance, coarse.n_wheel) == (5, 3)
    assert coarse.angle_finest_width_rad == scenario.profile().angle_finest_width_rad
    agent = GQAgent(scenario.profile(), AgentConfig(alpha=0.2), theta=np.ones(FULL.n_features))
    agent.learner.w = np.ones(FULL.n_features)
    projected = project_agent(agent, coarse)
    assert projected.config == agent.config and projected.profile == coarse
    np.testing.assert_allclose(projected.learner.theta, 1.0)
    assert not projected.learner.w.any()


def test_init_weights_loads_and_checks() -> None:
    doc = default_document("embedded")
    doc["theta"] = [float(i) for i in range(225)]
    agents = {"follower_1": GQAgent("embedded"), "follower_2": GQAgent("embedded")}
    assert init_weights(agents, doc, followers=["follower_2"]) == ["follower_2"]
    assert not agents["follower_1"].learner.theta.any()
    np.testing.assert_array_equal(agents["follower_2"].learner.theta, np.arange(225.0))
    assert agents["follower_2"].greedy_action(0) == 8
    with pytest.raises(ValueError, match="profile"):
        init_weights({"f": GQAgent("full")}, doc)
    other = GQAgent(Scenario().with_overrides({"learner.profile": "embedded", "state.distance_range": 0.08}).profile())
    with pytest.raises(ValueError, match="distance tiling"):
        init_weights({"f": other}, doc)


def test_run_from_cli_starts_from_the_weights(tmp_path) -> None:
    from pathlib import Path

    from embedded import weights as weights_file
    from formation.cli import main as cli_main
    from formation.export import build_document
    from formation.scenario import load_scenario

    target = Path(__file__).resolve().parents[2] / "scenarios" / "transfer-target.yaml"
    scenario = load_scenario(target)
    agent = GQAgent(scenario.profile(), AgentConfig())
    agent.learner.theta = np.random.default_rng(0).normal(size=225)
    doc = build_document(scenario, agent, provenance={"scenario_sha256": "", "steps": 0, "seed": 0, "follower": 1,
                                                       "created": "test"})
    path = tmp_path / "w.json"
    weights_file.dump(doc, str(path))
    wrong = tmp_path / "wrong"
    source = target.with_name("transfer-source.yaml")
    assert cli_main(["run-from", str(source), "--init-weights", str(path), "--out", str(wrong), "--no-progress"]) == 2
    assert not wrong.exists()
    out = tmp_path / "run"
    assert cli_main(["run-from", str(target), "--init-weights", str(path), "--steps", "50", "--out", str(out),
                     "--no-record", "--no-progress"]) == 0
    learned = GQAgent.load(out / "weights" / "follower_1.npz").learner.theta
    changed = np.flatnonzero(learned != agent.learner.theta)
    assert 0 < len(changed) < 225  # the run continued from the file's theta (50 steps touch few features)

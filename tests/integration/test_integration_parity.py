"""Simulator vs embedded runtime: estimator, greedy action and GQ(lambda) learning agree."""

from __future__ import annotations

import math
import numpy as np
import pytest

from embedded.agent import Runtime
from embedded.calibration import default_calibration
from embedded.estimator import DEFAULT_BEARINGS_RAD, Estimator
from embedded.gq import GQLambda as EmbeddedGQ
from formation.export import build_document
from formation.learners import AgentConfig, GQAgent, PROFILES
from formation.sensors.estimator import estimate_from_readings
from formation.sensors.proximity import scan

R = 0.037
N_VECTORS = 10_000


@pytest.mark.parametrize("aperture_deg", [70.0, 40.0])
def test_estimators_agree_on_random_vectors(aperture_deg: float) -> None:
    aperture = math.radians(aperture_deg)
    rng = np.random.default_rng(7)
    d = np.where(rng.random((N_VECTORS, 8)) < 0.45, rng.uniform(0.0, 0.15, (N_VECTORS, 8)), np.inf)
    de, ae, lost = estimate_from_readings(d, optimal_distance=0.12, aperture_rad=aperture)
    est = Estimator(body_radius=R, bearings=DEFAULT_BEARINGS_RAD, range_m=0.15, optimal_distance=0.12, aperture_rad=aperture)
    ref = [est(row) for row in d.tolist()]
    assert lost.tolist() == [r[2] for r in ref]
    np.testing.assert_allclose(de, [r[0] for r in ref], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(ae, [r[1] for r in ref], rtol=0.0, atol=1e-12)


def test_estimators_agree_on_scanned_placements() -> None:
    # physically consistent readings (where the geometric branches are taken), 40-deg cones
    aperture = math.radians(40.0)
    rng = np.random.default_rng(8)
    est = Estimator(body_radius=R, bearings=DEFAULT_BEARINGS_RAD, range_m=0.15, optimal_distance=0.0, aperture_rad=aperture)
    rows = []
    for _ in range(400):
        dist, bearing = rng.uniform(0.075, 0.2), rng.uniform(-1.6, 1.6)
        poses = np.array([[dist * math.cos(bearing), dist * math.sin(bearing), rng.uniform(-3, 3)], [0.0, 0.0, 0.0]])
        rows.append(scan(poses, np.zeros((0, 4)), aperture_rad=aperture)[1])
    d = np.array(rows)
    de, ae, lost = estimate_from_readings(d, optimal_distance=0.0, aperture_rad=aperture)
    ref = np.array([est(row) for row in d.tolist()])
    assert (lost == ref[:, 2].astype(bool)).all() and (~lost).sum() > 300
    np.testing.assert_allclose(de, ref[:, 0], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(ae, ref[:, 1], rtol=0.0, atol=1e-12)


def _scenario():
    from formation.scenario import Scenario

    return Scenario().with_overrides({"sensors.aperture_deg": 70.0})


@pytest.mark.parametrize("profile_name", ["full", "embedded"])
def test_greedy_action_parity_on_random_proximity_vectors(profile_name: str) -> None:
    scenario = _scenario().with_overrides({"learner.profile": profile_name})
    profile = scenario.profile()
    rng = np.random.default_rng(11)
    agent = GQAgent(profile, AgentConfig(), theta=rng.normal(size=profile.n_features))
    doc = build_document(scenario, agent, provenance={"scenario_sha256": scenario.digest, "steps": 0, "seed": 0,
                                                       "follower": 1, "created": "test"})
    runtime = Runtime(doc)
    cal = default_calibration()
    raw = np.where(rng.random((N_VECTORS, 8)) < 0.5, rng.integers(0, 4096, (N_VECTORS, 8)), 0)
    distances = np.array([cal.distances(row) for row in raw.tolist()])
    de, ae, lost = estimate_from_readings(distances, optimal_distance=scenario.followers.optimal_distance,
                                          aperture_rad=scenario.sensors.aperture_rad)
    checked = 0
    for i in range(N_VECTORS):
        if lost[i]:
            continue
        sim = agent.greedy_action((de[i], ae[i]))
        assert runtime.greedy_action_of(distances[i].tolist()) == sim
        checked += 1
    assert checked > 0.9 * N_VECTORS


def test_learning_on_a_recorded_stream_equals_the_simulator_learner() -> None:
    """Record every GQ(lambda) call of a simulator agent (phi, phi_bar, lambda, gamma, R, rho,
    episode ends) over 3000 transitions; replay the stream on embedded GQ(lambda)."""
    profile = PROFILES["embedded"]
    config = AgentConfig(alpha=0.1, eta=0.5, gamma=0.9, lam=0.8, epsilon=0.2)
    agent = GQAgent(profile, config)
    stream: list[tuple] = []
    sparse_learn = agent.learner.learn_sparse

    def recording(phi_idx, phi_val, bar_idx, bar_val, lam, gamma, reward, rho, interest=1.0):
        stream.append(("learn", dict(zip(phi_idx, phi_val)), dict(zip(bar_idx, bar_val)), lam, gamma, reward, rho, interest))
        return sparse_learn(phi_idx, phi_val, bar_idx, bar_val, lam, gamma, reward, rho, interest)

    reset = agent.learner.reset_traces

    def recording_reset():
        stream.append(("reset",))
        reset()

    agent.learner.learn_sparse = recording
    agent.learner.reset_traces = recording_reset
    rng = np.random.default_rng(3)
    state = int(rng.integers(profile.n_states))
    for t in range(3000):
        action = agent.act(state, rng)
        next_state = int(rng.integers(profile.n_states)) if rng.random() < 0.5 else state
        terminal = t % 97 == 96
        agent.learn(state, action, float(rng.normal()), None if terminal else next_state, terminal=terminal)
        state = int(rng.integers(profile.n_states)) if terminal else next_state
    assert sum(1 for item in stream if item[0] == "learn") == 3000
    assert any(item[0] == "learn" and item[6] not in (0.0, 1.0) for item in stream)  # off-policy ratios

    learner = EmbeddedGQ(profile.n_features, config.alpha, config.eta)
    for item in stream:
        if item[0] == "reset":
            learner.reset_traces()
        else:
            learner.learn(*item[1:])
    np.testing.assert_allclose(learner.theta, agent.learner.theta, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(learner.w, agent.learner.w, rtol=0.0, atol=1e-9)
    assert np.abs(agent.learner.theta).max() > 0.1  # something was learned

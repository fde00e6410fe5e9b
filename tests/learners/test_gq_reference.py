"""GQ(λ) against a dense implementation of the SPEC §6 equations written here, and the golden case."""

from __future__ import annotations

import numpy as np
import pytest

from formation.learners import GQLambda, as_sparse


def dense_gq_step(theta, w, e, phi, phi_bar, lam, gamma, reward, rho, interest, alpha, eta):
    """SPEC §6 per-step procedure on dense vectors (the reference)."""
    delta = reward + gamma * theta @ phi_bar - theta @ phi
    e = rho * e + interest * phi
    theta = theta + alpha * (delta * e - gamma * (1 - lam) * (w @ e) * phi_bar)
    w = w + alpha * eta * (delta * e - (w @ phi) * phi)
    e = gamma * lam * e
    return delta, theta, w, e


def random_vector(rng: np.random.Generator, n: int, one_hot: bool) -> np.ndarray:
    dense = np.zeros(n)
    if one_hot:
        dense[rng.integers(n)] = 1.0
    else:
        idx = rng.choice(n, size=rng.integers(1, 6), replace=False)
        dense[idx] = rng.normal(size=idx.size)
    return dense


def as_input(rng: np.random.Generator, dense: np.ndarray):
    """The same vector either as an (indices, values) tuple (random order) or dense."""
    if rng.random() < 0.5:
        return dense
    idx = np.flatnonzero(dense)
    rng.shuffle(idx)
    return (idx, dense[idx])


@pytest.mark.parametrize("seed", range(6))
def test_sparse_equals_dense_reference_on_random_streams(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, alpha, eta = 40, 0.05, rng.choice([0.0, 0.5, 2.0])
    theta0 = rng.normal(size=n)
    learner = GQLambda(n, alpha, eta, theta=theta0)
    theta, w, e = theta0.copy(), np.zeros(n), np.zeros(n)
    rho_seen = set()
    for step in range(300):
        one_hot = rng.random() < 0.5
        phi = random_vector(rng, n, one_hot)
        phi_bar = random_vector(rng, n, one_hot=False) * (rng.random() < 0.9)
        lam, gamma = rng.uniform(0, 1), rng.uniform(0, 1)
        rho = rng.choice([0.0, 1.0, rng.uniform(0, 3)])
        rho_seen.add(rho == 0.0)
        reward, interest = rng.normal(), rng.choice([1.0, rng.uniform(0, 2)])
        delta_ref, theta, w, e = dense_gq_step(
            theta, w, e, phi, phi_bar, lam, gamma, reward, rho, interest, alpha, eta
        )
        delta = learner.learn(as_input(rng, phi), as_input(rng, phi_bar), lam, gamma, reward, rho, interest)
        assert delta == pytest.approx(delta_ref, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(learner.theta, theta, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(learner.w, w, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(learner.traces(), e, rtol=1e-12, atol=1e-12)
    assert rho_seen == {True, False}
    assert np.all(np.isfinite(theta)) and np.all(np.isfinite(w))
    assert np.abs(e).max() > 0
    assert np.abs(w).max() > 0 or eta == 0.0


def test_trace_threshold_prunes_small_entries() -> None:
    learner = GQLambda(4, 0.1, 1.0, trace_threshold=0.3)
    learner.learn((np.array([0]), np.array([1.0])), np.zeros(4), lam=0.5, gamma=0.8, reward=0.0, rho=1.0)
    assert learner.n_active_traces == 1  # 0.4 kept
    np.testing.assert_allclose(learner.traces(), [0.4, 0, 0, 0])
    learner.learn((np.array([1]), np.array([1.0])), np.zeros(4), lam=0.5, gamma=0.8, reward=0.0, rho=1.0)
    np.testing.assert_allclose(learner.traces(), [0.0, 0.4, 0, 0])  # 0.16 <= 0.3 dropped
    learner.learn((np.array([2]), np.array([1.0])), np.zeros(4), lam=0.5, gamma=0.0, reward=0.0, rho=1.0)
    assert learner.n_active_traces == 0  # γλ = 0 empties the trace
    learner.learn((np.array([3]), np.array([1.0])), np.zeros(4), lam=1.0, gamma=1.0, reward=0.0, rho=1.0)
    learner.reset_traces()
    assert learner.n_active_traces == 0 and not learner.traces().any()


def test_golden_three_steps_by_hand() -> None:
    """α = 0.5, η = 0.5 (β = 0.25), three features, θ = w = e = 0 at the start."""
    learner = GQLambda(3, alpha=0.5, eta=0.5)
    # Step 1: φ = e0, φ̄ = e1, γ = 0.5, λ = 0.5, R = 1, ρ = 1.
    #   δ = 1 + 0.5·0 − 0 = 1;  e = e0;  wᵀe = 0
    #   θ = 0 + 0.5·(1·e0 − 0) = [0.5, 0, 0];  w = 0 + 0.25·(1·e0 − 0) = [0.25, 0, 0]
    #   e = 0.25·e0
    delta = learner.learn(([0], [1.0]), ([1], [1.0]), lam=0.5, gamma=0.5, reward=1.0, rho=1.0)
    assert delta == 1.0
    np.testing.assert_array_equal(learner.theta, [0.5, 0, 0])
    np.testing.assert_array_equal(learner.w, [0.25, 0, 0])
    np.testing.assert_array_equal(learner.traces(), [0.25, 0, 0])
    # Step 2: φ = e1, φ̄ = 0.5 e0 + 0.5 e2, γ = 1, λ = 0.5, R = 0, ρ = 2.
    #   δ = 0 + 1·(0.5·0.5 + 0.5·0) − θ1 = 0.25
    #   e = 2·[0.25, 0, 0] + e1 = [0.5, 1, 0];  wᵀe = 0.25·0.5 = 0.125;  wᵀφ = w1 = 0
    #   θ = [0.5,0,0] + 0.5·(0.25·[0.5,1,0] − 1·0.5·0.125·[0.5,0,0.5])
    #     = [0.5,0,0] + 0.5·[0.125 − 0.03125, 0.25, −0.03125] = [0.546875, 0.125, −0.015625]
    #   w = [0.25,0,0] + 0.25·(0.25·[0.5,1,0] − 0) = [0.28125, 0.0625, 0]
    #   e = 1·0.5·[0.5, 1, 0] = [0.25, 0.5, 0]
    delta = learner.learn(([1], [1.0]), ([0, 2], [0.5, 0.5]), lam=0.5, gamma=1.0, reward=0.0, rho=2.0)
    assert delta == 0.25
    np.testing.assert_array_equal(learner.theta, [0.546875, 0.125, -0.015625])
    np.testing.assert_array_equal(learner.w, [0.28125, 0.0625, 0])
    np.testing.assert_array_equal(learner.traces(), [0.25, 0.5, 0])
    # Step 3 (terminal, exploratory): φ = e0, φ̄ = 0, γ = 0, λ = 0.5, R = 2, ρ = 0.
    #   δ = 2 + 0 − 0.546875 = 1.453125
    #   e = 0·e + e0 = e0 (old trace cut, current φ still added);  wᵀφ = w0 = 0.28125
    #   θ = θ + 0.5·(1.453125·e0) = [1.2734375, 0.125, −0.015625]
    #   w = w + 0.25·(1.453125 − 0.28125)·e0 = [0.28125 + 0.29296875, 0.0625, 0] = [0.57421875, 0.0625, 0]
    #   e = 0·0.5·e = 0
    delta = learner.learn(([0], [1.0]), np.zeros(3), lam=0.5, gamma=0.0, reward=2.0, rho=0.0)
    assert delta == 1.453125
    np.testing.assert_array_equal(learner.theta, [1.2734375, 0.125, -0.015625])
    np.testing.assert_array_equal(learner.w, [0.57421875, 0.0625, 0])
    np.testing.assert_array_equal(learner.traces(), [0, 0, 0])


def test_constructor_and_inputs_are_checked() -> None:
    learner = GQLambda(5, 0.1, 1.0, theta=[1, 2, 3, 4, 5])
    assert learner.theta.dtype == np.float64 and learner.theta.tolist() == [1, 2, 3, 4, 5]
    learner.theta = np.zeros(5)  # reassignment keeps the fast scalar path consistent
    learner.learn(([2], [1.0]), ([3], [1.0]), 0.0, 0.0, 1.0, 1.0)
    assert learner.theta.tolist() == [0, 0, 0.1, 0, 0]
    with pytest.raises(ValueError, match="shape"):
        GQLambda(5, 0.1, 1.0, theta=np.zeros(4))
    with pytest.raises(ValueError, match="shape"):
        learner.w = np.zeros((5, 1))
    with pytest.raises(ValueError, match="n_features"):
        GQLambda(0, 0.1, 1.0)
    with pytest.raises(ValueError, match="alpha"):
        GQLambda(3, -0.1, 1.0)
    with pytest.raises(ValueError, match="outside"):
        as_sparse(([5], [1.0]), 5)
    with pytest.raises(ValueError, match="equal length"):
        as_sparse(([1, 2], [1.0]), 5)
    with pytest.raises(ValueError, match="unique"):
        as_sparse(([1, 1], [1.0, 2.0]), 5)
    with pytest.raises(ValueError, match="integers"):
        as_sparse(([1.0], [1.0]), 5)
    with pytest.raises(ValueError, match="dense"):
        as_sparse(np.zeros(4), 5)
    assert as_sparse(np.array([0.0, 2.0, 0.0, -1.0]), 4) == ([1, 3], [2.0, -1.0])


def test_set_traces_inverts_traces():
    import numpy as np

    from formation.learners import GQLambda

    learner = GQLambda(10, 0.1, 1.0)
    for step in range(5):
        learner.learn(((step,), (1.0,)), ((step + 1,), (1.0,)), 0.9, 0.9, 1.0, 1.0)
    copy = GQLambda(10, 0.1, 1.0)
    copy.set_traces(learner.traces())
    assert np.array_equal(copy.traces(), learner.traces()) and copy.n_active_traces == learner.n_active_traces

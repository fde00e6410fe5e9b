"""Sparse GQ(lambda) against a dense pure-Python reference written from SPEC section 6, and Watkins Q(lambda)."""

from __future__ import annotations

import random

import pytest

from embedded.gq import GQLambda


def dense_step(theta, w, e, phi, phi_bar, lam, gamma, reward, rho, interest, alpha, eta):
    """SPEC section 6 on dense lists, term by term (independent of embedded.gq)."""
    n = len(theta)
    dot = lambda a, b: sum(a[i] * b[i] for i in range(n))  # noqa: E731
    delta = reward + gamma * dot(theta, phi_bar) - dot(theta, phi)
    e = [rho * e[i] + interest * phi[i] for i in range(n)]
    we, wphi = dot(w, e), dot(w, phi)
    theta = [theta[i] + alpha * (delta * e[i] - gamma * (1 - lam) * we * phi_bar[i]) for i in range(n)]
    w = [w[i] + alpha * eta * (delta * e[i] - wphi * phi[i]) for i in range(n)]
    e = [gamma * lam * x for x in e]
    return theta, w, e, delta


def _dense(sparse: dict[int, float], n: int) -> list[float]:
    out = [0.0] * n
    for i, v in sparse.items():
        out[i] += v
    return out


@pytest.mark.parametrize("form", ["dict", "pairs"])
def test_sparse_equals_dense_reference_on_random_streams(form: str) -> None:
    rng = random.Random(42)
    n, alpha, eta = 60, 0.05, 0.7
    theta0 = [rng.uniform(-1, 1) for _ in range(n)]
    sparse = GQLambda(n, alpha, eta, theta=theta0)
    theta, w, e = list(theta0), [0.0] * n, [0.0] * n
    for _ in range(400):
        phi = {rng.randrange(n): 1.0} if rng.random() < 0.6 else {rng.randrange(n): rng.uniform(-1, 1) for _ in range(3)}
        phi_bar = {rng.randrange(n): rng.random() for _ in range(rng.randrange(0, 5))}
        lam, gamma = rng.choice([0.0, 0.5, 0.9, 1.0]), rng.choice([0.0, 0.8, 0.99])
        rho = rng.choice([0.0, 1.0, 1.3, 0.4])
        reward, interest = rng.uniform(-2, 2), rng.choice([1.0, 0.5])
        args = (phi, phi_bar) if form == "dict" else ((list(phi), list(phi.values())), (list(phi_bar), list(phi_bar.values())))
        delta = sparse.learn(*args, lam, gamma, reward, rho, interest)
        theta, w, e, ref_delta = dense_step(
            theta, w, e, _dense(phi, n), _dense(phi_bar, n), lam, gamma, reward, rho, interest, alpha, eta
        )
        assert delta == pytest.approx(ref_delta, abs=1e-12)
    assert max(abs(a - b) for a, b in zip(sparse.theta, theta)) < 1e-12
    assert max(abs(a - b) for a, b in zip(sparse.w, w)) < 1e-12
    traces = _dense(sparse.traces(), n)
    assert max(abs(a - b) for a, b in zip(traces, e)) < 1e-12
    assert any(x != 0.0 for x in sparse.w)  # the secondary weights were really exercised


def test_eta_zero_greedy_target_is_watkins_q_lambda() -> None:
    """With eta = 0 and rho in {0, 1}, GQ(lambda) is Watkins' Q(lambda) (accumulating traces)."""
    rng = random.Random(9)
    n_s, n_a, alpha, gamma, lam = 6, 3, 0.1, 0.9, 0.7
    gq = GQLambda(n_s * n_a, alpha, 0.0)
    q = [[0.0] * n_a for _ in range(n_s)]
    z = [[0.0] * n_a for _ in range(n_s)]
    s = 0
    for _ in range(500):
        a = rng.randrange(n_a)
        greedy_now = q[s][a] == max(q[s])
        s2, r = rng.randrange(n_s), rng.uniform(-1, 1)
        best = max(q[s2])
        ties = [b for b in range(n_a) if q[s2][b] == best]
        # Watkins: cut the traces after an exploratory action, then accumulate
        if not greedy_now:
            z = [[0.0] * n_a for _ in range(n_s)]
        delta = r + gamma * best - q[s][a]
        z[s][a] += 1.0
        for i in range(n_s):
            for b in range(n_a):
                q[i][b] += alpha * delta * z[i][b]
                z[i][b] *= gamma * lam
        rho = 1.0 if greedy_now else 0.0
        gq.learn({s * n_a + a: 1.0}, {s2 * n_a + b: 1.0 / len(ties) for b in ties}, lam, gamma, r, rho)
        s = s2
    flat = [v for row in q for v in row]
    assert max(abs(x - y) for x, y in zip(gq.theta, flat)) < 1e-12
    assert gq.w == [0.0] * (n_s * n_a)


def test_two_steps_by_hand() -> None:
    gq = GQLambda(2, 0.5, 1.0)
    # step 1: phi = e0, phi_bar = e1, R = 1, gamma = 0.5, lambda = 0.5, rho = 1
    d1 = gq.learn({0: 1.0}, {1: 1.0}, 0.5, 0.5, 1.0, 1.0)
    # delta = 1; e = [1, 0]; w.e = 0 -> theta = [0.5, 0]; w = [0.5, 0]; e = [0.25, 0]
    assert d1 == 1.0 and gq.theta == [0.5, 0.0] and gq.w == [0.5, 0.0] and gq.traces() == {0: 0.25}
    # step 2: phi = e1, phi_bar = e0, R = 0, same gamma/lambda, rho = 2
    d2 = gq.learn({1: 1.0}, {0: 1.0}, 0.5, 0.5, 0.0, 2.0)
    # delta = 0 + 0.5*0.5 - 0 = 0.25; e = [0.5, 1]; w.e = 0.25; w.phi = 0
    # theta0 = 0.5 + 0.5*(0.25*0.5 - 0.5*0.5*0.25*1) = 0.53125; theta1 = 0.5*0.25 = 0.125
    # w = [0.5 + 0.5*0.125, 0.5*0.25] = [0.5625, 0.125]; e = 0.25*[0.5, 1]
    assert d2 == 0.25
    assert gq.theta == pytest.approx([0.53125, 0.125])
    assert gq.w == pytest.approx([0.5625, 0.125])
    assert gq.traces() == pytest.approx({0: 0.125, 1: 0.25})


def test_trace_threshold_and_reset() -> None:
    gq = GQLambda(3, 0.1, 1.0, trace_threshold=0.3)
    gq.learn({0: 1.0}, {}, 0.5, 0.9, 0.0, 1.0)  # e0 = 0.45 > 0.3 stays
    assert set(gq.traces()) == {0}
    gq.learn({1: 1.0}, {}, 0.5, 0.9, 0.0, 1.0)  # e0 = 0.45 * 0.45 = 0.2025 dropped
    assert set(gq.traces()) == {1}
    gq.reset_traces()
    assert gq.traces() == {}
    with pytest.raises(ValueError):
        GQLambda(3, 0.1, 1.0, theta=[0.0, 0.0])
    with pytest.raises(ValueError):
        gq.learn(([0, 1], [1.0]), {}, 0.5, 0.9, 0.0, 1.0)

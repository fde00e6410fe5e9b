"""Micro-benchmark of the learning core (not a test): µs per call, median of repetitions.

    .venv/bin/python benchmarks/learners.py [--calls 2000] [--repeats 7]

Workload per profile (full: 3969 features, embedded: 225): one-hot φ and φ̄ (greedy target),
ε = 0.1 behaviour so ρ = 0 on ~10 % of steps (trace cut) and ρ = 1/b(A*) otherwise,
γ = 0.9, λ = 0.8. Rows:

* `GQLambda.learn_sparse` (Python lists, the agent's path) and `GQLambda.learn` ((indices, values)
  numpy tuples, the pinned API);
* `dense numpy reference`: the SPEC §6 equations on dense vectors, O(n_features) per call;
* `sparse numpy index arrays`: the same sparse algorithm with traces as numpy index/value arrays
  (the alternative to the dict, kept here only to measure it);
* `GQAgent.learn` (state indices given) and `GQAgent.act`.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from formation.learners import PROFILES, AgentConfig, GQAgent, GQLambda


def median_us(run: Callable[[int], None], calls: int, repeats: int) -> float:
    """Median over `repeats` of the mean µs per call of `run(i)` for i in range(calls)."""
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for i in range(calls):
            run(i)
        samples.append((time.perf_counter() - start) / calls * 1e6)
    return statistics.median(samples)


class DenseReference:
    """SPEC §6 on dense vectors."""

    def __init__(self, n: int, alpha: float, eta: float) -> None:
        self.theta, self.w, self.e = np.zeros(n), np.zeros(n), np.zeros(n)
        self.alpha, self.eta = alpha, eta

    def learn(self, phi, phi_bar, lam, gamma, reward, rho, interest=1.0) -> float:
        delta = reward + gamma * self.theta @ phi_bar - self.theta @ phi
        self.e = rho * self.e + interest * phi
        self.theta += self.alpha * (delta * self.e - gamma * (1 - lam) * (self.w @ self.e) * phi_bar)
        self.w += self.alpha * self.eta * (delta * self.e - (self.w @ phi) * phi)
        self.e *= gamma * lam
        return float(delta)


class ArrayTraces:
    """The sparse algorithm with traces in numpy index / value arrays (for comparison only)."""

    def __init__(self, n: int, alpha: float, eta: float) -> None:
        self.theta, self.w = np.zeros(n), np.zeros(n)
        self.idx, self.val = np.zeros(0, dtype=np.intp), np.zeros(0)
        self.alpha, self.eta = alpha, eta

    def learn(self, i: int, j: int, lam, gamma, reward, rho) -> float:
        theta, w = self.theta, self.w
        delta = reward + gamma * theta[j] - theta[i]
        val = self.val * rho if rho != 0.0 else self.val[:0]
        idx = self.idx if rho != 0.0 else self.idx[:0]
        hit = np.flatnonzero(idx == i)
        if hit.size:
            val[hit[0]] += 1.0
        else:
            idx, val = np.append(idx, i), np.append(val, 1.0)
        w_e = float(w[idx] @ val)
        w_phi = w[i]
        theta[idx] += self.alpha * delta * val
        theta[j] -= self.alpha * gamma * (1 - lam) * w_e
        w[idx] += self.alpha * self.eta * delta * val
        w[i] -= self.alpha * self.eta * w_phi
        self.idx, self.val = idx, val * (gamma * lam)
        return float(delta)


def stream(profile: str, calls: int, seed: int) -> dict[str, list]:
    """A one-hot transition stream: slowly wandering state, ε = 0.1 exploration."""
    rng = np.random.default_rng(seed)
    p = PROFILES[profile]
    s = p.n_states // 2
    states, actions, rhos = [], [], []
    b_greedy = 0.9 + 0.1 / p.n_actions
    for _ in range(calls + 1):
        s = int(np.clip(s + rng.integers(-1, 2) * rng.integers(0, 2), 0, p.n_states - 1))
        states.append(s)
        actions.append(int(rng.integers(p.n_actions)))
        rhos.append(0.0 if rng.random() < 0.1 else 1.0 / b_greedy)
    phi = [states[k] * p.n_actions + actions[k] for k in range(calls)]
    phi_bar = [states[k + 1] * p.n_actions + actions[k + 1] for k in range(calls)]
    return {"states": states, "phi": phi, "phi_bar": phi_bar, "rho": rhos}


def bench_profile(profile: str, calls: int, repeats: int) -> list[tuple[str, float, str]]:
    p = PROFILES[profile]
    n = p.n_features
    data = stream(profile, calls, seed=0)
    phi, phi_bar, rho, states = data["phi"], data["phi_bar"], data["rho"], data["states"]
    lam, gamma, alpha, eta = 0.8, 0.9, 0.1, 1.0
    rows = []

    gq = GQLambda(n, alpha, eta)
    active = []

    def run_sparse(i: int) -> None:
        gq.learn_sparse((phi[i],), (1.0,), (phi_bar[i],), (1.0,), lam, gamma, 1.0, rho[i])
        active.append(gq.n_active_traces)

    rows.append(("GQLambda.learn_sparse (lists)", median_us(run_sparse, calls, repeats), ""))
    rows[-1] = (*rows[-1][:2], f"mean active traces {np.mean(active):.1f}")

    gq2 = GQLambda(n, alpha, eta)
    tuples = [((np.array([phi[i]]), np.ones(1)), (np.array([phi_bar[i]]), np.ones(1))) for i in range(calls)]

    def run_tuple(i: int) -> None:
        gq2.learn(tuples[i][0], tuples[i][1], lam, gamma, 1.0, rho[i])

    rows.append(("GQLambda.learn ((indices, values))", median_us(run_tuple, calls, repeats), ""))

    dense = DenseReference(n, alpha, eta)
    eye = np.eye(n)

    def run_dense(i: int) -> None:
        dense.learn(eye[phi[i]], eye[phi_bar[i]], lam, gamma, 1.0, rho[i])

    rows.append(("dense numpy reference", median_us(run_dense, calls, repeats), "O(n_features)"))

    arrays = ArrayTraces(n, alpha, eta)

    def run_arrays(i: int) -> None:
        arrays.learn(phi[i], phi_bar[i], lam, gamma, 1.0, rho[i])

    rows.append(("sparse numpy index arrays", median_us(run_arrays, calls, repeats), ""))

    rng = np.random.default_rng(1)
    agent = GQAgent(profile, AgentConfig(alpha=alpha, eta=eta, gamma=gamma, lam=lam, epsilon=0.1))
    agent.learner.theta = rng.normal(scale=0.1, size=n)  # no artificial all-tied rows
    acts = [agent.act(s, rng) for s in states]

    def run_agent_learn(i: int) -> None:
        agent.learn(states[i], acts[i], 1.0, states[i + 1])

    rows.append(("GQAgent.learn (state index)", median_us(run_agent_learn, calls, repeats), ""))

    def run_agent_act(i: int) -> None:
        agent.act(states[i], rng)

    rows.append(("GQAgent.act (state index)", median_us(run_agent_act, calls, repeats), ""))
    pairs = [agent.state_coder.centre(s) for s in states]

    def run_agent_act_pair(i: int) -> None:
        agent.act(pairs[i], rng)

    rows.append(("GQAgent.act ((distance, angle))", median_us(run_agent_act_pair, calls, repeats), ""))

    def run_learn_index(i: int) -> None:
        agent.learn_index(states[i], acts[i], 1.0, states[i + 1], False)

    rows.append(("GQAgent.learn_index (training loop)", median_us(run_learn_index, calls, repeats), "one compiled kernel"))

    def run_act_index(i: int) -> None:
        agent.act_index(states[i], rng)

    rows.append(("GQAgent.act_index (training loop)", median_us(run_act_index, calls, repeats), "one compiled kernel"))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    print(f"median of {args.repeats} x {args.calls} calls, µs per call")
    for profile in ("full", "embedded"):
        print(f"\n[{profile}: {PROFILES[profile].n_features} features]")
        for name, us, note in bench_profile(profile, args.calls, args.repeats):
            print(f"  {name:<38} {us:8.2f}  {note}")


if __name__ == "__main__":
    main()

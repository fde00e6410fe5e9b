"""Microseconds per embedded control step (calibrate -> estimate -> state -> act -> learn), pure Python.

Both profiles, random weights files built here, a stream of realistic raw IR readings (robot in
front at a wandering gap and bearing, never lost, so every step learns). Compares the sparse runtime with a
dense pure-Python GQ(lambda) reference plugged into the same runtime, and checks they agree.

    .venv/bin/python benchmarks/embedded_runtime.py [--steps 20000] [--repeats 5]

Prints medians over the repeats. Target (issue 5): full profile <= 50 us per learning step.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import random
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from embedded import weights  # noqa: E402
from embedded.agent import Runtime  # noqa: E402
from embedded.calibration import default_calibration  # noqa: E402
from embedded.document import default_document  # noqa: E402
from embedded.estimator import DEFAULT_BEARINGS_RAD  # noqa: E402


class DenseGQ:
    """Dense GQ(lambda) on plain lists: every step touches all n features (the reference)."""

    def __init__(self, n: int, alpha: float, eta: float, theta: list, w: list):
        self.n, self.alpha, self.eta = n, alpha, eta
        self.theta, self.w, self.e = list(theta), list(w), [0.0] * n

    def reset_traces(self) -> None:
        self.e = [0.0] * self.n

    def learn(self, phi: dict, phi_bar: dict, lam: float, gamma: float, reward: float, rho: float, interest: float = 1.0) -> float:
        n, theta, w = self.n, self.theta, self.w
        phi_d = [0.0] * n
        for i, v in phi.items():
            phi_d[i] = v
        bar_d = [0.0] * n
        for i, v in phi_bar.items():
            bar_d[i] = v
        delta = reward + gamma * sum(t * b for t, b in zip(theta, bar_d)) - sum(t * p for t, p in zip(theta, phi_d))
        e = [rho * x + interest * p for x, p in zip(self.e, phi_d)]
        we = sum(a * b for a, b in zip(w, e))
        wphi = sum(a * b for a, b in zip(w, phi_d))
        c = gamma * (1.0 - lam) * we
        self.theta = [t + self.alpha * (delta * x - c * b) for t, x, b in zip(theta, e, bar_d)]
        self.w = [v + self.alpha * self.eta * (delta * x - wphi * p) for v, x, p in zip(w, e, phi_d)]
        self.e = [gamma * lam * x for x in e]
        return delta


def readings_stream(n: int, seed: int) -> list:
    """Raw readings of a robot in front wandering in gap and bearing (always seen)."""
    rng = random.Random(seed)
    cal = default_calibration()
    gap, bearing, out = 0.06, 0.0, []
    for _ in range(n):
        gap = min(max(gap + rng.gauss(0.0, 0.004), 0.0), 0.14)
        bearing = min(max(bearing + rng.gauss(0.0, 0.05), -1.2), 1.2)
        seen = [abs(b - bearing) < 0.4 for b in DEFAULT_BEARINGS_RAD]
        d = [gap + rng.uniform(0.0, 0.005) if s and gap < 0.15 else math.inf for s in seen]
        out.append(cal.readings(d))
    return out


def random_document(profile: str, seed: int, path: str) -> dict:
    rng = random.Random(seed)
    n = len(default_document(profile)["theta"])
    doc = default_document(profile, theta=[rng.gauss(0.0, 0.1) for _ in range(n)], w=[rng.gauss(0.0, 0.01) for _ in range(n)])
    weights.dump(doc, path)
    return weights.load(path, expect_profile=profile)


def time_runtime(runtime: Runtime, stream: list) -> float:
    step = runtime.step
    start = time.perf_counter()
    for raw in stream:
        step(raw)
    return (time.perf_counter() - start) / len(stream) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--dense-steps", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print("python %s on %s (%s), %d cores" % (platform.python_version(), platform.machine(), platform.processor() or "?", os.cpu_count() or 0))
    stream = readings_stream(args.steps, 1)
    with tempfile.TemporaryDirectory() as folder:
        for profile in ("full", "embedded"):
            doc = random_document(profile, 2, os.path.join(folder, profile + ".json"))
            act, learn, dense, traces = [], [], [], []
            for r in range(args.repeats):
                act.append(time_runtime(Runtime(doc, learn=False, rng=random.Random(r)), stream))
                rt = Runtime(doc, learn=True, rng=random.Random(r))
                learn.append(time_runtime(rt, stream))
                traces.append(len(rt.learner.traces()))
            sparse = Runtime(doc, learn=True, rng=random.Random(9))
            ref = Runtime(doc, learn=True, rng=random.Random(9))
            ref.learner = DenseGQ(len(doc["theta"]), doc["hyper"]["alpha"], doc["hyper"]["eta"], doc["theta"], doc["w"])
            short = stream[: args.dense_steps]
            for _ in range(max(1, args.repeats // 2)):
                dense.append(time_runtime(ref, short))
                ref = Runtime(doc, learn=True, rng=random.Random(9))
                ref.learner = DenseGQ(len(doc["theta"]), doc["hyper"]["alpha"], doc["hyper"]["eta"], doc["theta"], doc["w"])
            time_runtime(ref, short)
            time_runtime(sparse, short)
            diff = max(abs(a - b) for a, b in zip(sparse.learner.theta, ref.learner.theta))
            n_features = len(doc["theta"])
            print(
                "%-8s %4d features  act only %6.1f us  act+learn (sparse) %6.1f us  dense reference %8.1f us  "
                "speed-up %5.0fx  max|theta sparse - dense| %.1e after %d steps  traces at end %d"
                % (profile, n_features, statistics.median(act), statistics.median(learn), statistics.median(dense),
                   statistics.median(dense) / statistics.median(learn), diff, len(short), statistics.median(traces))
            )
    print("target: full profile act+learn <= 50 us per step")


if __name__ == "__main__":
    main()

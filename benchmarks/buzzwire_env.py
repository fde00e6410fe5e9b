"""Speed of the buzz-wire env: BuzzWire-v3 steps per second (median of repeats).

Run: .venv/bin/python benchmarks/buzzwire_env.py [--steps N] [--repeats R]
Policies: 'random' (uniform actions; many hits near the start) and 'mostly-forward' (action 16,
+u, with probability 0.8, else uniform: the loop travels and meets new grid cells). Resets on
termination/truncation are included in the time. 'unwrapped' is the bare env, 'make' the
gymnasium.make stack (TimeLimit, OrderEnforcing, PassiveEnvChecker). Rates are steps per second
of this process's CPU time (time.process_time), which other sessions on a shared machine disturb
less than wall time; the wall-time median is printed too.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import gymnasium as gym
import numpy as np

import buzzwire  # noqa: F401  (registers the ids)


def actions(policy: str, n: int, rng: np.random.Generator) -> list[int]:
    uniform = rng.integers(27, size=n)
    if policy == "random":
        return [int(a) for a in uniform]
    forward = rng.random(n) < 0.8
    return [16 if f else int(a) for f, a in zip(forward, uniform, strict=True)]


def steps_per_second(env: gym.Env, plan: list[int], seed: int) -> tuple[float, float]:
    """(CPU-time rate, wall-time rate) of running ``plan`` from ``reset(seed=seed)``."""
    env.reset(seed=seed)
    cpu, wall = time.process_time(), time.perf_counter()
    for action in plan:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return len(plan) / (time.process_time() - cpu), len(plan) / (time.perf_counter() - wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        made = gym.make("buzzwire/BuzzWire-v3", amp_max=20, percent_sine=0.75, theta_step=np.pi / 18)
    for policy in ("random", "mostly-forward"):
        for name, env in (("unwrapped", made.unwrapped), ("make", made)):
            if name == "unwrapped":
                env = gym.wrappers.TimeLimit(made.unwrapped, 400)  # keep episodes the same length
            runs = [
                steps_per_second(env, actions(policy, args.steps, np.random.default_rng(r)), r)
                for r in range(args.repeats)
            ]
            rates = [cpu for cpu, _ in runs]
            print(
                f"BuzzWire-v3 {policy:>14} {name:>9}: median {statistics.median(rates):8.0f} steps/s CPU "
                f"(min {min(rates):.0f}, max {max(rates):.0f}; wall median "
                f"{statistics.median(wall for _, wall in runs):.0f}; {args.repeats} x {args.steps} steps)"
            )


if __name__ == "__main__":
    main()

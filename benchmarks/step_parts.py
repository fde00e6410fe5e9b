"""Where one paper-scenario training step spends its time: each piece timed on its own.

    .venv/bin/python benchmarks/step_parts.py [--calls 3000] [--repeats 5]

Trains `scenarios/paper-line4.yaml` for 2000 steps, then times every piece of the step but the
physics (`FormationEnv.step_arrays`' leader and sensing, the agents' act/learn, the metrics) by
calling it repeatedly on the current state: the best of `--repeats` runs of `--calls` calls, in µs per call, and the number
of calls per env step. The pieces are not exactly additive (caches, the loop around them):
compare their sum with the full row of `formation bench`.
"""

from __future__ import annotations

import argparse
import tempfile
import timeit
from pathlib import Path

import numpy as np

from formation.bench import TrainerRunner, load_paper, machine
from formation.rewards import follower_reward
from formation.sensors.floor import floor_readings


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        runner = TrainerRunner(load_paper(), Path(tmp), record=False)
        runner(2000)
        trainer = runner.trainer
        env, agent, metrics = trainer.env, next(iter(trainer.agents.values())), trainer.metrics
        rng = np.random.default_rng(0)
        poses, walls = env.world.poses(), env.world.walls
        n = env.n_followers
        w = env.scenario.reward
        truth = env.true_errors
        abs_truth = np.abs(truth)
        s, s_next = trainer.state_index[0], trainer.state_index[1]
        pieces = [
            ("leader: floor readings + command", 1, lambda: env.leader.command(
                floor_readings(env.track, poses[:1], line_width=env._line_width)[0], rng)),
            ("world.poses", 1, env.world.poses),
            ("env._sense (scan, estimator, states)", 1, lambda: env._sense(poses)),
            ("  of which kernels.scan", 1, lambda: env._kernels.scan(poses, walls)),
            ("  of which kernels.estimate", 1, lambda: env._kernels.estimate(env.readings[1:])),
            ("reward (numpy follower_reward, for scale)", 0, lambda: follower_reward(
                truth[:, 0], truth[:, 1], np.zeros(n, bool), env.declared_lost, env.collided,
                w_cell=w.optimal_cell, w_distance=w.distance, w_angle=w.angle, w_lost=w.lost,
                w_collision=w.collision, distance_range=env.distance_range, angle_range=env.angle_range)),
            ("GQAgent.act_index", n, lambda: agent.act_index(s, rng)),
            ("GQAgent.learn_index", n, lambda: agent.learn_index(s, 3, 0.1, s_next, False)),
            ("MetricsTracker.record", 1, lambda: metrics.record(
                trainer.state_index, trainer.true_index, env.in_band, env.reward, abs_truth[:, 0],
                abs_truth[:, 1], env.declared_lost, env.collided, env.poses[:, 2])),
        ]
        print(machine())
        print(f"{'piece':45s} {'us/call':>8s} {'calls/step':>10s} {'us/step':>8s}")
        for label, per_step, call in pieces:
            best = min(timeit.repeat(call, number=args.calls, repeat=args.repeats)) / args.calls * 1e6
            print(f"{label:45s} {best:8.1f} {per_step:10d} {best * per_step:8.1f}")
    print("(physics, set_wheel_speeds + World.step, is `formation bench`'s bare row: stepping it here over and"
          " over would drive the robots into each other; compare the sum with bench's full row)")


if __name__ == "__main__":
    main()

"""Where one paper-scenario training step spends its time: each piece timed on its own.

    .venv/bin/python benchmarks/step_parts.py [--calls 3000] [--repeats 5]

Trains `scenarios/paper-line4.yaml` for 3000 steps (the fused training step, `formation.fused`),
then calls each piece of `FusedLoop.step` repeatedly on the current state: the best of
`--repeats` runs of `--calls` calls, in µs per call. Also: the two kernels' share that is only
numba's argument unboxing (a kernel with the same arguments that does nothing), and the pieces of
the physics. The pieces are not exactly additive (caches, the loop around them): compare their
sum with the full row of `formation bench`. Stepping the world over and over at the end leaves
the run in a state nobody trains from.
"""

from __future__ import annotations

import argparse
import tempfile
import timeit
from pathlib import Path

import numpy as np

from formation.bench import TrainerRunner, load_paper, machine
from formation.fused import FusedLoop
from formation.jit import kernel


@kernel
def _unboxing_only(*args):
    """Does nothing: what a call with these arguments costs before any work."""
    return 0


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        runner = TrainerRunner(load_paper(), Path(tmp), record=False)
        runner(3000)
        trainer = runner.trainer
        profile = trainer.profile
        actions = np.array([profile.wheel_speeds(a) for a in range(profile.n_actions)]) / profile.max_wheel_speed_m_s
        loop = FusedLoop(trainer, actions)
        world = trainer.env.world
        speeds = world.wheel_speeds
        pieces = [
            ("FusedLoop.before_physics (act, leader, commands)", loop.before_physics),
            ("FusedLoop.after_physics (sense, reward, learn, metrics)", loop.after_physics),
            ("  of which argument unboxing (47 arguments)", lambda: _unboxing_only(
                world._state, world._robot_row_array, world._pos_col, world._angle_col, loop.poses, world.walls,
                loop.readings, loop.estimates, loop.truth, trainer.env._last_angle, loop.state, loop.state_index,
                loop.true_index, loop.prev_state, loop.prev_true, loop.lost, loop.sensed, loop.in_band,
                trainer.env._unseen, loop.collided, loop.declared_lost, loop.episode_end, loop.reward,
                loop._sense_floats, loop._sense_ints, loop.theta, loop.w, loop.e, loop.order, loop.n_active,
                loop.chosen, 49, 0.1, 1.0, 0.8, 0.95, 0.05, 0.0, 0.0, loop.ties, loop.values, True, 0,
                *trainer.metrics.record_buffers())),
            ("world.set_wheel_speeds + world.step (bare physics)", lambda: (world.set_wheel_speeds(speeds), world.step())),
        ]
        print(machine())
        print(f"{'piece':58s} {'us/call':>8s}")
        for label, call in pieces:
            best = min(timeit.repeat(call, number=args.calls, repeat=args.repeats)) / args.calls * 1e6
            print(f"{label:58s} {best:8.1f}")
        loop.sync()


if __name__ == "__main__":
    main()

"""Cost of one control period of the physics world: set_wheel_speeds + step, median over repeats.

Run: .venv/bin/python benchmarks/physics.py
Robots start lined up on the default circle (4 body radii apart) and drive a gentle left arc,
like the leader and followers do, so no contacts happen. The machine is shared by other jobs, so
the fastest batch is printed too (the least disturbed estimate).
"""

from __future__ import annotations

import statistics
import timeit

import numpy as np

from formation.physics.world import World


def control_period_us(n_robots: int, number: int = 2000, repeat: int = 15) -> tuple[float, float]:
    """(median, minimum) microseconds per control period for n_robots robots over `repeat` batches."""
    world = World(n_robots)
    speeds = np.tile([0.05, 0.06], (n_robots, 1))

    def period() -> None:
        world.set_wheel_speeds(speeds)
        world.step()

    times = timeit.repeat(period, number=number, repeat=repeat)
    return statistics.median(times) / number * 1e6, min(times) / number * 1e6


def main() -> None:
    for n_robots in (1, 5, 17, 33):
        median, fastest = control_period_us(n_robots)
        print(f"N = {n_robots:2d}: {median:6.1f} us per control period (median; fastest batch {fastest:5.1f} us)")


if __name__ == "__main__":
    main()

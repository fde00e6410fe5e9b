"""Physics numbers for docs/physics.md: cost of one control period, and the leader's line accuracy.

Run: .venv/bin/python benchmarks/physics.py

Cost: set_wheel_speeds + step, median over repeats.
Robots start lined up on the default circle (4 body radii apart, closer for many robots) and all
drive along it at the same speed, like the leader and followers do, so no contacts happen (checked).
"""

from __future__ import annotations

import statistics
import time
import timeit

import numpy as np

from formation.physics.epuck import AXLE_M
from formation.physics.leader import Leader
from formation.physics.track import Circle, Ellipse, RoundedRectangle, Track
from formation.physics.world import World, line_up
from formation.sensors.floor import floor_readings


def control_period_us(n_robots: int, number: int = 2000, repeat: int = 15) -> tuple[float, float]:
    """(wall-clock median, CPU-time median) microseconds per control period for n_robots robots.

    The CPU time (``time.process_time``) leaves out the time the process waits while other jobs run on
    the shared machine, so it is the steadier of the two numbers.
    """
    world = World(n_robots)
    # every robot drives the default circle (radius 0.5 m) at 0.055 m/s, so none collide
    v, omega = 0.055, 0.055 / 0.5
    speeds = np.tile([v - omega * AXLE_M / 2, v + omega * AXLE_M / 2], (n_robots, 1))
    contacts = 0

    def period() -> None:
        nonlocal contacts
        world.set_wheel_speeds(speeds)
        contacts += world.step().any

    wall = timeit.repeat(period, number=number, repeat=repeat)
    cpu = timeit.Timer(period, timer=time.process_time).repeat(number=number, repeat=repeat)
    if contacts:
        raise RuntimeError(f"{contacts} periods with contacts: the benchmark is meant to be contact-free")
    return statistics.median(wall) / number * 1e6, statistics.median(cpu) / number * 1e6


def leader_accuracy(track: Track, seed: int, laps: float = 10.0) -> tuple[float, float, float]:
    """(mean |lateral offset|, max |lateral offset|, mean speed) of the leader over `laps` laps."""
    rng = np.random.default_rng(seed)
    world = World(1, poses=line_up(track, 1, 0.1))
    leader = Leader()
    leader.reset(rng)
    offsets, speeds = [], []
    progress = 0.0
    s_prev = float(track.project(world.poses()[:, :2])[0][0])
    while progress < laps * track.length:
        world.set_wheel_speeds(np.array([leader.command(floor_readings(track, world.poses())[0], rng)]))
        world.step()
        s, lateral = track.project(world.poses()[:, :2])
        offsets.append(abs(float(lateral[0])))
        speeds.append(leader.speed_m_s)
        progress += float(track.arc_delta(s_prev, s[0]))
        s_prev = float(s[0])
    return float(np.mean(offsets)), float(np.max(offsets)), float(np.mean(speeds))


def main() -> None:
    tracks = (("circle r=0.5", Circle()), ("ellipse 0.6x0.4", Ellipse()), ("rounded rect 1.2x0.8 r=0.2", RoundedRectangle()))
    for name, track in tracks:
        for seed in (0, 1, 2):
            mean, peak, speed = leader_accuracy(track, seed)
            print(f"leader, {name}, seed {seed}, 10 laps: |offset| mean {mean * 1000:.3f} mm, "
                  f"max {peak * 1000:.3f} mm, mean speed {speed:.4f} m/s")  # fmt: skip
    for n_robots in (1, 5, 17, 33):
        wall, cpu = control_period_us(n_robots)
        print(f"N = {n_robots:2d}: {wall:6.1f} us per control period (median wall clock; median CPU {cpu:5.1f} us)")


if __name__ == "__main__":
    main()

"""`formation bench`: throughput of the training pipeline (issue 7), medians of repetitions.

Rows (each the median over `--reps` repetitions of `--steps` steps, after a warm-up run):

* `paper, learning, recording off`: `scenarios/paper-line4.yaml` (leader + 4 followers, IR
  sensing, state from the sensors, 4 GQ(lambda) learners learning) through `Trainer.train`;
* `paper, learning, recording every N`: the same with the scenario's recording interval;
* `bare physics`: the same world (same scenario, N + 1 robots) stepped with
  `World.set_wheel_speeds` + `World.step` only (no sensing, learning or env API), all robots on
  the track's circle (contact-free); the full/bare ratio of the per-step costs;
* `scaling`: N = 1, 4, 8, 16, 32 followers, learning, recording off; the track radius grows
  with N so the chain fits (`scaled_scenario`): steps/s and µs per step per follower;
* `buzz-wire v3`: `gymnasium.make("buzzwire/BuzzWire-v3")` with seeded random actions.

Both CPU time (`time.process_time`, what this process used) and wall time are reported: the
machine may be shared. Peak memory is the process's maximum resident set size.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import resource
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np

PAPER_SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper-line4.yaml"
SCALING_FOLLOWERS = (1, 4, 8, 16, 32)
"""Follower counts of the scaling rows."""


@dataclass(frozen=True)
class Timing:
    """Median cost of one step over repetitions."""

    steps: int
    """Steps per repetition."""
    cpu_s: float
    """Median process CPU time of one repetition."""
    wall_s: float
    """Median wall time of one repetition."""

    @property
    def cpu_steps_per_s(self) -> float:
        """Steps per CPU second."""
        return self.steps / self.cpu_s

    @property
    def wall_steps_per_s(self) -> float:
        """Steps per wall second."""
        return self.steps / self.wall_s

    @property
    def cpu_us_per_step(self) -> float:
        """CPU µs per step."""
        return 1e6 * self.cpu_s / self.steps


def measure(run: Callable[[int], None], steps: int, reps: int) -> Timing:
    """Median CPU and wall time of `run(steps)` over `reps` calls (each call continues the last)."""
    cpu, wall = [], []
    for _ in range(reps):
        c0, w0 = time.process_time(), time.perf_counter()
        run(steps)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return Timing(steps, statistics.median(cpu), statistics.median(wall))


def load_paper():
    from formation.scenario import load_scenario

    return load_scenario(PAPER_SCENARIO)


def scaled_scenario(scenario, followers: int):
    """`scenario` with `followers` followers and a track (and arena) large enough for the chain."""
    spacing = scenario.followers.optimal_distance
    radius = max(scenario.world.track.radius, 1.5 * spacing * (followers + 1) / (2 * math.pi))
    arena = max(scenario.world.arena_side, 2 * radius + 0.6)
    return scenario.with_overrides(
        {"followers.count": followers, "world.track.radius": round(radius, 3), "world.arena_side": round(arena, 3)}
    )


class TrainerRunner:
    """Callable running `n` more training steps of one fresh Trainer (no end-of-run outputs)."""

    def __init__(self, scenario, out_dir: Path, *, record: bool) -> None:
        from formation.run import Trainer, with_run_overrides

        self.trainer = Trainer(with_run_overrides(scenario, steps=10**9), out_dir, record=record)
        self.trainer.start()

    def __call__(self, n: int) -> None:
        self.trainer.train(self.trainer.step_count + n, progress=False, finish=False)

    def close(self) -> None:
        """Close the recording, if any."""
        if self.trainer.recorder is not None:
            self.trainer.recorder.close()
            self.trainer.recorder = None


def bare_runner(scenario) -> Callable[[int], None]:
    """Physics + wheel speeds only: the scenario's world, every robot driving the track circle."""
    from formation.env import FormationEnv
    from formation.physics import epuck

    env = FormationEnv(scenario)
    env.reset(seed=scenario.run.seed)
    world = env.world
    speed = 0.5 * (scenario.leader.speed_min + scenario.leader.speed_max)
    half = speed / scenario.world.track.radius * epuck.AXLE_M / 2  # omega * axle / 2 on the circle
    commands = np.tile([speed - half, speed + half], (world.n_robots, 1))

    def run(n: int) -> None:
        for _ in range(n):
            world.set_wheel_speeds(commands)
            world.step()

    return run


def buzzwire_runner(seed: int = 0) -> Callable[[int], None]:
    """Seeded random actions in `buzzwire/BuzzWire-v3`, resetting at episode ends. The actions of
    a call are drawn before it (one `rng.integers` per step would cost a fifth of the step)."""
    import gymnasium

    import buzzwire  # noqa: F401  (registers the ids)

    env = gymnasium.make("buzzwire/BuzzWire-v3")
    env.reset(seed=seed)
    env.action_space.seed(seed)
    rng = np.random.default_rng(seed)
    n_actions = int(env.action_space.n)

    def run(n: int) -> None:
        for action in rng.integers(n_actions, size=n).tolist():
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()

    return run


def machine() -> str:
    model = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = []
    for name in ("numpy", "numba", "pymunk", "pettingzoo", "gymnasium", "rerun-sdk"):
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{name} missing")
    from formation import jit

    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    kernels = "compiled (numba)" if jit.ENABLED else "interpreted (no numba or FORMATION_JIT=0)"
    return (f"{model}, {os.cpu_count()} cores, load average {load}; Python {platform.python_version()}, "
            + ", ".join(versions) + f"; kernels {kernels}")


def peak_memory_mib() -> float:
    """Peak resident set size of this process in MiB (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def row(label: str, t: Timing, extra: str = "") -> str:
    return (f"{label:42s} {t.cpu_steps_per_s:9.0f} {t.wall_steps_per_s:9.0f} {t.cpu_us_per_step:9.1f}  {extra}").rstrip()


def bench(*, steps: int = 5000, reps: int = 5, warmup: int = 5000, scaling_steps: int = 2000,
          buzzwire_steps: int = 20000, scaling: tuple[int, ...] = SCALING_FOLLOWERS, print_fn=print) -> dict:
    """Run every row, print the table, return the numbers (steps/s are per CPU second)."""
    from formation.fused import FusedLoop

    scenario = load_paper()
    results: dict = {}
    print_fn(f"formation bench  {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print_fn(machine())
    with tempfile.TemporaryDirectory(prefix="formation-bench-") as tmp:
        tmp_path = Path(tmp)
        learn = TrainerRunner(scenario, tmp_path / "off", record=False)
        reason = FusedLoop.unsupported(learn.trainer)
        print_fn("training step: " + ("fused kernels (formation.fused)" if reason is None else f"modular ({reason})"))
        print_fn(f"median of {reps} repetitions; {steps} steps each after a {warmup}-step warm-up")
        print_fn(f"{'row':42s} {'steps/s':>9s} {'wall/s':>9s} {'us/step':>9s}  (steps/s per CPU second; wall = elapsed)")
        learn(warmup)
        t_learn = measure(learn, steps, reps)
        bare = bare_runner(scenario)
        bare(warmup)
        t_bare = measure(bare, steps, reps)
        ratio = t_learn.cpu_s / t_bare.cpu_s
        print_fn(row("paper, learning, recording off", t_learn))
        interval = scenario.run.record_interval
        rec = TrainerRunner(scenario, tmp_path / "rec", record=True)
        rec(warmup)
        t_rec = measure(rec, steps, reps)
        rec.close()
        print_fn(row(f"paper, learning, recording every {interval}", t_rec))
        print_fn(row("bare physics (set_wheel_speeds + step)", t_bare))
        print_fn(f"{'full / bare cost per step':42s} {ratio:9.2f}x")
        results.update(paper=t_learn, paper_recording=t_rec, bare=t_bare, ratio=ratio)
        scale = {}
        for n in scaling:
            run = TrainerRunner(scaled_scenario(scenario, n), tmp_path / f"n{n}", record=False)
            run(min(warmup, 1000))
            t = measure(run, scaling_steps, reps)
            scale[n] = t
            print_fn(row(f"scaling: {n:2d} followers", t, f"{t.cpu_us_per_step / n:7.1f} us/step/follower"))
        results["scaling"] = scale
    if buzzwire_steps:
        buzz = buzzwire_runner()
        buzz(min(warmup, 2000))
        t_buzz = measure(buzz, buzzwire_steps, reps)
        print_fn(row("buzz-wire v3, random actions", t_buzz))
        results["buzzwire"] = t_buzz
    results["peak_memory_mib"] = peak_memory_mib()
    print_fn(f"peak memory (max RSS of the process): {results['peak_memory_mib']:.0f} MiB")
    return results


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register `formation bench` on the CLI's subparsers."""
    parser = subparsers.add_parser("bench", help="throughput benchmark of the paper scenario (issue 7)")
    add_arguments(parser)
    parser.set_defaults(func=_cmd_bench)
    return parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=int, default=5000, help="steps per repetition of the paper rows")
    parser.add_argument("--reps", type=int, default=5, help="repetitions (the median is printed)")
    parser.add_argument("--warmup", type=int, default=5000, help="steps before timing")
    parser.add_argument("--scaling-steps", type=int, default=2000, help="steps per repetition of the scaling rows")
    parser.add_argument("--buzzwire-steps", type=int, default=20000, help="steps per repetition of buzz-wire (0 = skip)")
    parser.add_argument("--quick", action="store_true", help="a fast smoke run (few steps, 3 repetitions)")


def _cmd_bench(args: argparse.Namespace) -> int:
    if args.quick:
        bench(steps=500, reps=3, warmup=200, scaling_steps=200, buzzwire_steps=1000)
    else:
        bench(steps=args.steps, reps=args.reps, warmup=args.warmup, scaling_steps=args.scaling_steps,
              buzzwire_steps=args.buzzwire_steps)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="benchmarks/throughput.py", description=__doc__.splitlines()[0])
    add_arguments(parser)
    return _cmd_bench(parser.parse_args(argv))

"""Cost per call of each `Recorder` method, and the recording interval that keeps it < 10 %.

Run: `.venv/bin/python benchmarks/recording.py [--robots 5] [--calls 300] [--rounds 5]`.
Prints the median over rounds of the mean cost per call (µs) for an enabled and a disabled
recorder, the cost of one full frame (robots + cones + heatmaps + scalars), the file size per
frame, and the smallest interval (env steps between frames) for which recording stays below
10 % of a run stepping at `--steps-per-s` (default 10 000 env-steps/s), and the
overhead of the default `RecordSchedule` (metrics every 1000 steps, world in bursts), and the
time `report.draw_heatmaps` / `report.draw_curves` take for a 4-follower run.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from formation.recording import RecordSchedule, Recorder

BEARINGS = np.radians([-17, -49, -90, -153, 153, 90, 49, 17])


def scene(n_robots: int, rng: np.random.Generator) -> dict:
    """Poses on a circle, ~2 active sensors per follower, 9x9 visit histograms, 4 scalars each."""
    phase = np.linspace(0, 1.2, n_robots)
    poses = np.c_[0.5 * np.cos(phase), 0.5 * np.sin(phase), phase + math.pi / 2]
    distances = np.full((n_robots, 8), np.inf)
    distances[1:, [0, 7]] = 0.08
    followers = [f"follower_{i}" for i in range(1, n_robots)]
    visits = {a: rng.integers(0, 1000, (9, 9)) * (rng.random((9, 9)) < 0.4) for a in followers}
    scalars = {f"{a}/{m}": 0.5 for a in followers for m in ("reward", "abs_distance_error", "abs_angular_error", "share_3x3")}
    names = ["leader"] + followers
    return {"poses": poses, "distances": distances, "visits": visits, "scalars": scalars, "names": names}


def calls(recorder: Recorder, s: dict) -> dict:
    """One callable per recorder method, taking the step."""
    return {
        "log_robots": lambda k: recorder.log_robots(k, s["poses"], 0.037, s["names"]),
        "log_cones": lambda k: recorder.log_cones(k, s["poses"], s["distances"], BEARINGS, math.radians(40), 0.15),
        "log_heatmaps": lambda k: recorder.log_heatmaps(k, s["visits"]),
        "log_scalars": lambda k: recorder.log_scalars(k, s["scalars"]),
    }


def per_call_us(fn, n_calls: int, rounds: int, start: int) -> float:
    """Median over `rounds` of the mean cost of one call, in µs."""
    results = []
    step = start
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(n_calls):
            fn(step)
            step += 1
        results.append((time.perf_counter() - t0) / n_calls * 1e6)
    return statistics.median(results)


def figure_seconds(tmp: Path, rng: np.random.Generator, repeats: int = 3) -> tuple[float, float]:
    """Median wall time of draw_heatmaps (4 followers, 9x9) and draw_curves (4 x 1300 samples)."""
    from formation.report import draw_curves, draw_heatmaps

    visits = {f"follower_{i}": rng.integers(0, 1000, (9, 9)) * (rng.random((9, 9)) < 0.6) for i in range(1, 5)}
    edges_d, edges_a = np.linspace(-0.06, 0.06, 10), np.linspace(-math.pi / 2, math.pi / 2, 10)
    steps = np.arange(1, 1301) * 1000
    series = {"steps": steps}
    for i in range(1, 5):
        for metric in ("reward", "abs_distance_error", "abs_angular_error", "share_3x3"):
            series[f"follower_{i}/{metric}"] = rng.random(len(steps))
    heat, curves = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        draw_heatmaps(visits, edges_d, edges_a, tmp / "heatmaps.png")
        heat.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        draw_curves(series, tmp / "curves.png")
        curves.append(time.perf_counter() - t0)
    return statistics.median(heat), statistics.median(curves)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=5, help="leader + followers")
    parser.add_argument("--calls", type=int, default=300, help="calls per round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps-per-s", type=float, default=10_000.0, help="env speed without recording")
    parser.add_argument("--budget", type=float, default=0.10, help="allowed share of run time")
    args = parser.parse_args()
    s = scene(args.robots, np.random.default_rng(0))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.rrd"
        t0 = time.perf_counter()
        recorder = Recorder(path, recording_id="bench")
        open_ms = (time.perf_counter() - t0) * 1e3
        recorder.log_static_world(np.c_[np.cos(np.linspace(0, 6.28, 200)), np.sin(np.linspace(0, 6.28, 200))] * 0.5,
                                  np.array([[-1, -1, 1, -1], [1, -1, 1, 1], [1, 1, -1, 1], [-1, 1, -1, -1.0]]), 1.0)
        enabled = {name: per_call_us(fn, args.calls, args.rounds, 0) for name, fn in calls(recorder, s).items()}
        frames = args.calls * args.rounds
        t0 = time.perf_counter()
        recorder.close()
        close_ms = (time.perf_counter() - t0) * 1e3
        size_kb = path.stat().st_size / 1024
        off = Recorder(Path(tmp) / "off.rrd", recording_id="off", enabled=False)
        disabled = {name: per_call_us(fn, args.calls, args.rounds, 0) for name, fn in calls(off, s).items()}
        heat_s, curves_s = figure_seconds(Path(tmp), np.random.default_rng(1))
    followers = args.robots - 1
    print(f"Recorder cost per call, {args.robots} robots ({followers} followers, 9x9 heatmaps, "
          f"{len(s['scalars'])} scalars/frame), median of {args.rounds} rounds x {args.calls} calls")
    print(f"{'method':<14} {'enabled µs':>11} {'disabled µs':>12}")
    for name in enabled:
        print(f"{name:<14} {enabled[name]:>11.1f} {disabled[name]:>12.2f}")
    frame = sum(enabled.values())
    print(f"{'full frame':<14} {frame:>11.1f} {sum(disabled.values()):>12.2f}")
    print(f"open {open_ms:.1f} ms, close (flush + footer) {close_ms:.1f} ms, file {size_kb / frames:.2f} KiB per frame")
    step_us = 1e6 / args.steps_per_s
    interval = math.ceil(frame / (args.budget * step_us))
    schedule = RecordSchedule()
    metrics = enabled["log_heatmaps"] + enabled["log_scalars"]
    world = enabled["log_robots"] + enabled["log_cones"]
    per_step = metrics / schedule.metrics_every + world * schedule.world_burst / schedule.world_every
    print(f"default RecordSchedule(metrics_every={schedule.metrics_every}, world_every={schedule.world_every}, "
          f"world_burst={schedule.world_burst}): {per_step:.2f} µs per env step = "
          f"{per_step / (1e6 / args.steps_per_s):.1%} of a {args.steps_per_s:.0f} steps/s run")
    print(f"at {args.steps_per_s:.0f} env-steps/s ({step_us:.0f} µs/step), a {args.budget:.0%} budget allows one full "
          f"frame every {interval} steps; recording overhead at interval {interval}: "
          f"{frame / (interval * step_us):.1%}, at 200: {frame / (200 * step_us):.1%}, at 1000: {frame / (1000 * step_us):.1%}")
    print(f"report figures (median of 3): draw_heatmaps 4x(9x9) {heat_s:.2f} s, draw_curves 4x1300 samples {curves_s:.2f} s")


if __name__ == "__main__":
    main()

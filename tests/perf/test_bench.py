"""`formation bench` machinery on tiny step counts (numbers are not checked: speed is not tested)."""

import math

from formation.bench import Timing, bench, load_paper, measure, scaled_scenario
from formation.cli import build_parser


def test_measure_takes_the_median_and_continues_the_runner():
    calls = []
    t = measure(lambda n: calls.append(n), 7, 3)
    assert calls == [7, 7, 7] and t.steps == 7 and t.cpu_s >= 0 and t.wall_s >= 0
    assert Timing(10, 2.0, 4.0).cpu_steps_per_s == 5.0 and Timing(10, 2.0, 4.0).cpu_us_per_step == 2e5


def test_scaled_scenario_fits_the_chain_on_the_track_and_in_the_arena():
    paper = load_paper()
    assert scaled_scenario(paper, 4).world == paper.world  # the paper scenario itself is unchanged
    for n in (1, 8, 32, 64):
        sc = scaled_scenario(paper, n)
        chain = sc.followers.optimal_distance * (sc.followers.count + 1)
        assert sc.followers.count == n and 2 * math.pi * sc.world.track.radius >= 1.4 * chain


def test_bench_runs_every_row_and_is_on_the_cli():
    lines = []
    out = bench(steps=20, reps=1, warmup=5, scaling_steps=10, scaling=(1, 2), buzzwire_steps=20, print_fn=lines.append)
    assert set(out) == {"paper", "paper_recording", "bare", "ratio", "scaling", "buzzwire", "peak_memory_mib"}
    assert sorted(out["scaling"]) == [1, 2] and out["ratio"] > 0 and out["peak_memory_mib"] > 0
    assert any("bare physics" in line for line in lines) and any("cores" in line for line in lines)
    args = build_parser().parse_args(["bench", "--quick"])
    assert args.quick and args.func.__name__ == "_cmd_bench"

"""cProfile of the paper scenario's training loop: which functions the time goes to.

    .venv/bin/python benchmarks/profile_step.py [--steps 5000] [--top 20]

Trains `scenarios/paper-line4.yaml` (learning, no recording) for 3000 warm-up steps, times 3000
steps without the profiler, then profiles `--steps` more and prints the `--top` functions by
own time. cProfile inflates many small calls, so read it for the ranking, not the µs. It only
uses `formation.bench.TrainerRunner`, so the same script profiles an older checkout:
`PYTHONPATH=/path/to/old/checkout .venv/bin/python benchmarks/profile_step.py`.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import tempfile
import time
from pathlib import Path

from formation.bench import TrainerRunner, load_paper, machine


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--top", type=int, default=20)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        runner = TrainerRunner(load_paper(), Path(tmp), record=False)
        runner(3000)
        start = time.process_time()
        runner(3000)
        print(machine())
        print(f"without the profiler: {(time.process_time() - start) / 3000 * 1e6:.0f} µs per step (CPU)")
        profile = cProfile.Profile()
        profile.runcall(runner, args.steps)
    out = io.StringIO()
    stats = pstats.Stats(profile, stream=out).sort_stats("tottime")
    stats.print_stats(args.top)
    root = str(Path(__file__).resolve().parent.parent) + "/"
    print(out.getvalue().replace(root, ""))


if __name__ == "__main__":
    main()

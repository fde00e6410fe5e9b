"""Throughput benchmark (issue 7), the same as `formation bench`; see formation/bench.py.

    .venv/bin/python benchmarks/throughput.py [--steps 5000] [--reps 5] [--quick]
"""

from formation.bench import main

if __name__ == "__main__":
    raise SystemExit(main())

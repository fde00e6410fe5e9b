"""Throughput benchmark (issue 7), the same as `formation bench`; see formation/bench.py.

    .venv/bin/python benchmarks/throughput.py [--steps 5000] [--reps 5] [--quick]
"""

import sys
from pathlib import Path

# this folder holds benchmarks/buzzwire.py, which would shadow the buzzwire package
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

from formation.bench import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())

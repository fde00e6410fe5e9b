"""`formation sweep SWEEP.yaml [--backend local|ray] [--address ADDR] [--workers N] [--steps N] [--out DIR]`.

Registered by `formation.cli.build_parser` through `add_parser(subparsers)`. Exit codes as in
formation.cli: 0 all trials finished, 1 some trial failed (the others still ran), 2 bad input.
"""

from __future__ import annotations

import argparse
from pathlib import Path

# formation.cli imports this module only inside build_parser, so this import is not circular
from formation.cli import UserError, positive_int


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the `sweep` sub-command to `subparsers` (of `formation`)."""
    parser = subparsers.add_parser(
        "sweep", help="train every seed x grid combination of a sweep file; writes results.csv and summary.png",
        description="Train every trial of a sweep file (base scenario x seeds x grid) on a process pool or Ray. "
                    "Re-running skips finished trials and continues interrupted ones.",
    )
    parser.add_argument("sweep", help="sweep YAML file (keys: base, seeds, grid, set)")
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help="local: spawn process pool (default); ray: one Ray task per trial")
    parser.add_argument("--address", help="Ray cluster to join (ray backend; default: start a local one)")
    parser.add_argument("--workers", type=positive_int, help="parallel trials (default: CPU count)")
    parser.add_argument("--steps", type=positive_int, help="override run.steps of every trial")
    parser.add_argument("--out", help="output folder (default runs/sweeps/<sweep file name>)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=cmd_sweep)
    return parser


def cmd_sweep(args: argparse.Namespace) -> int:
    from formation.sweep.aggregate import format_table
    from formation.sweep.ray_backend import RayMissingError
    from formation.sweep.runner import run_sweep
    from formation.sweep.spec import load_sweep
    from formation.yamlconfig import ConfigError

    if args.address and args.backend != "ray":
        raise UserError("--address is for --backend ray")
    try:
        sweep = load_sweep(args.sweep, steps=args.steps)
    except ConfigError as error:
        raise UserError(str(error)) from None
    out = Path(args.out) if args.out else Path("runs") / "sweeps" / sweep.name
    print(f"{len(sweep.trials)} trials ({len(sweep.trials) // len(sweep.seeds)} combinations x {len(sweep.seeds)} seeds)"
          f" -> {out}")
    try:
        result = run_sweep(sweep, out, backend=args.backend, workers=args.workers, address=args.address,
                           progress=not args.no_progress)
    except RayMissingError as error:
        raise UserError(str(error)) from None
    except KeyboardInterrupt:
        print(f"interrupted: run the same command again to continue ({out / 'results.csv'} has the finished trials)")
        return 130
    print(format_table(result.summaries))
    for name in result.failed:
        outcome = result.outcomes[name]
        print(f"{outcome.source}: {name}: {outcome.error or ''}  (see {out / 'trials' / name / 'error.txt'})")
    print(f"results: {result.csv_path}")
    if result.plot_path:
        print(f"plot:    {result.plot_path}")
    return 1 if result.failed else 0

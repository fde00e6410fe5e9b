"""The `formation` command line. Each sub-command lives in its own small function.

Exit codes: 0 success, 1 unexpected failure, 2 bad input (a message, never a traceback).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from formation import __version__


COMMAND_MODULES = (
    "formation.bench",  # formation bench
    "formation.sweep.cli",  # formation sweep
    "formation.robustness",  # formation robustness
    "formation.export",  # formation export
    "formation.transfer",  # formation run-from (start a run from exported weights)
    "formation.serve_epuck",  # formation serve-epuck
)
"""Sub-commands that live in their own module, each with an `add_parser(subparsers)`."""


class UserError(Exception):
    """Bad input from the user: printed as one message, exit code 2."""


def _cmd_demo(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if (out / "scenario.yaml").is_file():  # a previous demo run: the demo starts afresh
        import shutil

        print(f"replacing the previous demo run in {out}")
        shutil.rmtree(out)
    elif out.exists() and any(out.iterdir()):
        raise UserError(f"{out} exists and is not a run folder; choose another --out")
    code = _cmd_run(argparse.Namespace(scenario=args.scenario, steps=args.steps, seed=None, out=str(out),
                                       resume=None, spawn=False, connect=None, no_progress=False))
    if code == 0:
        print(f"\nfigures:   {out / 'heatmaps.png'}  {out / 'curves.png'}")
        print(f"metrics:   {out / 'metrics.json'}")
        print(f"recording: {out / 'recording.rrd'}   open it with:  rerun {out / 'recording.rrd'}")
    return code


def _cmd_run(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from formation.run import RunFolderError, Trainer, with_run_overrides
    from formation.scenario import load_scenario
    from formation.yamlconfig import ConfigError
    from formation.jit import announce_compilation

    try:
        if args.resume:
            if args.scenario or args.seed is not None or args.out:
                raise UserError("--resume takes the scenario, seed and folder from RUN_DIR; drop SCENARIO/--seed/--out")
            announce_compilation()
            trainer = Trainer.resume(args.resume, spawn=args.spawn, connect=args.connect)
            if args.steps is not None and args.steps < trainer.step_count:
                raise UserError(f"--steps {args.steps} is below the checkpoint's step {trainer.step_count} in {args.resume}")
            print(f"resuming {args.resume} at step {trainer.step_count}")
        else:
            if not args.scenario:
                raise UserError("give a SCENARIO file or --resume RUN_DIR")
            try:
                scenario = with_run_overrides(load_scenario(args.scenario), steps=args.steps, seed=args.seed)
            except ValidationError as error:
                problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in error.errors())
                raise UserError(f"{args.scenario} with --steps/--seed: {problems}") from None
            out = Path(args.out) if args.out else Path("runs") / f"{scenario.name}-seed{scenario.run.seed}"
            if out.exists() and not out.is_dir():
                raise UserError(f"{out}: exists and is not a folder; choose another --out")
            if (out / "metrics.json").exists() or (out / "checkpoint").exists():
                raise UserError(f"{out} already holds a run; choose another --out or continue it with --resume {out}")
            announce_compilation()
            trainer = Trainer(scenario, out, spawn=args.spawn, connect=args.connect)
            try:
                trainer.start()
            except OSError as error:
                raise UserError(f"{out}: cannot write the run folder ({error.strerror or error})") from None
        summary = trainer.train(args.steps if args.resume else None, progress=not args.no_progress)
    except (ConfigError, RunFolderError) as error:
        raise UserError(str(error)) from None
    if summary:
        _print_summary(summary, trainer.out_dir)
    return 0


def _print_summary(summary: dict, out: Path) -> None:
    """The results table: learner-state shares over the trailing window, ground truth beside them."""
    print(f"{summary['steps']} steps in {summary['wall_time_s']:.1f} s ({summary['steps_per_second']:.0f} steps/s) -> {out}")
    first = next(iter(summary["followers"].values()))
    true_section = "window" if "window" in first["ground_truth"] else "all"
    print(f"learner state over the last {summary.get('window_steps', '?')} steps (and the whole run), "
          f"ground-truth state over the {'same window' if true_section == 'window' else 'whole run'}")
    print(f"{'follower':<12}{'optimal cell':>13}{'3x3':>8}{'3x3 (all)':>11}{'true opt.':>11}{'true 3x3':>10}"
          f"{'in band':>9}{'95% reached':>13}{'stabilised at':>15}{'losses':>8}{'contacts':>9}{'smooth':>8}")
    for agent, f in summary["followers"].items():
        stable = f["stabilisation_step"]
        truth = f["ground_truth"][true_section]
        ratio = f.get("smoothness_ratio_to_leader")
        print(f"{agent:<12}{f['window']['share_optimal_cell']:>13.1%}{f['window']['share_3x3']:>8.1%}"
              f"{f['all']['share_3x3']:>11.1%}{truth['share_optimal_cell']:>11.1%}{truth['share_3x3']:>10.1%}"
              f"{f['window']['time_in_band']:>9.1%}{_never(f.get('reach_step')):>13}{_never(stable):>15}{f['losses']:>8}"
              f"{f['collisions']:>9}{ratio if ratio is None else format(ratio, '.2f'):>8}")


def _cmd_world(args: argparse.Namespace) -> int:
    from formation.demo import print_world_demo, run_world_demo

    print_world_demo(run_world_demo(n_followers=args.followers, steps=args.steps, seed=args.seed))
    return 0


def _never(step: int | None) -> str:
    return "never" if step is None else str(step)


def _cmd_report(args: argparse.Namespace) -> int:
    from formation.report import RunOutputError, draw_run_figures

    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise UserError(f"{run_dir}: no such run folder")
    for name in ("metrics.json", "curves.npz", "scenario.yaml"):
        if not (run_dir / name).is_file():
            raise UserError(f"{run_dir}: not a finished run folder ({name} is missing)")
    try:
        paths = draw_run_figures(run_dir)
    except RunOutputError as error:
        raise UserError(str(error)) from None
    for path in paths:
        print(path)
    import json

    summary = json.loads((run_dir / "metrics.json").read_text())
    _add_reach_steps(summary, run_dir)
    _print_summary(summary, run_dir)
    return 0


def _add_reach_steps(summary: dict, run_dir: Path) -> None:
    """Runs written before `reach_step` existed: compute it from curves.npz."""
    import numpy as np

    from formation.metrics import first_reach_step

    with np.load(run_dir / "curves.npz", allow_pickle=False) as curves:
        for agent, follower in summary["followers"].items():
            if "reach_step" not in follower and f"{agent}/share_3x3" in curves.files:
                follower["reach_step"] = first_reach_step(curves["steps"], curves[f"{agent}/share_3x3"])


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="formation",
        description="e-puck leader-follower formation learned with epsilon-greedy GQ(lambda).",
    )
    parser.add_argument("--version", action="version", version=f"formation {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser("demo", help="train the quick scenario into runs/demo (what `make demo` runs)")
    demo.add_argument("--scenario", default=str(Path(__file__).resolve().parent.parent / "scenarios" / "quick.yaml"))
    demo.add_argument("--steps", type=int, default=None, help="override the scenario's run.steps")
    demo.add_argument("--out", default="runs/demo")
    demo.set_defaults(func=_cmd_demo)

    run = sub.add_parser("run", help="train a scenario; writes a run folder (metrics, weights, figures, recording)")
    run.add_argument("scenario", nargs="?", help="scenario YAML file")
    run.add_argument("--steps", type=positive_int, help="override run.steps (with --resume: the new total)")
    run.add_argument("--seed", type=int, help="override run.seed")
    run.add_argument("--out", help="run folder (default runs/<name>-seed<seed>)")
    run.add_argument("--resume", metavar="RUN_DIR", help="continue an interrupted run from its checkpoint")
    view = run.add_mutually_exclusive_group()
    view.add_argument("--spawn", action="store_true", help="also open a rerun viewer")
    view.add_argument("--connect", metavar="ADDR", help="also stream to a running rerun viewer")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)

    world = sub.add_parser("world", help="the world with a hand-written proportional follow controller (no learning; a baseline)")
    world.add_argument("--followers", type=positive_int, default=4)
    world.add_argument("--steps", type=positive_int, default=2000)
    world.add_argument("--seed", type=int, default=0)
    world.set_defaults(func=_cmd_world)

    report = sub.add_parser("report", help="redraw heatmaps.png and curves.png of a run folder")
    report.add_argument("run_dir")
    report.set_defaults(func=_cmd_report)
    for module in COMMAND_MODULES:
        importlib.import_module(module).add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except UserError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""`buzzwire` command line: train a GQ(lambda) agent on the buzz-wire game and evaluate it.

    buzzwire train SCENARIO.yaml [--steps N] [--seed S] [--out DIR] [--set SECTION.KEY=VALUE ...] [--no-progress]
    buzzwire eval RUN_DIR [--wire validation|fresh:N[:SEED]|finish:N[:SEED]|four_left_corners|FILE.npy] [--json]

Bad input (a scenario error, a missing run folder, a bad wire file) prints one line (or one
block of file:line:col lines) to stderr and exits with code 2, without a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from formation.yamlconfig import ConfigError

EXIT_BAD_INPUT = 2
"""Exit code for unusable input (argparse uses the same)."""


class UsageError(Exception):
    """Bad input from the user: the message is printed as is."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="buzzwire", description="Train and evaluate GQ(lambda) on the 2D buzz-wire game.")
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser("train", help="train from a scenario YAML file into a run folder")
    train.add_argument("scenario", type=Path, help="scenario YAML (e.g. scenarios/buzzwire-policy-b.yaml)")
    train.add_argument("--steps", type=int, help="training env steps (overrides run.steps)")
    train.add_argument("--seed", type=int, help="seed (overrides run.seed)")
    train.add_argument("--out", type=Path, help="run folder (default runs/buzzwire/<scenario name>-seed<S>)")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.add_argument(
        "--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
        help="override one scenario value, e.g. --set learner.tiling=concat (repeatable; VALUE is YAML)",
    )
    evaluate = sub.add_parser("eval", help="greedy evaluation of a trained run")
    evaluate.add_argument("run_dir", type=Path, help="run folder written by 'buzzwire train'")
    evaluate.add_argument(
        "--wire",
        default="validation",
        help=(
            "'validation', 'fresh:N[:SEED]' (N new wires drawn like the validation set, seed 4242 by default), "
            "'finish:N[:SEED]' (the same wires, each episode starting just before the goal with the "
            "buzzwire.starts.FINISH_* spreads: a quick test of the finish), 'four_left_corners' or an (n, 2) .npy file"
        ),
    )
    evaluate.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def with_overrides(scenario: Any, assignments: list[str]) -> Any:
    """The scenario with ``section.key=value`` assignments applied (values parsed as YAML), revalidated."""
    import yaml
    from pydantic import ValidationError

    data = scenario.model_dump()
    for assignment in assignments:
        name, sep, text = assignment.partition("=")
        section, dot, key = name.partition(".")
        if not sep or not dot or section not in data or key not in data[section]:
            raise UsageError(f"--set {assignment!r}: expected SECTION.KEY=VALUE with an existing key, e.g. learner.alpha=0.05")
        data[section][key] = yaml.safe_load(text)
    try:
        return type(scenario).model_validate(data)
    except ValidationError as error:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in error.errors())
        raise UsageError(f"--set: {problems}") from None


def _train(args: argparse.Namespace) -> int:
    from buzzwire.scenario import load_scenario
    from buzzwire.train import train
    from formation.jit import announce_compilation

    scenario = load_scenario(args.scenario)
    if args.set:
        scenario = with_overrides(scenario, args.set)
    run_overrides: dict[str, Any] = {}
    if args.steps is not None:
        if args.steps < 1:
            raise UsageError(f"--steps must be >= 1, got {args.steps}")
        run_overrides["steps"] = args.steps
    if args.seed is not None:
        run_overrides["seed"] = args.seed
    if run_overrides:
        scenario = scenario.model_copy(update={"run": scenario.run.model_copy(update=run_overrides)})
    out = args.out or Path("runs") / "buzzwire" / f"{args.scenario.stem}-seed{scenario.run.seed}"
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out}: exists and is not a folder")
    announce_compilation()
    metrics = train(scenario, out, progress=not args.no_progress)
    final = metrics["final_validation"]
    print(
        f"{out}: {scenario.run.steps} steps in {metrics['wall_time_s']:.1f} s; validation: "
        f"{final['finished']}/{final['episodes']} finished, {final['hits']} hits, mean return {final['mean_return']:.1f}"
    )
    return 0


FRESH_SEED = 4242
"""Default seed of ``--wire fresh:N`` and ``finish:N`` (neither the validation nor the selection wires' seed)."""


def _count_and_seed(choice: str) -> tuple[int, int]:
    """(n, seed) of ``KIND:N`` or ``KIND:N:SEED`` (KIND is ``fresh`` or ``finish``)."""
    parts = choice.split(":")
    try:
        if len(parts) not in (2, 3):
            raise ValueError
        n, seed = int(parts[1]), int(parts[2]) if len(parts) == 3 else FRESH_SEED
    except ValueError:
        raise UsageError(f"--wire {parts[0]}:N[:SEED] needs integers, got {choice!r}") from None
    if n < 1:
        raise UsageError(f"--wire {choice}: N must be >= 1")
    return n, seed


Draw = Callable[[Any, Any], tuple[list[Any], list[Any] | None]]
"""``draw(scenario, env) -> (wires, start poses or None)``."""


def _wires(choice: str) -> Draw:
    """The --wire choice as a :data:`Draw`; a bad choice or wire file is a UsageError now."""
    from buzzwire.evaluate import load_wire_file
    from buzzwire.train import finish_starts, seeded_wires, validation_set
    from buzzwire.wires import WIRES

    if choice == "validation":
        return lambda scenario, env: (validation_set(scenario), None)
    if choice.startswith("fresh:"):
        n, seed = _count_and_seed(choice)
        return lambda scenario, env: (seeded_wires(scenario, n, seed), None)
    if choice.startswith("finish:"):
        n, seed = _count_and_seed(choice)
        return lambda scenario, env: finish_starts(scenario, env, n, seed)
    if choice in WIRES:
        named = WIRES[choice]()
        return lambda scenario, env: ([named], None)
    if choice.endswith(".npy"):
        try:
            wire = load_wire_file(choice)
        except ValueError as error:
            raise UsageError(str(error)) from None
        return lambda scenario, env: ([wire], None)
    raise UsageError(
        f"--wire must be 'validation', 'fresh:N[:SEED]', 'finish:N[:SEED]', one of {sorted(WIRES)} or a .npy file, got {choice!r}"
    )


def _eval(args: argparse.Namespace) -> int:
    from buzzwire.agent import TiledGQAgent
    from buzzwire.evaluate import evaluate, summarise
    from buzzwire.scenario import Scenario
    from buzzwire.train import make_env

    weights = args.run_dir / "weights.npz"
    if not weights.is_file():
        raise UsageError(f"{args.run_dir}: no weights.npz (not a run folder written by 'buzzwire train')")
    label, draw = args.wire, _wires(args.wire)
    try:
        agent, extra = TiledGQAgent.load(weights)
        scenario = Scenario.model_validate_json(extra["scenario"])
    except (ValueError, KeyError) as error:
        raise UsageError(f"{weights}: unusable weights file: {error}") from None
    env = make_env(scenario)
    if tuple(env.config.feature_sizes) != agent.tiler.sizes:
        raise UsageError(f"{weights}: feature sizes {agent.tiler.sizes} do not match the env's {env.config.feature_sizes}")
    try:
        wires, poses = draw(scenario, env)
        summary = summarise(evaluate(env, agent, wires, max_steps=scenario.run.max_episode_steps, poses=poses))
    except ValueError as error:  # e.g. a user wire whose starting pose hits
        raise UsageError(f"{label}: {error}") from None
    summary = {"wire": label, **summary}
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"{label}: {summary['finished']}/{summary['episodes']} finished ({summary['finish_rate']:.0%}, "
            f"{summary['finished_without_hits']} without a hit), "
            f"{summary['hits']} hits in {summary['episodes_with_hits']} episodes; return mean {summary['mean_return']:.1f}, "
            f"min {summary['min_return']:.1f}, max {summary['max_return']:.1f}; mean length {summary['mean_length']:.1f}"
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``buzzwire`` console script; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        return _train(args) if args.command == "train" else _eval(args)
    except (ConfigError, UsageError) as error:
        print(f"buzzwire: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())

"""`formation robustness RUN_DIR`: a trained policy under each fault at several levels (issue 9).

For every fault of `FAULTS` and every level, the run's followers act greedily with their saved
weights (`weights/<id>.npz`, no learning) for `--steps` env steps from the same seed, and the
table reports the 3x3 share (sensed state, as the poster counts it, and ground truth), the time in
band and the losses. `--learn` also lets a copy of the agents keep learning under the fault
(ε-greedy, GQ(λ), `--learn-steps`) and then evaluates that copy greedily again: a fault is
*recovered* when the ground-truth 3x3 share after learning under it is within `RECOVERY_MARGIN`
of the share after the same learning without faults (the baseline row; same seeds and budget). Writes `robustness.csv` and `robustness.png` into RUN_DIR (atomically)
and prints the table. Bad input (run folder, weights, `--faults`, `--levels`) exits 2 and writes
nothing.
"""

from __future__ import annotations

import argparse
import csv
import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

RECOVERY_MARGIN = 0.05
"""Ground-truth 3x3 share a fault may cost after learning (vs learning without it) and still count as recovered."""
CSV_NAME = "robustness.csv"
"""Table written into the run folder."""
PNG_NAME = "robustness.png"
"""Figure written into the run folder."""


@dataclass(frozen=True)
class FaultAxis:
    """One fault and how a level maps to scenario keys."""

    keys: tuple[str, ...]
    """Dotted scenario keys set to the level (sensor faults: the sensor index)."""
    levels: tuple[float, ...]
    """Default levels."""
    unit: str
    """Unit of a level, for the table."""
    fixed: tuple[tuple[str, Any], ...] = ()
    """Extra dotted keys set whenever this fault is on."""

    def overrides(self, level: float) -> dict[str, Any]:
        """Scenario overrides of this fault at `level` (validated by the scenario schema)."""
        value: float | int = int(level) if float(level).is_integer() else float(level)
        return {**{key: value for key in self.keys}, **dict(self.fixed)}


FAULTS: dict[str, FaultAxis] = {
    "ir_noise": FaultAxis(("faults.ir_sigma_m",), (0.0, 0.005, 0.01, 0.02), "m"),
    "ambient_offset": FaultAxis(("faults.ambient.offset_sigma",), (0.0, 0.1, 0.2, 0.4), "activation"),
    "ambient_gain": FaultAxis(("faults.ambient.gain_sigma",), (0.0, 0.1, 0.2, 0.4), "activation"),
    "dead_sensor": FaultAxis(("faults.sensor.index",), (0, 1, 6, 7), "sensor", (("faults.sensor.mode", "dead"),)),
    "stuck_sensor": FaultAxis(("faults.sensor.index",), (0, 1, 6, 7), "sensor", (("faults.sensor.mode", "stuck"),)),
    "wheel_noise": FaultAxis(("faults.wheels.noise_sigma_m_s",), (0.0, 0.005, 0.01, 0.02), "m/s"),
    "wheel_drift": FaultAxis(("faults.wheels.drift_m_s_per_sqrt_s",), (0.0, 0.001, 0.002, 0.005), "m/s/sqrt(s)"),
    "latency": FaultAxis(("faults.latency_steps",), (0, 1, 2, 3), "steps"),
}
"""Fault names of `--faults` (a small explicit map, CONVENTIONS §7)."""

COLUMNS = ("fault", "level", "unit", "share_3x3", "share_3x3_true", "time_in_band", "losses", "collisions")
LEARN_COLUMNS = ("learned_share_3x3", "learned_share_3x3_true", "learned_time_in_band", "learned_losses", "recovered")


class RobustnessInputError(ValueError):
    """Bad command-line input or run folder (shown as one message, exit code 2)."""


# --------------------------------------------------------------------------- inputs


def parse_faults(text: str | None) -> list[str]:
    """`ir_noise,latency` → names (all of FAULTS if None)."""
    if text is None:
        return list(FAULTS)
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in FAULTS]
    if unknown or not names:
        raise RobustnessInputError(f"--faults: unknown fault {', '.join(unknown) or '(none given)'}; known: {', '.join(FAULTS)}")
    return list(dict.fromkeys(names))


def parse_levels(items: list[str] | None) -> dict[str, tuple[float, ...]]:
    """`["latency=0,2,4", "ir_noise=0.01"]` → {name: levels}."""
    levels: dict[str, tuple[float, ...]] = {}
    for item in items or []:
        name, sep, values = item.partition("=")
        if not sep or name not in FAULTS:
            raise RobustnessInputError(f"--levels {item!r}: expected NAME=V1,V2,... with NAME one of {', '.join(FAULTS)}")
        try:
            parsed = tuple(float(v) for v in values.split(","))
        except ValueError:
            raise RobustnessInputError(f"--levels {item!r}: levels must be numbers") from None
        if not all(np.isfinite(parsed)):
            raise RobustnessInputError(f"--levels {item!r}: levels must be finite numbers")
        levels[name] = parsed
    return levels


def fault_scenarios(scenario, faults: list[str], levels: dict[str, tuple[float, ...]]) -> list[tuple[str, float, Any]]:
    """(fault, level, scenario) for the fault-free baseline and every chosen fault level, validated."""
    from pydantic import ValidationError

    rows = [("none", 0.0, scenario)]
    for name in faults:
        axis = FAULTS[name]
        for level in levels.get(name, axis.levels):
            try:
                rows.append((name, float(level), scenario.with_overrides(axis.overrides(level))))
            except ValidationError as error:
                problem = "; ".join(e["msg"].removeprefix("Value error, ") for e in error.errors())
                raise RobustnessInputError(f"--levels {name}={level:g}: {problem}") from None
    return rows


def load_run(run_dir: str | Path):
    """(scenario, {agent id: GQAgent}) of a finished run folder, or RobustnessInputError."""
    from formation.learners import GQAgent
    from formation.safeload import MAX_WEIGHTS_BYTES, UnreadableFile, read_npz
    from formation.scenario import load_scenario
    from formation.yamlconfig import ConfigError

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RobustnessInputError(f"{run_dir}: no such run folder")
    if not (run_dir / "scenario.yaml").is_file():
        raise RobustnessInputError(f"{run_dir}: not a run folder (scenario.yaml is missing)")
    try:
        scenario = load_scenario(run_dir / "scenario.yaml")
    except ConfigError as error:
        raise RobustnessInputError(str(error)) from None
    if scenario.faults.enabled:
        raise RobustnessInputError(f"{run_dir / 'scenario.yaml'}: the run was trained with faults on; evaluate a fault-free run")
    profile = scenario.profile()
    agents = {}
    for i in range(1, scenario.followers.count + 1):
        path = run_dir / "weights" / f"follower_{i}.npz"
        if not path.is_file():
            raise RobustnessInputError(f"{path}: missing (has the run finished? `formation run --resume {run_dir}`)")
        try:
            read_npz(path, max_bytes=MAX_WEIGHTS_BYTES)  # size, zip bomb, pickle, truncation
            agent = GQAgent.load(path)
        except UnreadableFile as error:
            raise RobustnessInputError(str(error)) from None
        except (ValueError, KeyError, TypeError, OSError) as error:
            raise RobustnessInputError(f"{path}: not a formation weights file ({error})") from None
        if agent.profile != profile:
            raise RobustnessInputError(
                f"{path}: weights of profile {agent.profile.name!r} ({agent.profile.n_features} features) "
                f"do not match the run's scenario (profile {profile.name!r}, {profile.n_features} features)"
            )
        agents[f"follower_{i}"] = agent
    return scenario, agents


# --------------------------------------------------------------------------- evaluation


def evaluate(scenario, agents: dict, *, steps: int, seed: int, learn_rng: np.random.Generator | None = None) -> dict[str, float]:
    """Run `steps` env steps of `scenario`; greedy actions, or ε-greedy + GQ(λ) updates with `learn_rng`.

    Returns the means over followers of the 3x3 share (sensed and true state) and the time in band,
    and the total losses and collisions.
    """
    from formation.env import FormationEnv
    from formation.metrics import MetricsTracker

    env = FormationEnv(scenario)
    env.reset(seed=seed)
    profile = scenario.profile()
    coder = profile.state_coder()
    ids = env.possible_agents
    followers = [agents[agent_id] for agent_id in ids]
    actions = np.array([profile.wheel_speeds(a) for a in range(profile.n_actions)]) / profile.max_wheel_speed_m_s
    chunk = min(steps, 1000)
    metrics = MetricsTracker(ids, profile.n_distance, profile.n_angle, chunk=chunk, window=steps, stabilisation_window=steps)
    states = coder.indices(env.state)
    true_states = coder.indices(env.true_errors)
    chosen = [0] * len(followers)
    for _ in range(steps):
        for i, agent in enumerate(followers):
            chosen[i] = agent.greedy_action(int(states[i])) if learn_rng is None else agent.act(int(states[i]), learn_rng)
        env.step({agent_id: actions[chosen[i]] for i, agent_id in enumerate(ids)})
        next_states = coder.indices(env.state)
        if learn_rng is not None:
            for i, agent in enumerate(followers):
                agent.learn(int(states[i]), chosen[i], float(env.reward[i]), int(next_states[i]), terminal=bool(env.episode_end[i]))
        metrics.record(states, true_states, env.in_band, env.reward, np.abs(env.true_errors[:, 0]), np.abs(env.true_errors[:, 1]),
                       env.declared_lost, env.collided, env.poses[:, 2])
        states, true_states = next_states, coder.indices(env.true_errors)
    summary = metrics.summary(wall_time_s=1.0)["followers"]
    return {
        "share_3x3": float(np.mean([f["all"]["share_3x3"] for f in summary.values()])),
        "share_3x3_true": float(np.mean([f["ground_truth"]["all"]["share_3x3"] for f in summary.values()])),
        "time_in_band": float(np.mean([f["all"]["time_in_band"] for f in summary.values()])),
        "losses": int(sum(f["losses"] for f in summary.values())),
        "collisions": int(sum(f["collisions"] for f in summary.values())),
    }


def _copy_agents(agents: dict) -> dict:
    from formation.learners import GQAgent

    return {key: GQAgent(agent.profile, agent.config, theta=agent.learner.theta.copy(), w=agent.learner.w.copy())
            for key, agent in agents.items()}


def robustness_table(scenario, agents: dict, faults: list[str], levels: dict[str, tuple[float, ...]], *, steps: int,
                     seed: int, learn_steps: int = 0, progress: bool = False) -> list[dict[str, Any]]:
    """One row per (fault, level), the fault-free baseline first; see the module docstring."""
    rows, cache = [], {}
    cases = fault_scenarios(scenario, faults, levels)
    for k, (name, level, faulty) in enumerate(cases):
        key = faulty.faults.model_dump_json()  # a level equal to "off" repeats the baseline exactly
        if key not in cache:
            result = evaluate(faulty, agents, steps=steps, seed=seed)
            if learn_steps:
                learner = _copy_agents(agents)
                evaluate(faulty, learner, steps=learn_steps, seed=seed + 1, learn_rng=np.random.default_rng([seed, 2]))
                after = evaluate(faulty, learner, steps=steps, seed=seed)
                result.update({f"learned_{metric}": after[metric] for metric in ("share_3x3", "share_3x3_true", "time_in_band", "losses")})
            cache[key] = result
        row = {"fault": name, "level": level, "unit": FAULTS[name].unit if name in FAULTS else "", **cache[key]}
        if learn_steps:  # rows[0] is the fault-free baseline
            baseline = (rows[0] if rows else row)["learned_share_3x3_true"]
            row["recovered"] = bool(row["learned_share_3x3_true"] >= baseline - RECOVERY_MARGIN)
        rows.append(row)
        if progress:
            print(f"  [{k + 1}/{len(cases)}] {format_row(row)}", flush=True)
    return rows


# --------------------------------------------------------------------------- outputs


def format_row(row: dict[str, Any]) -> str:
    text = (f"{row['fault']:<15}{row['level']:>8g} {row['unit']:<12}{row['share_3x3']:>8.1%}{row['share_3x3_true']:>10.1%}"
            f"{row['time_in_band']:>9.1%}{row['losses']:>8d}")
    if "learned_share_3x3_true" in row:
        text += f"{row['learned_share_3x3_true']:>12.1%}{row['learned_losses']:>8d}  {'yes' if row['recovered'] else 'no'}"
    return text


def format_table(rows: list[dict[str, Any]]) -> str:
    header = f"{'fault':<15}{'level':>8} {'unit':<12}{'3x3':>8}{'3x3 true':>10}{'in band':>9}{'losses':>8}"
    if rows and "learned_share_3x3_true" in rows[0]:
        header += f"{'learned 3x3':>12}{'losses':>8}  recovered"
    return "\n".join([header, *(format_row(row) for row in rows)])


def table_csv(rows: list[dict[str, Any]]) -> str:
    columns = COLUMNS + (LEARN_COLUMNS if rows and "recovered" in rows[0] else ())
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: (f"{row[key]:.6g}" if isinstance(row[key], float) else row[key]) for key in columns})
    return buffer.getvalue()


# --------------------------------------------------------------------------- command line


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register `formation robustness` on the CLI's sub-parsers."""
    from formation.cli import positive_int  # shared argument type (lazy: cli imports this module)

    parser = subparsers.add_parser("robustness", help="evaluate a run's trained policy under faults (table + plot)",
                                   description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a finished run folder (formation run)")
    parser.add_argument("--faults", help=f"comma-separated faults (default all: {','.join(FAULTS)})")
    parser.add_argument("--levels", nargs="+", metavar="NAME=V1,V2", help="levels of a fault, e.g. latency=0,1,2,3 (SI units)")
    parser.add_argument("--steps", type=positive_int, default=4000, help="evaluation steps per level (default 4000 = 200 s)")
    parser.add_argument("--seed", type=int, default=None, help="evaluation seed (default: the run's seed + 1)")
    parser.add_argument("--learn", action="store_true", help="also keep learning under each fault and report recovery")
    parser.add_argument("--learn-steps", type=positive_int, default=20000, help="learning steps per level with --learn (default 20000)")
    parser.set_defaults(func=run_command)
    return parser


def run_command(args: argparse.Namespace) -> int:
    """`formation robustness`: validate everything, evaluate, then write the CSV and PNG."""
    from formation import atomic
    from formation.cli import UserError

    run_dir = Path(args.run_dir)
    try:
        faults = parse_faults(args.faults)
        levels = parse_levels(args.levels)
        unused = sorted(set(levels) - set(faults))
        if unused:
            raise RobustnessInputError(f"--levels given for {', '.join(unused)}, which --faults leaves out")
        if args.seed is not None and args.seed < 0:
            raise RobustnessInputError(f"--seed must be >= 0, got {args.seed}")
        scenario, agents = load_run(run_dir)
        fault_scenarios(scenario, faults, levels)  # every level checked before any work
        if not os.access(run_dir, os.W_OK):
            raise RobustnessInputError(f"{run_dir}: not writable (robustness.csv and robustness.png go there)")
    except RobustnessInputError as error:
        raise UserError(str(error)) from None
    seed = scenario.run.seed + 1 if args.seed is None else args.seed
    print(f"{run_dir}: {scenario.name}, {len(agents)} followers, {args.steps} greedy steps per level"
          + (f", {args.learn_steps} learning steps under each fault" if args.learn else ""), flush=True)
    rows = robustness_table(scenario, agents, faults, levels, steps=args.steps, seed=seed,
                            learn_steps=args.learn_steps if args.learn else 0, progress=True)
    from formation.report import draw_robustness

    atomic.write_text(run_dir / CSV_NAME, table_csv(rows))
    draw_robustness(rows, run_dir / PNG_NAME, title=f"{scenario.name}: trained policy under faults ({args.steps} steps per level)")
    print(format_table(rows))
    print(f"wrote {run_dir / CSV_NAME} and {run_dir / PNG_NAME}")
    return 0

"""Sweep results: one row per trial (`results.csv`) and a per-combination summary table.

Row columns: `trial`, `group` (the grid combination), one column per grid key (full dotted
name), `seed`, `status` (ok / failed / interrupted / pending), `source` (ran / resumed / reused / failed /
interrupted / pending), `error`, `steps`, `steps_per_second`, `wall_time_s`, then per follower
`<id>.share_3x3`, `<id>.share_optimal_cell` (both over the run's trailing window, metrics.json
`window` section) and `<id>.stabilisation_step` (empty = never), then the same three as
`mean.*` over the followers (`mean.stabilisation_step` only if every follower stabilised) and
`stabilised` (how many followers did).

The summary groups trials by combination and gives mean ± 95 % t-interval half-width over the
seeds (formation.sweep.stats); a stabilisation mean is over the seeds whose followers all
stabilised, and says how many those were.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from formation.sweep.spec import Sweep, Trial
from formation.sweep.stats import MeanCI, mean_ci
from formation.sweep.trial import TrialOutcome, metrics_match, read_metrics

FOLLOWER_METRICS = ("share_3x3", "share_optimal_cell", "stabilisation_step")
"""Per-follower columns of results.csv."""


def follower_metrics(metrics: Mapping[str, Any]) -> dict[str, dict[str, float | int | None]]:
    """metrics.json -> {follower id: {share_3x3, share_optimal_cell, stabilisation_step}}."""
    return {
        agent: {
            "share_3x3": f["window"]["share_3x3"],
            "share_optimal_cell": f["window"]["share_optimal_cell"],
            "stabilisation_step": f["stabilisation_step"],
        }
        for agent, f in metrics["followers"].items()
    }


def _mean(values: list) -> float | None:
    return math.fsum(values) / len(values) if values and all(v is not None for v in values) else None


def trial_row(trial: Trial, outcome: TrialOutcome | None, metrics: Mapping[str, Any] | None) -> dict[str, Any]:
    """One results.csv row. `outcome` None: not run by this invocation (reused if `metrics`, else pending)."""
    if outcome is None:
        source = "reused" if metrics is not None else "pending"
    else:
        source = outcome.source
    if metrics is not None and (outcome is None or outcome.ok):
        status = "ok"
    else:
        status = source if source in ("interrupted", "pending") else "failed"
    row: dict[str, Any] = {"trial": trial.name, "group": trial.group, **trial.overrides, "seed": trial.seed,
                           "status": status, "source": source, "error": outcome.error if outcome else None}
    if status != "ok":
        return row
    row.update(steps=metrics["steps"], steps_per_second=metrics["steps_per_second"], wall_time_s=metrics["wall_time_s"])
    per = follower_metrics(metrics)
    for agent, values in per.items():
        for key in FOLLOWER_METRICS:
            row[f"{agent}.{key}"] = values[key]
    for key in FOLLOWER_METRICS:
        row[f"mean.{key}"] = _mean([values[key] for values in per.values()])
    row["stabilised"] = sum(values["stabilisation_step"] is not None for values in per.values())
    return row


def collect_rows(sweep: Sweep, trials_dir: Path, outcomes: Mapping[str, TrialOutcome]) -> list[dict[str, Any]]:
    """Rows of every trial of `sweep` (metrics read from each run folder under `trials_dir`)."""
    rows = []
    for trial in sweep.trials:
        metrics = read_metrics(trials_dir / trial.name)
        rows.append(trial_row(trial, outcomes.get(trial.name), metrics if metrics_match(metrics, trial.scenario) else None))
    return rows


def columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Union of the row keys, in first-seen order."""
    return list(dict.fromkeys(key for row in rows for key in row))


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, dict, bool)):
        return json.dumps(value)
    return str(value)


def write_csv(rows: list[dict[str, Any]], path: Path) -> Path:
    """results.csv: a header of `columns(rows)`, one line per row, empty cells for None."""
    names = columns(rows)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        for row in rows:
            writer.writerow([_cell(row.get(name)) for name in names])
    tmp.replace(path)
    return path


@dataclass(frozen=True)
class GroupSummary:
    """Mean and 95 % CI over the seeds of one grid combination."""

    group: str
    """Combination name (e.g. `lam=0.4`)."""
    overrides: dict[str, Any]
    """Its grid values."""
    trials: int
    """Trials in the combination (one per seed)."""
    ok: int
    """Trials that finished."""
    share_3x3: MeanCI
    """Mean over followers of the windowed 3x3 share."""
    share_optimal_cell: MeanCI
    """Mean over followers of the windowed optimal-cell share."""
    stabilisation_step: MeanCI
    """Mean over followers of the stabilisation step (seeds where all followers stabilised)."""
    steps_per_second: MeanCI
    """Training speed per trial."""


def summarise(sweep: Sweep, rows: list[dict[str, Any]]) -> list[GroupSummary]:
    """One GroupSummary per grid combination, in grid order."""
    by_group: dict[str, list[dict[str, Any]]] = {}
    overrides: dict[str, dict[str, Any]] = {}
    for trial, row in zip(sweep.trials, rows):
        by_group.setdefault(trial.group, []).append(row)
        overrides.setdefault(trial.group, trial.overrides)
    out = []
    for group, members in by_group.items():
        done = [row for row in members if row["status"] == "ok"]
        out.append(GroupSummary(
            group=group, overrides=overrides[group], trials=len(members), ok=len(done),
            share_3x3=mean_ci([row["mean.share_3x3"] for row in done]),
            share_optimal_cell=mean_ci([row["mean.share_optimal_cell"] for row in done]),
            stabilisation_step=mean_ci([row["mean.stabilisation_step"] for row in done]),
            steps_per_second=mean_ci([row["steps_per_second"] for row in done]),
        ))
    return out


def _pm(ci: MeanCI, fmt: str, scale: float = 1.0) -> str:
    if ci.n == 0:
        return "-"
    mean = format(ci.mean * scale, fmt)
    return mean if math.isnan(ci.half_width) else f"{mean} ± {format(ci.half_width * scale, fmt)}"


def format_table(summaries: list[GroupSummary]) -> str:
    """The printed summary: one line per combination, mean ± 95 % CI half-width over seeds."""
    header = ("combination", "ok", "3x3 share %", "optimal cell %", "stabilised at (seeds)", "steps/s")
    lines = [
        (s.group, f"{s.ok}/{s.trials}", _pm(s.share_3x3, ".1f", 100), _pm(s.share_optimal_cell, ".1f", 100),
         f"{_pm(s.stabilisation_step, '.0f')} ({s.stabilisation_step.n}/{s.ok})", _pm(s.steps_per_second, ".0f"))
        for s in summaries
    ]
    widths = [max(len(row[i]) for row in (header, *lines)) for i in range(len(header))]
    fmt = "  ".join(f"{{:<{w}}}" if i == 0 else f"{{:>{w}}}" for i, w in enumerate(widths))
    return "\n".join(fmt.format(*row) for row in (header, *lines))

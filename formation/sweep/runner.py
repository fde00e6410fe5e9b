"""Run a sweep end to end: skip finished trials, run the rest on a backend, aggregate.

Output folder layout:

    sweep.yaml        copy of the sweep file that was run
    trials/<trial>/   one run folder per trial (the `formation run` layout, + error.txt on failure)
    results.csv       one row per trial (formation.sweep.aggregate)
    summary.png       mean and 95 % CI per combination (formation.report)
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from formation.sweep.aggregate import GroupSummary, collect_rows, summarise, write_csv
from formation.sweep.spec import Sweep
from formation.sweep.trial import TrialOutcome, TrialTask, is_finished

Backend = Literal["local", "ray"]
BACKENDS: tuple[Backend, ...] = ("local", "ray")
"""Names accepted by `--backend`."""


@dataclass(frozen=True)
class SweepResult:
    """What `run_sweep` returns."""

    out_dir: Path
    """The sweep's output folder."""
    outcomes: dict[str, TrialOutcome]
    """Trial name -> outcome (finished trials found on disk are `reused`)."""
    rows: list[dict]
    """results.csv rows."""
    summaries: list[GroupSummary]
    """One per grid combination."""
    csv_path: Path
    """results.csv."""
    plot_path: Path | None
    """summary.png (None if no trial finished)."""

    @property
    def failed(self) -> list[str]:
        return [name for name, outcome in self.outcomes.items() if not outcome.ok]


def default_workers(n_trials: int) -> int:
    return max(1, min(n_trials, os.cpu_count() or 1))


def run_sweep(
    sweep: Sweep,
    out_dir: str | Path,
    *,
    backend: Backend = "local",
    workers: int | None = None,
    address: str | None = None,
    record: bool = True,
    progress: bool = True,
    plot: bool = True,
) -> SweepResult:
    """Run every unfinished trial of `sweep` into `out_dir`/trials and write results.csv, summary.png."""
    out_dir = Path(out_dir).resolve()  # workers (Ray ones too) may run in another folder
    trials_dir = out_dir / "trials"
    trials_dir.mkdir(parents=True, exist_ok=True)
    if not (out_dir / "sweep.yaml").exists() or not (out_dir / "sweep.yaml").samefile(sweep.path):
        shutil.copyfile(sweep.path, out_dir / "sweep.yaml")
    outcomes: dict[str, TrialOutcome] = {}
    tasks = []
    for trial in sweep.trials:
        run_dir = trials_dir / trial.name
        if is_finished(run_dir, trial.scenario):
            outcomes[trial.name] = TrialOutcome(trial.name, "reused")
        else:
            tasks.append(TrialTask(trial.name, trial.scenario, str(run_dir), record))
    bar = _bar(len(sweep.trials), len(outcomes), enabled=progress)

    def on_result(outcome: TrialOutcome) -> None:
        outcomes[outcome.name] = outcome
        if bar is not None:
            bar.set_postfix_str(f"{outcome.name}: {outcome.source}", refresh=False)
            bar.update(1)

    try:
        if tasks:
            n = workers or default_workers(len(tasks))
            if backend == "local":
                from formation.sweep.local import run_local

                run_local(tasks, workers=n, on_result=on_result)
            elif backend == "ray":
                from formation.sweep.ray_backend import run_ray

                run_ray(tasks, workers=n, address=address, on_result=on_result)
            else:
                raise ValueError(f"unknown backend {backend!r}, expected one of {BACKENDS}")
    finally:
        if bar is not None:
            bar.close()
        rows = collect_rows(sweep, trials_dir, outcomes)
        csv_path = write_csv(rows, out_dir / "results.csv")
    summaries = summarise(sweep, rows)
    plot_path = None
    if plot and any(s.ok for s in summaries):
        from formation.report import draw_summary

        plot_path = draw_summary(sweep, summaries, out_dir / "summary.png")
    ordered = {trial.name: outcomes[trial.name] for trial in sweep.trials if trial.name in outcomes}
    return SweepResult(out_dir, ordered, rows, summaries, csv_path, plot_path)


def _bar(total: int, initial: int, *, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="trial", dynamic_ncols=True)

"""One sweep trial in a worker: the picklable function both backends run.

`run_trial(task)` trains one trial into its run folder (the `formation run` layout, see
`formation.run`) and never raises for a failing trial: the error and its traceback go to
`error.txt` in the folder and into the returned `TrialOutcome`. A folder whose `metrics.json`
belongs to the same resolved scenario (same digest) is finished and is reused untouched; a
folder with a checkpoint of the same scenario continues from it (`Trainer.resume`), so an
interrupted sweep picks up where it stopped (a `Trainer.train(n)` cut short leaves metrics.json of
fewer steps than the scenario's: not finished); anything else in the folder is replaced.
"""

from __future__ import annotations

import json
import os
import shutil
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from formation.scenario import Scenario, load_scenario
from formation.yamlconfig import ConfigError

ERROR_FILE = "error.txt"
"""Traceback of a failed trial, in its run folder."""

Source = Literal["ran", "resumed", "reused", "failed", "interrupted"]


@dataclass(frozen=True)
class TrialTask:
    """What a worker needs to run one trial (picklable)."""

    name: str
    """Trial name (its folder name)."""
    scenario: Scenario
    """Resolved scenario of the trial."""
    run_dir: str
    """Run folder of the trial."""
    record: bool = True
    """Write a rerun recording if the scenario's record_interval > 0."""


@dataclass(frozen=True)
class TrialOutcome:
    """What came back from a worker."""

    name: str
    """Trial name."""
    source: Source
    """ran / resumed (from a checkpoint) / reused (finished earlier) / failed / interrupted."""
    error: str | None = None
    """`ExceptionType: message` of a failed trial."""
    pid: int = 0
    """Worker process id (shows the trials really ran in parallel)."""

    @property
    def ok(self) -> bool:
        return self.source in ("ran", "resumed", "reused")


def read_metrics(run_dir: str | Path) -> dict | None:
    """metrics.json of a run folder (None if missing or unreadable)."""
    try:
        metrics = json.loads((Path(run_dir) / "metrics.json").read_text())
    except (OSError, ValueError):
        return None
    return metrics if isinstance(metrics, dict) else None


def metrics_match(metrics: dict | None, scenario: Scenario) -> bool:
    """True if `metrics` come from a complete run of exactly `scenario` (same digest, all steps)."""
    return metrics is not None and metrics.get("scenario_digest") == scenario.digest and metrics.get("steps") == scenario.run.steps


def is_finished(run_dir: str | Path, scenario: Scenario) -> bool:
    """True if `run_dir` holds a finished run (metrics.json) of exactly `scenario`."""
    return metrics_match(read_metrics(run_dir), scenario)


def _resumable(run_dir: Path, scenario: Scenario) -> bool:
    if not (run_dir / "checkpoint" / "state.json").is_file():
        return False
    try:
        return load_scenario(run_dir / "scenario.yaml").digest == scenario.digest
    except ConfigError:
        return False


def run_trial(task: TrialTask) -> TrialOutcome:
    """Train one trial into `task.run_dir` (skip it if finished); failures are returned, not raised."""
    run_dir = Path(task.run_dir)
    pid = os.getpid()
    if is_finished(run_dir, task.scenario):
        return TrialOutcome(task.name, "reused", pid=pid)
    try:
        from formation.run import RunFolderError, Trainer  # lazy: the driver never trains

        trainer = None
        if _resumable(run_dir, task.scenario):
            try:
                trainer, source = Trainer.resume(run_dir, record=task.record), "resumed"
            except RunFolderError:  # a damaged checkpoint: start over
                trainer = None
        if trainer is None:
            if run_dir.exists():
                shutil.rmtree(run_dir)
            trainer, source = Trainer(task.scenario, run_dir, record=task.record), "ran"
            trainer.start()
        summary = trainer.train(progress=False)
    except Exception as error:  # noqa: BLE001 - a failing trial must not stop the sweep
        try:
            run_dir.mkdir(parents=True, exist_ok=True)
            (run_dir / ERROR_FILE).write_text(traceback.format_exc())
        except OSError:
            pass  # the folder itself is the problem; the outcome still carries the error
        return TrialOutcome(task.name, "failed", error=f"{type(error).__name__}: {error}", pid=pid)
    if not summary:  # Ctrl-C: the trainer wrote a checkpoint
        return TrialOutcome(task.name, "interrupted", pid=pid)
    (run_dir / ERROR_FILE).unlink(missing_ok=True)
    return TrialOutcome(task.name, source, pid=pid)

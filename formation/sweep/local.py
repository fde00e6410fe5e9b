"""Local backend: a `spawn` process pool, one trial per task.

Spawn (not fork) because rerun and pymunk run native threads (notes/ecosystem.md §3). Workers
ignore SIGINT while idle; a running trial's Trainer turns Ctrl-C into a checkpoint, so an
interrupted sweep continues from there when it is run again.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from formation.sweep.trial import TrialOutcome, TrialTask, run_trial


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(tasks: Sequence[TrialTask], *, workers: int, on_result: Callable[[TrialOutcome], None]) -> list[TrialOutcome]:
    """Run `tasks` on `workers` spawned processes; `on_result` sees each outcome as it arrives."""
    outcomes: list[TrialOutcome] = []
    reported: set[str] = set()

    def report(future, task: TrialTask) -> None:
        try:
            outcome = future.result()
        except BrokenProcessPool as error:  # a worker died (killed, out of memory, crash)
            outcome = TrialOutcome(task.name, "failed", error=f"worker process died: {error}")
        except Exception as error:  # noqa: BLE001 - e.g. an unpicklable result; fails only this trial
            outcome = TrialOutcome(task.name, "failed", error=f"{type(error).__name__}: {error}")
        reported.add(task.name)
        outcomes.append(outcome)
        on_result(outcome)

    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=context, initializer=_ignore_sigint) as pool:
        futures = {pool.submit(run_trial, task): task for task in tasks}
        try:
            for future in as_completed(futures):
                report(future, futures[future])
        except KeyboardInterrupt:
            pool.shutdown(wait=True, cancel_futures=True)  # running trials checkpoint and return
            for future, task in futures.items():
                if future.done() and not future.cancelled() and task.name not in reported:
                    report(future, task)
            raise
    return outcomes

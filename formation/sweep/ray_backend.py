"""Ray backend: one Ray task per trial (the only module that imports ray, and only when used).

`ray.init(address=ADDR)` joins an existing cluster; without an address a new local instance
(`address="local"`) with `num_cpus = workers` starts and is shut down afterwards. Every node must have formation installed
and see the output folder at the same path (the workers write the run folders). Ray 2.60 facts
(notes/ecosystem.md §3): token auth and usage stats are turned off unless the caller set the
variables; `ray[rllib]` pins an old gymnasium, so the extra is plain `ray`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

from formation.sweep.trial import TrialOutcome, TrialTask, run_trial

INSTALL_HINT = "pip install -e '.[ray]'"
"""How to get the optional dependency."""


class RayMissingError(RuntimeError):
    """ray is not installed."""


def import_ray():
    """`import ray`, or RayMissingError naming the extra."""
    os.environ.setdefault("RAY_AUTH_MODE", "disabled")
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        import ray
    except ImportError as error:
        raise RayMissingError(f"the ray backend needs ray ({error}); install it with: {INSTALL_HINT}") from None
    return ray


def run_ray(
    tasks: Sequence[TrialTask], *, workers: int, address: str | None, on_result: Callable[[TrialOutcome], None]
) -> list[TrialOutcome]:
    """Run `tasks` as Ray tasks (1 CPU each); `on_result` sees each outcome as it arrives."""
    ray = import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            # "local": always a new instance, never a cluster that `ray start` left on this machine
            ray.init(address="local", num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False)
    outcomes: list[TrialOutcome] = []
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_trial)
        pending = {remote.remote(task): task for task in tasks}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                task = pending.pop(ref)
                try:
                    outcome = ray.get(ref)
                except Exception as error:  # noqa: BLE001 - a lost worker or node fails only its trial
                    outcome = TrialOutcome(task.name, "failed", error=f"{type(error).__name__}: {error}".splitlines()[0])
                outcomes.append(outcome)
                on_result(outcome)
    finally:
        if started_here:
            ray.shutdown()
    return outcomes

"""Every shipped file in scenarios/ loads and runs briefly (CONVENTIONS: one parametrised test)."""

from pathlib import Path

import pytest

SCENARIOS = sorted((Path(__file__).resolve().parent.parent / "scenarios").glob("*.yaml"))


def _kind(path: Path) -> str:
    if path.name.startswith("sweep-"):
        return "sweep"
    if path.name.startswith("buzzwire-"):
        return "buzzwire"
    return "formation"


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.name for p in SCENARIOS])
def test_scenario_loads_and_runs(path, tmp_path):
    kind = _kind(path)
    if kind == "sweep":
        from formation.sweep.spec import load_sweep

        sweep = load_sweep(path, steps=50)
        assert sweep.trials and all(trial.scenario.run.steps == 50 for trial in sweep.trials)
        return
    if kind == "buzzwire":
        from buzzwire.cli import main

        assert main(["train", str(path), "--steps", "300", "--out", str(tmp_path / "bw")]) == 0
        return
    from formation.run import Trainer
    from formation.scenario import load_scenario

    scenario = load_scenario(path).with_overrides(
        {"run.steps": 60, "run.log_interval": 20, "run.checkpoint_interval": 0, "run.record_interval": 0}
    )
    trainer = Trainer(scenario, tmp_path / "run", record=False)
    trainer.start()
    summary = trainer.train(progress=False)
    assert summary["steps"] == 60 and set(summary["followers"]) == set(trainer.env.possible_agents)


def test_every_scenario_kind_is_present():
    assert {_kind(p) for p in SCENARIOS} >= {"formation", "sweep"}

"""Sweeps end to end: a 4-trial local sweep, the same on Ray, resume, failures, interrupted trials."""

import csv
import json
import os
import shutil
from pathlib import Path

import pytest

from formation.run import Trainer
from formation.sweep.runner import run_sweep
from formation.sweep.spec import load_sweep
from formation.sweep.trial import TrialTask, run_trial

TINY_BASE = """\
name: tiny
followers: {count: 2}
run:
  steps: 300
  log_interval: 100
  checkpoint_interval: 0
  window: 300
  stabilisation_window: 100
  record_interval: 0
"""
TIMING = ("wall_time_s", "steps_per_second")


def make_sweep(folder: Path, grid: str, seeds: str = "[0, 1]") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tiny.yaml").write_text(TINY_BASE)
    path = folder / "sweep.yaml"
    path.write_text(f"base: tiny.yaml\nseeds: {seeds}\ngrid:\n{grid}")
    return path


def metrics_of(run_dir: Path, *, drop_timing: bool = True) -> dict:
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for key in TIMING if drop_timing else ():
        metrics.pop(key)
    return metrics


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The 4-trial sweep (lam 0.0 / 0.8 x seeds 0 / 1) run once on the spawn pool."""
    root = tmp_path_factory.mktemp("local")
    sweep = load_sweep(make_sweep(root / "spec", "  learner.lam: [0.0, 0.8]\n"))
    result = run_sweep(sweep, root / "out", backend="local", workers=2, progress=False)
    return sweep, result


def test_local_sweep_writes_one_run_folder_per_trial(local):
    sweep, result = local
    assert [t.name for t in sweep.trials] == ["lam=0.0_seed=0", "lam=0.0_seed=1", "lam=0.8_seed=0", "lam=0.8_seed=1"]
    assert {o.source for o in result.outcomes.values()} == {"ran"} and not result.failed
    assert all(o.pid not in (0, os.getpid()) for o in result.outcomes.values())  # ran in worker processes
    for trial in sweep.trials:
        run_dir = result.out_dir / "trials" / trial.name
        for name in ("scenario.yaml", "metrics.json", "curves.npz", "weights/follower_1.npz", "heatmaps.png"):
            assert (run_dir / name).is_file(), (trial.name, name)
        metrics = metrics_of(run_dir)
        assert metrics["scenario_digest"] == trial.scenario.digest and metrics["steps"] == 300
    assert (result.out_dir / "sweep.yaml").read_text() == sweep.path.read_text()
    assert result.plot_path is not None and result.plot_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_results_csv_holds_the_metrics_of_every_trial(local):
    sweep, result = local
    with result.csv_path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["trial"] for row in rows] == [t.name for t in sweep.trials]
    for row, trial in zip(rows, sweep.trials):
        metrics = metrics_of(result.out_dir / "trials" / trial.name, drop_timing=False)
        assert (row["learner.lam"], row["seed"], row["status"], row["source"]) == (
            str(trial.overrides["learner.lam"]), str(trial.seed), "ok", "ran")
        assert float(row["steps_per_second"]) == metrics["steps_per_second"]
        shares = []
        for agent, f in metrics["followers"].items():
            assert float(row[f"{agent}.share_3x3"]) == f["window"]["share_3x3"]
            assert float(row[f"{agent}.share_optimal_cell"]) == f["window"]["share_optimal_cell"]
            assert row[f"{agent}.stabilisation_step"] == ("" if f["stabilisation_step"] is None else str(f["stabilisation_step"]))
            shares.append(f["window"]["share_3x3"])
        assert float(row["mean.share_3x3"]) == pytest.approx(sum(shares) / len(shares))


def test_a_trial_trains_exactly_like_a_direct_run(local, tmp_path):
    sweep, result = local
    trial = sweep.trials[3]
    trainer = Trainer(trial.scenario, tmp_path / "direct", record=False)
    trainer.start()
    trainer.train(progress=False)
    assert metrics_of(tmp_path / "direct") == metrics_of(result.out_dir / "trials" / trial.name)


def test_rerun_skips_finished_trials(local, tmp_path):
    sweep, result = local
    out = tmp_path / "out"
    shutil.copytree(result.out_dir, out)
    stamps = {t.name: (out / "trials" / t.name / "metrics.json").stat().st_mtime_ns for t in sweep.trials}
    again = run_sweep(sweep, out, workers=2, progress=False)
    assert {o.source for o in again.outcomes.values()} == {"reused"}
    assert {t.name: (out / "trials" / t.name / "metrics.json").stat().st_mtime_ns for t in sweep.trials} == stamps
    assert [row["status"] for row in again.rows] == ["ok"] * 4

    # a folder of another scenario (other digest) and one without metrics.json run again; the rest stay
    tampered = out / "trials" / "lam=0.0_seed=1" / "metrics.json"
    tampered.write_text(json.dumps({**json.loads(tampered.read_text()), "scenario_digest": "0" * 64}))
    (out / "trials" / "lam=0.8_seed=1" / "metrics.json").unlink()
    third = run_sweep(sweep, out, workers=2, progress=False, plot=False)
    assert {name: o.source for name, o in third.outcomes.items()} == {
        "lam=0.0_seed=0": "reused", "lam=0.0_seed=1": "ran", "lam=0.8_seed=0": "reused", "lam=0.8_seed=1": "ran"}
    for name in ("lam=0.0_seed=1", "lam=0.8_seed=1"):
        assert metrics_of(out / "trials" / name) == metrics_of(result.out_dir / "trials" / name)
    assert (out / "trials" / "lam=0.0_seed=0" / "metrics.json").stat().st_mtime_ns == stamps["lam=0.0_seed=0"]


def test_ray_backend_gives_identical_metrics(local, tmp_path):
    pytest.importorskip("ray", reason="ray is not installed (pip install -e '.[ray]'): the Ray backend cannot run")
    sweep, result = local
    ray_result = run_sweep(sweep, tmp_path / "ray", backend="ray", workers=2, progress=False, plot=False)
    assert {o.source for o in ray_result.outcomes.values()} == {"ran"}
    for trial in sweep.trials:
        assert metrics_of(tmp_path / "ray" / "trials" / trial.name) == metrics_of(result.out_dir / "trials" / trial.name)
    local_rows = [{k: v for k, v in row.items() if k not in TIMING} for row in result.rows]
    assert [{k: v for k, v in row.items() if k not in TIMING} for row in ray_result.rows] == local_rows


def test_a_failing_trial_is_recorded_and_the_others_finish(tmp_path):
    # a file stands where one trial's folder should go: that trial raises, the other one runs
    sweep = load_sweep(make_sweep(tmp_path / "spec", "  reward.distance: [1.0, 2.0]\n", seeds="[0]"))
    (tmp_path / "out" / "trials").mkdir(parents=True)
    (tmp_path / "out" / "trials" / "distance=2.0_seed=0").write_text("not a folder")
    result = run_sweep(sweep, tmp_path / "out", workers=2, progress=False)
    assert result.failed == ["distance=2.0_seed=0"]
    bad = result.outcomes["distance=2.0_seed=0"]
    assert bad.source == "failed" and bad.error.startswith("NotADirectoryError")
    assert result.outcomes["distance=1.0_seed=0"].source == "ran"
    with result.csv_path.open(newline="") as handle:
        rows = {row["trial"]: row for row in csv.DictReader(handle)}
    assert rows["distance=2.0_seed=0"]["status"] == "failed" and rows["distance=2.0_seed=0"]["error"] == bad.error
    assert rows["distance=2.0_seed=0"]["mean.share_3x3"] == ""
    assert rows["distance=1.0_seed=0"]["status"] == "ok" and rows["distance=1.0_seed=0"]["error"] == ""
    assert [(s.group, s.ok, s.trials) for s in result.summaries] == [("distance=1.0", 1, 1), ("distance=2.0", 0, 1)]


def test_an_interrupted_trial_continues_from_its_checkpoint(tmp_path):
    sweep = load_sweep(make_sweep(tmp_path / "spec", "  learner.lam: [0.8]\n", seeds="[2]"))
    scenario = sweep.trials[0].scenario.with_overrides({"run.checkpoint_interval": 100})
    straight = run_trial(TrialTask("straight", scenario, str(tmp_path / "straight"), record=False))
    assert straight.source == "ran"

    cut = Trainer(scenario, tmp_path / "cut", record=False)
    cut.start()
    cut.train(250, progress=False)  # checkpoints at 100 and 200; leaves metrics.json of 250 steps
    assert metrics_of(tmp_path / "cut")["steps"] == 250
    shutil.copytree(tmp_path / "cut", tmp_path / "damaged")
    resumed = run_trial(TrialTask("cut", scenario, str(tmp_path / "cut"), record=False))
    assert resumed.source == "resumed"
    assert metrics_of(tmp_path / "cut") == metrics_of(tmp_path / "straight")
    assert run_trial(TrialTask("cut", scenario, str(tmp_path / "cut"), record=False)).source == "reused"

    checkpoint = tmp_path / "damaged" / "checkpoint"
    arrays = json.loads((checkpoint / "state.json").read_text())["arrays"]  # the arrays file the state names
    (checkpoint / arrays).write_bytes(b"not an npz")  # a damaged checkpoint: start over instead
    assert run_trial(TrialTask("damaged", scenario, str(tmp_path / "damaged"), record=False)).source == "ran"
    assert metrics_of(tmp_path / "damaged") == metrics_of(tmp_path / "straight")

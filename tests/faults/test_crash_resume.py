"""Crash safety: a real `formation run` killed with SIGKILL and resumed ends exactly like an uninterrupted run."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from formation import run as run_module
from formation.run import Trainer
from formation.scenario import Scenario

SMALL_YAML = """\
name: crash
followers:
  count: 2
run:
  steps: 2000
  seed: 7
  window: 1000
  stabilisation_window: 500
  log_interval: 100
  record_interval: 0
  checkpoint_interval: 500
"""
WALL_KEYS = ("wall_time_s", "steps_per_second")


def _formation(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    return subprocess.Popen([sys.executable, "-m", "formation", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)


def _metrics(run_dir: Path) -> dict:
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for key in WALL_KEYS:
        metrics.pop(key)
    return metrics


def _arrays(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def _assert_same_outputs(a: Path, b: Path) -> None:
    assert _metrics(a) == _metrics(b)
    names = sorted(p.name for p in (a / "weights").glob("*.npz"))
    assert names == sorted(p.name for p in (b / "weights").glob("*.npz")) and names
    for name in names:
        x, y = _arrays(a / "weights" / name), _arrays(b / "weights" / name)
        assert x.keys() == y.keys()
        for key in x:
            assert np.array_equal(x[key], y[key]), (name, key)
    cx, cy = _arrays(a / "curves.npz"), _arrays(b / "curves.npz")
    assert cx.keys() == cy.keys() and all(np.array_equal(cx[k], cy[k]) for k in cx)


def test_sigkill_after_the_first_checkpoint_then_resume_is_identical(tmp_path):
    scenario = tmp_path / "crash.yaml"
    scenario.write_text(SMALL_YAML)
    straight_dir, killed_dir = tmp_path / "straight", tmp_path / "killed"
    straight = _formation("run", str(scenario), "--out", str(straight_dir), "--no-progress")
    victim = _formation("run", str(scenario), "--out", str(killed_dir), "--no-progress")
    state = killed_dir / "checkpoint" / "state.json"
    deadline = time.monotonic() + 120
    while not state.exists():
        assert victim.poll() is None, victim.communicate()
        assert time.monotonic() < deadline, "no checkpoint within 120 s"
        time.sleep(0.01)
    assert victim.poll() is None  # still training when it dies
    victim.send_signal(signal.SIGKILL)
    victim.communicate()
    assert victim.returncode == -signal.SIGKILL
    assert not (killed_dir / "metrics.json").exists() and not (killed_dir / "weights").exists()
    checkpoint_step = json.loads(state.read_text())["step"]
    assert 500 <= checkpoint_step < 2000 and checkpoint_step % 500 == 0

    resumed = _formation("run", "--resume", str(killed_dir), "--no-progress")
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err.decode()
    assert f"resuming {killed_dir} at step {checkpoint_step}".encode() in out
    out, err = straight.communicate(timeout=300)
    assert straight.returncode == 0, err.decode()
    _assert_same_outputs(straight_dir, killed_dir)


TINY = Scenario().with_overrides({
    "followers.count": 2, "run.steps": 700, "run.log_interval": 100, "run.checkpoint_interval": 200,
    "run.window": 300, "run.stabilisation_window": 200, "run.record_interval": 0,
})


def test_a_crash_between_the_arrays_and_state_json_resumes_from_the_previous_checkpoint(tmp_path, monkeypatch):
    straight = Trainer(TINY, tmp_path / "straight")
    straight.start()
    straight.train(progress=False)

    real_write_json = run_module.atomic.write_json
    calls = []

    def crash_on_second_state(path, obj):
        calls.append(path)
        if Path(path).name == "state.json" and len(calls) == 2:
            raise KeyboardInterrupt("simulated kill after arrays-400.npz, before state.json")
        return real_write_json(path, obj)

    monkeypatch.setattr(run_module.atomic, "write_json", crash_on_second_state)
    torn = Trainer(TINY, tmp_path / "torn")
    torn.start()
    with pytest.raises(KeyboardInterrupt):
        torn.train(progress=False)
    monkeypatch.setattr(run_module.atomic, "write_json", real_write_json)
    folder = tmp_path / "torn" / "checkpoint"
    assert (folder / "arrays-400.npz").exists()  # the new arrays landed, state.json still names the old ones
    assert json.loads((folder / "state.json").read_text())["arrays"] == "arrays-200.npz"

    resumed = Trainer.resume(tmp_path / "torn")
    assert resumed.step_count == 200
    resumed.train(progress=False)
    assert sorted(p.name for p in folder.glob("arrays*.npz")) == ["arrays-600.npz"]
    _assert_same_outputs(tmp_path / "straight", tmp_path / "torn")


def test_resume_is_exact_with_every_fault_on(tmp_path):
    faulty = TINY.with_overrides({
        "faults.ir_sigma_m": 0.003, "faults.ambient.offset_sigma": 0.05, "faults.ambient.gain_sigma": 0.05,
        "faults.sensor.mode": "stuck", "faults.sensor.index": 3, "faults.wheels.noise_sigma_m_s": 0.003,
        "faults.wheels.drift_m_s_per_sqrt_s": 0.002, "faults.latency_steps": 2,
    })
    straight = Trainer(faulty, tmp_path / "straight")
    straight.start()
    straight.train(progress=False)
    first = Trainer(faulty, tmp_path / "resumed")
    first.start()
    first.train(500, progress=False)  # stops after the checkpoint at 400
    resumed = Trainer.resume(tmp_path / "resumed")
    assert resumed.step_count == 400
    resumed.train(progress=False)
    _assert_same_outputs(tmp_path / "straight", tmp_path / "resumed")


def test_ctrl_c_between_chunks_writes_a_resumable_checkpoint(tmp_path):
    scenario = tmp_path / "crash.yaml"
    scenario.write_text(SMALL_YAML)
    run_dir = tmp_path / "interrupted"
    victim = _formation("run", str(scenario), "--out", str(run_dir), "--no-progress")
    state = run_dir / "checkpoint" / "state.json"
    deadline = time.monotonic() + 120
    while not state.exists():
        assert victim.poll() is None and time.monotonic() < deadline
        time.sleep(0.01)
    victim.send_signal(signal.SIGINT)
    out, err = victim.communicate(timeout=120)
    assert victim.returncode == 0 and b"Traceback" not in err, err.decode()
    step = json.loads(state.read_text())["step"]
    assert f"interrupted at step {step}".encode() in out and step % 100 == 0 and step < 2000
    assert not (run_dir / "metrics.json").exists()
    resumed = _formation("run", "--resume", str(run_dir), "--no-progress")
    _, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err.decode()
    assert json.loads((run_dir / "metrics.json").read_text())["steps"] == 2000

"""Training runs end to end: run folder, metrics keys, and exact resume from a checkpoint."""

import json

import numpy as np

from formation.run import Trainer
from formation.scenario import Scenario

TINY = Scenario().with_overrides({
    "followers.count": 2, "run.steps": 1200, "run.log_interval": 100, "run.checkpoint_interval": 400,
    "run.window": 500, "run.stabilisation_window": 200, "run.record_interval": 0,
})


def _weights(run_dir):
    out = {}
    for path in sorted((run_dir / "weights").glob("*.npz")):
        with np.load(path, allow_pickle=False) as data:
            out[path.stem] = (data["theta"].copy(), data["w"].copy())
    return out


def test_run_folder_and_pinned_metric_keys(tmp_path):
    trainer = Trainer(TINY, tmp_path / "run")
    trainer.start()
    summary = trainer.train(progress=False)
    run = tmp_path / "run"
    for name in ("scenario.yaml", "metrics.json", "curves.npz", "heatmaps.png", "curves.png", "weights/follower_1.npz"):
        assert (run / name).is_file(), name
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics == json.loads(json.dumps(summary))
    assert metrics["steps"] == 1200 and metrics["steps_per_second"] > 0
    for agent in ("follower_1", "follower_2"):
        f = metrics["followers"][agent]
        for share in (f["window"]["share_optimal_cell"], f["window"]["share_3x3"], f["all"]["share_3x3"]):
            assert 0.0 <= share <= 1.0
        assert f["stabilisation_step"] is None or 0 < f["stabilisation_step"] <= 1200
        assert sum(map(sum, f["all"]["visits"])) == 1200
    assert any(theta.any() for theta, _ in _weights(run).values())  # it learned something


def test_resume_after_checkpoint_is_identical_to_an_uninterrupted_run(tmp_path):
    straight = Trainer(TINY, tmp_path / "straight")
    straight.start()
    expected = straight.train(progress=False)

    first = Trainer(TINY, tmp_path / "resumed")
    first.start()
    first.train(900, progress=False)  # stops after the checkpoint at 800 (nothing saved after it)
    resumed = Trainer.resume(tmp_path / "resumed")
    assert resumed.step_count == 800
    got = resumed.train(progress=False)
    for key in ("wall_time_s", "steps_per_second"):
        expected.pop(key), got.pop(key)
    assert got == expected
    a, b = _weights(tmp_path / "straight"), _weights(tmp_path / "resumed")
    assert a.keys() == b.keys()
    for agent in a:
        assert np.array_equal(a[agent][0], b[agent][0]) and np.array_equal(a[agent][1], b[agent][1])


def test_ctrl_c_mid_chunk_writes_a_checkpoint_that_resumes(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    scenario = tmp_path / "s.yaml"
    scenario.write_text("followers: {count: 1}\nrun: {steps: 1000000, log_interval: 700, checkpoint_interval: 0, record_interval: 0}\n")
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "formation", "run", str(scenario), "--out", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "scenario.yaml").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.5)  # well inside some chunk
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert "interrupted at step" in stdout and "Traceback" not in stderr
    state = json.loads((out / "checkpoint" / "state.json").read_text())
    assert state["step"] % 700 == 0 and state["step"] > 0
    resumed = Trainer.resume(out)
    assert resumed.step_count == state["step"]
    assert resumed.train(state["step"] + 700, progress=False)["steps"] == state["step"] + 700

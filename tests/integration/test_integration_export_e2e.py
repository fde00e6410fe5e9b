"""`formation export` on a trained run, and the end-to-end loop: serve-epuck <-pty-> python -m embedded."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from embedded import weights as weights_file
from embedded.agent import Runtime
from formation.cli import main as cli_main
from formation.export import export_run
from formation.learners import GQAgent
from formation.physics import epuck
from formation.run import Trainer
from formation.scenario import load_scenario
from formation.serve_epuck import SimulatedEpuck, proportional_command

ROOT = Path(__file__).resolve().parents[2]
SOURCE = ROOT / "scenarios" / "transfer-source.yaml"
TRAIN_STEPS = 4000
E2E_STEPS = 2000
SHARE_THRESHOLD = 0.8
"""3x3 share the exported greedy policy must keep over E2E_STEPS served steps (measured: ~0.95-1.0)."""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A tiny leader + 1 follower run (full profile, 70-deg cones), ~10-20 s."""
    out = tmp_path_factory.mktemp("run")
    scenario = load_scenario(SOURCE).with_overrides({"run.steps": TRAIN_STEPS, "run.window": 2000})
    trainer = Trainer(scenario, out, record=False)
    trainer.start()
    trainer.train(progress=False)
    return out


def test_export_full_document_matches_the_run(run_dir: Path, tmp_path: Path) -> None:
    path = tmp_path / "w.json"
    assert cli_main(["export", str(run_dir), "-o", str(path)]) == 0
    doc = weights_file.load(str(path))
    agent = GQAgent.load(run_dir / "weights" / "follower_1.npz")
    scenario = load_scenario(run_dir / "scenario.yaml")
    assert doc["profile"] == "full" and doc["version"] == weights_file.VERSION
    np.testing.assert_array_equal(doc["theta"], agent.learner.theta)
    np.testing.assert_array_equal(doc["w"], agent.learner.w)
    coder = scenario.profile().state_coder()
    assert doc["state_tiling"]["distance"]["inner_edges"] == coder.first.edges[1:-1].tolist()
    assert doc["state_tiling"]["angle"]["inner_edges"] == coder.second.edges[1:-1].tolist()
    # action 0 = both wheels in the lowest tile: centre -v + v/7 = -6/7 v -> -857 steps/s
    assert doc["actions"]["steps_per_s"][0] == [round(-6 / 7 * 1000)] * 2
    assert doc["actions"]["steps_per_s"][24] == [0, 0]
    for a in range(49):
        speeds = agent.wheel_speeds(a)
        assert doc["actions"]["steps_per_s"][a] == [round(v * epuck.STEPS_PER_M) for v in speeds]
    est = doc["estimator"]
    assert est["aperture_rad"] == pytest.approx(math.radians(70.0))
    assert est["optimal_distance_m"] == scenario.followers.optimal_distance
    prov = doc["provenance"]
    assert (prov["scenario_sha256"], prov["steps"], prov["seed"], prov["follower"]) == (
        scenario.digest, TRAIN_STEPS, scenario.run.seed, 1)
    assert doc["hyper"]["alpha"] == scenario.learner.alpha and doc["hyper"]["gamma"] == scenario.learner.gamma
    assert doc["control_period_s"] == 0.05


def test_export_embedded_profile_projects(run_dir: Path) -> None:
    doc = export_run(run_dir, profile="embedded")
    assert doc["profile"] == "embedded" and len(doc["theta"]) == 225 and not any(doc["w"])
    assert "transfer" in doc["provenance"]
    Runtime(doc)  # usable by the robot


def test_export_errors_exit_2(run_dir: Path, tmp_path: Path, capsys) -> None:
    out = str(tmp_path / "x.json")
    assert cli_main(["export", str(tmp_path / "missing"), "-o", out]) == 2
    assert "no such run folder" in capsys.readouterr().err
    assert cli_main(["export", str(tmp_path), "-o", out]) == 2
    assert "not a run folder" in capsys.readouterr().err
    assert cli_main(["export", str(run_dir), "--follower", "2", "-o", out]) == 2
    assert "followers 1..1" in capsys.readouterr().err
    foreign = tmp_path / "foreign"
    (foreign / "weights").mkdir(parents=True)
    (foreign / "scenario.yaml").write_text("planet: mars\n")
    assert cli_main(["export", str(foreign), "-o", out]) == 2
    assert "not a formation scenario" in capsys.readouterr().err
    embedded_doc = export_run(run_dir, profile="embedded")
    assert embedded_doc["profile"] == "embedded"
    assert not Path(out).exists()


def test_simulated_epuck_advances_one_step_per_speed_command() -> None:
    from formation.env import FormationEnv

    env = FormationEnv(load_scenario(SOURCE))
    env.reset(seed=1)
    robot = SimulatedEpuck(env, 1, max_steps=2)
    before = env.poses.copy()
    intensities = robot.proximity()
    assert len(intensities) == 8 and max(intensities) > 0  # the leader is in front
    robot.set_speeds(500, 500)
    assert robot.steps_served == 1 and env.cycles == 1 and not np.array_equal(env.poses, before)
    robot.stop()
    assert robot.speeds() == (0, 0) and env.cycles == 1
    robot.set_speeds(0, 0)
    robot.set_speeds(0, 0)  # beyond max_steps: no advance
    assert env.cycles == 2 and robot.steps_served == 2 and robot.floor() == (0, 0, 0)
    assert 0.0 <= robot.share_3x3 <= 1.0
    # proportional controller: ahead and to the left -> faster right wheel, both forward
    cmd = proportional_command(np.array([0.0]), np.array([0.5]))
    assert cmd[0, 1] > cmd[0, 0] > 0


def test_end_to_end_over_a_pty(run_dir: Path, tmp_path: Path) -> None:
    weights_path = tmp_path / "w.json"
    assert cli_main(["export", str(run_dir), "-o", str(weights_path)]) == 0
    server = subprocess.Popen(
        [sys.executable, "-m", "formation", "serve-epuck", str(SOURCE), "--follower", "1", "--steps", str(E2E_STEPS),
         "--idle-timeout", "20"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
    )
    try:
        first = server.stdout.readline()
        assert first.startswith("pty: "), first + server.stderr.read()
        device = first.split(" ", 1)[1].strip()
        client = subprocess.run(
            [sys.executable, "-m", "embedded", "--weights", str(weights_path), "--port", device,
             "--steps", str(E2E_STEPS), "--period", "0.0001", "--timeout", "5"],
            capture_output=True, text=True, cwd=ROOT, timeout=120,
        )
        assert client.returncode == 0, client.stderr
        rest, err = server.communicate(timeout=60)
    finally:
        if server.poll() is None:
            server.kill()
    assert server.returncode == 0, err
    lines = dict(line.split(": ", 1) for line in rest.strip().splitlines())
    assert int(lines["steps served"]) == E2E_STEPS
    assert float(lines["3x3 share"]) >= SHARE_THRESHOLD

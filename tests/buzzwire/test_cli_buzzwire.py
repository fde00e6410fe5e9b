"""`buzzwire train` / `buzzwire eval` end to end: a tiny training run, eval --json, bad input -> exit 2."""

import json
import subprocess
import sys

import numpy as np
import pytest

from buzzwire.cli import main
from buzzwire.train import selection_score

SCENARIO = """\
env:
  amp_max: 20.0
  eval_episodes: 100
  percent_sine: 0.75
  reward_finish: 2000.0
  theta_step: 0.17453292519943295
learner:
  tiling: joint_pairs
  epsilon_decay_steps: 500
run:
  steps: 100000
  validation_interval: 1000
  validation_episodes: 3
  selection_episodes: 2
  recorded_episodes: 1
  max_episode_steps: 60
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bw")
    (folder / "tiny.yaml").write_text(SCENARIO)
    out = folder / "run"
    assert main(["train", str(folder / "tiny.yaml"), "--steps", "2500", "--seed", "7", "--out", str(out), "--no-progress"]) == 0
    return out


def test_train_writes_the_run_folder(run_dir):
    assert {p.name for p in run_dir.iterdir()} == {"weights.npz", "scenario.json", "metrics.json", "curves.png", "validation.rrd"}
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["steps"] == 2500 and metrics["seed"] == 7 and metrics["final_selection"] == []  # no final round by default
    assert [row["step"] for row in metrics["validation"]] == [1000, 2000, 2500]  # every interval and the end
    assert all(row["episodes"] == 3 for row in metrics["validation"])
    # 2500 steps of at most 60-step episodes: at least 41 training episodes over the three windows
    assert sum(row["episodes"] for row in metrics["training"]) >= 2500 // 60
    assert metrics["steps_per_s"] > 0 and metrics["wall_time_s"] > 0
    assert (run_dir / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (run_dir / "validation.rrd").stat().st_size > 1000
    assert json.loads((run_dir / "scenario.json").read_text())["run"]["seed"] == 7
    # keep_best: the kept weights are those of the best selection score; their validation is final
    best = max(metrics["selection"], key=selection_score)
    assert metrics["kept_step"] == min(r["step"] for r in metrics["selection"] if selection_score(r) == selection_score(best))
    kept = next(r for r in metrics["validation"] if r["step"] == metrics["kept_step"])
    assert metrics["final_validation"] == kept


def eval_json(capsys, *args):
    assert main(["eval", *args, "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_eval_json_on_the_validation_wires_matches_the_final_validation(run_dir, capsys):
    summary = eval_json(capsys, str(run_dir))
    for key in ("episodes", "finished", "finish_rate", "hits", "mean_return", "min_return", "max_return", "mean_length"):
        assert key in summary
    final = json.loads((run_dir / "metrics.json").read_text())["final_validation"]
    assert {k: summary[k] for k in final if k != "step"} == {k: v for k, v in final.items() if k != "step"}
    assert summary["finish_rate"] == summary["finished"] / summary["episodes"]
    assert summary["min_return"] <= summary["mean_return"] <= summary["max_return"]


def test_eval_four_left_corners_and_a_user_wire(run_dir, capsys, tmp_path):
    assert eval_json(capsys, str(run_dir), "--wire", "four_left_corners")["episodes"] == 1
    wire = np.column_stack((np.linspace(0.0, 100.0, 500), np.zeros(500)))
    np.save(tmp_path / "straight.npy", wire)
    summary = eval_json(capsys, str(run_dir), "--wire", str(tmp_path / "straight.npy"))
    assert summary["episodes"] == 1 and summary["wire"].endswith("straight.npy")
    assert main(["eval", str(run_dir)]) == 0
    assert "finished" in capsys.readouterr().out


def test_eval_on_fresh_wires_draws_them_like_the_validation_set_from_a_seed(run_dir, capsys):
    from buzzwire.agent import TiledGQAgent
    from buzzwire.evaluate import evaluate, summarise
    from buzzwire.scenario import Scenario
    from buzzwire.train import make_env, seeded_wires, validation_set

    agent, extra = TiledGQAgent.load(run_dir / "weights.npz")
    scenario = Scenario.model_validate_json(extra["scenario"])
    for choice, seed in (("fresh:4", 4242), ("fresh:4:11", 11)):
        summary = eval_json(capsys, str(run_dir), "--wire", choice)
        wires = seeded_wires(scenario, 4, seed)
        expected = summarise(evaluate(make_env(scenario), agent, wires, max_steps=scenario.run.max_episode_steps))
        assert summary == {"wire": choice, **expected}
        assert not np.array_equal(wires[0], validation_set(scenario)[0])
    assert not np.array_equal(seeded_wires(scenario, 1, 4242)[0], seeded_wires(scenario, 1, 11)[0])
    for bad in ("fresh:", "fresh:x", "fresh:0", "fresh:2:3:4"):
        assert main(["eval", str(run_dir), "--wire", bad]) == 2
        assert "fresh:" in capsys.readouterr().err


def test_eval_finish_starts_each_fresh_wire_near_its_goal(run_dir, capsys, monkeypatch):
    import buzzwire.evaluate as evaluation
    from buzzwire.agent import TiledGQAgent
    from buzzwire.scenario import Scenario
    from buzzwire.starts import FINISH_HEADING, FINISH_LATERAL, FINISH_WINDOW, start_poses
    from buzzwire.train import make_env, seeded_wires

    agent, extra = TiledGQAgent.load(run_dir / "weights.npz")
    scenario = Scenario.model_validate_json(extra["scenario"])
    wires = seeded_wires(scenario, 5, 11)
    env = make_env(scenario)
    poses = start_poses(env, wires, np.random.default_rng(11), lateral=FINISH_LATERAL, heading=FINISH_HEADING, window=FINISH_WINDOW)
    assert all(pose is not None for pose in poses)
    for wire, (x, y, _) in zip(wires, poses):
        env.reset(options={"wire": wire})
        goal = wire[env.goal_index]
        assert 0.0 < np.hypot(x - goal[0], y - goal[1]) <= FINISH_WINDOW + FINISH_LATERAL
    expected = evaluation.summarise(evaluation.evaluate(env, agent, wires, max_steps=scenario.run.max_episode_steps, poses=poses))
    assert eval_json(capsys, str(run_dir), "--wire", "finish:5:11") == {"wire": "finish:5:11", **expected}
    seen = []
    real = evaluation.evaluate
    monkeypatch.setattr(evaluation, "evaluate", lambda *a, **k: seen.append(k["poses"]) or real(*a, **k))
    eval_json(capsys, str(run_dir), "--wire", "finish:5:11")
    eval_json(capsys, str(run_dir), "--wire", "fresh:5:11")
    assert seen == [poses, None]  # the same wires as fresh:5:11, started near the goal
    for bad in ("finish:", "finish:x", "finish:0", "finish:2:3:4"):
        assert main(["eval", str(run_dir), "--wire", bad]) == 2
        assert "finish:" in capsys.readouterr().err


def test_bad_wire_file_is_exit_2_with_one_message(run_dir, capsys, tmp_path):
    np.save(tmp_path / "bad.npy", np.ones((4, 2)))
    assert main(["eval", str(run_dir), "--wire", str(tmp_path / "bad.npy")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("buzzwire: error: ") and "must start at the origin" in err and err.count("\n") == 1
    assert main(["eval", str(run_dir), "--wire", "spiral"]) == 2
    assert "--wire must be" in capsys.readouterr().err


def test_bad_scenario_and_missing_run_are_exit_2(tmp_path, capsys):
    (tmp_path / "bad.yaml").write_text("run:\n  steps: 10\n  stepz: 3\n")
    assert main(["train", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "r")]) == 2
    assert "bad.yaml:3:3: run.stepz: unknown key" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
    assert main(["eval", str(tmp_path / "nowhere")]) == 2
    assert "no weights.npz" in capsys.readouterr().err


def test_console_entry_point_prints_no_traceback(tmp_path):
    missing = tmp_path / "missing.yaml"
    done = subprocess.run([sys.executable, "-m", "buzzwire.cli", "train", str(missing)], capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and f"{missing}: no such file" in done.stderr


def test_set_overrides_are_validated(tmp_path):
    from buzzwire.cli import UsageError, with_overrides
    from buzzwire.scenario import Scenario

    scenario = with_overrides(Scenario(), ["learner.tiling=concat", "run.steps=1_000", "env.amp_max=5"])
    assert (scenario.learner.tiling, scenario.run.steps, scenario.env.amp_max) == ("concat", 1000, 5.0)
    with pytest.raises(UsageError, match="existing key"):
        with_overrides(Scenario(), ["learner.alpah=0.1"])
    with pytest.raises(UsageError, match="learner.gamma: Input should be less than or equal to 1"):
        with_overrides(Scenario(), ["learner.gamma=2"])
    with pytest.raises(UsageError, match="percent_sine must be in"):
        with_overrides(Scenario(), ["env.percent_sine=3"])


def test_final_selection_round_rescores_the_best_points_on_a_wider_selection_set(tmp_path, capsys):
    (tmp_path / "tiny.yaml").write_text(SCENARIO.replace("  selection_episodes: 2\n", "  selection_episodes: 2\n  selection_finalists: 2\n  selection_final_episodes: 3\n"))
    out = tmp_path / "run"
    assert main(["train", str(tmp_path / "tiny.yaml"), "--steps", "4000", "--seed", "7", "--out", str(out), "--no-progress"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    stage1 = sorted(metrics["selection"], key=lambda r: (selection_score(r), r["step"]), reverse=True)
    final = metrics["final_selection"]
    # the two best points of the first round (ties: the later one), re-scored on 2 + 3 wires
    assert sorted(r["step"] for r in final) == sorted(r["step"] for r in stage1[:2])
    assert all(r["episodes"] == 5 for r in final)
    kept = max(final, key=lambda r: (selection_score(r), r["step"]))
    assert metrics["kept_step"] == kept["step"]
    assert metrics["final_validation"] == next(r for r in metrics["validation"] if r["step"] == kept["step"])
    # the kept weights are that point's: eval on the validation wires reproduces its validation
    capsys.readouterr()
    summary = eval_json(capsys, str(out))
    assert {k: summary[k] for k in metrics["final_validation"] if k != "step"} == {
        k: v for k, v in metrics["final_validation"].items() if k != "step"}


def test_final_round_with_finish_starts_counts_them_with_the_selection_wires(tmp_path):
    from buzzwire.agent import TiledGQAgent
    from buzzwire.evaluate import evaluate, summarise
    from buzzwire.scenario import Scenario
    from buzzwire.starts import FINISH_HEADING, FINISH_LATERAL, FINISH_WINDOW, start_poses
    from buzzwire.train import SELECTION_SEED, finish_starts, make_env, selection_set

    extra = "  selection_finalists: 2\n  selection_final_episodes: 3\n  selection_finish_episodes: 4\n"
    (tmp_path / "tiny.yaml").write_text(SCENARIO.replace("  selection_episodes: 2\n", "  selection_episodes: 2\n" + extra))
    out = tmp_path / "run"
    assert main(["train", str(tmp_path / "tiny.yaml"), "--steps", "4000", "--seed", "7", "--out", str(out), "--no-progress"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert all(r["episodes"] == 2 + 3 + 4 for r in metrics["final_selection"])
    agent, saved = TiledGQAgent.load(out / "weights.npz")
    scenario = Scenario.model_validate_json(saved["scenario"])
    env = make_env(scenario)
    wires, poses = finish_starts(scenario, env, 4, SELECTION_SEED)  # what the final round plays
    assert len(wires) == 4 and all(np.array_equal(a, b) for a, b in zip(wires, selection_set(scenario, 4)))
    assert poses == start_poses(env, wires, np.random.default_rng(SELECTION_SEED), lateral=FINISH_LATERAL,
                                heading=FINISH_HEADING, window=FINISH_WINDOW)
    assert all(pose is not None and np.hypot(*pose[:2]) > 1.0 for pose in poses)  # not the origin start
    # the kept finalist's row is its summary on the 5 selection wires plus the 4 finish starts
    max_steps = scenario.run.max_episode_steps
    results = evaluate(env, agent, selection_set(scenario, 5), max_steps=max_steps)
    results += evaluate(env, agent, wires, max_steps=max_steps, poses=poses)
    kept = next(r for r in metrics["final_selection"] if r["step"] == metrics["kept_step"])
    assert {k: v for k, v in kept.items() if k not in ("step", "weights")} == summarise(results)
    assert finish_starts(scenario, env, 0, SELECTION_SEED) == ([], [])  # selection_finish_episodes 0: none


RAW_SCENARIO = (  # short, flat wires, so that 4000 steps already finish some
    SCENARIO.replace("  amp_max: 20.0\n", "  amp_max: 2.0\n  goal: 15.0\n")
    .replace("  epsilon_decay_steps: 500\n", "  epsilon_decay_steps: 500\n  average_start: 1500\n")
    .replace("  selection_episodes: 2\n", "  selection_episodes: 2\n  selection_raw: true\n")
)


def kept_by_first_round(rows):
    """The first round's choice: best selection score; ties go to the earlier step, then the average."""
    return max(rows, key=lambda r: (selection_score(r), -r["step"], r["weights"] == "average"))


def test_selection_raw_offers_the_raw_theta_beside_the_average(tmp_path, capsys):
    (tmp_path / "tiny.yaml").write_text(RAW_SCENARIO)
    out = tmp_path / "run"
    assert main(["train", str(tmp_path / "tiny.yaml"), "--steps", "4000", "--seed", "2", "--out", str(out), "--no-progress"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    # the average exists from step 1500: the 1000 point is raw weights, later points the average plus a raw candidate
    assert [(r["step"], r["weights"]) for r in metrics["selection"]] == [(1000, "raw"), (2000, "average"), (3000, "average"), (4000, "average")]
    assert [(r["step"], r["weights"]) for r in metrics["selection_raw"]] == [(2000, "raw"), (3000, "raw"), (4000, "raw")]
    kept = kept_by_first_round(metrics["selection"] + metrics["selection_raw"])
    assert (metrics["kept_step"], metrics["kept_weights"]) == (kept["step"], kept["weights"])
    # this seed keeps a raw candidate (it finished a selection wire, no average did): validated after training
    assert kept in metrics["selection_raw"] and kept["finished"] > max(r["finished"] for r in metrics["selection"])
    assert metrics["kept_weights"] == "raw"
    assert metrics["final_validation"]["step"] == kept["step"] and metrics["final_validation"]["episodes"] == 3
    capsys.readouterr()
    summary = eval_json(capsys, str(out))
    assert {k: summary[k] for k in metrics["final_validation"] if k != "step"} == {
        k: v for k, v in metrics["final_validation"].items() if k != "step"}


def test_selection_raw_is_off_by_default_and_without_averaging(run_dir):
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["selection_raw"] == [] and metrics["kept_weights"] == "raw"  # no average_start: raw weights throughout
    assert all(r["weights"] == "raw" for r in metrics["selection"])


def test_final_round_takes_raw_candidates_too(tmp_path):
    scenario = RAW_SCENARIO.replace("  selection_raw: true\n", "  selection_raw: true\n  selection_finalists: 2\n  selection_final_episodes: 3\n")
    (tmp_path / "tiny.yaml").write_text(scenario)
    out = tmp_path / "run"
    assert main(["train", str(tmp_path / "tiny.yaml"), "--steps", "4000", "--seed", "2", "--out", str(out), "--no-progress"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    order = lambda r: (selection_score(r), r["step"], r["weights"] == "average")  # ties: later, then the average
    stage1 = sorted(metrics["selection"] + metrics["selection_raw"], key=order, reverse=True)
    final = metrics["final_selection"]
    assert sorted((r["step"], r["weights"]) for r in final) == sorted((r["step"], r["weights"]) for r in stage1[:2])
    assert all(r["episodes"] == 5 for r in final) and any(r["weights"] == "raw" for r in final)  # this seed: raw finalists
    kept = max(final, key=order)
    assert (metrics["kept_step"], metrics["kept_weights"]) == (kept["step"], kept["weights"])



def tied_summaries(monkeypatch):
    """Make every greedy summary of a run finish all its wires without a hit at return 2000, with
    a mean length that varies from call to call: only the length can tell the points apart."""
    import itertools

    import buzzwire.train as train_module

    real, calls = train_module.summarise, itertools.count()

    def tied(results):
        return {**real(results), "finished": len(results), "episodes_with_hits": 0, "mean_return": 2000.0,
                "mean_length": 40.0 + (7 * next(calls)) % 11}

    monkeypatch.setattr(train_module, "summarise", tied)


@pytest.mark.parametrize("shorter", [False, True])
def test_selection_shorter_breaks_ties_by_the_shorter_episodes_before_the_later_step(tmp_path, monkeypatch, shorter):
    tied_summaries(monkeypatch)
    extra = f"  selection_finalists: 2\n  selection_final_episodes: 3\n  selection_shorter: {str(shorter).lower()}\n"
    (tmp_path / "tiny.yaml").write_text(SCENARIO.replace("  selection_episodes: 2\n", "  selection_episodes: 2\n" + extra))
    out = tmp_path / "run"
    assert main(["train", str(tmp_path / "tiny.yaml"), "--steps", "4000", "--seed", "2", "--out", str(out), "--no-progress"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    rows, final = metrics["selection"], metrics["final_selection"]
    assert len({r["mean_length"] for r in rows}) > 1 and len({selection_score(r) for r in rows}) == 1  # tied but for length
    order = lambda r: (selection_score(r, shorter=shorter), r["step"])
    assert sorted(r["step"] for r in final) == sorted(r["step"] for r in sorted(rows, key=order, reverse=True)[:2])
    assert metrics["kept_step"] == max(final, key=order)["step"]
    if shorter:
        assert max(final, key=order)["mean_length"] == min(r["mean_length"] for r in final)
    else:  # ties go to the later step, whatever the lengths
        assert {r["step"] for r in final} == {3000, 4000} and metrics["kept_step"] == 4000


def test_selection_score_with_shorter_appends_the_negated_mean_length():
    row = {"finished": 99, "episodes_with_hits": 1, "mean_return": 1700.0, "mean_length": 130.5}
    assert selection_score(row) == (99, -1, 1700.0)
    assert selection_score(row, shorter=True) == (99, -1, 1700.0, -130.5)
    assert selection_score({**row, "mean_length": 120.0}, shorter=True) > selection_score(row, shorter=True)

"""Broken or foreign run folders for `formation run --resume` and `formation report`: exit 2, nothing written."""

from __future__ import annotations

import json

import numpy as np
import pytest
from badinput_helpers import assert_bad_input, cli, snapshot


def _arrays_file(run_dir):
    state = json.loads((run_dir / "checkpoint" / "state.json").read_text())
    return run_dir / "checkpoint" / state["arrays"]


def _rewrite_npz(path, change):
    with np.load(path, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    change(arrays)
    np.savez(path, **arrays)


def _edit_state(run_dir, change):
    path = run_dir / "checkpoint" / "state.json"
    state = json.loads(path.read_text())
    change(state)
    path.write_text(json.dumps(state))


RESUME_CASES = {
    "state-json-truncated": (lambda d: (d / "checkpoint" / "state.json").write_text('{"version": 1, "step": 2'), ["state.json:1:", "invalid JSON or truncated"]),
    "state-json-binary": (lambda d: (d / "checkpoint" / "state.json").write_bytes(b"\xff\xfe\x00\x01"), ["state.json", "not UTF-8"]),
    "state-json-a-list": (lambda d: (d / "checkpoint" / "state.json").write_text("[1, 2]"), ["state.json", "expected a JSON object"]),
    "state-json-other-version": (lambda d: _edit_state(d, lambda s: s.update(version=99)), ["state.json", "checkpoint version 99"]),
    "state-json-missing-keys": (lambda d: _edit_state(d, lambda s: s.pop("env")), ["checkpoint does not fit", "KeyError"]),
    "state-json-arrays-path-escape": (lambda d: _edit_state(d, lambda s: s.update(arrays="../../etc/passwd")), ["arrays must name a file in"]),
    "arrays-missing": (lambda d: _arrays_file(d).unlink(), ["no such file"]),
    "arrays-truncated": (lambda d: _arrays_file(d).write_bytes(_arrays_file(d).read_bytes()[:300]), ["not a numpy .npz archive or truncated"]),
    "arrays-foreign-npz": (lambda d: np.savez(_arrays_file(d), something=np.zeros(3)), ["checkpoint does not fit", "follower_1/theta"]),
    "arrays-wrong-shape": (lambda d: _rewrite_npz(_arrays_file(d), lambda a: a.update({"follower_1/theta": np.zeros(5)})), ["theta must have shape (3969,)"]),
    "arrays-other-step": (lambda d: _rewrite_npz(_arrays_file(d), lambda a: a.update({"checkpoint/step": np.array(7)})), ["holds step 7, state.json says 200"]),
    "arrays-pickled-object": (lambda d: _rewrite_npz(_arrays_file(d), lambda a: a.update(evil=np.array([{"x": 1}], dtype=object))),
                              ["pickled Python objects"]),
    "scenario-edited": (lambda d: (d / "scenario.yaml").write_text((d / "scenario.yaml").read_text().replace("count: 2", "count: 3")),
                        ["checkpoint belongs to another scenario"]),
    "scenario-broken": (lambda d: (d / "scenario.yaml").write_text("name: [x\n"), ["scenario.yaml:2:1"]),
    "no-checkpoint": (lambda d: [p.unlink() for p in (d / "checkpoint").iterdir()], ["not a resumable run folder (checkpoint/state.json is missing)"]),
}


@pytest.mark.parametrize("case", list(RESUME_CASES))
def test_resume_refuses_a_broken_run_folder_and_leaves_it_alone(run_dir, capsys, case):
    damage, fragments = RESUME_CASES[case]
    damage(run_dir)
    before = snapshot(run_dir)
    code, _, err = cli(["run", "--resume", str(run_dir), "--no-progress"], capsys)
    assert_bad_input(code, err, str(run_dir), *fragments)
    assert snapshot(run_dir) == before


def test_resume_of_a_missing_folder(tmp_path, capsys):
    code, _, err = cli(["run", "--resume", str(tmp_path / "nowhere")], capsys)
    assert_bad_input(code, err, str(tmp_path / "nowhere"), "no such run folder")
    assert not (tmp_path / "nowhere").exists()


def test_resume_steps_below_the_checkpoint(run_dir, capsys):
    before = snapshot(run_dir)
    code, _, err = cli(["run", "--resume", str(run_dir), "--steps", "100"], capsys)
    assert_bad_input(code, err, "--steps 100 is below the checkpoint's step 200")
    assert snapshot(run_dir) == before


def test_resume_with_a_scenario_too(run_dir, capsys):
    code, _, err = cli(["run", "x.yaml", "--resume", str(run_dir)], capsys)
    assert_bad_input(code, err, "--resume takes the scenario")


def test_run_into_a_folder_that_holds_a_run(run_dir, tmp_path, capsys):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("followers:\n  count: 1\n")
    before = snapshot(run_dir)
    code, _, err = cli(["run", str(scenario), "--out", str(run_dir)], capsys)
    assert_bad_input(code, err, str(run_dir), "already holds a run")
    assert snapshot(run_dir) == before


REPORT_CASES = {
    "metrics-missing": (lambda d: (d / "metrics.json").unlink(), ["metrics.json is missing"]),
    "curves-missing": (lambda d: (d / "curves.npz").unlink(), ["curves.npz is missing"]),
    "metrics-invalid-json": (lambda d: (d / "metrics.json").write_text("{\n  \"steps\": 400,\n  oops\n}"), ["metrics.json:3:3", "invalid JSON"]),
    "metrics-foreign": (lambda d: (d / "metrics.json").write_text('{"accuracy": 0.9}'), ["metrics.json", "not the metrics of this run's scenario"]),
    "metrics-wrong-visits": (lambda d: (d / "metrics.json").write_text(
        (d / "metrics.json").read_text().replace('"visits": [', '"visits": [[1, 2], ', 1)), ["metrics.json", "followers.follower_1 has no 9x9"]),
    "metrics-nan": (lambda d: (d / "metrics.json").write_text('{"steps": NaN}'), ["metrics.json", "non-finite number NaN"]),
    "curves-garbage": (lambda d: (d / "curves.npz").write_bytes(b"not a zip at all" * 10), ["curves.npz", "not a numpy .npz archive"]),
    "curves-foreign": (lambda d: np.savez(d / "curves.npz", image=np.zeros((4, 4))), ["curves.npz", "not the curves of a formation run"]),
    "curves-pickled": (lambda d: np.savez(d / "curves.npz", steps=np.arange(3), x=np.array([None, 1], dtype=object)), ["pickled Python objects"]),
    "scenario-broken": (lambda d: (d / "scenario.yaml").write_text("followers:\n  count: 2\n  colour: red\n"), ["scenario.yaml:3:3", "unknown key"]),
}


@pytest.mark.parametrize("case", list(REPORT_CASES))
def test_report_refuses_a_broken_run_folder_and_draws_nothing(run_dir, capsys, case):
    damage, fragments = REPORT_CASES[case]
    for figure in ("heatmaps.png", "curves.png"):
        (run_dir / figure).unlink()
    damage(run_dir)
    before = snapshot(run_dir)
    code, _, err = cli(["report", str(run_dir)], capsys)
    assert_bad_input(code, err, str(run_dir), *fragments)
    assert snapshot(run_dir) == before
    assert not (run_dir / "heatmaps.png").exists() and not (run_dir / "curves.png").exists()


def test_report_of_a_missing_folder(tmp_path, capsys):
    code, _, err = cli(["report", str(tmp_path / "nowhere")], capsys)
    assert_bad_input(code, err, "no such run folder")


def test_report_redraws_a_good_folder(run_dir, capsys):
    code, out, _ = cli(["report", str(run_dir)], capsys)
    assert code == 0 and "heatmaps.png" in out and "curves.png" in out

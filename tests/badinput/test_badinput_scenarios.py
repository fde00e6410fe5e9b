"""Malformed scenario files and run options through the real `formation run`: exit 2, one message, nothing written."""

from __future__ import annotations

import subprocess
import sys

import pytest
from badinput_helpers import assert_bad_input, cli

BOMB = "\n".join(
    ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 10)]
    + ["faults: {followers: *a9}"]
) + "\n"

# (case id, file content, fragments the message must contain besides the file name)
CASES = [
    ("syntax-unclosed-list", b"name: [quick\nfollowers:\n  count: 2\n", ["bad.yaml:2:10", "expected ','"]),
    ("syntax-bad-indent", b"followers:\n  count: 2\n    extra: 1\n", ["bad.yaml:3:10", "mapping values are not allowed"]),
    ("syntax-tab-indent", b"followers:\n\tcount: 2\n", ["bad.yaml:2:1", "cannot start any token"]),
    ("unknown-top-key", b"name: x\nfolowers:\n  count: 2\n", ["bad.yaml:2:1", "folowers: unknown key"]),
    ("unknown-nested-key", b"learner:\n  alpha: 0.1\n  alhpa: 0.2\n", ["bad.yaml:3:3", "learner.alhpa: unknown key"]),
    ("unknown-faults-key", b"faults:\n  wheels:\n    drift: 0.1\n", ["bad.yaml:3:5", "faults.wheels.drift: unknown key"]),
    ("missing-key-ellipse", b"world:\n  track:\n    kind: ellipse\n", ["bad.yaml:3:5", "an ellipse track needs minor_radius"]),
    ("wrong-type-count", b"followers:\n  count: four\n", ["bad.yaml:2:10", "followers.count", "valid integer"]),
    ("wrong-type-mapping", b"learner: 0.5\n", ["bad.yaml:1:10", "learner"]),
    ("yaml11-bool-is-a-string", b"run:\n  steps: yes\n", ["bad.yaml:2:10", "run.steps"]),
    ("out-of-range-alpha", b"learner:\n  alpha: 2.0\n", ["bad.yaml:2:10", "learner.alpha", "less than or equal to 1"]),
    ("out-of-range-latency", b"faults:\n  latency_steps: -1\n", ["bad.yaml:2:18", "faults.latency_steps"]),
    ("out-of-range-sensor-index", b"faults:\n  sensor:\n    mode: dead\n    index: 8\n", ["bad.yaml:4:12", "faults.sensor.index"]),
    ("bad-fault-mode", b"faults:\n  sensor:\n    mode: broken\n", ["bad.yaml:3:11", "faults.sensor.mode"]),
    ("faulty-follower-missing", b"followers:\n  count: 2\nfaults:\n  latency_steps: 1\n  followers: [1, 3]\n",
     ["faults.followers lists follower 3, but followers.count is 2"]),
    ("band-reversed", b"followers:\n  distance_band: [0.17, 0.09]\n", ["distance_band"]),
    ("duplicate-key", b"run:\n  steps: 10\nrun:\n  seed: 1\n", ["bad.yaml:3:1", "duplicate key 'run' (first defined on line 1)"]),
    ("duplicate-nested-key", b"learner:\n  alpha: 0.1\n  alpha: 0.2\n", ["bad.yaml:3:3", "duplicate key 'alpha'"]),
    ("empty-file", b"", ["file is empty"]),
    ("only-comments", b"# nothing here\n\n", ["file is empty"]),
    ("binary-file", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ["binary file"]),
    ("not-utf8", "name: caf\u00e9\n".encode("latin-1"), ["not UTF-8"]),
    ("huge-file", b"# " + b"x" * 1_000_100 + b"\n", ["larger than the 1000000-byte limit"]),
    ("python-object-tag", b"name: !!python/object:formation.scenario.Scenario {}\n", ["bad.yaml:1:7", "python/object", "not allowed"]),
    ("python-apply-tag", b"name: !!python/object/apply:os.system ['echo pwned']\n", ["bad.yaml:1:7", "not allowed"]),
    ("binary-tag", b"name: !!binary aGVsbG8=\n", ["bad.yaml:1:7", "not allowed"]),
    ("top-level-list", b"- name: x\n- followers: 2\n", ["bad.yaml:1:1", "expected a mapping"]),
    ("top-level-scalar", b"just a string\n", ["expected a mapping"]),
    ("alias-bomb", BOMB.encode(), ["bad.yaml:1:1", "a0: unknown key"]),
    ("nan-value", b"learner:\n  alpha: .nan\n", ["learner.alpha"]),
]


@pytest.mark.parametrize("content, fragments", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_malformed_scenario_is_refused_and_writes_nothing(tmp_path, capsys, content, fragments):
    path = tmp_path / "bad.yaml"
    path.write_bytes(content)
    out_dir = tmp_path / "out"
    code, out, err = cli(["run", str(path), "--out", str(out_dir), "--no-progress"], capsys)
    assert_bad_input(code, err, str(path), *fragments)
    assert err.startswith(f"error: {path}")
    assert not out_dir.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_python_tags_are_never_executed(tmp_path, capsys):
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.yaml"
    path.write_text(f"name: !!python/object/apply:os.system ['touch {marker}']\n"
                    f"description: !!python/object/new:pathlib.Path ['{marker}']\n")
    code, _, err = cli(["run", str(path), "--out", str(tmp_path / "out")], capsys)
    assert_bad_input(code, err, str(path))
    assert not marker.exists()


@pytest.mark.parametrize("missing", ["nope.yaml", "folder"])
def test_missing_file_or_folder_instead_of_file(tmp_path, capsys, missing):
    (tmp_path / "folder").mkdir()
    code, _, err = cli(["run", str(tmp_path / missing), "--out", str(tmp_path / "out")], capsys)
    assert_bad_input(code, err, str(tmp_path / missing))
    assert not (tmp_path / "out").exists()


@pytest.fixture
def good_yaml(tmp_path):
    path = tmp_path / "good.yaml"
    path.write_text("followers:\n  count: 1\nrun:\n  steps: 100\n  log_interval: 100\n  checkpoint_interval: 0\n  record_interval: 0\n")
    return path


@pytest.mark.parametrize("options, fragments", [
    (["--seed", "-1"], ["run.seed", "greater than or equal to 0"]),
    (["--steps", "0"], ["--steps", "must be >= 1"]),
    (["--steps", "ten"], ["--steps", "expected a whole number"]),
    (["--steps", "2000000000"], ["run.steps", "less than or equal to 1000000000"]),
], ids=["negative-seed", "zero-steps", "steps-not-a-number", "steps-too-large"])
def test_bad_run_options(tmp_path, capsys, good_yaml, options, fragments):
    code, _, err = cli(["run", str(good_yaml), "--out", str(tmp_path / "out"), *options], capsys)
    assert_bad_input(code, err, *fragments)
    assert not (tmp_path / "out").exists()


def test_out_is_an_existing_file(tmp_path, capsys, good_yaml):
    target = tmp_path / "taken"
    target.write_text("keep me")
    code, _, err = cli(["run", str(good_yaml), "--out", str(target)], capsys)
    assert_bad_input(code, err, str(target), "not a folder")
    assert target.read_text() == "keep me"


def test_neither_scenario_nor_resume(capsys):
    code, _, err = cli(["run"], capsys)
    assert_bad_input(code, err, "give a SCENARIO file or --resume RUN_DIR")


def test_through_a_real_process_one_line_and_exit_code_2(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("followers:\n  count: 0\n")
    done = subprocess.run([sys.executable, "-m", "formation", "run", str(path), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines() == [f"error: {path}:2:10: followers.count: Input should be greater than or equal to 1"]
    assert not (tmp_path / "out").exists()

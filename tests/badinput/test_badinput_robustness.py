"""`formation robustness` refuses broken run folders, weights files and options: exit 2, writes nothing."""

from __future__ import annotations

import numpy as np
import pytest
from badinput_helpers import assert_bad_input, cli, snapshot

from formation.learners import GQAgent


def _weights(run_dir):
    return run_dir / "weights" / "follower_1.npz"


def _rewrite(path, change):
    with np.load(path, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    change(arrays)
    with open(path, "wb") as handle:
        np.savez(handle, **arrays)


FOLDER_CASES = {
    "no-scenario": (lambda d: (d / "scenario.yaml").unlink(), ["scenario.yaml is missing"]),
    "scenario-broken": (lambda d: (d / "scenario.yaml").write_text("learner:\n  alpha: -1\n"), ["scenario.yaml:2:10", "learner.alpha"]),
    "scenario-with-faults": (lambda d: (d / "scenario.yaml").write_text("followers:\n  count: 2\nfaults:\n  latency_steps: 1\n"),
                             ["trained with faults on"]),
    "weights-missing": (lambda d: _weights(d).unlink(), ["follower_1.npz: missing"]),
    "weights-text": (lambda d: _weights(d).write_text("theta = [1, 2, 3]\n"), ["follower_1.npz", "not a numpy .npz archive"]),
    "weights-truncated": (lambda d: _weights(d).write_bytes(_weights(d).read_bytes()[:1000]), ["follower_1.npz", "truncated"]),
    "weights-empty": (lambda d: _weights(d).write_bytes(b""), ["follower_1.npz", "not a numpy .npz archive"]),
    "weights-foreign-npz": (lambda d: np.savez(_weights(d), a=np.zeros(3)), ["follower_1.npz", "not a formation.learners.GQAgent file"]),
    "weights-other-version": (lambda d: _rewrite(_weights(d), lambda a: a.update(format_version=np.array(9))), ["format version 9"]),
    "weights-wrong-shape": (lambda d: _rewrite(_weights(d), lambda a: a.update(theta=np.zeros(10))), ["theta has shape (10,)"]),
    "weights-pickled": (lambda d: _rewrite(_weights(d), lambda a: a.update(extra=np.array([object()], dtype=object))), ["pickled Python objects"]),
    "weights-other-profile": (lambda d: GQAgent("embedded").save(_weights(d)), ["profile 'embedded' (225 features) do not match", "'full', 3969"]),
    "weights-a-folder": (lambda d: (_weights(d).unlink(), _weights(d).mkdir()), ["follower_1.npz: missing"]),
}


@pytest.mark.parametrize("case", list(FOLDER_CASES))
def test_broken_run_folder_or_weights(run_dir, capsys, case):
    damage, fragments = FOLDER_CASES[case]
    damage(run_dir)
    before = snapshot(run_dir)
    code, _, err = cli(["robustness", str(run_dir), "--steps", "10", "--faults", "latency"], capsys)
    assert_bad_input(code, err, str(run_dir), *fragments)
    assert snapshot(run_dir) == before
    assert not (run_dir / "robustness.csv").exists() and not (run_dir / "robustness.png").exists()


def test_missing_run_folder(tmp_path, capsys):
    code, _, err = cli(["robustness", str(tmp_path / "nowhere")], capsys)
    assert_bad_input(code, err, "no such run folder")


OPTION_CASES = {
    "unknown-fault": (["--faults", "latency,gremlins"], ["unknown fault gremlins", "known: ir_noise"]),
    "empty-fault-list": (["--faults", ","], ["unknown fault (none given)"]),
    "levels-no-equals": (["--levels", "latency"], ["--levels 'latency': expected NAME=V1,V2"]),
    "levels-unknown-name": (["--levels", "gremlins=1"], ["expected NAME=V1,V2"]),
    "levels-not-numbers": (["--levels", "latency=one,two"], ["levels must be numbers"]),
    "levels-infinite": (["--levels", "ir_noise=inf"], ["finite numbers"]),
    "levels-negative-latency": (["--levels", "latency=-1"], ["--levels latency=-1", "greater than or equal to 0"]),
    "levels-fractional-latency": (["--levels", "latency=1.5"], ["--levels latency=1.5", "integer"]),
    "levels-noise-too-large": (["--levels", "ir_noise=0.5"], ["--levels ir_noise=0.5", "less than or equal to 0.1"]),
    "levels-no-such-sensor": (["--levels", "dead_sensor=8"], ["--levels dead_sensor=8", "less than or equal to 7"]),
    "levels-for-unselected-fault": (["--faults", "latency", "--levels", "ir_noise=0.01"], ["--levels given for ir_noise"]),
    "zero-steps": (["--steps", "0"], ["--steps", "must be >= 1"]),
    "negative-seed": (["--seed", "-3"], ["--seed must be >= 0"]),
}


@pytest.mark.parametrize("case", list(OPTION_CASES))
def test_bad_options(run_dir, capsys, case):
    options, fragments = OPTION_CASES[case]
    before = snapshot(run_dir)
    code, _, err = cli(["robustness", str(run_dir), *options], capsys)
    assert_bad_input(code, err, *fragments)
    assert snapshot(run_dir) == before

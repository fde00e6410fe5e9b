"""`formation sweep` on the command line: exit codes, messages, the printed table."""

import sys

import pytest

from formation.cli import main
from formation.sweep.ray_backend import INSTALL_HINT, RayMissingError, import_ray

BASE = """\
name: tiny
followers: {count: 1}
run: {steps: 200, log_interval: 100, checkpoint_interval: 0, window: 200, stabilisation_window: 100, record_interval: 0}
"""


def test_bad_sweep_file_exits_2_with_the_line(tmp_path, capsys):
    (tmp_path / "tiny.yaml").write_text(BASE)
    path = tmp_path / "sweep.yaml"
    path.write_text("base: tiny.yaml\nseeds: [0]\ngrid:\n  learner.lambda: [0.1]\n")
    assert main(["sweep", str(path)]) == 2
    assert f"error: {path}:4:3: grid.learner.lambda: unknown key 'lambda' in learner" in capsys.readouterr().err


def test_address_needs_the_ray_backend(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "x.yaml"), "--address", "auto"]) == 2
    assert "--address is for --backend ray" in capsys.readouterr().err


def test_missing_ray_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` raise ImportError
    with pytest.raises(RayMissingError, match=INSTALL_HINT.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        import_ray()
    (tmp_path / "tiny.yaml").write_text(BASE)
    path = tmp_path / "sweep.yaml"
    path.write_text("base: tiny.yaml\nseeds: [0]\n")
    assert main(["sweep", str(path), "--backend", "ray", "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert "pip install -e '.[ray]'" in capsys.readouterr().err


def test_sweep_prints_the_table_and_exits_1_when_a_trial_failed(tmp_path, capsys):
    (tmp_path / "tiny.yaml").write_text(BASE)
    path = tmp_path / "sweep.yaml"
    path.write_text("base: tiny.yaml\nseeds: [5]\ngrid:\n  reward.angle: [0.5, 2.0]\n")
    out = tmp_path / "out"
    (out / "trials").mkdir(parents=True)
    (out / "trials" / "angle=2.0_seed=5").write_text("a file where the trial folder should go")  # the trial fails
    code = main(["sweep", str(path), "--workers", "2", "--steps", "100", "--out", str(out), "--no-progress"])
    text = capsys.readouterr().out
    assert code == 1
    assert text.startswith(f"2 trials (2 combinations x 1 seeds) -> {out}")
    assert "angle=0.5    1/1" in text and "angle=2.0    0/1" in text
    assert "failed: angle=2.0_seed=5: NotADirectoryError" in text
    assert f"results: {out / 'results.csv'}" in text and f"plot:    {out / 'summary.png'}" in text
    assert (out / "trials" / "angle=0.5_seed=5" / "metrics.json").is_file()

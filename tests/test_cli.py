import subprocess
import sys

from formation.cli import main


def test_help_lists_commands(capsys):
    try:
        main(["--help"])
    except SystemExit as stop:
        assert stop.code == 0
    out = capsys.readouterr().out
    assert "usage: formation" in out and "demo" in out


def test_console_entry_point_runs():
    done = subprocess.run([sys.executable, "-m", "formation", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.startswith("formation ")


def test_world_baseline_command_prints_summary(capsys):
    assert main(["world", "--followers", "2", "--steps", "100"]) == 0
    out = capsys.readouterr().out
    assert "hand-written proportional" in out and "follower_2" in out


def test_run_rejects_missing_scenario_with_exit_2(capsys, tmp_path):
    assert main(["run", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "nope.yaml: no such file" in err and not (tmp_path / "o").exists()


def test_demo_replaces_its_previous_run_but_not_foreign_folders(tmp_path, capsys):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("followers: {count: 1}\nrun: {steps: 200, log_interval: 100, checkpoint_interval: 0, record_interval: 0}\n")
    out = tmp_path / "demo"
    for _ in range(2):
        assert main(["demo", "--scenario", str(scenario), "--out", str(out)]) == 0
    assert "replacing the previous demo run" in capsys.readouterr().out
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("keep me")
    assert main(["demo", "--scenario", str(scenario), "--out", str(foreign)]) == 2
    assert (foreign / "thesis.tex").read_text() == "keep me"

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

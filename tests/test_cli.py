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

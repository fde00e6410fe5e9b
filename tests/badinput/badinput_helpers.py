"""Shared helpers of the bad-input tests: call the real CLI, snapshot folders, build a tiny finished run."""

from __future__ import annotations

import shutil
from pathlib import Path

from formation.cli import main
from formation.run import Trainer
from formation.scenario import Scenario

TINY = Scenario().with_overrides({
    "name": "tiny", "followers.count": 2, "run.steps": 400, "run.log_interval": 100, "run.checkpoint_interval": 200,
    "run.window": 200, "run.stabilisation_window": 100, "run.record_interval": 0,
})


def cli(argv: list[str], capsys) -> tuple[int, str, str]:
    """Run `formation ARGV` in-process: (exit code, stdout, stderr)."""
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse errors
        code = stop.code
    out, err = capsys.readouterr()
    return code, out, err


def assert_bad_input(code: int, err: str, *fragments: str) -> None:
    """Exit code 2, an `error:` message (argparse's usage line allowed) naming every fragment, no traceback."""
    assert code == 2, err
    assert "Traceback" not in err
    assert "error:" in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


def snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    """(size, mtime_ns) of every file below `folder`: equal snapshots = nothing was written."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(folder.rglob("*")) if p.is_file()}


def finished_run(folder: Path) -> Path:
    """A tiny finished run (with its last checkpoint) in `folder`."""
    trainer = Trainer(TINY, folder, record=False)
    trainer.start()
    trainer.train(progress=False)
    return folder


def copy_run(source: Path, target: Path) -> Path:
    shutil.copytree(source, target)
    return target

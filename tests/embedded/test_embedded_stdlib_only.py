"""embedded/ is standard library only and Python >= 3.8: import it with numpy, pymunk and formation blocked."""

from __future__ import annotations

import ast
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "embedded"
MODULES = ["embedded"] + ["embedded." + m.name for m in pkgutil.iter_modules([str(PACKAGE)])]

BLOCKER = r"""
import sys
BLOCKED = {"numpy", "pymunk", "formation"}
class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError("blocked import: " + name)
        return None
sys.meta_path.insert(0, Blocker())
sys.path.insert(0, ROOT)
import importlib
for name in MODULES:
    importlib.import_module(name)
leaked = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
assert not leaked, leaked
print("imported", len(MODULES))
"""


def _run_blocked(modules: list[str]) -> subprocess.CompletedProcess:
    code = "ROOT = %r\nMODULES = %r\n" % (str(ROOT), modules) + BLOCKER
    # -I: no user site / PYTHONPATH; -S: no site-packages at all, so only the stdlib is importable.
    return subprocess.run([sys.executable, "-I", "-S", "-c", code], capture_output=True, text=True, timeout=60)


def test_every_module_is_listed() -> None:
    assert {"embedded.weights", "embedded.gq", "embedded.epuck", "embedded.__main__", "embedded.agent"} <= set(MODULES)


def test_every_embedded_module_imports_with_only_the_stdlib() -> None:
    result = _run_blocked(MODULES)
    assert result.returncode == 0, result.stderr
    assert "imported %d" % len(MODULES) in result.stdout


def test_the_blocker_really_blocks() -> None:
    result = _run_blocked(["formation.epuck_pty"])
    assert result.returncode != 0
    assert "blocked import: formation" in result.stderr


@pytest.mark.parametrize("path", sorted(PACKAGE.glob("*.py")), ids=lambda p: p.name)
def test_parses_with_python38_grammar(path: Path) -> None:
    ast.parse(path.read_text(encoding="utf-8"), filename=str(path), feature_version=(3, 8))


def _vermin() -> str:
    exe = Path(sys.executable).with_name("vermin")
    found = str(exe) if exe.exists() else shutil.which("vermin")
    if found is None:
        pytest.skip("vermin is not installed (test extra)")
    return found


def test_vermin_minimum_version_is_at_most_38() -> None:
    result = subprocess.run(
        [_vermin(), "-t=3.8-", "--no-tips", "--violations", str(PACKAGE)], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_vermin_catches_a_39_feature(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text('x = "abc".removeprefix("a")\n', encoding="utf-8")
    result = subprocess.run(
        [_vermin(), "-t=3.8-", "--no-tips", "--violations", str(bad)], capture_output=True, text=True, timeout=60
    )
    assert result.returncode != 0

"""Security: safe YAML only, no pickle, size limits, and the serial/pty code never evaluates what it reads."""

from __future__ import annotations

import ast
import builtins
import pickle
from pathlib import Path

import numpy as np
import pytest

from embedded.epuck import EpuckError, parse_reply
from formation import safeload
from formation.epuck_pty import EpuckPtyServer
from formation.yamlconfig import _StrictLoader

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted(p for package in ("formation", "embedded", "buzzwire") for p in (ROOT / package).rglob("*.py"))
FORBIDDEN_CALLS = {"eval", "exec", "compile", "__import__", "input"}
FORBIDDEN_MODULES = {"pickle", "cPickle", "dill", "marshal", "shelve", "cloudpickle", "joblib"}


def _dotted(node: ast.AST) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return f"{_dotted(node.value)}.{node.attr}"
    return ""


def _findings(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        where = f"{path.name}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [alias.name for alias in node.names] + ([node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            found += [f"{where}: imports {name}" for name in names if name.split(".")[0] in FORBIDDEN_MODULES]
        if not isinstance(node, ast.Call):
            continue
        name = _dotted(node.func)
        keywords = {k.arg: k.value for k in node.keywords}
        if name in FORBIDDEN_CALLS:
            found.append(f"{where}: calls {name}")
        if name.endswith(("np.load", "numpy.load")):
            flag = keywords.get("allow_pickle")
            if not (isinstance(flag, ast.Constant) and flag.value is False):
                found.append(f"{where}: {name} without allow_pickle=False")
        if name in ("yaml.load", "yaml.load_all", "yaml.unsafe_load", "yaml.full_load", "yaml.unsafe_load_all"):
            loader = keywords.get("Loader", node.args[1] if len(node.args) > 1 else None)
            if name.startswith("yaml.unsafe") or name == "yaml.full_load" or _dotted(loader) != "_StrictLoader":
                found.append(f"{where}: {name} with an unsafe loader")
    return found


def test_the_scanner_catches_what_it_looks_for(tmp_path):
    bad = tmp_path / "probe.py"
    bad.write_text("import pickle\nimport numpy as np\nimport yaml\nnp.load('x')\nnp.load('x', allow_pickle=True)\n"
                   "yaml.load(s, Loader=yaml.Loader)\neval('1')\nnp.load('x', allow_pickle=False)\nyaml.load(s, Loader=_StrictLoader)\n")
    assert [item.split(": ", 1)[1] for item in _findings(bad)] == [
        "imports pickle", "np.load without allow_pickle=False", "np.load without allow_pickle=False",
        "yaml.load with an unsafe loader", "calls eval"]


def test_no_pickle_eval_or_unsafe_loading_anywhere_in_the_packages():
    assert len(SOURCES) > 30
    found = [item for path in SOURCES for item in _findings(path)]
    assert found == []


def test_the_strict_yaml_loader_knows_only_plain_data_tags():
    tags = {tag for tag in _StrictLoader.yaml_constructors if tag is not None}
    assert all(tag.startswith("tag:yaml.org,2002:") for tag in tags)
    assert {tag.rsplit(":", 1)[1] for tag in tags} == {"null", "bool", "int", "float", "str", "seq", "map"}
    assert not _StrictLoader.yaml_multi_constructors


@pytest.fixture
def no_evaluation(monkeypatch):
    """Make every evaluating builtin and pickle loader explode while the test runs."""
    def refuse(*args, **kwargs):
        raise AssertionError("something tried to evaluate input")
    for name in ("eval", "exec", "compile"):
        monkeypatch.setattr(builtins, name, refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(pickle, "load", refuse)


HOSTILE = [
    b"__import__('os').system('touch /tmp/pwned')",
    b"D,__import__('os'),1",
    b"D,1e3,5",
    b"N,;rm -rf /",
    b"V;exec('1')",
    b"\x80\x04\x95pickle",
    b"D,0x10,1",
    b"E,1",
]


@pytest.mark.parametrize("line", HOSTILE)
def test_the_pty_server_answers_hostile_commands_with_an_error_and_touches_nothing(no_evaluation, line):
    class Robot:
        calls: list = []

        def __getattr__(self, name):
            def record(*args):
                self.calls.append((name, args))
                return [0] * 8
            return record

    robot = Robot()
    server = EpuckPtyServer(robot)
    try:
        reply = server.handle(line)
    finally:
        server.close()
    assert reply.startswith(b"z,") and reply.endswith(b"\r\n")
    assert robot.calls == []


@pytest.mark.parametrize("reply", [
    b"n,__import__('os').system('x'),2,3,4,5,6,7,8\r\n", b"n,1,2,3,4,5,6,7,1e9\r\n", b"d;exec('1')\r\n",
    b"n,1,2,3,4,5,6,7\r\n", b"\x80\x04\x95\r\n", b"e,0x1f,2\r\n",
])
def test_the_client_refuses_hostile_replies(no_evaluation, reply):
    letter = chr(reply[0]) if reply[0] < 128 else "n"
    with pytest.raises(EpuckError):
        parse_reply(reply, letter, (8, 10) if letter == "n" else (0, 2))


def test_npz_size_limit_and_zip_bomb(tmp_path):
    big = tmp_path / "big.npz"
    np.savez(big, x=np.zeros(1000))
    with pytest.raises(safeload.UnreadableFile, match="larger than the 100-byte limit"):
        safeload.read_npz(big, max_bytes=100)
    bomb = tmp_path / "bomb.npz"
    np.savez_compressed(bomb, x=np.zeros(1_000_000))  # ~8 MB expanded, a few kB on disk
    assert bomb.stat().st_size < 100_000
    with pytest.raises(safeload.UnreadableFile, match="expands to"):
        safeload.read_npz(bomb, max_bytes=1_000_000)
    assert safeload.read_npz(big)["x"].shape == (1000,)


def test_json_size_limit(tmp_path):
    path = tmp_path / "m.json"
    path.write_text('{"a": [' + ", ".join(["1"] * 100) + "]}")
    with pytest.raises(safeload.UnreadableFile, match="limit for JSON files"):
        safeload.read_json(path, max_bytes=50)
    assert safeload.read_json(path)["a"][0] == 1

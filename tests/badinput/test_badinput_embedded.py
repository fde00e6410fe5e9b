"""`python -m embedded --weights FILE` refuses damaged weights files with one message and exit code 2."""

from __future__ import annotations

import io
import json
import subprocess
import sys

import pytest

from embedded import weights
from embedded.__main__ import main
from embedded.document import default_document

NO_PORT = "/dev/nonexistent-epuck"


@pytest.fixture
def good(tmp_path):
    path = tmp_path / "w.json"
    weights.dump(default_document("embedded"), str(path))
    return path


def _edit(path, change, *, reseal):
    doc = json.loads(path.read_text())
    change(doc)
    if reseal:
        doc["checksum"] = weights.checksum(doc)
    path.write_text(json.dumps(doc))


CASES = {
    "missing": (lambda p: p.unlink(), ["cannot read"]),
    "truncated": (lambda p: p.write_bytes(p.read_bytes()[:200]), ["not JSON or truncated"]),
    "binary": (lambda p: p.write_bytes(b"\x00\xff\x13" * 50), ["not UTF-8"]),
    "checksum-mismatch": (lambda p: _edit(p, lambda d: d["theta"].__setitem__(0, 1.5), reseal=False), ["checksum mismatch"]),
    "wrong-version": (lambda p: _edit(p, lambda d: d.update(version=99), reseal=True), ["unsupported version 99"]),
    "unknown-profile": (lambda p: _edit(p, lambda d: d.update(profile="huge"), reseal=True), ["unknown profile 'huge'"]),
    "wrong-shape": (lambda p: _edit(p, lambda d: d.update(theta=d["theta"][:-1]), reseal=True), ["theta has 224 entries, expected 225"]),
    "nan-weight": (lambda p: p.write_text(p.read_text().replace('"theta": [\n  0.0', '"theta": [\n  NaN', 1)), ["non-finite number"]),
    "duplicate-key": (lambda p: p.write_text(p.read_text().replace('{\n "actions"', '{\n "version": 1,\n "actions"', 1)), ["duplicate key 'version'"]),
    "huge": (lambda p: p.write_bytes(b" " * (weights.MAX_FILE_BYTES + 1)), ["file too large"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_weights_file(good, case):
    damage, fragments = CASES[case]
    damage(good)
    out, err = io.StringIO(), io.StringIO()
    code = main(["--weights", str(good), "--port", NO_PORT], out=out, err=err)
    assert code == 2
    message = err.getvalue()
    assert message.startswith(f"error: {good}: ") and message.count("\n") == 1 and "Traceback" not in message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


def test_good_weights_reach_the_port_check(good):
    err = io.StringIO()
    assert main(["--weights", str(good), "--port", NO_PORT], out=io.StringIO(), err=err) == 2
    assert err.getvalue().startswith(f"error: cannot open {NO_PORT}")


def test_as_a_real_process(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    done = subprocess.run([sys.executable, "-m", "embedded", "--weights", str(path), "--port", NO_PORT], capture_output=True, text=True)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.startswith(f"error: {path}: not JSON or truncated")

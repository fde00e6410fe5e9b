"""Without numba (`FORMATION_JIT=0`) the kernels run as plain Python and give the same run bit
for bit: a short paper-scenario training in a subprocess hashes to what the compiled kernels give."""

import os
import subprocess
import sys

import pytest

from formation import jit

SCRIPT = """
import hashlib, sys, tempfile, pathlib
from formation import jit
from formation.bench import TrainerRunner, load_paper
runner = TrainerRunner(load_paper(), pathlib.Path(tempfile.mkdtemp()), record=False)
runner(300)
digest = hashlib.sha256()
for agent in runner.trainer.agents.values():
    digest.update(agent.learner.theta.tobytes())
    digest.update(agent.learner.traces().tobytes())
digest.update(runner.trainer.env.poses.tobytes())
digest.update(runner.trainer.env.readings.tobytes())
print(jit.ENABLED, digest.hexdigest())
"""


def _run(jit_flag: str) -> tuple[str, str]:
    env = {**os.environ, "FORMATION_JIT": jit_flag}
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, check=True, timeout=600)
    enabled, digest = out.stdout.split()
    return enabled, digest


@pytest.mark.skipif(not jit.ENABLED, reason="numba not installed: only the interpreted kernels exist")
def test_interpreted_kernels_give_the_compiled_run_bit_for_bit():
    interpreted, compiled = _run("0"), _run("1")
    assert interpreted[0] == "False" and compiled[0] == "True"
    assert interpreted[1] == compiled[1]


def test_uncached_names_kernels_without_a_cache_index_and_announce_says_so(tmp_path, capsys):
    source = tmp_path / "demo_kernels.py"
    source.write_text("def add(a, b):\n    return a + b\n")
    namespace: dict = {}
    exec(compile(source.read_text(), str(source), "exec"), namespace)
    add = namespace["add"]
    add.__module__ = "demo_kernels"
    saved, saved_enabled = list(jit._KERNELS), jit.ENABLED
    try:
        jit._KERNELS[:] = [add]
        jit.ENABLED = True
        assert jit.uncached() == ["demo_kernels.add"]
        jit.announce_compilation()
        assert "compiling the simulation kernels" in capsys.readouterr().out
        version = f"py{sys.version_info.major}{sys.version_info.minor}"
        (tmp_path / "__pycache__").mkdir()
        (tmp_path / "__pycache__" / f"demo_kernels.add-1.{version}.nbi").write_bytes(b"")
        assert jit.uncached() == []
        jit.announce_compilation()
        assert capsys.readouterr().out == ""
        jit.ENABLED = False
        jit._KERNELS[:] = [add]
        (tmp_path / "__pycache__" / f"demo_kernels.add-1.{version}.nbi").unlink()
        assert jit.uncached() == []  # interpreted: nothing to compile
    finally:
        jit._KERNELS[:] = saved
        jit.ENABLED = saved_enabled

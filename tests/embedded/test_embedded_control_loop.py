"""`python -m embedded` drives a fake kinematic robot behind the pty server for a few hundred steps."""

from __future__ import annotations

import io
import math
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Iterator

import pytest

from embedded import __main__ as cli
from embedded import weights
from embedded.calibration import default_calibration
from embedded.document import default_document
from embedded.estimator import DEFAULT_BEARINGS_RAD
from formation.epuck_pty import EpuckPtyServer

ROOT = Path(__file__).resolve().parents[2]
STEPS_PER_M = 1000 / 0.128
AXLE = 0.053
DT = 0.05
CAL = default_calibration()


class KinematicRobot:
    """A leader point ahead at surface gap `gap` and bearing `bearing`; it drives away at 0.05 m/s.

    Every D command advances the fake world by DT, so the result does not depend on wall time.
    """

    def __init__(self, gap: float = 0.03, bearing: float = 0.3, fail_after: int | None = None):
        self.gap, self.bearing = gap, bearing
        self.left = self.right = 0
        self.calls: list[object] = []
        self.reads = 0
        self.fail_after = fail_after
        self.max_abs_error = 0.0
        self.lost_reads = 0

    def proximity(self) -> list[int]:
        self.reads += 1
        if self.fail_after is not None and self.reads > self.fail_after:
            return [1, 2, 3]  # a broken reply: the client must reject it
        seen = [abs(math.remainder(b - self.bearing, 2 * math.pi)) < 0.35 for b in DEFAULT_BEARINGS_RAD]
        distances = [self.gap if s and self.gap < 0.15 else math.inf for s in seen]
        if all(d == math.inf for d in distances):
            self.lost_reads += 1
        return CAL.readings(distances)

    def set_speeds(self, left: int, right: int) -> None:
        self.calls.append((left, right))
        self.left, self.right = left, right
        v = (left + right) / 2 / STEPS_PER_M
        omega = (right - left) / STEPS_PER_M / AXLE
        self.gap += (0.05 - v * math.cos(self.bearing)) * DT
        self.gap = max(self.gap, 0.0)
        self.bearing -= omega * DT

    def speeds(self) -> tuple[int, int]:
        return self.left, self.right

    def floor(self) -> tuple[int, int, int]:
        return 0, 0, 0

    def stop(self) -> None:
        self.calls.append("S")
        self.left = self.right = 0


def hand_made_weights(path: Path) -> dict:
    """Embedded profile: drive forward when too far, wait when too near, turn towards the leader."""
    doc = default_document("embedded", optimal_distance_m=0.13)
    theta = [0.0] * 225
    for i_d in range(5):
        for i_a in range(5):
            if i_d < 2:
                best = 4  # (0, 0): wait, the leader drives away
            elif i_a > 2:
                best = 5  # (0, +667): leader to the left -> turn left
            elif i_a < 2:
                best = 7  # (+667, 0): turn right
            else:
                best = 8  # straight ahead
            theta[(i_d * 5 + i_a) * 9 + best] = 1.0
    doc["theta"] = theta
    return weights.dump(doc, str(path))


class Served:
    def __init__(self, robot: KinematicRobot):
        self.robot = robot
        self.server = EpuckPtyServer(robot)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.server.serve_forever, args=(self._stop.is_set, 0.01), daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.server.close()


@pytest.fixture
def served() -> Iterator[Served]:
    s = Served(KinematicRobot())
    yield s
    s.close()


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "embedded", *args], cwd=ROOT, capture_output=True, text=True, timeout=60
    )


def test_greedy_control_loop_keeps_the_leader_in_front(served: Served, tmp_path: Path) -> None:
    doc = hand_made_weights(tmp_path / "w.json")
    result = _run(["--weights", str(tmp_path / "w.json"), "--port", served.server.path, "--period", "0.001",
                   "--steps", "300", "--status-every", "0.05"])
    assert result.returncode == 0, result.stderr
    robot = served.robot
    moves = [c for c in robot.calls if c != "S"]
    assert len(moves) == 301  # 300 steps + the safe stop's D,0,0
    table = {tuple(p) for p in doc["actions"]["steps_per_s"]}
    assert all(m in table for m in moves[:-1])
    assert robot.calls[-2:] == [(0, 0), "S"]
    assert robot.lost_reads == 0
    # bang-bang around the central distance tile: the gap stays near 0.056 m (error 0)
    assert abs(robot.gap + 0.074 - 0.13) < 0.01
    assert abs(robot.bearing) < 0.35
    assert result.stdout.count("step ") >= 2 and "lost 0.0%" in result.stdout


def test_learning_run_saves_elsewhere_and_leaves_the_input_alone(served: Served, tmp_path: Path) -> None:
    hand_made_weights(tmp_path / "w.json")
    before = (tmp_path / "w.json").read_bytes()
    result = _run(["--weights", str(tmp_path / "w.json"), "--port", served.server.path, "--period", "0.001",
                   "--steps", "300", "--learn", "--epsilon", "0.2", "--seed", "4", "--save", str(tmp_path / "out.json")])
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "w.json").read_bytes() == before
    learned = weights.load(str(tmp_path / "out.json"))
    assert learned["provenance"]["robot_steps"] == 299
    assert learned["theta"] != weights.load(str(tmp_path / "w.json"))["theta"]
    assert "saved learned weights (299 updates)" in result.stdout


def test_robot_error_stops_the_motors_exit_1(tmp_path: Path) -> None:
    s = Served(KinematicRobot(fail_after=20))
    try:
        hand_made_weights(tmp_path / "w.json")
        out, err = io.StringIO(), io.StringIO()
        code = cli.main(["--weights", str(tmp_path / "w.json"), "--port", s.server.path, "--period", "0.001"], out, err)
        assert code == 1
        assert "error: robot:" in err.getvalue() and "has 3 values" in err.getvalue()
        assert s.robot.calls[-2:] == [(0, 0), "S"]
    finally:
        s.close()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--weights", "{missing}", "--port", "/dev/null"], "cannot read"),
        (["--weights", "{good}", "--port", "{tmp}/no-such-device"], "cannot open"),
        (["--weights", "{good}", "--port", "/dev/null"], "cannot open /dev/null"),
        (["--weights", "{good}", "--port", "/dev/null", "--period", "0"], "--period"),
        (["--weights", "{good}", "--port", "/dev/null", "--epsilon", "2"], "--epsilon"),
        (["--weights", "{bad}", "--port", "/dev/null"], "not JSON or truncated"),
        (["--weights", "{good}", "--port", "/dev/null", "--learn", "--save", "{tmp}/no/x.json"], "no such folder"),
    ],
)
def test_bad_input_exits_2_with_one_message(args: list[str], message: str, tmp_path: Path) -> None:
    hand_made_weights(tmp_path / "good.json")
    (tmp_path / "bad.json").write_text("{", encoding="utf-8")
    names = {"missing": tmp_path / "missing.json", "good": tmp_path / "good.json", "bad": tmp_path / "bad.json", "tmp": tmp_path}
    argv = [a.format(**names) for a in args]
    out, err = io.StringIO(), io.StringIO()
    assert cli.main(argv, out, err) == 2
    lines = err.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]


class FakeClock:
    """Replaces time.monotonic / time.sleep in embedded.__main__: time only moves when told."""

    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def monotonic(self) -> float:
        return self.now

    def sleep(self, dt: float) -> None:
        self.sleeps.append(dt)
        self.now += dt


class TimedClient:
    """Each exchange costs `cost_s` of fake time."""

    def __init__(self, clock: FakeClock, cost_s: float):
        self.clock, self.cost_s = clock, cost_s
        self.sent: list[tuple[int, int]] = []

    def proximity(self) -> list[int]:
        self.clock.now += self.cost_s
        return CAL.readings([0.05] + [math.inf] * 6 + [0.05])

    def set_speeds(self, left: int, right: int) -> tuple[int, int]:
        self.clock.now += self.cost_s
        self.sent.append((left, right))
        return left, right


@pytest.mark.parametrize("cost_s, overrun", [(0.002, False), (0.008, True)])
def test_loop_keeps_the_period_on_the_monotonic_clock(cost_s: float, overrun: bool, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    clock = FakeClock()
    monkeypatch.setattr(cli.time, "monotonic", clock.monotonic)
    monkeypatch.setattr(cli.time, "sleep", clock.sleep)
    from embedded.agent import Runtime

    runtime = Runtime(hand_made_weights(tmp_path / "w.json"))
    client = TimedClient(clock, cost_s)
    out = io.StringIO()
    start = clock.now
    assert cli.run(client, runtime, period_s=0.01, steps=50, status_every_s=0.1, out=out) == 50  # type: ignore[arg-type]
    assert len(client.sent) == 50
    if overrun:
        # 16 ms of work per 10 ms period: never sleeps, every step is an overrun, no catching up
        assert clock.sleeps == [] and "overruns 50" in out.getvalue()
        assert clock.now - start == pytest.approx(50 * 2 * cost_s)
    else:
        # 4 ms of work, then sleep to the next 10 ms deadline: 50 steps take 50 periods
        assert clock.sleeps == pytest.approx([0.01 - 2 * cost_s] * 50)
        assert clock.now - start == pytest.approx(50 * 0.01)
        assert "overruns 0" in out.getvalue()
    assert out.getvalue().count("step ") >= 3  # status lines every 0.1 s of (fake) time, plus the last


def test_end_episode_forgets_the_pending_transition(tmp_path: Path) -> None:
    from embedded.agent import Runtime

    runtime = Runtime(hand_made_weights(tmp_path / "w.json"), learn=True, epsilon=0.0)
    raw = CAL.readings([0.05] + [math.inf] * 6 + [0.05])
    runtime.step(raw)
    runtime.end_episode()
    runtime.step(raw)
    assert runtime.updates == 0 and runtime.learner.traces() == {}
    runtime.step(raw)
    assert runtime.updates == 1


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_stops_at_a_step_boundary_and_saves(signum: int, served: Served, tmp_path: Path) -> None:
    hand_made_weights(tmp_path / "w.json")
    proc = subprocess.Popen(
        [sys.executable, "-m", "embedded", "--weights", str(tmp_path / "w.json"), "--port", served.server.path,
         "--period", "0.002", "--learn", "--seed", "3"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    deadline = time.monotonic() + 30
    while len(served.robot.calls) < 50 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert served.robot.calls[-2:] == [(0, 0), "S"]
    steps = int(out.split("stopped: motors off after ")[1].split()[0])
    updates = int(out.split("saved learned weights (")[1].split()[0])
    # stopped between steps: every step read the sensors AND set the wheels, then the safe stop
    moves = [c for c in served.robot.calls if c != "S"]
    assert len(moves) == steps + 1 and served.robot.reads == steps
    assert 0 < updates < steps
    # saved back to --weights (no --save given)
    assert weights.load(str(tmp_path / "w.json"))["provenance"]["robot_steps"] == updates


@pytest.mark.parametrize("argv", [["--port", "x"], ["--weights", "w", "--port", "x", "--period", "fast"]])
def test_argument_errors_are_one_line_exit_2(argv: list[str]) -> None:
    result = _run(argv)
    assert result.returncode == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and lines[0].endswith("(see --help)")

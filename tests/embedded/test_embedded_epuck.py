"""e-puck client <-> simulated e-puck on a pty, end to end; reply validation; timeouts; safe stop."""

from __future__ import annotations

import io
import threading
from typing import Iterator

import pytest

from embedded.epuck import EpuckClient, EpuckError, clip_speed, parse_reply
from formation.epuck_pty import VERSION, EpuckPtyServer


class FakeRobot:
    def __init__(self, proximity: list[int] | None = None):
        self.prox = proximity if proximity is not None else [10, 20, 30, 40, 50, 60, 70, 4095]
        self.left = self.right = 0
        self.calls: list[object] = []

    def proximity(self) -> list[int]:
        return self.prox

    def set_speeds(self, left: int, right: int) -> None:
        self.left, self.right = left, right
        self.calls.append(("D", left, right))

    def speeds(self) -> tuple[int, int]:
        return self.left, self.right

    def floor(self) -> tuple[int, int, int]:
        return 900, 15, 901

    def stop(self) -> None:
        self.left = self.right = 0
        self.calls.append("S")


class Served:
    def __init__(self, robot: FakeRobot, serve: bool = True):
        self.robot = robot
        self.server = EpuckPtyServer(robot)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.server.serve_forever, args=(self._stop.is_set, 0.01), daemon=True)
        if serve:
            self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5)
        self.server.close()


@pytest.fixture
def served() -> Iterator[Served]:
    s = Served(FakeRobot())
    yield s
    s.close()


def test_every_command_end_to_end(served: Served) -> None:
    with EpuckClient.open(served.server.path, prefer_pyserial=False) as client:
        assert client.proximity() == [10, 20, 30, 40, 50, 60, 70, 4095]
        assert client.set_speeds(1500.4, -300.6) == (1000, -301)
        assert (served.robot.left, served.robot.right) == (1000, -301)
        assert client.speeds() == (1000, -301)
        assert client.floor() == (900, 15, 901)
        assert client.version() == VERSION
        client.stop()
        assert client.speeds() == (0, 0)
    assert served.robot.calls[-2:] == [("D", 0, 0), "S"]  # safe stop on exit
    assert served.server.commands_served == 9


def test_exit_by_exception_stops_the_motors(served: Served) -> None:
    with pytest.raises(RuntimeError):
        with EpuckClient.open(served.server.path, prefer_pyserial=False) as client:
            client.set_speeds(500, 500)
            raise RuntimeError("boom")
    assert (served.robot.left, served.robot.right) == (0, 0)
    assert served.robot.calls[-2:] == [("D", 0, 0), "S"]
    with pytest.raises(EpuckError, match="closed"):
        client.proximity()


def test_ten_value_firmware_reply() -> None:
    s = Served(FakeRobot(list(range(10))))
    try:
        with EpuckClient.open(s.server.path, prefer_pyserial=False) as client:
            assert client.proximity() == list(range(8))
    finally:
        s.close()


def test_malformed_reply_is_rejected_and_stops_the_robot() -> None:
    s = Served(FakeRobot([1, 2, 3, 4, 5, 6, 7]))  # 7 values: no firmware sends that
    try:
        with EpuckClient.open(s.server.path, prefer_pyserial=False) as client:
            client.set_speeds(200, 200)
            with pytest.raises(EpuckError, match="has 7 values"):
                client.proximity()
            assert s.robot.calls[-2:] == [("D", 0, 0), "S"]
            assert client.speeds() == (0, 0)  # the connection stays usable
    finally:
        s.close()


def test_timeout_when_nobody_answers() -> None:
    s = Served(FakeRobot(), serve=False)
    try:
        client = EpuckClient.open(s.server.path, timeout_s=0.1, prefer_pyserial=False)
        with pytest.raises(EpuckError, match=r"timeout: no reply to 'N' within 0.1 s"):
            client.proximity()
        assert client.safe_stop() is not None  # the stop could not be confirmed either
        client.close()
    finally:
        s.close()


class FakeTransport:
    def __init__(self, replies: list[bytes]):
        self.replies = list(replies)
        self.written: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.written.append(data)

    def readline(self, timeout_s: float) -> bytes | None:
        return self.replies.pop(0) if self.replies else None

    def discard_input(self) -> None:
        pass

    def close(self) -> None:
        pass


@pytest.mark.parametrize(
    "reply, message",
    [
        (b"x,1,2\r\n", "expected a reply starting with 'e'"),
        (b"e,1\r\n", "has 1 values"),
        (b"e,1,2.5\r\n", "non-integer value '2.5'"),
        (b"e,1,__import__('os')\r\n", "non-integer value"),
        (b"e,1, 2\r\n", "non-integer value ' 2'"),
        (b"e,\xff,2\r\n", "not ASCII"),
        (b"z,Command not found\r\n", "robot rejected 'E': Command not found"),
    ],
)
def test_reply_validation(reply: bytes, message: str) -> None:
    transport = FakeTransport([reply, b"d\r\n", b"s\r\n"])
    client = EpuckClient(transport)
    with pytest.raises(EpuckError, match=message.replace("(", r"\(").replace(")", r"\)")):
        client.speeds()
    assert transport.written == [b"E\r", b"D,0,0\r", b"S\r"]  # safe stop after the bad reply


def test_parse_and_clip_helpers() -> None:
    assert parse_reply(b"m,1,-2,+3\r\n", "m", (3,)) == [1, -2, 3]
    assert parse_reply(b"d\r\n", "d", (0,)) == []
    assert clip_speed(-1e6) == -1000 and clip_speed(999.6) == 1000 and clip_speed(-0.4) == 0


def test_server_answers_bad_lines_with_an_error_reply() -> None:
    server = EpuckPtyServer(FakeRobot())
    try:
        assert server.handle(b"X") == b"z,unknown command 'X'\r\n"
        assert server.handle(b"D,1") == b"z,D needs two integers\r\n"
        assert server.handle(b"D,1,abc") == b"z,D needs two integers\r\n"
        assert server.handle(b"N,__import__('os')") == b"z,N takes no arguments\r\n"
        assert server.handle(b"\xff") == b"z,not ASCII\r\n"
        assert server.handle(b"D,2000,-5") == b"d\r\n" and server.robot.speeds() == (1000, -5)
        out = io.StringIO()
        assert server.announce(out) == server.path and out.getvalue() == "pty: %s\n" % server.path
    finally:
        server.close()


def test_pyserial_transport_if_installed(served: Served) -> None:
    pytest.importorskip("serial")
    with EpuckClient.open(served.server.path, prefer_pyserial=True) as client:
        assert client.proximity()[0] == 10


def test_io_errors_become_epuck_errors() -> None:
    class Broken(FakeTransport):
        def write(self, data: bytes) -> None:
            self.written.append(data)
            raise OSError(5, "Input/output error")

    transport = Broken([])
    client = EpuckClient(transport)
    with pytest.raises(EpuckError, match="serial I/O error on 'N'"):
        client.proximity()
    assert transport.written == [b"N\r", b"D,0,0\r", b"S\r"]  # the safe stop still tried both


def test_serve_once_timeout_split_lines_and_overlong_input() -> None:
    import os
    import select

    robot = FakeRobot()
    server = EpuckPtyServer(robot)
    fd = os.open(server.path, os.O_RDWR | os.O_NOCTTY)
    try:
        assert server.serve_once(0.01) == 0  # nothing sent: times out
        os.write(fd, b"E\r\nV")  # one full line (the \n after \r is an empty line), one partial
        assert server.serve_once(1.0) == 1
        os.write(fd, b"\rS\n")
        assert server.serve_once(1.0) == 2
        os.write(fd, b"N" * 300)
        assert server.serve_once(1.0) == 1
        replies = b""
        while select.select([fd], [], [], 0.2)[0]:
            replies += os.read(fd, 4096)
        assert replies == b"e,0,0\r\nv," + VERSION.encode() + b"\r\ns\r\nz,line too long\r\n"
        assert server.commands_served == 4
    finally:
        os.close(fd)
        server.close()

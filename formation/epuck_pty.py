"""A simulated e-puck on a pseudo-terminal: serves the "advanced sercom" ASCII protocol (SPEC section 9).

`EpuckPtyServer(robot)` opens a pty pair in raw mode; a client (the unmodified embedded runtime)
opens `server.path` like a serial device. Commands are lines ending in `\\r` or `\\n`; replies end
in `\\r\\n`. Standard library only; nothing read is ever evaluated.

| command | reply            | robot call                       |
|---------|------------------|----------------------------------|
| `N`     | `n,p0,...,p7`    | `robot.proximity()` (8 ints)     |
| `D,l,r` | `d`              | `robot.set_speeds(l, r)` (clipped to +-1000) |
| `E`     | `e,l,r`          | `robot.speeds()`                 |
| `S`     | `s`              | `robot.stop()`                   |
| `M`     | `m,g0,g1,g2`     | `robot.floor()` (3 ints)         |
| `V`     | `v,<VERSION>`    | -                                |
| other   | `z,<reason>`     | - (the client rejects it)        |
"""

from __future__ import annotations

import os
import re
import select
import sys
import tty
from typing import Any, Callable, Optional, TextIO

VERSION = "formation simulated e-puck, advanced sercom subset N D E S M V"
"""Text of the `V` reply."""
MAX_LINE_BYTES = 256
"""Longer command lines are dropped with an error reply."""
MAX_SPEED = 1000
_INTEGER = re.compile(r"^[+-]?[0-9]{1,9}$")


class EpuckPtyServer:
    """Serve one robot object over a pty; `path` is the device a client opens."""

    def __init__(self, robot: Any):
        self.robot = robot
        self._master, self._slave = os.openpty()
        tty.setraw(self._master)
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        """Device path of the pty's slave side (what the client opens)."""
        self._buffer = b""
        self.commands_served = 0
        """Number of command lines answered (errors included)."""
        self.closed = False

    def announce(self, stream: Optional[TextIO] = None) -> str:
        """Print `pty: <path>` (flushed) and return the path."""
        out = stream if stream is not None else sys.stdout
        out.write("pty: %s\n" % self.path)
        out.flush()
        return self.path

    # -- protocol --------------------------------------------------------------------------------
    def handle(self, line: bytes) -> bytes:
        """The reply (with `\\r\\n`) to one command line (without its terminator)."""
        try:
            text = line.decode("ascii").strip()
        except UnicodeDecodeError:
            return b"z,not ASCII\r\n"
        fields = text.split(",")
        command, args = fields[0], fields[1:]
        try:
            reply = self._dispatch(command, args)
        except _BadCommand as error:
            reply = "z,%s" % error
        return (reply + "\r\n").encode("ascii", "replace")

    def _dispatch(self, command: str, args: list) -> str:
        robot = self.robot
        if command == "D":
            if len(args) != 2 or not all(_INTEGER.match(a) for a in args):
                raise _BadCommand("D needs two integers")
            left, right = (max(-MAX_SPEED, min(MAX_SPEED, int(a))) for a in args)
            robot.set_speeds(left, right)
            return "d"
        if args:
            raise _BadCommand("%s takes no arguments" % command[:8])
        if command == "N":
            return "n," + ",".join("%d" % int(v) for v in robot.proximity())
        if command == "E":
            left, right = robot.speeds()
            return "e,%d,%d" % (int(left), int(right))
        if command == "S":
            robot.stop()
            return "s"
        if command == "M":
            return "m," + ",".join("%d" % int(v) for v in robot.floor())
        if command == "V":
            return "v," + VERSION
        raise _BadCommand("unknown command %r" % command[:8])

    # -- serving ---------------------------------------------------------------------------------
    def serve_once(self, timeout_s: Optional[float] = None) -> int:
        """Wait up to `timeout_s` for input, answer every complete line; returns lines answered."""
        if self.closed:
            return 0
        ready, _, _ = select.select([self._master], [], [], timeout_s)
        if not ready:
            return 0
        try:
            chunk = os.read(self._master, 4096)
        except (BlockingIOError, InterruptedError):
            return 0
        except OSError:  # EIO: no client has the slave open right now
            return 0
        self._buffer += chunk
        served = 0
        while True:
            cut = min((i for i in (self._buffer.find(b"\r"), self._buffer.find(b"\n")) if i >= 0), default=-1)
            if cut < 0:
                break
            line, self._buffer = self._buffer[:cut], self._buffer[cut + 1 :]
            if not line.strip():
                continue
            reply = self.handle(line)
            served += 1
            self.commands_served += 1  # counted before the reply leaves, so a client never sees it lag
            self._write(reply)
        if len(self._buffer) > MAX_LINE_BYTES:
            self._buffer = b""
            served += 1
            self.commands_served += 1
            self._write(b"z,line too long\r\n")
        return served

    def serve_forever(self, should_stop: Optional[Callable[[], bool]] = None, poll_s: float = 0.1) -> None:
        """`serve_once` until `close()` is called or `should_stop()` returns True."""
        while not self.closed and not (should_stop is not None and should_stop()):
            self.serve_once(poll_s)

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._master, view)
            except BlockingIOError:
                select.select([], [self._master], [], 0.1)
                continue
            view = view[n:]

    def close(self) -> None:
        """Close both pty ends (idempotent)."""
        if not self.closed:
            self.closed = True
            os.close(self._master)
            os.close(self._slave)

    def __enter__(self) -> "EpuckPtyServer":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class _BadCommand(Exception):
    """A command line the server answers with `z,<reason>`."""

"""Line-oriented serial transports: pyserial when installed, else `os` + `termios` + `select`.

Both offer `write(data)`, `readline(timeout_s) -> bytes | None` (a line ending in `\\n`, or
None on timeout), `discard_input()` and `close()`. The termios transport puts the device in raw
mode (no echo, no CR/LF translation) at the requested baud rate; it also works on a pty.
"""

from __future__ import annotations

import os
import select
import time
from typing import Optional

MAX_LINE_BYTES = 4096
"""A reply longer than this without a newline is an error (a runaway or wrong device)."""

BAUD_RATES = (9600, 19200, 38400, 57600, 115200, 230400)
"""Baud rates the termios transport knows."""


class SerialTimeout(Exception):
    """No complete line arrived in time."""


class LineTooLong(Exception):
    """More than MAX_LINE_BYTES without a newline."""


class _LineReader:
    """`readline` on top of a subclass's `_read_chunk(timeout_s) -> bytes | None` (None: nothing came)."""

    _buffer = b""

    def _read_chunk(self, timeout_s: float) -> Optional[bytes]:
        raise NotImplementedError

    def readline(self, timeout_s: float) -> Optional[bytes]:
        """Next line including its `\\n`, or None when none completes within `timeout_s`."""
        deadline = time.monotonic() + timeout_s
        while b"\n" not in self._buffer:
            if len(self._buffer) > MAX_LINE_BYTES:
                self._buffer = b""
                raise LineTooLong("reply longer than %d bytes without a newline" % MAX_LINE_BYTES)
            left = deadline - time.monotonic()
            if left <= 0.0:
                return None
            chunk = self._read_chunk(left)
            if chunk is None:
                return None
            self._buffer += chunk
        line, _, self._buffer = self._buffer.partition(b"\n")
        return line + b"\n"


class TermiosSerial(_LineReader):
    """A serial device opened with `os.open`, set raw with `termios`, read with `select`."""

    def __init__(self, device: str, baud: int = 115200):
        import termios
        import tty

        if baud not in BAUD_RATES:
            raise ValueError("unsupported baud rate %r (known: %s)" % (baud, ", ".join(map(str, BAUD_RATES))))
        self._fd = os.open(device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            tty.setraw(self._fd)
            attrs = termios.tcgetattr(self._fd)
            speed = getattr(termios, "B%d" % baud)
            attrs[4] = attrs[5] = speed
            attrs[2] |= termios.CLOCAL | termios.CREAD
            termios.tcsetattr(self._fd, termios.TCSANOW, attrs)
        except termios.error as error:
            os.close(self._fd)
            raise OSError("%s is not a serial device (%s)" % (device, error.args[-1])) from None
        except Exception:
            os.close(self._fd)
            raise
        self._buffer = b""

    def write(self, data: bytes) -> None:
        """Write all of `data` (waits for the device to accept it)."""
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._fd, view)
            except BlockingIOError:
                select.select([], [self._fd], [], 1.0)
                continue
            view = view[n:]

    def _read_chunk(self, timeout_s: float) -> Optional[bytes]:
        ready, _, _ = select.select([self._fd], [], [], timeout_s)
        if not ready:
            return None
        try:
            return os.read(self._fd, 1024) or None
        except BlockingIOError:
            return b""
        except OSError:  # EIO: the other side of a pty went away
            return None

    def discard_input(self) -> None:
        """Drop anything received but not read yet (a late reply to a timed-out command)."""
        self._buffer = b""
        while True:
            ready, _, _ = select.select([self._fd], [], [], 0.0)
            if not ready:
                return
            try:
                if not os.read(self._fd, 4096):
                    return
            except OSError:
                return

    def close(self) -> None:
        """Close the device (idempotent)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class PySerial(_LineReader):
    """The same interface on a `serial.Serial` (pyserial)."""

    def __init__(self, device: str, baud: int = 115200):
        import serial  # optional dependency: the `serial` extra

        self._port = serial.Serial(device, baud, timeout=0.0)
        self._buffer = b""

    def write(self, data: bytes) -> None:
        self._port.write(data)
        self._port.flush()

    def _read_chunk(self, timeout_s: float) -> Optional[bytes]:
        self._port.timeout = timeout_s
        return self._port.read(max(1, self._port.in_waiting)) or None

    def discard_input(self) -> None:
        self._buffer = b""
        self._port.reset_input_buffer()

    def close(self) -> None:
        self._port.close()


def open_serial(device: str, baud: int = 115200, *, prefer_pyserial: bool = True):
    """Open `device`: pyserial if installed (and preferred), else the termios transport."""
    if prefer_pyserial:
        try:
            import serial  # noqa: F401
        except ImportError:
            pass
        else:
            return PySerial(device, baud)
    return TermiosSerial(device, baud)

"""e-puck client for the ASCII "advanced sercom" protocol (SPEC section 9).

A command is one line ending in `\\r`; the reply starts with the command's letter in lower case
and ends in `\\r\\n`:

| command   | reply              | method                  |
|-----------|--------------------|-------------------------|
| `N`       | `n,p0,...,p7`      | `proximity()` (8 or 10 values accepted, 8 returned) |
| `D,l,r`   | `d`                | `set_speeds(l, r)` (steps/s, clipped to +-1000) |
| `E`       | `e,l,r`            | `speeds()`              |
| `S`       | `s`                | `stop()`                |
| `M`       | `m,g0,g1,g2`       | `floor()`               |
| `V`       | `v,<version text>` | `version()`             |

Replies are validated (letter, field count, plain decimal integers) and never evaluated; any
problem raises `EpuckError`. Any error in a command, and leaving the `with` block, first tries a
safe stop (`D,0,0` then `S`).
"""

from __future__ import annotations

import re
from typing import Any, List, Optional, Tuple

from embedded.serial_port import LineTooLong, open_serial

MAX_SPEED_STEPS_PER_S = 1000
"""Wheel speed commands are clipped to +- this."""
_INTEGER = re.compile(r"^[+-]?[0-9]{1,9}$")


class EpuckError(Exception):
    """The robot did not answer, or answered something this client does not accept."""


def clip_speed(value: float) -> int:
    """Round to an integer and clip to +-MAX_SPEED_STEPS_PER_S."""
    v = int(round(value))
    return max(-MAX_SPEED_STEPS_PER_S, min(MAX_SPEED_STEPS_PER_S, v))


def parse_reply(line: bytes, letter: str, counts: Tuple[int, ...]) -> List[int]:
    """Integers of a reply `letter,v1,...` whose value count is in `counts` (EpuckError otherwise)."""
    try:
        text = line.decode("ascii")
    except UnicodeDecodeError:
        raise EpuckError("reply to %r is not ASCII: %r" % (letter.upper(), line[:80])) from None
    text = text.rstrip("\r\n")
    fields = text.split(",")
    if fields[0] != letter:
        if fields[0] == "z":
            raise EpuckError("robot rejected %r: %s" % (letter.upper(), text[2:80]))
        raise EpuckError("expected a reply starting with %r to %r, got %r" % (letter, letter.upper(), text[:80]))
    values = fields[1:]
    if len(values) not in counts:
        raise EpuckError(
            "reply to %r has %d values, expected %s: %r"
            % (letter.upper(), len(values), " or ".join(map(str, counts)), text[:80])
        )
    for v in values:
        if not _INTEGER.match(v):
            raise EpuckError("reply to %r has a non-integer value %r" % (letter.upper(), v[:20]))
    return [int(v) for v in values]


class EpuckClient:
    """Talks to one e-puck over a line transport (see `embedded.serial_port`)."""

    def __init__(self, transport: Any, *, timeout_s: float = 0.5):
        self._transport = transport
        self.timeout_s = timeout_s
        self._closed = False
        self._stopping = False

    @classmethod
    def open(cls, device: str, *, baud: int = 115200, timeout_s: float = 0.5, prefer_pyserial: bool = True) -> "EpuckClient":
        """Open a serial device (OSError if it cannot be opened)."""
        return cls(open_serial(device, baud, prefer_pyserial=prefer_pyserial), timeout_s=timeout_s)

    # -- protocol --------------------------------------------------------------------------------
    def _request(self, command: str) -> bytes:
        """Send one command line and return its reply line (EpuckError on timeout / I/O error)."""
        if self._closed:
            raise EpuckError("the connection is closed")
        try:
            self._transport.discard_input()
            self._transport.write((command + "\r").encode("ascii"))
            line = self._transport.readline(self.timeout_s)
        except LineTooLong as error:
            raise EpuckError("reply to %r: %s" % (command, error)) from None
        except OSError as error:
            raise EpuckError("serial I/O error on %r: %s" % (command, error)) from None
        if line is None:
            raise EpuckError("timeout: no reply to %r within %g s" % (command, self.timeout_s))
        return line

    def _exchange(self, command: str, letter: str, counts: Tuple[int, ...]) -> List[int]:
        try:
            return parse_reply(self._request(command), letter, counts)
        except Exception:
            self._safe_stop()
            raise

    def _text_exchange(self, command: str, letter: str) -> str:
        try:
            line = self._request(command)
            try:
                text = line.decode("ascii").rstrip("\r\n")
            except UnicodeDecodeError:
                raise EpuckError("reply to %r is not ASCII" % command) from None
            if not text.startswith(letter + ","):
                raise EpuckError("expected a reply starting with %r to %r, got %r" % (letter, command, text[:80]))
            return text[2:]
        except Exception:
            self._safe_stop()
            raise

    def proximity(self) -> List[int]:
        """The 8 IR readings ps0..ps7 (`N`; firmwares sending 10 values: the first 8)."""
        return self._exchange("N", "n", (8, 10))[:8]

    def set_speeds(self, left: float, right: float) -> Tuple[int, int]:
        """Set wheel speeds (steps/s, rounded and clipped to +-1000); returns what was sent."""
        l, r = clip_speed(left), clip_speed(right)
        self._exchange("D,%d,%d" % (l, r), "d", (0,))
        return l, r

    def speeds(self) -> Tuple[int, int]:
        """Current wheel speeds (`E`)."""
        l, r = self._exchange("E", "e", (2,))
        return l, r

    def stop(self) -> None:
        """Stop the motors (`S`)."""
        self._exchange("S", "s", (0,))

    def floor(self) -> Tuple[int, int, int]:
        """The 3 floor (ground) sensors (`M`)."""
        g0, g1, g2 = self._exchange("M", "m", (3,))
        return g0, g1, g2

    def version(self) -> str:
        """Firmware version text (`V`)."""
        return self._text_exchange("V", "v")

    # -- safety ----------------------------------------------------------------------------------
    def _safe_stop(self) -> Optional[str]:
        """Best effort `D,0,0` then `S`; returns a problem description or None. Never raises."""
        if self._stopping or self._closed:
            return None
        self._stopping = True
        problem = None
        try:
            for command, letter in (("D,0,0", "d"), ("S", "s")):
                try:
                    self._transport.discard_input()
                    self._transport.write((command + "\r").encode("ascii"))
                    line = self._transport.readline(self.timeout_s)
                    if line is None:
                        problem = "no reply to %r" % command
                    else:
                        parse_reply(line, letter, (0,))
                except Exception as error:  # the stop must try both commands whatever happens
                    problem = "%s: %s" % (command, error)
        finally:
            self._stopping = False
        return problem

    def safe_stop(self) -> Optional[str]:
        """Send `D,0,0` and `S`, tolerating failures; returns None or what went wrong."""
        return self._safe_stop()

    def close(self) -> None:
        """Safe stop, then close the transport (idempotent)."""
        if self._closed:
            return
        try:
            self._safe_stop()
        finally:
            self._closed = True
            self._transport.close()

    def __enter__(self) -> "EpuckClient":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

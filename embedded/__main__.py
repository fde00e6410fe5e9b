"""`python -m embedded --weights FILE --port DEVICE [--learn] [--period 0.05] [--epsilon E] [--steps N]`

Reads the 8 IR readings, computes the state, sets the wheel speeds, optionally keeps learning,
holds the control period on the monotonic clock, prints a status line every few seconds, stops
the motors on Ctrl-C, SIGTERM (at the next step boundary, never mid-update; a second signal
stops at once) or any error, and (with --learn) saves the weights atomically on
exit to --save or back to --weights. Exit codes: 0 done, 1 robot/serial failure, 2 bad input.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import sys
import time
from typing import Any, Callable, List, Optional, TextIO

from embedded.agent import Runtime
from embedded.epuck import EpuckClient, EpuckError
from embedded.weights import WeightsError, load


class _StopRequest:
    """Set by SIGINT / SIGTERM; the loop stops at the next step boundary (never mid-update).

    A second signal while stopping raises KeyboardInterrupt at once (the escape hatch).
    """

    def __init__(self) -> None:
        self.requested = False

    def __call__(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt()
        self.requested = True


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, "error: %s (see --help)\n" % message)


def build_parser() -> argparse.ArgumentParser:
    """The command-line arguments."""
    p = _Parser(prog="python -m embedded", description="Run exported GQ(lambda) weights on an e-puck.")
    p.add_argument("--weights", required=True, help="weights file (docs/weights-format.md)")
    p.add_argument("--port", required=True, help="serial device of the e-puck (or a simulator pty)")
    p.add_argument("--learn", action="store_true", help="keep learning with GQ(lambda) on the robot")
    p.add_argument("--period", type=float, default=None, help="control period in s (default: the file's)")
    p.add_argument("--epsilon", type=float, default=None, help="exploration rate (default: file's when learning, else 0)")
    p.add_argument("--steps", type=int, default=0, help="stop after N control steps (0: run until Ctrl-C)")
    p.add_argument("--save", default=None, help="where to save learned weights (default: back to --weights)")
    p.add_argument("--baud", type=int, default=115200, help="serial baud rate")
    p.add_argument("--timeout", type=float, default=0.5, help="reply timeout in s")
    p.add_argument("--status-every", type=float, default=5.0, help="seconds between status lines")
    p.add_argument("--seed", type=int, default=None, help="seed of the exploration RNG")
    return p


def _bad(message: str, err: TextIO) -> int:
    err.write("error: %s\n" % message)
    return 2


def _status(runtime: Runtime, started: float, overruns: int) -> str:
    de, ae, lost, state, action = runtime.last
    elapsed = max(time.monotonic() - started, 1e-9)
    mean_r = runtime.reward_sum / runtime.updates if runtime.updates else 0.0
    where = "lost" if lost else "state %d action %d  d_err %+.3f m  a_err %+.2f rad" % (state, action, de, ae)
    return "step %d  %.1f Hz  lost %.1f%%  updates %d  mean reward %.3f  overruns %d  %s" % (
        runtime.steps,
        runtime.steps / elapsed,
        100.0 * runtime.lost_steps / max(runtime.steps, 1),
        runtime.updates,
        mean_r,
        overruns,
        where,
    )


def run(
    client: EpuckClient,
    runtime: Runtime,
    *,
    period_s: float,
    steps: int,
    status_every_s: float,
    out: TextIO,
    should_stop: Optional[Callable[[], bool]] = None,
) -> int:
    """The control loop; returns the number of steps taken. Raises on robot errors."""
    started = time.monotonic()
    next_status = started + status_every_s
    deadline = started
    overruns = 0
    done = 0
    while (steps <= 0 or done < steps) and not (should_stop is not None and should_stop()):
        left, right = runtime.step(client.proximity())
        client.set_speeds(left, right)
        done += 1
        now = time.monotonic()
        if now >= next_status:
            out.write(_status(runtime, started, overruns) + "\n")
            out.flush()
            next_status = now + status_every_s
        deadline += period_s
        if deadline > now:
            time.sleep(deadline - now)
        else:
            overruns += 1
            deadline = now
    out.write(_status(runtime, started, overruns) + "\n")
    out.flush()
    return done


def main(argv: Optional[List[str]] = None, out: TextIO = sys.stdout, err: TextIO = sys.stderr) -> int:
    """Entry point; see the module docstring."""
    args = build_parser().parse_args(argv)
    if args.period is not None and not 0.0 < args.period <= 60.0:
        return _bad("--period must be in (0, 60] s, got %r" % args.period, err)
    if args.epsilon is not None and not 0.0 <= args.epsilon <= 1.0:
        return _bad("--epsilon must be in [0, 1], got %r" % args.epsilon, err)
    if args.steps < 0:
        return _bad("--steps must be >= 0", err)
    if args.timeout <= 0.0:
        return _bad("--timeout must be > 0", err)
    save_to = args.save or args.weights
    if args.learn and not os.path.isdir(os.path.dirname(os.path.abspath(save_to))):
        return _bad("cannot save learned weights to %s: no such folder" % save_to, err)
    try:
        doc = load(args.weights)
    except WeightsError as error:
        return _bad(str(error), err)
    runtime = Runtime(doc, learn=args.learn, epsilon=args.epsilon, rng=random.Random(args.seed))
    period = args.period if args.period is not None else doc["control_period_s"]
    try:
        client = EpuckClient.open(args.port, baud=args.baud, timeout_s=args.timeout)
    except (OSError, ValueError) as error:
        return _bad("cannot open %s: %s" % (args.port, getattr(error, "strerror", None) or error), err)

    stop = _StopRequest()
    previous = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[signum] = signal.signal(signum, stop)
        except ValueError:  # not the main thread: Ctrl-C raises KeyboardInterrupt as usual
            pass
    code = 0
    try:
        with client:
            run(client, runtime, period_s=period, steps=args.steps, status_every_s=args.status_every, out=out,
                should_stop=lambda: stop.requested)
        if stop.requested:
            out.write("stopped: motors off after %d steps\n" % runtime.steps)
    except KeyboardInterrupt:
        out.write("stopped: motors off after %d steps\n" % runtime.steps)
    except EpuckError as error:
        err.write("error: robot: %s (motors stopped)\n" % error)
        code = 1
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if args.learn:
            try:
                runtime.save(save_to)
                out.write("saved learned weights (%d updates) to %s\n" % (runtime.updates, save_to))
            except (OSError, WeightsError) as error:
                err.write("error: could not save weights to %s: %s\n" % (save_to, error))
                code = code or 1
    return code


if __name__ == "__main__":
    sys.exit(main())

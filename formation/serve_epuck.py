"""`formation serve-epuck SCENARIO --follower K`: a simulated follower as an e-puck on a pty.

The simulation (`FormationEnv`) runs the scenario; follower K is driven over a pseudo-terminal
speaking the e-puck's advanced sercom subset (`formation.epuck_pty.EpuckPtyServer`), so the
unmodified embedded runtime (`python -m embedded --port <pty>`) controls it.

* First output line: `pty: <device path>`.
* `N` reports follower K's IR readings as *intensities* through the default calibration table
  (`embedded.calibration.default_calibration().readings(distances)`, `inf` -> 0).
* `D,l,r` sets its wheel speeds (steps/s) and **advances the simulation by one control period**
  (one env step, 0.05 s simulated): the robot's clock is the client's command stream, so a
  client that reads `N` then sends `D` each period sees exactly what a real robot would, at any
  wall-clock speed. `S` sets the speeds to 0 without advancing; `E` returns the last speeds;
  `M` returns three floor readings of 0 (not simulated for followers).
* The leader drives as in the scenario; the other followers use a proportional controller on
  their ground-truth errors (`proportional_command`).
* After `--steps N` served steps, `D` no longer advances the simulation, and the server stops once the client has been quiet for `--linger` s, after
  `--idle-timeout` s without any command, or on Ctrl-C / SIGTERM; then prints follower K's share
  of served steps whose sensed state is in the 3x3 block around the optimal cell, and the steps
  served: `3x3 share: 0.9731` / `steps served: 2000`.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from typing import Any, TextIO

import numpy as np

from embedded.calibration import default_calibration
from formation.physics import epuck

GAIN_DISTANCE_PER_S = 3.0
"""Proportional controller: forward speed per metre of distance error (1/s)."""
GAIN_ANGLE_PER_S = 2.0
"""Proportional controller: turn rate per radian of angular error (1/s)."""
BASE_SPEED_M_S = 0.06
"""Proportional controller: forward speed at zero distance error (m/s)."""


def proportional_command(distance_error: np.ndarray, angular_error: np.ndarray) -> np.ndarray:
    """(F, 2) normalised (left, right) commands that steer towards the robot in front.

    v = BASE + k_d * distance_error, omega = k_a * angular_error; wheels v -+ omega * axle / 2,
    as fractions of the maximum wheel speed, clipped to [-1, 1].
    """
    v = BASE_SPEED_M_S + GAIN_DISTANCE_PER_S * np.asarray(distance_error)
    omega = GAIN_ANGLE_PER_S * np.asarray(angular_error)
    half_turn = omega * epuck.AXLE_M / 2.0
    wheels = np.column_stack([v - half_turn, v + half_turn]) / epuck.MAX_WHEEL_SPEED_M_S
    return np.clip(wheels, -1.0, 1.0)


class SimulatedEpuck:
    """The robot object `EpuckPtyServer` serves: follower K of a running FormationEnv."""

    def __init__(self, env: Any, follower: int, max_steps: int = 0):
        from formation.metrics import block_mask

        self.env = env
        self.index = follower - 1
        self.agent_id = f"follower_{follower}"
        self.calibration = default_calibration()
        self.speeds_steps = (0, 0)
        self.steps_served = 0
        """D commands served = simulation steps advanced."""
        self.max_steps = max_steps
        """After this many steps (0 = no limit) `D` only records the speeds."""
        profile = env.scenario.profile()
        self._coder = profile.state_coder()
        self._block = block_mask(profile.n_distance, profile.n_angle).ravel()
        self.in_block = 0
        """Served steps whose sensed state was in the 3x3 block around the optimal cell."""

    def proximity(self) -> list[int]:
        """8 IR intensities of follower K (robot K of the env) via the calibration table."""
        return self.calibration.readings(self.env.readings[self.index + 1].tolist())

    def set_speeds(self, left: int, right: int) -> None:
        """Set follower K's wheel speeds (steps/s) and advance the simulation one control period."""
        self.speeds_steps = (int(left), int(right))
        if 0 < self.max_steps <= self.steps_served:
            return
        env = self.env
        commands = proportional_command(env.true_errors[:, 0], env.true_errors[:, 1])
        commands[self.index] = np.array(self.speeds_steps) / epuck.STEPS_PER_M / epuck.MAX_WHEEL_SPEED_M_S
        env.step({agent: commands[i] for i, agent in enumerate(env.possible_agents)})
        state = self._coder.indices(env.state[self.index : self.index + 1])[0]
        self.in_block += bool(self._block[state])
        self.steps_served += 1

    def speeds(self) -> tuple[int, int]:
        """Last commanded speeds (steps/s)."""
        return self.speeds_steps

    def stop(self) -> None:
        """Speeds to zero (the simulation does not advance)."""
        self.speeds_steps = (0, 0)

    def floor(self) -> tuple[int, int, int]:
        """Floor sensors are not simulated for followers."""
        return (0, 0, 0)

    @property
    def share_3x3(self) -> float:
        """Share of served steps in the 3x3 block (0 if none)."""
        return self.in_block / self.steps_served if self.steps_served else 0.0


def serve(scenario_path: str, follower: int, *, steps: int, linger_s: float, idle_timeout_s: float,
          seed: int | None, out: TextIO) -> SimulatedEpuck:
    """Run the server until a stop condition (module docstring); returns the robot."""
    from formation.env import FormationEnv
    from formation.epuck_pty import EpuckPtyServer
    from formation.scenario import load_scenario

    scenario = load_scenario(scenario_path)
    if not 1 <= follower <= scenario.followers.count:
        raise ValueError(f"follower {follower} does not exist: the scenario has followers 1..{scenario.followers.count}")
    env = FormationEnv(scenario)
    env.reset(seed=scenario.run.seed if seed is None else seed)
    robot = SimulatedEpuck(env, follower, max_steps=steps)
    stop = {"flag": False}

    def request_stop(signum: int, frame: Any) -> None:
        stop["flag"] = True

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with EpuckPtyServer(robot) as server:
            server.announce(out)
            last = time.monotonic()
            while not stop["flag"]:
                quiet = robot.steps_served >= steps > 0
                served = server.serve_once(min(0.05, linger_s) if quiet else 0.05)
                now = time.monotonic()
                if served:
                    last = now
                elif quiet and now - last >= linger_s:
                    break
                elif now - last >= idle_timeout_s:
                    break
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    return robot


def _cmd_serve(args: argparse.Namespace) -> int:
    from formation.cli import UserError
    from formation.yamlconfig import ConfigError

    try:
        robot = serve(args.scenario, args.follower, steps=args.steps, linger_s=args.linger,
                      idle_timeout_s=args.idle_timeout, seed=args.seed, out=sys.stdout)
    except (ConfigError, ValueError, OSError) as error:
        raise UserError(str(error)) from None
    print(f"3x3 share: {robot.share_3x3:.4f}")
    print(f"steps served: {robot.steps_served}")
    return 0


def _positive_seconds(text: str) -> float:
    value = float(text)
    if not value > 0.0 or math.isinf(value):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text!r}")
    return value


def add_parser(subparsers: Any) -> None:
    """Register `formation serve-epuck`."""
    cmd = subparsers.add_parser("serve-epuck", help="expose a simulated follower as an e-puck on a pty")
    cmd.add_argument("scenario", help="scenario YAML file")
    cmd.add_argument("--follower", type=int, default=1, help="follower K served on the pty (default 1)")
    cmd.add_argument("--steps", type=int, default=0, help="stop after N served steps (0 = no limit)")
    cmd.add_argument("--seed", type=int, help="override run.seed for the env reset")
    cmd.add_argument("--linger", type=_positive_seconds, default=0.5,
                     help="after --steps, keep answering until the client is quiet this long (s)")
    cmd.add_argument("--idle-timeout", type=_positive_seconds, default=30.0,
                     help="stop after this long without any command (s)")
    cmd.set_defaults(func=_cmd_serve)

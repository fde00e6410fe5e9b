"""Run metrics: state-visit histograms, 3x3 shares, stabilisation, band time, smoothness.

The training loop writes one row per env step into preallocated chunk buffers (a few array
stores, no allocation); every `chunk` steps the chunk is folded into histograms and a curve
sample. Windowed values are exact over whole chunks (the window is rounded to chunks).

`metrics.json` keys (pinned ones marked *):
  steps*, steps_per_second*, wall_time_s, window_steps, stabilisation_window_steps,
  followers.<id>.window.share_optimal_cell*, .window.share_3x3*, .all.share_3x3*,
  followers.<id>.stabilisation_step* (null if never), followers.<id>.reach_step (first sample at
  which the trailing-`window` 3x3 share reaches 95 %; null if never), and per follower for `window` and `all`:
  visits (n_d x n_a counts), share_optimal_cell, share_3x3, most_visited_cell [i_d, i_a],
  most_visited_share, time_in_band, mean_reward, mean_abs_distance_error_m,
  mean_abs_angular_error_rad; per follower overall: losses, collisions, smoothness,
  smoothness_ratio_to_leader, ground_truth.{all,window} (the same shares computed on the
  true state tiles).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from formation.jit import kernel

STABLE_SHARE = 0.95
"""3x3 share the stabilisation step requires to hold from then on."""


def block_mask(n_distance: int, n_angle: int, radius: int = 1) -> np.ndarray:
    """Boolean (n_d, n_a) mask of the (2r+1)^2 block around the central (optimal) cell."""
    mask = np.zeros((n_distance, n_angle), dtype=bool)
    centre_d, centre_a = n_distance // 2, n_angle // 2
    mask[max(centre_d - radius, 0) : centre_d + radius + 1, max(centre_a - radius, 0) : centre_a + radius + 1] = True
    return mask


def histogram_shares(visits: np.ndarray) -> dict:
    """Shares of a (n_d, n_a) visit histogram: optimal cell, 3x3 block, most visited cell."""
    total = float(visits.sum())
    n_d, n_a = visits.shape
    if total == 0:
        return {"share_optimal_cell": 0.0, "share_3x3": 0.0, "most_visited_cell": None, "most_visited_share": 0.0}
    top = np.unravel_index(int(np.argmax(visits)), visits.shape)
    return {
        "share_optimal_cell": float(visits[n_d // 2, n_a // 2]) / total,
        "share_3x3": float(visits[block_mask(n_d, n_a)].sum()) / total,
        "most_visited_cell": [int(top[0]), int(top[1])],
        "most_visited_share": float(visits[top]) / total,
    }


def stabilisation_step(sample_steps: np.ndarray, shares: np.ndarray, threshold: float = STABLE_SHARE) -> int | None:
    """First sample step from which every later windowed share stays >= threshold (None if never)."""
    below = np.flatnonzero(np.asarray(shares) < threshold)
    if len(shares) == 0:
        return None
    if len(below) == 0:
        return int(sample_steps[0])
    if below[-1] == len(shares) - 1:
        return None
    return int(sample_steps[below[-1] + 1])


def first_reach_step(sample_steps: np.ndarray, shares: np.ndarray, threshold: float = STABLE_SHARE) -> int | None:
    """First sample step at which the windowed share reaches threshold (None if never)."""
    above = np.flatnonzero(np.asarray(shares) >= threshold)
    return int(sample_steps[above[0]]) if len(above) else None


@dataclass
class _Totals:
    visits: np.ndarray
    true_visits: np.ndarray
    in_band: np.ndarray
    reward: np.ndarray
    abs_distance: np.ndarray
    abs_angle: np.ndarray
    steps: int = 0

    @classmethod
    def zeros(cls, n_followers: int, n_distance: int, n_angle: int) -> _Totals:
        f = n_followers
        return cls(
            np.zeros((f, n_distance * n_angle), np.int64), np.zeros((f, n_distance * n_angle), np.int64),
            np.zeros(f), np.zeros(f), np.zeros(f), np.zeros(f),
        )

    def add(self, other: _Totals, sign: int = 1) -> None:
        for name in ("visits", "true_visits", "in_band", "reward", "abs_distance", "abs_angle"):
            getattr(self, name).__iadd__(sign * getattr(other, name))
        self.steps += sign * other.steps


class MetricsTracker:
    """Accumulates per-step follower data; `summary()` gives the metrics.json content."""

    def __init__(
        self,
        agent_ids: list[str],
        n_distance: int,
        n_angle: int,
        *,
        chunk: int,
        window: int,
        stabilisation_window: int,
    ) -> None:
        self.agent_ids = list(agent_ids)
        self.n_distance, self.n_angle = n_distance, n_angle
        self.n_states = n_distance * n_angle
        f = len(agent_ids)
        self.chunk = chunk
        self.window_chunks = max(1, round(window / chunk))
        self.stable_chunks = max(1, round(stabilisation_window / chunk))
        # per-step buffers, one row per step of the current chunk
        self.state = np.zeros((chunk, f), np.int64)
        self.true_state = np.zeros((chunk, f), np.int64)
        self.in_band = np.zeros((chunk, f), bool)
        self.reward = np.zeros((chunk, f))
        self.abs_distance = np.zeros((chunk, f))
        self.abs_angle = np.zeros((chunk, f))
        self.row = 0
        self.steps = 0
        self.losses = np.zeros(f, np.int64)
        self.collisions = np.zeros(f, np.int64)
        self.heading_jerk = np.zeros(f + 1)
        self._last_turn: np.ndarray | None = None
        self._last_heading: np.ndarray | None = None
        self.all = _Totals.zeros(f, n_distance, n_angle)
        self.window = _Totals.zeros(f, n_distance, n_angle)
        self.stable = _Totals.zeros(f, n_distance, n_angle)
        self._window_chunks: deque[_Totals] = deque()
        self._stable_chunks: deque[_Totals] = deque()
        self._mask = block_mask(n_distance, n_angle).ravel()
        self.samples: dict[str, list] = {"steps": []}
        for agent in self.agent_ids:
            for key in ("reward", "abs_distance_error", "abs_angular_error", "share_3x3", "stable_share_3x3"):
                self.samples[f"{agent}/{key}"] = []

    def record(self, state, true_state, in_band, reward, abs_distance, abs_angle, lost, collided, headings) -> None:
        """One env step: arrays over followers (headings over all robots, leader first)."""
        row = self.row
        self.state[row] = state
        self.true_state[row] = true_state
        self.in_band[row] = in_band
        self.reward[row] = reward
        self.abs_distance[row] = abs_distance
        self.abs_angle[row] = abs_angle
        self.losses += lost
        self.collisions += collided
        if self._last_heading is None:
            self._last_heading = np.array(headings, dtype=float)
        else:
            first_turn = self._last_turn is None
            if first_turn:
                self._last_turn = np.empty_like(self._last_heading)
            _heading_step(headings, self._last_heading, self._last_turn, self.heading_jerk, first_turn)
        self.advance()

    def record_buffers(self) -> tuple[np.ndarray, ...] | None:
        """The arrays `record_row` writes (chunk rows, counters, heading memory), or None while
        `record` still has to set up the heading memory (the first two steps)."""
        if self._last_turn is None:
            return None
        return (self.state, self.true_state, self.in_band, self.reward, self.abs_distance, self.abs_angle,
                self.losses, self.collisions, self._last_heading, self._last_turn, self.heading_jerk)

    def advance(self) -> None:
        """Close a row that `record_row` wrote (what `record` does after writing it)."""
        self.row += 1
        self.steps += 1
        if self.row == self.chunk:
            self.flush()

    def _chunk_totals(self, rows: int) -> _Totals:
        f = len(self.agent_ids)
        totals = _Totals.zeros(f, self.n_distance, self.n_angle)
        offsets = np.arange(f) * self.n_states
        totals.visits += np.bincount((self.state[:rows] + offsets).ravel(), minlength=f * self.n_states).reshape(f, -1)
        totals.true_visits += np.bincount((self.true_state[:rows] + offsets).ravel(), minlength=f * self.n_states).reshape(f, -1)
        totals.in_band += self.in_band[:rows].sum(axis=0)
        totals.reward += self.reward[:rows].sum(axis=0)
        totals.abs_distance += self.abs_distance[:rows].sum(axis=0)
        totals.abs_angle += self.abs_angle[:rows].sum(axis=0)
        totals.steps = rows
        return totals

    @staticmethod
    def _slide(queue: deque, running: _Totals, chunk: _Totals, keep: int) -> None:
        queue.append(chunk)
        running.add(chunk)
        while len(queue) > keep:
            running.add(queue.popleft(), sign=-1)

    def flush(self) -> None:
        """Fold the current chunk into the totals and take a curve sample."""
        if self.row == 0:
            return
        chunk = self._chunk_totals(self.row)
        self.all.add(chunk)
        self._slide(self._window_chunks, self.window, chunk, self.window_chunks)
        self._slide(self._stable_chunks, self.stable, chunk, self.stable_chunks)
        self.row = 0
        self.samples["steps"].append(self.steps)
        for i, agent in enumerate(self.agent_ids):
            self.samples[f"{agent}/reward"].append(chunk.reward[i] / chunk.steps)
            self.samples[f"{agent}/abs_distance_error"].append(chunk.abs_distance[i] / chunk.steps)
            self.samples[f"{agent}/abs_angular_error"].append(chunk.abs_angle[i] / chunk.steps)
            self.samples[f"{agent}/share_3x3"].append(self._share(self.window.visits[i]))
            self.samples[f"{agent}/stable_share_3x3"].append(self._share(self.stable.visits[i]))

    def _share(self, visits: np.ndarray) -> float:
        total = visits.sum()
        return float(visits[self._mask].sum() / total) if total else 0.0

    def live_share_3x3(self) -> dict[str, float]:
        """Windowed 3x3 share per follower as of the last flush (for the progress bar)."""
        return {agent: self._share(self.window.visits[i]) for i, agent in enumerate(self.agent_ids)}

    def _section(self, totals: _Totals, i: int) -> dict:
        visits = totals.visits[i].reshape(self.n_distance, self.n_angle)
        steps = max(totals.steps, 1)
        return {
            "steps": int(totals.steps),
            "visits": visits.tolist(),
            **histogram_shares(visits),
            "time_in_band": float(totals.in_band[i]) / steps,
            "mean_reward": float(totals.reward[i]) / steps,
            "mean_abs_distance_error_m": float(totals.abs_distance[i]) / steps,
            "mean_abs_angular_error_rad": float(totals.abs_angle[i]) / steps,
        }

    # -- checkpoints: JSON-able scalars + plain arrays (no pickle); only between chunks -------------
    _TOTAL_FIELDS = ("visits", "true_visits", "in_band", "reward", "abs_distance", "abs_angle")

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        if self.row:
            raise RuntimeError("metrics can only be checkpointed at a chunk boundary")
        arrays: dict[str, np.ndarray] = {"losses": self.losses, "collisions": self.collisions, "heading_jerk": self.heading_jerk}
        if self._last_heading is not None:
            arrays["last_heading"] = self._last_heading
        if self._last_turn is not None:
            arrays["last_turn"] = self._last_turn
        for label, totals in (("all", self.all), ("window", self.window), ("stable", self.stable)):
            for name in self._TOTAL_FIELDS:
                arrays[f"{label}.{name}"] = getattr(totals, name)
        for label, queue in (("window_q", self._window_chunks), ("stable_q", self._stable_chunks)):
            for name in self._TOTAL_FIELDS:
                arrays[f"{label}.{name}"] = np.array([getattr(c, name) for c in queue])
            arrays[f"{label}.steps"] = np.array([c.steps for c in queue], np.int64)
        for key, values in self.samples.items():
            arrays[f"samples.{key}"] = np.asarray(values, dtype=np.int64 if key == "steps" else np.float64)
        scalars = {"steps": self.steps, "totals_steps": [self.all.steps, self.window.steps, self.stable.steps]}
        return scalars, arrays

    def set_state(self, scalars: dict, arrays: dict[str, np.ndarray]) -> None:
        self.row = 0
        self.steps = int(scalars["steps"])
        self.losses, self.collisions = arrays["losses"].copy(), arrays["collisions"].copy()
        self.heading_jerk = arrays["heading_jerk"].copy()
        self._last_heading = arrays["last_heading"].copy() if "last_heading" in arrays else None
        self._last_turn = arrays["last_turn"].copy() if "last_turn" in arrays else None
        for label, totals, steps in zip(("all", "window", "stable"), (self.all, self.window, self.stable), scalars["totals_steps"]):
            for name in self._TOTAL_FIELDS:
                setattr(totals, name, arrays[f"{label}.{name}"].copy())
            totals.steps = int(steps)
        for label, queue in (("window_q", self._window_chunks), ("stable_q", self._stable_chunks)):
            queue.clear()
            for k, steps in enumerate(arrays[f"{label}.steps"]):
                chunk = _Totals(*(arrays[f"{label}.{name}"][k].copy() for name in self._TOTAL_FIELDS), steps=int(steps))
                queue.append(chunk)
        for key in self.samples:
            self.samples[key] = arrays[f"samples.{key}"].tolist()

    def summary(self, *, wall_time_s: float) -> dict:
        self.flush()
        steps_arr = np.asarray(self.samples["steps"])
        turns = max(self.steps - 2, 1)
        smooth = self.heading_jerk / turns
        followers = {}
        for i, agent in enumerate(self.agent_ids):
            true_visits = self.all.true_visits[i].reshape(self.n_distance, self.n_angle)
            true_window = self.window.true_visits[i].reshape(self.n_distance, self.n_angle)
            followers[agent] = {
                "window": self._section(self.window, i),
                "all": self._section(self.all, i),
                "stabilisation_step": stabilisation_step(steps_arr, np.asarray(self.samples[f"{agent}/stable_share_3x3"])),
                "reach_step": first_reach_step(steps_arr, np.asarray(self.samples[f"{agent}/share_3x3"])),
                "losses": int(self.losses[i]),
                "collisions": int(self.collisions[i]),
                "smoothness": float(smooth[i + 1]),
                "smoothness_ratio_to_leader": float(smooth[i + 1] / smooth[0]) if smooth[0] > 0 else None,
                "ground_truth": {
                    "all": {"visits": true_visits.tolist(), **histogram_shares(true_visits)},
                    "window": {"visits": true_window.tolist(), **histogram_shares(true_window)},
                },
            }
        return {
            "steps": int(self.steps),
            "wall_time_s": float(wall_time_s),
            "steps_per_second": float(self.steps / wall_time_s) if wall_time_s > 0 else None,
            "window_steps": int(self.window.steps),
            "stabilisation_window_steps": int(self.stable_chunks * self.chunk),
            "leader_smoothness": float(smooth[0]),
            "followers": followers,
        }


@kernel
def _heading_step(headings, last_heading, last_turn, heading_jerk, first_turn):
    """Per robot: turn = heading change wrapped to (-pi, pi]; heading_jerk += |turn - last turn|
    (not on the first turn); then last_turn, last_heading = turn, heading (in place)."""
    for i in range(headings.shape[0]):
        change = headings[i] - last_heading[i]
        turn = math.atan2(math.sin(change), math.cos(change))
        if not first_turn:
            heading_jerk[i] += abs(turn - last_turn[i])
        last_turn[i] = turn
        last_heading[i] = headings[i]


@kernel
def record_row(row, state, true_state, in_band, reward, truth, declared_lost, collided, poses,
               state_buf, true_buf, band_buf, reward_buf, distance_buf, angle_buf, losses, collisions,
               last_heading, last_turn, heading_jerk):
    """`MetricsTracker.record` of one step after its first two (the heading memory exists), from the
    env's arrays: |truth| columns are the absolute errors, poses[:, 2] the headings."""
    for f in range(state.shape[0]):
        state_buf[row, f] = state[f]
        true_buf[row, f] = true_state[f]
        band_buf[row, f] = in_band[f]
        reward_buf[row, f] = reward[f]
        distance_buf[row, f] = abs(truth[f, 0])
        angle_buf[row, f] = abs(truth[f, 1])
        losses[f] += declared_lost[f]
        collisions[f] += collided[f]
    _heading_step(poses[:, 2], last_heading, last_turn, heading_jerk, False)

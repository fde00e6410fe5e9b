"""Greedy evaluation of a buzz-wire agent on fixed wires, and wire-file loading.

`run_episode` plays one greedy episode (ties to the lowest action) and returns its
:class:`EpisodeResult`; `evaluate` plays a list of wires and `summarise` turns results into the
JSON-able summary printed by ``buzzwire eval --json``. An optional ``on_step`` callback sees
the env after every step (the recording uses it); it only reads state.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from buzzwire.agent import StepMemory, TiledGQAgent
from buzzwire.env import BuzzWireEnv


@dataclass(frozen=True)
class EpisodeResult:
    """Outcome of one episode."""

    length: int
    """Steps taken (finish or step limit)."""
    episode_return: float
    """Sum of the rewards."""
    finished: bool
    """Reached the finish (terminated)."""
    hits: int
    """Steps whose attempted move hit the wire or a wall."""


def run_episode(
    env: BuzzWireEnv,
    agent: TiledGQAgent,
    wire: np.ndarray,
    *,
    max_steps: int = 400,
    on_step: Callable[[BuzzWireEnv, int], None] | None = None,
    pose: tuple[float, float, float] | None = None,
) -> EpisodeResult:
    """One greedy episode of ``agent`` on ``wire`` (``env`` must use the feature observation),
    from the wire's start or, if given, from ``pose`` = (x, y, theta)."""
    obs, info = env.reset(options={"wire": wire} if pose is None else {"wire": wire, "pose": pose})
    total, hits, finished, steps = 0.0, 0, False, 0
    if on_step is not None:
        on_step(env, 0)
    memory = StepMemory(info["loop_pose"])  # the agent's own last hits (hit memory, shield)
    while steps < max_steps and not finished:
        action = agent.greedy_action(agent.rows(obs, memory.hit_action), memory.pose_hits)
        obs, reward, finished, _, info = env.step(action)
        memory.update(action, info["hit"], info["loop_pose"])
        steps += 1
        total += reward
        hits += bool(info["hit"])
        if on_step is not None:
            on_step(env, steps)
    return EpisodeResult(steps, total, finished, hits)


def evaluate(
    env: BuzzWireEnv,
    agent: TiledGQAgent,
    wires: Sequence[np.ndarray],
    *,
    max_steps: int = 400,
    on_step: Callable[[int, BuzzWireEnv, int], None] | None = None,
    poses: Sequence[tuple[float, float, float] | None] | None = None,
) -> list[EpisodeResult]:
    """Greedy episodes on each wire, from its start or from ``poses[i]`` (None: the start);
    ``on_step(episode, env, step)`` if given."""
    if poses is not None and len(poses) != len(wires):
        raise ValueError(f"{len(poses)} start poses for {len(wires)} wires")
    results = []
    for episode, wire in enumerate(wires):
        callback = None if on_step is None else (lambda e, s, _ep=episode: on_step(_ep, e, s))
        pose = None if poses is None else poses[episode]
        results.append(run_episode(env, agent, wire, max_steps=max_steps, on_step=callback, pose=pose))
    return results


def summarise(results: Sequence[EpisodeResult]) -> dict[str, Any]:
    """episodes, finished, finished_without_hits, finish_rate, hits, episodes_with_hits,
    mean/min/max return, mean/min/max length."""
    if not results:
        raise ValueError("no episodes to summarise")
    returns = [r.episode_return for r in results]
    lengths = [r.length for r in results]
    finished = sum(r.finished for r in results)
    return {
        "episodes": len(results),
        "finished": finished,
        "finished_without_hits": sum(r.finished and r.hits == 0 for r in results),
        "finish_rate": finished / len(results),
        "hits": sum(r.hits for r in results),
        "episodes_with_hits": sum(r.hits > 0 for r in results),
        "mean_return": float(np.mean(returns)),
        "min_return": float(np.min(returns)),
        "max_return": float(np.max(returns)),
        "mean_length": float(np.mean(lengths)),
        "min_length": int(np.min(lengths)),
        "max_length": int(np.max(lengths)),
    }


def load_wire_file(path: str | Path) -> np.ndarray:
    """An (n, 2) wire from a .npy file (no pickle): n >= 2, finite, starting at the origin, no repeats.

    Raises ValueError with a message naming the file and the problem.
    """
    path = Path(path)
    try:
        points = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: not a readable .npy array ({error})") from None
    if not isinstance(points, np.ndarray):
        raise ValueError(f"{path}: expected one .npy array, got an .npz archive")
    if points.dtype.kind not in "iuf":
        raise ValueError(f"{path}: wire points must be numbers, got dtype {points.dtype}")
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 2:
        raise ValueError(f"{path}: wire must be an (n, 2) array with n >= 2, got shape {points.shape}")
    points = points.astype(np.float64)
    if not np.all(np.isfinite(points)):
        raise ValueError(f"{path}: wire points must be finite (found NaN or inf)")
    if np.hypot(*points[0]) > 1e-9 * max(1.0, float(np.abs(points).max())):
        raise ValueError(f"{path}: the wire must start at the origin (0, 0), its first point is {points[0].tolist()}")
    if np.any(np.all(np.diff(points, axis=0) == 0.0, axis=1)):
        raise ValueError(f"{path}: consecutive wire points must differ")
    return points

"""rerun recording of greedy validation episodes: the only buzzwire module that imports rerun.

`record_validation(path, env, agent, wires)` replays a few greedy episodes and writes a `.rrd`
file. Each episode is its own entity subtree ``episode_<k>`` and the time line ``step`` is the
episode step. Logged every ``every`` steps (and the last), so a recording stays small:

| path | archetype | what |
|---|---|---|
| `world` (static) | Transform3D | y-flip: rerun's 2-D view is y-down, the wire is shown y-up |
| `world/episode_<k>/wire`, `.../walls` (static) | LineStrips2D, Points2D | the wire and the end walls |
| `world/episode_<k>/loop` | LineStrips2D | loop outline A-B-D-C-A (red on a hit) |
| `world/episode_<k>/roi_point` | Points2D | I4, the point that defines phi |
| `features/episode_<k>/<block>` | Scalars | value of each one-hot block (size = "none") |
| `reward/episode_<k>` | Scalars | reward of the step |
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from buzzwire.agent import StepMemory, TiledGQAgent
from buzzwire.env import BuzzWireEnv
from buzzwire.tiling import BLOCK_NAMES, block_values

LOOP_RGB = (30, 90, 220)
"""Loop outline colour."""
HIT_RGB = (220, 30, 30)
"""Loop outline colour on a hit."""
WIRE_RGB = (60, 60, 60)
"""Wire colour."""
WALL_RGB = (150, 150, 150)
"""Wall colour."""


def loop_outline(corners: np.ndarray) -> np.ndarray:
    """Closed outline A-B-D-C-A of the (4, 2) corners A, B, C, D."""
    return corners[[0, 1, 3, 2, 0]]


def roi_world(env: BuzzWireEnv) -> tuple[float, float]:
    """I4 (stored in the loop frame u, w) in world coordinates."""
    x, y, theta = env.pose
    u, w = env.features.roi_point
    c, s = np.cos(theta), np.sin(theta)
    return (float(x + c * u - s * w), float(y + s * u + c * w))


def record_validation(
    path: str | Path,
    env: BuzzWireEnv,
    agent: TiledGQAgent,
    wires: Sequence[np.ndarray],
    *,
    max_steps: int = 400,
    every: int = 2,
) -> None:
    """Replay greedy episodes on ``wires`` and write them to the rerun file ``path``."""
    rr = importlib.import_module("rerun")
    rec = rr.RecordingStream("buzzwire", recording_id=f"buzzwire-{Path(path).resolve().parent.name}-{Path(path).stem}")
    rec.set_sinks(rr.FileSink(str(path)))
    rec.log("world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
    sizes = env.config.feature_sizes
    for k, wire in enumerate(wires):
        world = f"world/episode_{k}"
        obs, info = env.reset(options={"wire": wire})
        rec.log(f"{world}/wire", rr.LineStrips2D([env.wire], radii=env.config.thickness, colors=[WIRE_RGB]), static=True)
        rec.log(f"{world}/walls", rr.Points2D(env.walls, radii=env.config.thickness, colors=[WALL_RGB]), static=True)
        finished, hit, reward = False, False, 0.0
        memory = StepMemory(info["loop_pose"])  # the agent's own last hits (hit memory, shield)
        for step in range(max_steps + 1):
            last = finished or step == max_steps
            if step % every == 0 or last:
                rec.set_time("step", sequence=step)
                colour = HIT_RGB if hit else LOOP_RGB
                rec.log(f"{world}/loop", rr.LineStrips2D([loop_outline(env.corners())], radii=0.2, colors=[colour]))
                rec.log(f"{world}/roi_point", rr.Points2D([roi_world(env)], radii=0.5, colors=[[200, 0, 200]]))
                values = block_values(np.flatnonzero(obs).tolist(), sizes)
                for name, value in zip(BLOCK_NAMES, values):
                    rec.log(f"features/episode_{k}/{name}", rr.Scalars(float(value)))
                rec.log(f"reward/episode_{k}", rr.Scalars(reward))
            if last:
                break
            action = agent.greedy_action(agent.rows(obs, memory.hit_action), memory.pose_hits)
            obs, reward, finished, _, info = env.step(action)
            hit = bool(info["hit"])
            memory.update(action, hit, info["loop_pose"])
    rec.flush()
    rec.disconnect()

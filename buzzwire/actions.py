"""The 27 discrete moves of the loop (thesis Table C.4) and the pose transition (eq. 4.2).

Pure functions, no state. A pose is ``(x, y, theta)``; theta is CCW from +x, wrapped to (-pi, pi].
"""

from __future__ import annotations

import math

import numpy as np

N_ACTIONS = 27
"""Number of discrete actions: 3 longitudinal x 3 lateral x 3 rotational choices."""

FRAMES = ("local", "global")
"""'local': translations along the loop's own axes (u, w); 'global': along x, y."""


def action_signs(index: int) -> tuple[int, int, int]:
    """Signs (s_u, s_w, s_theta) in {-1, 0, +1} of action ``index``.

    Table C.4 ordering: ``index = 9 * i_w + 3 * i_u + i_theta`` with i = 0 for -, 1 for 0, 2 for +.
    """
    if not 0 <= index < N_ACTIONS:
        raise ValueError(f"action index must be in [0, {N_ACTIONS}), got {index}")
    i_w, rest = divmod(index, 9)
    i_u, i_theta = divmod(rest, 3)
    return i_u - 1, i_w - 1, i_theta - 1


def action_table(x_step: float, y_step: float, theta_step: float) -> np.ndarray:
    """(27, 3) array of moves (du, dw, dtheta), row = action index.

    A combined translation (both du and dw non-zero) is scaled by 1/sqrt(2), so each
    translating action moves the same distance when ``x_step == y_step`` (thesis App. E).
    """
    table = np.empty((N_ACTIONS, 3))
    for index in range(N_ACTIONS):
        s_u, s_w, s_theta = action_signs(index)
        scale = 1.0 / math.sqrt(2.0) if s_u != 0 and s_w != 0 else 1.0
        table[index] = (s_u * scale * x_step, s_w * scale * y_step, s_theta * theta_step)
    return table


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def transition(
    pose: tuple[float, float, float], move: tuple[float, float, float], frame: str
) -> tuple[float, float, float]:
    """Pose after applying ``move = (du, dw, dtheta)``.

    ``frame='local'`` (eq. 4.2): x += cos(theta) du - sin(theta) dw, y += sin(theta) du + cos(theta) dw,
    using the heading *before* the move; ``frame='global'``: x += du, y += dw. Both: theta += dtheta.
    """
    x, y, theta = pose
    du, dw, dtheta = move
    if frame == "local":
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        x, y = x + cos_t * du - sin_t * dw, y + sin_t * du + cos_t * dw
    elif frame == "global":
        x, y = x + du, y + dw
    else:
        raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
    return x, y, wrap_angle(theta + dtheta)

"""buzzwire: the thesis' 2D buzz-wire game as Gymnasium envs (``buzzwire/BuzzWire-v0`` ... ``v3``).

Importing the package registers the four ids of thesis Table C.2, each with a 400-step TimeLimit:

| id | frame | observation |
|---|---|---|
| buzzwire/BuzzWire-v0 | global | camera image + end-effector pose |
| buzzwire/BuzzWire-v1 | global | one-hot features |
| buzzwire/BuzzWire-v2 | local  | camera image + end-effector pose |
| buzzwire/BuzzWire-v3 | local  | one-hot features |

The env module itself is imported lazily by ``gymnasium.make``; see docs/buzzwire.md.
"""

from __future__ import annotations

import gymnasium

MAX_EPISODE_STEPS = 400
"""Episode step limit of the registered ids (thesis Sec. 4.4)."""

VARIANTS = {
    "buzzwire/BuzzWire-v0": {"frame": "global", "observation": "image"},
    "buzzwire/BuzzWire-v1": {"frame": "global", "observation": "features"},
    "buzzwire/BuzzWire-v2": {"frame": "local", "observation": "image"},
    "buzzwire/BuzzWire-v3": {"frame": "local", "observation": "features"},
}
"""Registered id -> the constructor keywords that distinguish it (Table C.2)."""

for _env_id, _kwargs in VARIANTS.items():
    if _env_id not in gymnasium.registry:
        gymnasium.register(
            id=_env_id,
            entry_point="buzzwire.env:BuzzWireEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs=dict(_kwargs),
        )

"""The `GQAgent` npz file: versioned, no pickle (`numpy.load(..., allow_pickle=False)`).

Keys (format version 1):

| key | content |
|---|---|
| `format` | the string `formation.learners.GQAgent` |
| `format_version` | integer, currently 1 |
| `profile.<field>` | every `Profile` field (name, tile counts, ranges, v_max) |
| `config.<field>` | every `AgentConfig` field (α, η, γ, λ, ε, target ε, trace threshold) |
| `state_distance_edges`, `state_angle_edges`, `action_wheel_edges` | tiling edges (checked on load) |
| `theta`, `w` | weights, float64, length n_features |

Traces are episode state and are not saved.
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike
from typing import Any

import numpy as np
from numpy.typing import NDArray

FORMAT = "formation.learners.GQAgent"
FORMAT_VERSION = 1
EDGE_KEYS = ("state_distance_edges", "state_angle_edges", "action_wheel_edges")


@dataclass(frozen=True)
class AgentFile:
    """The decoded content of an agent file."""

    profile: dict[str, Any]
    """Keyword arguments of `Profile`."""
    config: dict[str, Any]
    """Keyword arguments of `AgentConfig`."""
    edges: dict[str, NDArray[np.float64]]
    """Stored tiling edges by key."""
    theta: NDArray[np.float64]
    """Main weights."""
    w: NDArray[np.float64]
    """Secondary weights."""


def write_agent_file(
    path: str | PathLike[str],
    *,
    profile: dict[str, Any],
    config: dict[str, Any],
    edges: dict[str, NDArray[np.float64]],
    theta: NDArray[np.float64],
    w: NDArray[np.float64],
) -> None:
    """Write one agent file exactly at `path` (no `.npz` suffix is appended)."""
    arrays: dict[str, Any] = {"format": np.array(FORMAT), "format_version": np.array(FORMAT_VERSION)}
    arrays.update({f"profile.{k}": np.array(v) for k, v in profile.items()})
    arrays.update({f"config.{k}": np.array(v) for k, v in config.items()})
    arrays.update({k: np.asarray(edges[k], dtype=np.float64) for k in EDGE_KEYS})
    arrays["theta"] = np.asarray(theta, dtype=np.float64)
    arrays["w"] = np.asarray(w, dtype=np.float64)
    with open(path, "wb") as handle:
        np.savez(handle, **arrays)


def _scalar(array: NDArray[Any]) -> Any:
    return array.item()


def read_agent_file(path: str | PathLike[str]) -> AgentFile:
    """Read and check an agent file; raises ValueError with the reason if it is not a version-1 file."""
    with np.load(path, allow_pickle=False) as data:
        keys = set(data.files)
        if "format" not in keys or "format_version" not in keys or _scalar(data["format"]) != FORMAT:
            raise ValueError(f"{path}: not a {FORMAT} file")
        version = _scalar(data["format_version"])
        if version != FORMAT_VERSION:
            raise ValueError(
                f"{path}: {FORMAT} file format version {version}, this code reads version {FORMAT_VERSION}"
            )
        missing = [k for k in (*EDGE_KEYS, "theta", "w") if k not in keys]
        if missing:
            raise ValueError(f"{path}: missing keys {missing}")
        return AgentFile(
            profile={k.split(".", 1)[1]: _scalar(data[k]) for k in keys if k.startswith("profile.")},
            config={k.split(".", 1)[1]: _scalar(data[k]) for k in keys if k.startswith("config.")},
            edges={k: data[k] for k in EDGE_KEYS},
            theta=data["theta"],
            w=data["w"],
        )

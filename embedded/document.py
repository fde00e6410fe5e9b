"""Build a weights document from parts (what `formation export` and the tests call).

`make_document` assembles a version-2 dict from tiling specs, an action table, weights and
parameters, and validates it; `default_document` fills everything from the pinned defaults
(the `formation.learners` profile ranges, SPEC constants) with zero weights.
"""

from __future__ import annotations

import math
import time
from typing import Any, Dict, List, Optional, Sequence

from embedded.calibration import default_calibration
from embedded.estimator import BODY_RADIUS_M, DEFAULT_APERTURE_RAD, DEFAULT_BEARINGS_RAD, DEFAULT_USE
from embedded.tiling import log_spec
from embedded.weights import FORMAT, PROFILES, VERSION, seal

MAX_WHEEL_SPEED_M_S = 0.128
"""Pinned e-puck maximum wheel speed (1000 steps/s)."""
STEPS_PER_M = 1000 / 0.128
"""Pinned wheel-speed conversion: steps/s per m/s."""
DEFAULT_TILING = {
    "distance_half_range_m": 0.06,
    "distance_finest_width_m": 0.01,
    "angle_half_range_rad": math.pi / 2,
    "angle_finest_width_rad": 0.1,
}
"""Log-tiling parameters of the simulator's profiles (formation.learners defaults)."""


def action_table(n_wheel: int, max_speed_m_s: float = MAX_WHEEL_SPEED_M_S) -> Dict[str, Any]:
    """`actions` section: uniform tile centres over [-v, v] per wheel, index = i_left * n + i_right."""
    width = 2.0 * max_speed_m_s / n_wheel
    centres = [-max_speed_m_s + (i + 0.5) * width for i in range(n_wheel)]
    m_per_s = [[left, right] for left in centres for right in centres]
    steps = [[int(round(left * STEPS_PER_M)), int(round(right * STEPS_PER_M))] for left, right in m_per_s]
    return {"n_left": n_wheel, "n_right": n_wheel, "steps_per_s": steps, "m_per_s": m_per_s}


def make_document(
    *,
    profile: str,
    distance_tiling: Dict[str, Any],
    angle_tiling: Dict[str, Any],
    actions: Dict[str, Any],
    hyper: Dict[str, Any],
    estimator: Dict[str, Any],
    reward: Dict[str, Any],
    provenance: Dict[str, Any],
    theta: Optional[Sequence[float]] = None,
    w: Optional[Sequence[float]] = None,
    control_period_s: float = 0.05,
    calibration: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """A validated, checksummed weights document (zero `theta` / `w` when not given)."""
    n_dist, n_ang, n_actions = PROFILES[profile] if profile in PROFILES else (0, 0, 0)
    n_features = n_dist * n_ang * n_actions
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "profile": profile,
        "state_tiling": {"distance": distance_tiling, "angle": angle_tiling},
        "actions": actions,
        "theta": list(theta) if theta is not None else [0.0] * n_features,
        "w": list(w) if w is not None else [0.0] * n_features,
        "hyper": hyper,
        "control_period_s": control_period_s,
        "estimator": estimator,
        "reward": reward,
        "calibration": calibration if calibration is not None else default_calibration().to_dict(),
        "provenance": provenance,
    }
    return seal(doc)


def default_document(
    profile: str = "embedded",
    *,
    optimal_distance_m: float = 0.13,
    theta: Optional[Sequence[float]] = None,
    w: Optional[Sequence[float]] = None,
    seed: Optional[int] = None,
) -> Dict[str, Any]:
    """A complete document with the pinned defaults; handy for tests, benchmarks and new robots."""
    n_dist, n_ang, n_actions = PROFILES[profile]
    t = DEFAULT_TILING
    bearings: List[float] = list(DEFAULT_BEARINGS_RAD)
    return make_document(
        profile=profile,
        distance_tiling=log_spec(n_dist, 0.0, t["distance_half_range_m"], t["distance_finest_width_m"]),
        angle_tiling=log_spec(n_ang, 0.0, t["angle_half_range_rad"], t["angle_finest_width_rad"]),
        actions=action_table(int(round(math.sqrt(n_actions)))),
        hyper={"alpha": 0.1, "eta": 1.0, "lambda": 0.8, "gamma": 0.9, "epsilon": 0.1, "target": "greedy"},
        estimator={
            "body_radius_m": BODY_RADIUS_M,
            "bearings_rad": bearings,
            "range_m": 0.15,
            "aperture_rad": DEFAULT_APERTURE_RAD,
            "optimal_distance_m": optimal_distance_m,
            "use": list(DEFAULT_USE),
        },
        reward={"distance_weight_per_m": 10.0, "angle_weight_per_rad": 1.0, "lost_penalty": 2.0},
        provenance={
            "scenario_sha256": "",
            "steps": 0,
            "seed": seed,
            "follower": 1,
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        },
        theta=theta,
        w=w,
    )

"""`formation export`: a run folder's follower weights -> the embedded weights JSON (docs/embedded.md).

The document is built with `embedded.document.make_document` from the simulator's own objects:
tiling edges from `Scenario.profile()`, the action table from the profile's wheel-speed tile centres
(in e-puck steps/s), theta and w from `weights/follower_K.npz` (`GQAgent.load`), hyper-parameters
from the agent's config, the estimator parameters of the scenario's sensors, the default
calibration, and provenance (scenario digest, steps, seed, follower). Exporting a `full` agent
with `--profile embedded` projects it onto 5x5 / 3x3 with `formation.transfer.project_agent`.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from embedded import weights as weights_file
from embedded.calibration import default_calibration
from embedded.document import make_document
from formation.learners import GQAgent
from formation.learners.profiles import Profile
from formation.physics import epuck
from formation.scenario import Scenario, load_scenario
from formation.sensors.estimator import FRONT_SENSORS

CONTROL_PERIOD_S = 0.05
"""The simulator's control period (SPEC §2; one env step)."""


class ExportError(Exception):
    """A run folder, follower or profile that cannot be exported (one message)."""


@dataclass(frozen=True)
class RunFolder:
    """What export needs from a finished (or checkpointed) run folder."""

    path: Path
    """The run folder."""
    scenario: Scenario
    """Its resolved scenario.yaml."""
    metrics: dict | None
    """metrics.json, if the run finished."""

    @property
    def n_followers(self) -> int:
        """Followers in the run."""
        return self.scenario.followers.count

    def weights_path(self, follower: int) -> Path:
        """weights/follower_K.npz."""
        return self.path / "weights" / f"follower_{follower}.npz"

    def visits(self, follower: int) -> np.ndarray | None:
        """(n_states,) state-visit counts of the whole run (metrics followers.<id>.all.visits)."""
        if self.metrics is None:
            return None
        section = self.metrics.get("followers", {}).get(f"follower_{follower}", {}).get("all", {})
        visits = section.get("visits")
        return None if visits is None else np.asarray(visits, dtype=np.float64).ravel()


def open_run(run_dir: str | Path) -> RunFolder:
    """Read scenario.yaml (and metrics.json if present); ExportError if it is no run folder."""
    from formation.yamlconfig import ConfigError

    path = Path(run_dir)
    if not path.is_dir():
        raise ExportError(f"{path}: no such run folder")
    if not (path / "scenario.yaml").is_file() or not (path / "weights").is_dir():
        raise ExportError(f"{path}: not a run folder (needs scenario.yaml and weights/)")
    try:
        scenario = load_scenario(path / "scenario.yaml")
    except ConfigError as error:
        raise ExportError(f"{path}/scenario.yaml is not a formation scenario: {error}") from None
    metrics = None
    if (path / "metrics.json").is_file():
        try:
            metrics = json.loads((path / "metrics.json").read_text())
        except ValueError as error:
            raise ExportError(f"{path}/metrics.json: {error}") from None
    return RunFolder(path, scenario, metrics)


def load_follower(run: RunFolder, follower: int) -> GQAgent:
    """GQAgent of follower K; ExportError for a bad number, a missing or foreign weights file."""
    if not 1 <= follower <= run.n_followers:
        raise ExportError(f"follower {follower} does not exist: the run has followers 1..{run.n_followers}")
    path = run.weights_path(follower)
    if not path.is_file():
        raise ExportError(f"{path} is missing (the run has not saved weights yet)")
    try:
        agent = GQAgent.load(path)
    except (ValueError, KeyError, OSError) as error:
        raise ExportError(f"{path}: not a formation agent file ({error})") from None
    expected = run.scenario.profile()
    if agent.profile != expected:
        raise ExportError(f"{path}: its profile {agent.profile.name!r} differs from the run's scenario profile")
    return agent


def tiling_spec(profile: Profile) -> tuple[dict, dict]:
    """(distance, angle) `state_tiling` specs with the simulator's own inner edges."""
    coder = profile.state_coder()
    specs = []
    for tiling, half, finest in ((coder.first, profile.distance_half_range_m, profile.distance_finest_width_m),
                                 (coder.second, profile.angle_half_range_rad, profile.angle_finest_width_rad)):
        specs.append({"kind": "log", "n": tiling.n, "center": 0.0, "half_range": half, "finest_width": finest,
                      "inner_edges": tiling.edges[1:-1].tolist()})
    return specs[0], specs[1]


def action_spec(profile: Profile) -> dict:
    """`actions` section: the profile's tile-centre wheel speeds in m/s and e-puck steps/s."""
    m_per_s = [list(profile.wheel_speeds(a)) for a in range(profile.n_actions)]
    steps = [[int(round(v * epuck.STEPS_PER_M)) for v in pair] for pair in m_per_s]
    return {"n_left": profile.n_wheel, "n_right": profile.n_wheel, "steps_per_s": steps, "m_per_s": m_per_s}


def estimator_spec(scenario: Scenario) -> dict:
    """`estimator` section from the scenario's sensors and followers."""
    return {
        "body_radius_m": epuck.BODY_RADIUS_M,
        "bearings_rad": list(epuck.IR_BEARINGS_RAD),
        "range_m": scenario.sensors.range_m,
        "aperture_rad": scenario.sensors.aperture_rad,
        "optimal_distance_m": scenario.followers.optimal_distance,
        "use": list(FRONT_SENSORS),
    }


def reward_spec(scenario: Scenario) -> dict:
    """`reward` section: the embedded reward's linear weights matching the scenario's reward terms.

    The simulator's reward divides |errors| by the tiling half-ranges (and clips at 1) and adds an
    optimal-cell bonus; the embedded reward is linear without bonus: the weights per m / per rad are
    the scenario's weights over the half-ranges, the lost penalty is the same.
    """
    r, s = scenario.reward, scenario.state
    return {
        "distance_weight_per_m": r.distance / s.distance_range,
        "angle_weight_per_rad": r.angle / math.radians(s.angle_range_deg),
        "lost_penalty": r.lost,
    }


def build_document(scenario: Scenario, agent: GQAgent, *, provenance: dict[str, Any],
                   theta: np.ndarray | None = None, w: np.ndarray | None = None) -> dict:
    """A sealed weights document of `agent` (or of `theta`/`w` on the agent's profile)."""
    cfg = agent.config
    profile = agent.profile
    distance, angle = tiling_spec(profile)
    target = "greedy" if cfg.target_epsilon == 0.0 else "epsilon-greedy"
    return make_document(
        profile=profile.name,
        distance_tiling=distance,
        angle_tiling=angle,
        actions=action_spec(profile),
        hyper={"alpha": cfg.alpha, "eta": cfg.eta, "lambda": cfg.lam, "gamma": cfg.gamma,
               "epsilon": cfg.epsilon, "target": target},
        estimator=estimator_spec(scenario),
        reward=reward_spec(scenario),
        provenance=provenance,
        theta=(agent.learner.theta if theta is None else theta).tolist(),
        w=(agent.learner.w if w is None else w).tolist(),
        control_period_s=CONTROL_PERIOD_S,
        calibration=default_calibration().to_dict(),
    )


def export_run(run_dir: str | Path, *, follower: int = 1, profile: str | None = None) -> dict:
    """The weights document of follower K of a run, in `profile` (default: the run's)."""
    from formation import transfer

    run = open_run(run_dir)
    agent = load_follower(run, follower)
    provenance = {
        "scenario_sha256": run.scenario.digest,
        "steps": int(run.metrics["steps"]) if run.metrics else 0,
        "seed": run.scenario.run.seed,
        "follower": follower,
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "run_profile": agent.profile.name,
        "scenario_name": run.scenario.name,
    }
    target = profile or agent.profile.name
    if target == agent.profile.name:
        return build_document(run.scenario, agent, provenance=provenance)
    if (agent.profile.name, target) != ("full", "embedded"):
        raise ExportError(f"cannot export a {agent.profile.name!r} agent as {target!r} (only full -> embedded)")
    coarse = transfer.project_agent(agent, transfer.target_profile(run.scenario), run.visits(follower))
    provenance["transfer"] = transfer.METHOD
    return build_document(run.scenario, coarse, provenance=provenance)


def _cmd_export(args: argparse.Namespace) -> int:
    try:
        doc = export_run(args.run_dir, follower=args.follower, profile=args.profile)
        weights_file.dump(doc, args.output)
    except (ExportError, weights_file.WeightsError, OSError) as error:
        from formation.cli import UserError

        raise UserError(str(error)) from None
    prov = doc["provenance"]
    print(f"{args.output}: profile {doc['profile']}, follower {prov['follower']}, {prov['steps']} steps,"
          f" {len(doc['theta'])} features, sha256 {doc['checksum'][:12]}")
    return 0


def add_parser(subparsers: Any) -> None:
    """Register `formation export`."""
    cmd = subparsers.add_parser("export", help="export a follower's weights to the embedded JSON weights file")
    cmd.add_argument("run_dir", help="run folder (scenario.yaml, weights/follower_K.npz)")
    cmd.add_argument("--follower", type=int, default=1, help="follower number K (default 1)")
    cmd.add_argument("--profile", choices=("full", "embedded"), help="output profile (default: the run's;"
                     " full -> embedded projects the value function)")
    cmd.add_argument("-o", "--output", required=True, help="weights JSON file to write")
    cmd.set_defaults(func=_cmd_export)

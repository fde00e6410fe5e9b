"""Transfer a learned value function to the reduced profile, and start runs from given weights.

Projection (`project_theta`, docs/embedded.md "Transfer"): for every coarse state tile S and
coarse action tile A,

    Q_c(S, A) = sum_{s, a} W(s, S) V(a, A) Q_f(s, a) / sum_{s, a} W(s, S) V(a, A)

* V(a, A) = area of fine action tile a (a square in (left, right) wheel-speed space) inside coarse
  action tile A, as a fraction of a's area;
* W(s, S) = visits(s) * (area of fine state tile s inside coarse tile S, as a fraction of s's
  area), with the state tiles' outer edges at +-half_range (the tiling clamps beyond them);
  visits = the fine run's state-visit histogram (metrics.json `followers.<id>.all.visits`).
  Where a coarse state tile overlaps no visited fine tile, W falls back to the area fractions.
The secondary weights w start at 0 (they estimate the expected TD error of the *fine* features and
have no meaning on the coarse ones). `init_weights` loads a weights file into a Trainer's agents:
that is what `formation run-from SCENARIO --init-weights FILE` does.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from embedded import weights as weights_file
from formation.learners import GQAgent
from formation.learners.profiles import PROFILES, Profile
from formation.scenario import Scenario

METHOD = "visit- and area-weighted mean of the fine Q over overlapping (state, action) tiles; w = 0"
"""Recorded in the exported file's provenance.transfer."""


def target_profile(scenario: Scenario, name: str = "embedded") -> Profile:
    """The reduced profile with the scenario's state ranges (what a target run would use)."""
    fine = scenario.profile()
    return replace(PROFILES[name], distance_half_range_m=fine.distance_half_range_m,
                   distance_finest_width_m=fine.distance_finest_width_m,
                   angle_half_range_rad=fine.angle_half_range_rad,
                   angle_finest_width_rad=fine.angle_finest_width_rad,
                   max_wheel_speed_m_s=fine.max_wheel_speed_m_s)


def overlap_fractions(fine_edges: np.ndarray, coarse_edges: np.ndarray) -> np.ndarray:
    """(n_fine, n_coarse): length of fine tile i inside coarse tile j over the fine tile's length."""
    lo = np.maximum(fine_edges[:-1, None], coarse_edges[None, :-1])
    hi = np.minimum(fine_edges[1:, None], coarse_edges[None, 1:])
    return np.maximum(hi - lo, 0.0) / np.diff(fine_edges)[:, None]


def project_theta(fine: Profile, coarse: Profile, theta: np.ndarray,
                  visits: np.ndarray | None = None) -> np.ndarray:
    """Coarse theta (coarse.n_features,) from fine theta by the weighted mean above."""
    fs, cs = fine.state_coder(), coarse.state_coder()
    state_area = np.kron(overlap_fractions(fs.first.edges, cs.first.edges),
                         overlap_fractions(fs.second.edges, cs.second.edges))  # (n_s, N_S)
    fa, ca = fine.action_coder(), coarse.action_coder()
    action_area = np.kron(overlap_fractions(fa.first.edges, ca.first.edges),
                          overlap_fractions(fa.second.edges, ca.second.edges))  # (n_a, N_A)
    if visits is None:
        visits = np.ones(fine.n_states)
    visits = np.asarray(visits, dtype=np.float64).ravel()
    if visits.shape != (fine.n_states,):
        raise ValueError(f"visits must have {fine.n_states} entries, got {visits.shape}")
    weight = visits[:, None] * state_area
    unseen = weight.sum(axis=0) == 0.0
    weight[:, unseen] = state_area[:, unseen]
    q = np.asarray(theta, dtype=np.float64).reshape(fine.n_states, fine.n_actions)
    numerator = weight.T @ q @ action_area  # (N_S, N_A)
    denominator = weight.sum(axis=0)[:, None] * action_area.sum(axis=0)[None, :]
    return (numerator / denominator).ravel()


def project_agent(agent: GQAgent, coarse: Profile, visits: np.ndarray | None = None) -> GQAgent:
    """A new GQAgent on `coarse` with the projected theta, w = 0, the same hyper-parameters."""
    theta = project_theta(agent.profile, coarse, agent.learner.theta, visits)
    return GQAgent(coarse, agent.config, theta=theta)


def init_weights(agents: dict[str, GQAgent], doc: dict, *, followers: list[str] | None = None) -> list[str]:
    """Load a weights document's theta and w into `agents` (all, or the ids in `followers`).

    The document's profile, state-tiling edges and action count must match each agent's.
    Returns the ids loaded. Raises ValueError with one message on a mismatch.
    """
    ids = list(agents) if followers is None else followers
    for agent_id in ids:
        agent = agents[agent_id]
        if doc["profile"] != agent.profile.name or len(doc["theta"]) != agent.profile.n_features:
            raise ValueError(f"weights are for profile {doc['profile']!r} ({len(doc['theta'])} features),"
                             f" {agent_id} uses {agent.profile.name!r} ({agent.profile.n_features})")
        coder = agent.profile.state_coder()
        for key, tiling in (("distance", coder.first), ("angle", coder.second)):
            edges = np.asarray(doc["state_tiling"][key]["inner_edges"])
            if edges.shape != (tiling.n - 1,) or not np.allclose(edges, tiling.edges[1:-1], rtol=0.0, atol=1e-12):
                raise ValueError(f"the weights' {key} tiling differs from the scenario's state tiling")
        agent.learner.theta = np.array(doc["theta"], dtype=np.float64)
        agent.learner.w = np.array(doc["w"], dtype=np.float64)
    return ids


def _cmd_run_from(args: argparse.Namespace) -> int:
    from formation.cli import UserError, _print_summary
    from formation.run import Trainer, with_run_overrides
    from formation.scenario import load_scenario
    from formation.yamlconfig import ConfigError

    try:
        doc = weights_file.load(args.init_weights)
        scenario = with_run_overrides(load_scenario(args.scenario), steps=args.steps, seed=args.seed)
        out = Path(args.out) if args.out else Path("runs") / f"{scenario.name}-seed{scenario.run.seed}-init"
        if (out / "metrics.json").exists() or (out / "checkpoint").exists():
            raise UserError(f"{out} already holds a run; choose another --out")
        trainer = Trainer(scenario, out, record=not args.no_record)
        init_weights(trainer.agents, doc)  # before start(): a mismatch leaves no run folder behind
        trainer.start()
        summary = trainer.train(progress=not args.no_progress)
    except (ConfigError, weights_file.WeightsError, ValueError) as error:
        raise UserError(str(error)) from None
    if summary:
        _print_summary(summary, trainer.out_dir)
    return 0


def add_parser(subparsers: Any) -> None:
    """Register `formation run-from` (a fresh run whose followers start from a weights file)."""
    cmd = subparsers.add_parser("run-from", help="train a scenario with every follower starting from a weights file")
    cmd.add_argument("scenario", help="scenario YAML file")
    cmd.add_argument("--init-weights", required=True, metavar="FILE", help="weights JSON (formation export)")
    cmd.add_argument("--steps", type=int, help="override run.steps")
    cmd.add_argument("--seed", type=int, help="override run.seed")
    cmd.add_argument("--out", help="run folder (default runs/<name>-seed<seed>-init)")
    cmd.add_argument("--no-record", action="store_true", help="no rerun recording")
    cmd.add_argument("--no-progress", action="store_true", help="no progress bar")
    cmd.set_defaults(func=_cmd_run_from)

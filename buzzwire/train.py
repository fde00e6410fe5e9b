"""Training loop: epsilon-greedy GQ(lambda) on BuzzWire (local frame, one-hot features).

`train(scenario, out_dir)` runs ``scenario.run.steps`` env steps on fresh random wires (the
training env ignores ``eval_episodes``: it never sees the validation wires), validates the
greedy policy every ``validation_interval`` steps (and at the end) on the fixed validation
wires, and writes the run folder:

| file | content |
|---|---|
| `weights.npz` | the agent (:meth:`TiledGQAgent.save`, versioned, no pickle), with the scenario JSON; with ``keep_best`` the weights of the validation point that did best on the *selection* wires (another seeded set; with ``run.selection_finalists`` the best of that many finalists on a wider selection set), else the last; with ``learner.average_start`` a validation point's weights are the iterate average (buzzwire/averaging.py) once it has begun, and with ``run.selection_raw`` its raw theta is a second candidate |
| `scenario.json` | the resolved scenario |
| `metrics.json` | training windows and validations (see :func:`window_summary`), wall time, steps/s |
| `curves.png` | episode length and mean/max/min return, training and validation (report.py) |
| `validation.rrd` | rerun recording of a few final validation episodes (recording.py) |

A training episode ends at the finish (gamma = 0) or after ``max_episode_steps`` (a time-out:
the last update bootstraps, then the traces are reset). With ``learner.hit_terminal`` the learner
also treats each hit as terminal (gamma = 0, traces reset) while the env episode goes on.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from buzzwire.agent import StepMemory, TiledGQAgent
from buzzwire.averaging import IterateAverage
from buzzwire.env import BuzzWireEnv
from buzzwire.evaluate import EpisodeResult, evaluate, summarise
from buzzwire.scenario import Scenario
from buzzwire.starts import FINISH_HEADING, FINISH_LATERAL, FINISH_WINDOW, exploring_reset, start_poses
from buzzwire.tiling import FeatureTiler
from buzzwire.wires import VALIDATION_SEED, WIRE_SETS, validation_wires

NOOP_ACTION = 13
"""Table C.4 row 13 = 9 * 1 + 3 * 1 + 1: (0, 0, 0), the move that does nothing."""
BACKWARD_ACTIONS = tuple(9 * i_w + i_theta for i_w in range(3) for i_theta in range(3))
"""Table C.4 rows 9 * i_w + 3 * 0 + i_theta: the nine moves with -u (backwards in the loop frame)."""
DIAGONAL_ACTIONS = tuple(9 * i_w + 3 * i_u + i_theta for i_w in (0, 2) for i_u in (0, 2) for i_theta in range(3))
"""Table C.4 rows with i_u and i_w both not 1: the twelve combined (1/sqrt(2)) translations."""
TURNING_TRANSLATIONS = tuple(
    9 * i_w + 3 * i_u + i_theta for i_w in range(3) for i_u in range(3) for i_theta in (0, 2) if (i_w, i_u) != (1, 1)
)
"""Table C.4 rows that translate and turn in one move (i_theta not 1, and i_u or i_w not 1): 16 of them."""
METRICS_VERSION = 1
"""Version of the metrics.json layout."""


def make_env(scenario: Scenario) -> BuzzWireEnv:
    """The bare env of the scenario with fresh wires every episode (eval_episodes ignored)."""
    return BuzzWireEnv(**{**scenario.env.model_dump(), "eval_episodes": None})


def validation_set(scenario: Scenario) -> list[np.ndarray]:
    """The scenario's fixed validation wires (the env's own eval_episodes set, in order)."""
    env = BuzzWireEnv(**{**scenario.env.model_dump(), "eval_episodes": scenario.n_validation})
    wires = []
    for _ in range(scenario.n_validation):
        env.reset()
        wires.append(np.array(env.wire))
    return wires


SELECTION_SEED = VALIDATION_SEED + 1
"""Seed of the selection wires used by keep_best (the validation set uses VALIDATION_SEED)."""


def selection_set(scenario: Scenario, n: int | None = None) -> list[np.ndarray]:
    """Wires for choosing the kept weights: drawn like the validation set, from SELECTION_SEED;
    ``n`` (default ``run.selection_episodes``) of them, a shorter set a prefix of a longer one."""
    return seeded_wires(scenario, scenario.run.selection_episodes if n is None else n, SELECTION_SEED)


def seeded_wires(scenario: Scenario, n: int, seed: int) -> list[np.ndarray]:
    """``n`` wires drawn like the scenario's validation set (its wire parameters) from ``seed``."""
    env = scenario.env
    return validation_wires(
        n,
        seed,
        wire_set=env.wire_set if env.wire_set in WIRE_SETS else "switched",
        goal=env.goal,
        n_points=env.n_ele_wire,
        amp_max=env.amp_max,
        n_waves_max=env.n_waves_max,
        percent_sine=env.percent_sine,
    )


def finish_starts(
    scenario: Scenario, env: BuzzWireEnv, n: int, seed: int
) -> tuple[list[np.ndarray], list[tuple[float, float, float] | None]]:
    """Finish starts: ``n`` wires drawn like the validation set from ``seed``
    (:func:`seeded_wires`), each with a start pose just before its goal drawn from
    ``default_rng(seed)`` (:func:`buzzwire.starts.start_poses` with the ``FINISH_*`` spreads).
    ``buzzwire eval --wire finish:N[:SEED]`` and the final selection round
    (``run.selection_finish_episodes``, from SELECTION_SEED) play them."""
    wires = seeded_wires(scenario, n, seed)
    poses = start_poses(env, wires, np.random.default_rng(seed), lateral=FINISH_LATERAL,
                        heading=FINISH_HEADING, window=FINISH_WINDOW)
    return wires, poses


def selection_score(summary: dict[str, Any], shorter: bool = False) -> tuple[float, ...]:
    """Order of merit of a greedy summary: most finished, then fewest episodes with hits, then mean
    return, then (``shorter``, ``run.selection_shorter``) the shorter mean episode length."""
    score = (summary["finished"], -summary["episodes_with_hits"], summary["mean_return"])
    return (*score, -summary["mean_length"]) if shorter else score


def finalist_order(point: dict[str, Any], shorter: bool = False) -> tuple[tuple[float, ...], int, bool]:
    """Order of the final selection round: the selection score, then the later step (more averaging),
    then the average before the raw weights of the same step (``run.selection_raw``)."""
    return (selection_score(point["selection"], shorter), point["step"], point["weights"] == "average")


def excluded_actions(noop: bool, backward: bool, diagonal: bool = False, turning_translation: bool = False) -> tuple[int, ...]:
    """The actions the agent never takes (sorted): the no-op, the backward, the diagonal and/or
    the turning translations (a translation and a turn in one move)."""
    excluded = set(TURNING_TRANSLATIONS) if turning_translation else set()
    if noop:
        excluded.add(NOOP_ACTION)
    if backward:
        excluded.update(BACKWARD_ACTIONS)
    if diagonal:
        excluded.update(DIAGONAL_ACTIONS)
    return tuple(sorted(excluded))


def make_agent(scenario: Scenario, sizes: tuple[int, ...]) -> TiledGQAgent:
    """A fresh agent from the scenario's learner section."""
    learner = scenario.learner
    return TiledGQAgent(
        FeatureTiler.named(learner.tiling, sizes),
        alpha=learner.alpha,
        eta=learner.eta,
        gamma=learner.gamma,
        lam=learner.lam,
        target_epsilon=learner.target_epsilon,
        initial_q=learner.initial_q,
        tiling_name=learner.tiling,
        excluded_actions=excluded_actions(
            learner.exclude_noop, learner.exclude_backward, learner.exclude_diagonal, learner.exclude_turning_translation
        ),
        hit_memory=learner.hit_memory,
        shield=learner.shield,
    )


def make_average(scenario: Scenario) -> IterateAverage | None:
    """The scenario's iterate average of theta (``learner.average_start``), or None if off."""
    learner = scenario.learner
    if learner.average_start is None:
        return None
    return IterateAverage(learner.average_start, learner.average_horizon)


def evaluated_kind(average: IterateAverage | None) -> str:
    """What :func:`evaluated_theta` returns now: ``"average"`` once the iterate average exists, else ``"raw"``."""
    return "average" if average is not None and average.value is not None else "raw"


def evaluated_theta(agent: TiledGQAgent, average: IterateAverage | None) -> np.ndarray:
    """The weights a validation point evaluates: the iterate average once it exists, else the last theta."""
    if average is not None and average.value is not None:
        return average.value
    return agent.learner.theta


@dataclass
class TrainingLog:
    """Training episodes since the last validation, and the history of summaries."""

    window: list[EpisodeResult] = field(default_factory=list)
    """Episodes completed since the last summary."""
    training: list[dict[str, Any]] = field(default_factory=list)
    """One summary per validation interval (training episodes of that interval)."""
    validation: list[dict[str, Any]] = field(default_factory=list)
    """One greedy validation summary per interval."""
    selection: list[dict[str, Any]] = field(default_factory=list)
    """One greedy summary on the selection wires per interval (keep_best only)."""
    selection_raw: list[dict[str, Any]] = field(default_factory=list)
    """The raw theta's summary on the selection wires per interval once the average has begun (run.selection_raw only)."""
    final_selection: list[dict[str, Any]] = field(default_factory=list)
    """The finalists' summaries on the wider selection set (run.selection_finalists only), by step."""


def window_summary(results: list[EpisodeResult], step: int, epsilon: float) -> dict[str, Any]:
    """Summary of the training episodes of one interval, tagged with the step and epsilon."""
    base: dict[str, Any] = {"step": step, "epsilon": epsilon}
    if not results:
        return {**base, "episodes": 0}
    return {**base, **summarise(results)}


def train_steps(
    env: BuzzWireEnv,
    agent: TiledGQAgent,
    scenario: Scenario,
    rng: np.random.Generator,
    *,
    on_interval: Callable[[int, float], None],
    log: TrainingLog,
    on_progress: Callable[[int], None] = lambda n: None,
    average: IterateAverage | None = None,
) -> None:
    """The training loop proper: ``scenario.run.steps`` steps, ``on_interval(step, epsilon)``
    every ``validation_interval`` steps and at the end, ``on_progress(n)`` every 1000 steps;
    ``average.update(step, theta)`` after every step's update if given."""
    run, learner = scenario.run, scenario.learner
    max_steps, interval = run.max_episode_steps, run.validation_interval
    obs, info = env.reset(seed=run.seed)
    agent.reset_episode()
    memory = StepMemory(info["loop_pose"])  # the agent's own last hits (hit memory, shield)
    rows = agent.rows(obs)
    q = agent.q_values(rows)
    length, total, hits = 0, 0.0, 0
    epsilon = learner.epsilon(0)
    decaying_alpha = learner.alpha_end is not None
    hit_shift = 0.0 if learner.hit_reward is None else learner.hit_reward - env.config.reward_hit
    hit_ends = learner.hit_terminal
    gap = learner.action_gap
    explore = run.exploring_starts
    for step in range(1, run.steps + 1):
        epsilon = learner.epsilon(step - 1)
        if decaying_alpha:
            agent.set_step_size(learner.step_size(step - 1))
        action, rho = agent.act(q, epsilon, rng)
        obs, reward, finished, _, info = env.step(action)
        length += 1
        total += reward
        hits += info["hit"]
        agent.record_outcome(rows, action, info["hit"])
        memory.update(action, info["hit"], info["loop_pose"])
        learned = reward + hit_shift if info["hit"] else reward  # the learner's own hit cost
        if gap and q[action] > -math.inf:  # advantage learning: the move's shortfall against the greedy value
            learned -= gap * (max(q) - q[action])  # (before this update; a move the shield hides learns as it is)
        if finished or (hit_ends and info["hit"]):
            agent.learn(rows, action, learned, rho, None, None)
            if not finished:  # hit_terminal: the learner starts afresh from the pose it stayed at
                agent.reset_episode()
                rows = agent.rows(obs, memory.hit_action)
                q = agent.q_values(rows, memory.pose_hits)
        else:
            next_rows = agent.rows(obs, memory.hit_action)
            next_q = agent.q_values(next_rows, memory.pose_hits)
            agent.learn(rows, action, learned, rho, next_rows, next_q)
            rows, q = next_rows, agent.q_values(next_rows, memory.pose_hits)  # q after the update
        if average is not None:
            average.update(step, agent.learner.theta)
        if finished or length >= max_steps:
            log.window.append(EpisodeResult(length, total, finished, hits))
            obs, info = env.reset()
            if explore and rng.random() < explore:
                obs, info = exploring_reset(env, rng, lateral=run.start_lateral, heading=run.start_heading, window=run.start_window) or (obs, info)
            agent.reset_episode()
            memory.reset(info["loop_pose"])
            rows = agent.rows(obs)
            q = agent.q_values(rows)
            length, total, hits = 0, 0.0, 0
        if step % 1000 == 0:
            on_progress(1000)
        if step % interval == 0 or step == run.steps:
            on_interval(step, epsilon)
    on_progress(run.steps % 1000)


def train(scenario: Scenario, out_dir: str | Path, *, progress: bool = True) -> dict[str, Any]:
    """Train, validate and write the run folder; return the metrics dict (also metrics.json)."""
    from tqdm import tqdm

    from buzzwire import recording, report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    env = make_env(scenario)
    eval_env = make_env(scenario)
    wires = validation_set(scenario)
    selection = selection_set(scenario) if scenario.run.keep_best else []
    agent = make_agent(scenario, env.config.feature_sizes)
    average = make_average(scenario)
    greedy = make_agent(scenario, env.config.feature_sizes)  # holds the evaluated weights
    rng = np.random.default_rng(scenario.run.seed)
    log = TrainingLog()
    bar = tqdm(total=scenario.run.steps, unit="step", disable=not progress, dynamic_ncols=True)
    started = time.perf_counter()
    cpu_started = time.process_time()
    eval_seconds = 0.0
    max_steps = scenario.run.max_episode_steps
    best: dict[str, Any] = {}
    n_finalists = scenario.run.selection_finalists if selection else 0
    finalists: list[dict[str, Any]] = []  # the n_finalists best points so far (finalist_order)
    shorter = scenario.run.selection_shorter

    def on_interval(step: int, epsilon: float) -> None:
        nonlocal eval_seconds
        t0 = time.perf_counter()
        log.training.append(window_summary(log.window, step, epsilon))
        log.window.clear()
        kind = evaluated_kind(average)
        greedy.learner.theta = evaluated_theta(agent, average)  # a copy
        greedy.shield_tries, greedy.shield_hits = agent.shield_tries.copy(), agent.shield_hits.copy()
        summary = {"step": step, **summarise(evaluate(eval_env, greedy, wires, max_steps=max_steps))}
        log.validation.append(summary)
        if selection:
            candidates = [(kind, greedy.learner.theta, summary)]
            if scenario.run.selection_raw and kind == "average":  # the raw theta too (not validated)
                candidates.append(("raw", agent.learner.theta, None))
            for weights, theta, validation in candidates:
                greedy.learner.theta = theta  # a copy
                chosen = {"step": step, "weights": weights,
                          **summarise(evaluate(eval_env, greedy, selection, max_steps=max_steps))}
                (log.selection if validation is not None else log.selection_raw).append(chosen)
                offer(dict(
                    step=step, weights=weights, selection=chosen, validation=validation, theta=greedy.learner.theta,
                    w=agent.learner.w.copy(), shield=(greedy.shield_tries, greedy.shield_hits),
                ))
        eval_seconds += time.perf_counter() - t0
        bar.set_postfix(val_finish=f"{summary['finish_rate']:.2f}", val_hits=summary["hits"])

    def offer(point: dict[str, Any]) -> None:  # a candidate for the kept weights
        if not best or selection_score(point["selection"], shorter) > selection_score(best["selection"], shorter):
            best.clear()
            best.update(point)
        if n_finalists:
            finalists.append(point)
            finalists.sort(key=lambda p: finalist_order(p, shorter), reverse=True)
            del finalists[n_finalists:]

    def use(point: dict[str, Any]) -> None:
        greedy.learner.theta, greedy.learner.w = point["theta"], point["w"]
        greedy.shield_tries, greedy.shield_hits = point["shield"]

    train_steps(env, agent, scenario, rng, on_interval=on_interval, log=log, on_progress=bar.update, average=average)
    bar.close()
    if finalists:  # the final round: the finalists on the selection wires and selection_final_episodes more
        t0 = time.perf_counter()
        wide = selection_set(scenario, scenario.run.selection_episodes + scenario.run.selection_final_episodes)
        near, near_poses = finish_starts(scenario, eval_env, scenario.run.selection_finish_episodes, SELECTION_SEED)
        final_bar = tqdm(total=len(finalists) * (len(wide) + len(near)), unit="episode", desc="final selection",
                         disable=not progress, dynamic_ncols=True)
        for point in finalists:
            use(point)
            results = evaluate(eval_env, greedy, wide, max_steps=max_steps)
            results += evaluate(eval_env, greedy, near, max_steps=max_steps, poses=near_poses)
            point["selection"] = {"step": point["step"], "weights": point["weights"], **summarise(results)}
            final_bar.update(len(wide) + len(near))
        final_bar.close()
        log.final_selection = sorted((p["selection"] for p in finalists), key=lambda row: (row["step"], row["weights"]))
        best = max(finalists, key=lambda p: finalist_order(p, shorter))
        eval_seconds += time.perf_counter() - t0
    final, kept_weights = log.validation[-1], evaluated_kind(average)  # without keep_best: the last point's weights
    greedy.learner.w = agent.learner.w
    if best:
        use(best)
        kept_weights, final = best["weights"], best["validation"]
        if final is None:  # a raw candidate: validated once it is kept
            t0 = time.perf_counter()
            final = {"step": best["step"], **summarise(evaluate(eval_env, greedy, wires, max_steps=max_steps))}
            eval_seconds += time.perf_counter() - t0
    wall = time.perf_counter() - started
    cpu = time.process_time() - cpu_started
    train_seconds = wall - eval_seconds
    scenario_json = scenario.model_dump_json()
    greedy.save(out / "weights.npz", scenario=scenario_json)
    (out / "scenario.json").write_text(json.dumps(json.loads(scenario_json), indent=2) + "\n")
    metrics = {
        "metrics_version": METRICS_VERSION,
        "steps": scenario.run.steps,
        "seed": scenario.run.seed,
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "training_time_s": train_seconds,
        "validation_time_s": eval_seconds,
        "steps_per_s": scenario.run.steps / train_seconds if train_seconds > 0 else None,
        "training": log.training,
        "validation": log.validation,
        "selection": log.selection,
        "selection_raw": log.selection_raw,
        "final_selection": log.final_selection,
        "kept_step": final["step"],
        "kept_weights": kept_weights,
        "averaged_from_step": None if average is None else average.start,
        "final_validation": final,
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    report.draw_curves(metrics, out / "curves.png")
    recording.record_validation(
        out / "validation.rrd", eval_env, greedy, wires[: scenario.run.recorded_episodes],
        max_steps=scenario.run.max_episode_steps,
    )
    return metrics

"""Training runs: the loop, the run folder, checkpoints, resume and Ctrl-C.

Run folder layout (docs/run-folder.md):

    scenario.yaml         the resolved scenario (every default filled in)
    metrics.json          formation.metrics keys (pinned: steps, steps_per_second, followers.*)
    curves.npz            the sampled learning curves (for `formation report`)
    weights/<id>.npz      each follower's GQAgent (formation.learners save format)
    recording.rrd         rerun recording (if record_interval > 0)
    heatmaps.png          state-visit distributions, log colour scale (poster Fig. 4)
    curves.png            reward, |errors|, windowed 3x3 share over steps
    checkpoint/           everything `--resume` needs to continue bit for bit

Exact resume: at every checkpoint step the run saves its state and then *reloads* it (the
world is rebuilt from the saved poses), in an uninterrupted run as well as in a resumed one,
so both follow the same path and end with identical weights and metrics.
"""

from __future__ import annotations

import signal
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from formation import atomic
from formation.env import FormationEnv
from formation.fused import FusedLoop
from formation.physics import epuck
from formation.learners import AgentConfig, GQAgent
from formation.metrics import MetricsTracker
from formation.scenario import Scenario, load_scenario

CHECKPOINT_VERSION = 1


class RunFolderError(Exception):
    """A run folder is missing files or holds foreign ones."""


def agent_config(scenario: Scenario) -> AgentConfig:
    learner = scenario.learner
    return AgentConfig(
        alpha=learner.alpha, eta=learner.eta, gamma=learner.gamma, lam=learner.lam, epsilon=learner.epsilon,
        target_epsilon=learner.epsilon if learner.target == "epsilon-greedy" else 0.0,
    )


class Trainer:
    """One training run of a scenario into a run folder."""

    def __init__(self, scenario: Scenario, out_dir: str | Path, *, record: bool = True, spawn: bool = False, connect: str | None = None):
        self.scenario = scenario
        self.out_dir = Path(out_dir)
        self.env = FormationEnv(scenario)
        self.profile = scenario.profile()
        config = agent_config(scenario)
        self.agents = {agent: GQAgent(self.profile, config) for agent in self.env.possible_agents}
        run = scenario.run
        self.metrics = MetricsTracker(
            self.env.possible_agents, self.profile.n_distance, self.profile.n_angle,
            chunk=run.log_interval, window=run.window, stabilisation_window=run.stabilisation_window,
        )
        self.rng = np.random.default_rng([run.seed, 1])
        self.step_count = 0
        self.wall_time_s = 0.0
        self.record = record and run.record_interval > 0
        self.spawn, self.connect = spawn, connect
        self.recorder = None

    # ------------------------------------------------------------------ loop
    def start(self) -> None:
        """Fresh run: reset the env with the scenario seed and write scenario.yaml."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        atomic.write_text(self.out_dir / "scenario.yaml", yaml.safe_dump(self.scenario.model_dump(mode="json"), sort_keys=False))
        self.env.reset(seed=self.scenario.run.seed)
        self._begin()

    def _begin(self) -> None:
        env = self.env
        self.state_index = env.state_index
        self.true_index = env.true_index
        if self.record:
            from formation.recording import Recorder

            # a resumed run records into its own file with the same recording id; the viewer merges them
            name = "recording.rrd" if self.step_count == 0 else f"recording-from-{self.step_count}.rrd"
            self.recorder = Recorder(
                self.out_dir / name, recording_id=f"{self.scenario.name}-{self.scenario.run.seed}",
                spawn=self.spawn, connect=self.connect,
            )
            self.recorder.log_static_world(env.track.polyline(256), env.world.walls, self.scenario.world.arena_side / 2)

    def train(self, steps: int | None = None, *, progress: bool = True, fast: bool = True, finish: bool = True) -> dict:
        """Run until `steps` total env steps (default: the scenario's); returns metrics.json content.

        `fast` (default) steps through the compiled `formation.fused.FusedLoop` when the scenario
        allows it (`FusedLoop.unsupported`), else the env's array path `env.step_arrays` and the
        agents' `act_index` / `learn_index`; `fast=False` goes through the PettingZoo
        `env.step(actions_dict)` and `GQAgent.act` / `learn`. All give identical runs
        (tests/perf/test_fast_paths.py, tests/perf/test_fused.py). `finish=False` skips writing the run outputs at the end
        (weights, metrics.json, figures) and returns {}: for benchmarks and tests that continue.
        """
        total = self.scenario.run.steps if steps is None else steps
        run = self.scenario.run
        env, agents, rng, metrics = self.env, list(self.agents.values()), self.rng, self.metrics
        ids = env.possible_agents
        actions_norm = np.array([self.profile.wheel_speeds(a) for a in range(self.profile.n_actions)]) / self.profile.max_wheel_speed_m_s
        interrupted = _Interrupt()
        bar = _progress(total, self.step_count, enabled=progress)
        chosen = [0] * len(agents)
        pairs = list(enumerate(agents))
        started = time.perf_counter() - self.wall_time_s
        self._set_epsilon(self.step_count)
        fused = self._fused(actions_norm) if fast else None
        try:
            with interrupted:
                while self.step_count < total:
                    if fused is not None:
                        quiet = self._quiet_steps(total)  # steps before the next one with anything to do
                        fused.run(quiet)
                        self.step_count += quiet
                        fused.step()
                    else:
                        states = self.state_index
                        if fast:
                            for i, agent in pairs:
                                chosen[i] = agent.act_index(states[i], rng)
                            env.step_arrays(actions_norm[chosen])
                            ends = env.episode_end.tolist()
                            rewards = env.reward.tolist()
                            next_states = env.state_index
                            for i, agent in pairs:
                                agent.learn_index(states[i], chosen[i], rewards[i], next_states[i], ends[i])
                        else:
                            for i, agent in pairs:
                                chosen[i] = agent.act(int(states[i]), rng)
                            env.step({agent_id: actions_norm[chosen[i]] for i, agent_id in enumerate(ids)})
                            next_states = env.state_index
                            for i, agent in pairs:
                                agent.learn(int(states[i]), chosen[i], float(env.reward[i]), int(next_states[i]), terminal=bool(env.episode_end[i]))
                        self.state_index = next_states
                        abs_truth = np.abs(env.true_errors)
                        metrics.record(states, self.true_index, env.in_band, env.reward, abs_truth[:, 0],
                                       abs_truth[:, 1], env.declared_lost, env.collided, env.poses[:, 2])
                        self.true_index = env.true_index
                    self.step_count += 1
                    step = self.step_count
                    if self.recorder is not None and step % run.record_interval == 0:
                        self._record(step)
                    if step % run.log_interval == 0:
                        bar.update(step, metrics.live_share_3x3())
                    if run.checkpoint_interval and step % run.checkpoint_interval == 0 and step < total:
                        self.wall_time_s = time.perf_counter() - started
                        if fused is not None:
                            fused.sync()
                        self.checkpoint()
                        if fused is not None:  # the reload replaced the world and the learners' arrays
                            fused = self._fused(actions_norm)
                    if interrupted.flag and step % run.log_interval == 0:
                        break  # Ctrl-C: stop at the next chunk boundary (metrics checkpoint there)
                    if step % run.log_interval == 0:
                        self._set_epsilon(step)
        finally:
            if fused is not None:
                fused.sync()
            bar.close()
        self.wall_time_s = time.perf_counter() - started
        if interrupted.flag and self.step_count < total:
            self.checkpoint()
            print(f"interrupted at step {self.step_count}: checkpoint written; continue with "
                  f"`formation run --resume {self.out_dir}`")
            return {}
        return self.finish() if finish else {}

    def _quiet_steps(self, total: int) -> int:
        """How many steps from now none of the loop's per-step checks can act on: the next step
        that records, logs (progress bar, ε schedule, Ctrl-C), checkpoints or ends the run is not
        among them."""
        run = self.scenario.run
        intervals = [run.log_interval]
        if self.recorder is not None:
            intervals.append(run.record_interval)
        if run.checkpoint_interval:
            intervals.append(run.checkpoint_interval)
        step = self.step_count
        upcoming = min([total] + [step + interval - step % interval for interval in intervals])
        return max(upcoming - step - 1, 0)

    def _fused(self, actions_norm: np.ndarray) -> FusedLoop | None:
        """The compiled step for this trainer, or None when the scenario needs the modular one."""
        return FusedLoop(self, actions_norm) if FusedLoop.unsupported(self) is None else None

    def _set_epsilon(self, step: int) -> None:
        """Apply the scenario's epsilon schedule (constant by default) to every agent."""
        learner = self.scenario.learner
        epsilon = learner.epsilon_at(step)
        for agent in self.agents.values():
            if agent.config.epsilon != epsilon:
                target = epsilon if learner.target == "epsilon-greedy" else 0.0
                agent.config = replace(agent.config, epsilon=epsilon, target_epsilon=target)

    def _record(self, step: int) -> None:
        env, rec = self.env, self.recorder
        rec.log_robots(step, env.poses, epuck.BODY_RADIUS_M, ["leader", *env.possible_agents])
        rec.log_cones(step, env.poses, env.readings, epuck.IR_BEARINGS_RAD, env.aperture_rad, env.range_m)
        scalars = {}
        for i, agent in enumerate(env.possible_agents):
            scalars[f"{agent}/reward"] = float(env.reward[i])
            scalars[f"{agent}/abs_distance_error"] = float(abs(env.true_errors[i, 0]))
            scalars[f"{agent}/abs_angular_error"] = float(abs(env.true_errors[i, 1]))
        rec.log_scalars(step, scalars)
        if step % self.scenario.run.log_interval == 0:
            rec.log_scalars(step, {f"{agent}/share_3x3": share for agent, share in self.metrics.live_share_3x3().items()})
            rec.log_heatmaps(step, {agent: self.metrics.window.visits[i].reshape(self.profile.n_distance, self.profile.n_angle)
                                    for i, agent in enumerate(env.possible_agents)})

    # ------------------------------------------------------------------ outputs
    def finish(self) -> dict:
        summary = self.metrics.summary(wall_time_s=self.wall_time_s)
        summary["scenario"] = self.scenario.name
        summary["scenario_digest"] = self.scenario.digest
        summary["seed"] = self.scenario.run.seed
        self.save_weights()
        atomic.write_json(self.out_dir / "metrics.json", summary)
        atomic.write_npz(self.out_dir / "curves.npz", **{k: np.asarray(v) for k, v in self.metrics.samples.items()})
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None
        from formation.report import draw_run_figures

        draw_run_figures(self.out_dir)
        return summary

    def save_weights(self) -> None:
        for agent_id, agent in self.agents.items():
            atomic.write_via_path(self.out_dir / "weights" / f"{agent_id}.npz", agent.save)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint(self) -> None:
        """Save everything `--resume` needs, then reload it (so both paths agree bit for bit).

        Crash-safe: the arrays go to a new `arrays-<step>.npz`, then `state.json` (which names that
        file) replaces the old one atomically, then older arrays files are removed. A kill at any
        moment leaves a `state.json` whose arrays file is complete.
        """
        folder = self.out_dir / "checkpoint"
        folder.mkdir(parents=True, exist_ok=True)
        arrays = {"checkpoint/step": np.array(self.step_count, np.int64)}
        for agent_id, agent in self.agents.items():
            arrays[f"{agent_id}/theta"] = agent.learner.theta
            arrays[f"{agent_id}/w"] = agent.learner.w
            arrays[f"{agent_id}/traces"] = agent.learner.traces()
        env_state, env_arrays = self.env.get_state()
        arrays.update({f"env/{k}": v for k, v in env_arrays.items()})
        metrics_state, metrics_arrays = self.metrics.get_state()
        arrays.update({f"metrics/{k}": v for k, v in metrics_arrays.items()})
        arrays.update({f"faults/{k}": v for k, v in self.env.faults.get_state().items()})
        arrays_name = f"arrays-{self.step_count}.npz"
        atomic.write_npz(folder / arrays_name, **arrays)
        state = {
            "version": CHECKPOINT_VERSION, "step": self.step_count, "wall_time_s": self.wall_time_s,
            "scenario_digest": self.scenario.digest, "rng": self.rng.bit_generator.state,
            "env": env_state, "metrics": metrics_state, "arrays": arrays_name,
        }
        atomic.write_json(folder / "state.json", state)  # written last: marks the checkpoint complete
        for old in folder.glob("arrays*.npz"):
            if old.name != arrays_name:
                old.unlink(missing_ok=True)
        self._restore(folder)

    def _restore(self, folder: Path) -> None:
        from formation.safeload import UnreadableFile, read_json, read_npz

        try:
            state = read_json(folder / "state.json")
            if not isinstance(state, dict):
                raise RunFolderError(f"{folder / 'state.json'}: not a checkpoint (expected a JSON object)")
            if state.get("version") != CHECKPOINT_VERSION:
                raise RunFolderError(f"{folder / 'state.json'}: checkpoint version {state.get('version')!r}, expected {CHECKPOINT_VERSION}")
            if state.get("scenario_digest") != self.scenario.digest:
                raise RunFolderError(f"{folder / 'state.json'}: checkpoint belongs to another scenario than {self.out_dir / 'scenario.yaml'}")
            name = state.get("arrays", "arrays.npz")
            if not isinstance(name, str) or Path(name).name != name:
                raise RunFolderError(f"{folder / 'state.json'}: arrays must name a file in {folder}, got {name!r}")
            arrays = read_npz(folder / name)
        except UnreadableFile as error:
            raise RunFolderError(f"unreadable checkpoint: {error}") from None
        if "checkpoint/step" in arrays and int(arrays["checkpoint/step"]) != state.get("step"):
            raise RunFolderError(f"{folder / name}: holds step {int(arrays['checkpoint/step'])}, state.json says {state.get('step')!r}")
        try:
            for agent_id, agent in self.agents.items():
                agent.learner.theta = arrays[f"{agent_id}/theta"]
                agent.learner.w = arrays[f"{agent_id}/w"]
                agent.learner.set_traces(arrays[f"{agent_id}/traces"])
            faults = {k[7:]: v for k, v in arrays.items() if k.startswith("faults/")}
            if faults:  # before the env: its set_state senses through the faults
                self.env.faults.set_state(faults)
            self.env.set_state(state["env"], {k[4:]: v for k, v in arrays.items() if k.startswith("env/")})
            self.metrics.set_state(state["metrics"], {k[8:]: v for k, v in arrays.items() if k.startswith("metrics/")})
            self.rng.bit_generator.state = state["rng"]
            self.step_count = int(state["step"])
            self.wall_time_s = float(state["wall_time_s"])
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as error:
            raise RunFolderError(f"{folder}: checkpoint does not fit {self.out_dir / 'scenario.yaml'} ({type(error).__name__}: {error})") from None
        self.state_index = self.env.state_index
        self.true_index = self.env.true_index

    @classmethod
    def resume(cls, run_dir: str | Path, **kwargs) -> Trainer:
        run_dir = Path(run_dir)
        if not run_dir.is_dir():
            raise RunFolderError(f"{run_dir}: no such run folder")
        for name in ("scenario.yaml", "checkpoint/state.json"):
            if not (run_dir / name).is_file():
                raise RunFolderError(f"{run_dir}: not a resumable run folder ({name} is missing)")
        trainer = cls(load_scenario(run_dir / "scenario.yaml"), run_dir, **kwargs)
        trainer.env.reset(seed=trainer.scenario.run.seed)
        trainer._restore(run_dir / "checkpoint")
        trainer._begin()
        return trainer


def with_run_overrides(scenario: Scenario, *, steps: int | None = None, seed: int | None = None) -> Scenario:
    overrides = {}
    if steps is not None:
        overrides["run.steps"] = steps
    if seed is not None:
        overrides["run.seed"] = seed
    return scenario.with_overrides(overrides) if overrides else scenario


class _Interrupt:
    """Turns the first Ctrl-C (SIGINT) into a flag the loop checks; a second one aborts."""

    def __init__(self) -> None:
        self.flag = False
        self._previous = None

    def _handle(self, signum, frame) -> None:
        if self.flag:
            raise KeyboardInterrupt
        self.flag = True

    def __enter__(self) -> _Interrupt:
        try:
            self._previous = signal.signal(signal.SIGINT, self._handle)
        except ValueError:  # not the main thread
            self._previous = None
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


class _progress:
    """tqdm bar with steps/s and the live windowed 3x3 share of each follower."""

    def __init__(self, total: int, initial: int, *, enabled: bool) -> None:
        self.bar = None
        self.last = initial
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit="step", unit_scale=True, dynamic_ncols=True, smoothing=0.1)

    def update(self, step: int, shares: dict[str, float]) -> None:
        if self.bar is None:
            return
        self.bar.update(step - self.last)
        self.last = step
        self.bar.set_postfix_str(" ".join(f"f{agent.rsplit('_', 1)[-1]}={share:.0%}" for agent, share in shares.items()), refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()

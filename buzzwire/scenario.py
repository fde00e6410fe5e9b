"""Buzz-wire training scenarios: a frozen pydantic schema read through formation.yamlconfig.

`load_scenario(path)` returns a :class:`Scenario` or raises ``ConfigError`` whose lines read
``file:line:column: field: message``. Sections: ``env`` (every BuzzWireEnv keyword, Table C.3
defaults), ``learner`` (GQ(lambda) and the tiling) and ``run`` (steps, seed, validation).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from buzzwire.config import BuzzWireConfig
from formation.yamlconfig import ConfigError, load_model

__all__ = ["ConfigError", "EnvSection", "LearnerSection", "RunSection", "Scenario", "load_scenario"]


TilingName = Literal["concat", "joint", "joint_theta", "joint_pairs", "concat_joint_pairs", "singles_joint_pairs"]
"""The names of buzzwire.tiling.TILINGS (a test keeps them in step)."""


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)


class EnvSection(_Frozen):
    """Every BuzzWireEnv keyword (Table C.3 names and defaults); checked again by BuzzWireConfig."""

    amp_max: float = 10.0
    """a_max: maximum amplitude of the sine wires."""
    diameter: float = 10.0
    """d_loop: diameter of the loop."""
    distance_roi: float = 5.0
    """d_roi: radius of the half circle ahead of the loop that defines phi."""
    eval_episodes: int | None = None
    """Number of fixed validation wires (the training env itself always draws fresh wires)."""
    goal: float = 100.0
    """d_goal: distance from the start to the finish."""
    length: float = 1.0
    """t_loop: thickness of the loop."""
    n_checkpoints: int = 1
    """Number of checkpoints between start and goal."""
    n_ele_wall: int = 1000
    """Number of points of the two end walls."""
    n_ele_wire: int = 1000
    """Number of points of a generated wire."""
    n_enc_angle: int = 11
    """One-hot segments of phi."""
    n_enc_circle: int = 21
    """One-hot segments of theta."""
    n_enc_line: int = 9
    """One-hot segments of each edge BD, AC."""
    n_waves_max: float = 2.0
    """Maximum number of sine periods over the goal distance."""
    obs_ele_h: int = 32
    """Camera image height, pixels (image variants only)."""
    obs_ele_w: int = 32
    """Camera image width, pixels (image variants only)."""
    obs_pixel_size_h: float = 1.0
    """World height of one camera pixel (image variants only)."""
    obs_pixel_size_w: float = 1.0
    """World width of one camera pixel (image variants only)."""
    percent_sine: float = 0.5
    """Probability that a 'switched' wire is a sine wire."""
    reset_mode: Literal["prev_pos", "checkpoint", "start"] = "prev_pos"
    """Where the loop goes after a hit."""
    reward_checkpoint: float = 0.0
    """Reward the first time each checkpoint is reached."""
    reward_finish: float = 1000.0
    """Reward for reaching the finish without a hit."""
    reward_hit: float = -100.0
    """Reward of a move that hits the wire or a wall."""
    reward_progress: float = 0.0
    """Progress reward (policy A: 2000, policy B: 0)."""
    seed: int | None = None
    """If set, every training episode uses the single wire of this seed."""
    thickness: float = 1.0
    """r_wire: radius of the wire."""
    theta_step: float = math.pi / 36.0
    """Rotation of one rotating action, rad."""
    wire_set: str = "switched"
    """'sine', 'corner', 'switched' or a named wire."""
    x_step: float = 1.0
    """Longitudinal translation of one action."""
    y_step: float = 1.0
    """Lateral translation of one action."""
    frame: Literal["local", "global"] = "local"
    """Moves in the loop frame (v3) or the global frame (v1)."""
    observation: Literal["features"] = "features"
    """GQ(lambda) trains on the one-hot features only."""
    roi_end: Literal["last_point", "extended"] = "last_point"
    """Where phi looks once the wire ends inside the ROI disc: its last point, or the last segment continued (not in Table C.3)."""

    @model_validator(mode="after")
    def _valid_env(self) -> EnvSection:
        BuzzWireConfig(**self.model_dump())  # the env's own checks (ValueError -> file:line)
        return self

    def config(self) -> BuzzWireConfig:
        """The validated env parameters."""
        return BuzzWireConfig(**self.model_dump())


class LearnerSection(_Frozen):
    """Epsilon-greedy Greedy-GQ(lambda) over a tiling of the one-hot features."""

    tiling: TilingName = "concat"
    """Feature tiling: a name in buzzwire.tiling.TILINGS."""
    alpha: float = Field(0.1, gt=0.0, le=1.0)
    """Step size at step 0, divided by the number of tilings (each active feature has value 1)."""
    alpha_end: float | None = Field(None, gt=0.0, le=1.0)
    """Step size from alpha_decay_steps on (None = constant alpha); linear in between."""
    alpha_decay_steps: int = Field(0, ge=0)
    """Steps of the linear step-size decay."""
    eta: float = Field(0.0, ge=0.0)
    """Relative step size of the secondary weights w (0 = Watkins' Q(lambda))."""
    lam: float = Field(0.9, ge=0.0, le=1.0)
    """Trace decay lambda."""
    gamma: float = Field(0.99, ge=0.0, le=1.0)
    """Discount gamma (0 on the finish)."""
    epsilon_start: float = Field(1.0, ge=0.0, le=1.0)
    """Behaviour epsilon at step 0."""
    epsilon_end: float = Field(0.05, ge=0.0, le=1.0)
    """Behaviour epsilon from epsilon_decay_steps on."""
    epsilon_decay_steps: int = Field(100_000, ge=0)
    """Steps of the linear epsilon decay."""
    target_epsilon: float = Field(0.0, ge=0.0, le=1.0)
    """Epsilon of the target policy (0 = greedy target, Greedy-GQ(lambda))."""
    exclude_noop: bool = True
    """Never take action 13, the no-op (0, 0, 0): see docs/buzzwire-training.md."""
    exclude_backward: bool = False
    """Never take the 9 actions that move backwards (-u, Table C.4 rows with i_u = 0): see docs/buzzwire-training.md."""
    exclude_diagonal: bool = False
    """Never take the 12 combined translations (u and w both nonzero, Table C.4's 1/sqrt(2) moves)."""
    exclude_turning_translation: bool = False
    """Never take the 16 moves that translate and turn at once: with the two above, 5 pure moves are left (forward, sideways, turn)."""
    hit_memory: bool = False
    """After a hit, the state also holds the action that hit (one extra row per action): see docs/buzzwire-training.md."""
    shield: float | None = Field(None, gt=0.0, lt=1.0)
    """Learned safety filter: leave out of the greedy choice an action whose counted hit rate in its d_BD x d_AC x phi cell exceeds this, and the actions that already hit from the current pose (None = off; docs/buzzwire-training.md)."""
    hit_reward: float | None = Field(None, le=0.0)
    """The reward the learner learns from on a step that hits, in place of the env's reward_hit (None = the env's): a learner-side cost; returns and metrics stay the env's (docs/buzzwire-training.md)."""
    hit_terminal: bool = False
    """The learner treats a hit as the end of its episode (no bootstrap from the pose it stays at, traces cleared); the env goes on as before (docs/buzzwire-training.md)."""
    action_gap: float = Field(0.0, ge=0.0, lt=1.0)
    """Advantage learning (Baird 1999; Bellemare et al. 2016): the update's reward is lowered by this times max_b Q(s, b) - Q(s, a), which leaves the greedy action's target as it is and widens the gaps to the others (0 = off; docs/buzzwire-training.md)."""
    initial_q: float = 0.0
    """Initial value of every theta entry, divided by the number of tilings (Q at start)."""
    average_start: int | None = Field(None, ge=0)
    """Iterate (Polyak) averaging of theta from this training step on (None = off): validation, selection and the saved weights use the average, learning the raw theta (buzzwire/averaging.py)."""
    average_horizon: int | None = Field(None, ge=1)
    """None: uniform mean of the iterates since average_start; N: theta_bar += (theta - theta_bar) / min(n, N)."""

    @model_validator(mode="after")
    def _horizon_needs_start(self) -> LearnerSection:
        if self.average_horizon is not None and self.average_start is None:
            raise ValueError("average_horizon needs average_start")
        return self

    def step_size(self, step: int) -> float:
        """Step size (before the division by the number of tilings) at a training step."""
        if self.alpha_end is None:
            return self.alpha
        if step >= self.alpha_decay_steps:
            return self.alpha_end
        return self.alpha + (self.alpha_end - self.alpha) * step / self.alpha_decay_steps

    def epsilon(self, step: int) -> float:
        """Behaviour epsilon at a training step (linear from start to end, then constant)."""
        if step >= self.epsilon_decay_steps:
            return self.epsilon_end
        return self.epsilon_start + (self.epsilon_end - self.epsilon_start) * step / self.epsilon_decay_steps


class RunSection(_Frozen):
    """Length, seed and validation of a training run."""

    steps: int = Field(500_000, ge=1)
    """Training env steps."""
    seed: int = 0
    """Seed of the training env's wires and of the behaviour policy."""
    validation_interval: int = Field(50_000, ge=1)
    """Greedy validation every this many training steps (and at the end)."""
    validation_episodes: int | None = Field(None, ge=1)
    """Validation wires per validation (default: env.eval_episodes, else 100)."""
    keep_best: bool = True
    """Keep the weights of the validation point that did best on the selection wires (not the validation set)."""
    selection_episodes: int = Field(100, ge=1)
    """Number of selection wires (drawn like the validation set, from another seed)."""
    selection_finalists: int = Field(0, ge=0)
    """With keep_best: after training, re-score this many best points (ties: the later point) on the selection wires plus selection_final_episodes more, and keep the best of them (0 = off: the best point on the selection wires)."""
    selection_final_episodes: int = Field(500, ge=1)
    """Extra selection wires of the final round (the selection set continued)."""
    selection_finish_episodes: int = Field(0, ge=0)
    """With selection_finalists: the final round also plays this many episodes per finalist from finish starts (just before the goal, as buzzwire eval --wire finish:N) on selection wires, counted with the others (0 = off)."""
    selection_raw: bool = False
    """With keep_best and learner.average_start: once the average has begun, also offer each validation point's raw theta (scored on the selection wires only) as a candidate for the kept weights."""
    selection_shorter: bool = False
    """With keep_best: between points of equal finishes, episodes with hits and mean return, prefer the shorter mean episode length (before the later step)."""
    exploring_starts: float = Field(0.0, ge=0.0, le=1.0)
    """Probability that a training episode (after the first) starts at a random point along the wire (buzzwire/starts.py); validation always starts at the origin."""
    start_lateral: float = Field(2.0, ge=0.0)
    """Exploring starts: the loop is shifted sideways from the wire by U(-start_lateral, start_lateral)."""
    start_heading: float = Field(math.radians(20.0), ge=0.0, le=math.pi)
    """Exploring starts: the loop is turned from the wire's local heading by U(-start_heading, start_heading) rad."""
    start_window: float | None = Field(None, gt=0.0)
    """Exploring starts: draw the start point among those at most this far (arc length) before the goal (default: the whole wire before it)."""
    recorded_episodes: int = Field(3, ge=0)
    """Validation episodes logged to validation.rrd at the final validation."""
    max_episode_steps: int = Field(400, ge=1)
    """Episode step limit (thesis Sec. 4.4: 400)."""


class Scenario(_Frozen):
    """A buzz-wire training scenario."""

    env: EnvSection = EnvSection()
    """BuzzWireEnv keywords."""
    learner: LearnerSection = LearnerSection()
    """GQ(lambda) settings."""
    run: RunSection = RunSection()
    """Run length and validation."""

    @model_validator(mode="after")
    def _starts_inside_the_loop(self) -> Scenario:
        inside = self.env.diameter / 2.0 - self.env.thickness  # the farthest the wire can sit from the loop's axis
        if self.run.exploring_starts and self.run.start_lateral >= inside:
            raise ValueError(f"run.start_lateral must be below diameter / 2 - thickness = {inside:g}, got {self.run.start_lateral:g}")
        return self

    @property
    def n_validation(self) -> int:
        """Number of validation wires."""
        if self.run.validation_episodes is not None:
            return self.run.validation_episodes
        return self.env.eval_episodes or 100


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file (ConfigError with file:line:col on bad input)."""
    return load_model(Scenario, path)


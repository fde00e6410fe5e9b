"""`GQAgent`: log state grid + uniform action grid + `GQLambda` + ε-greedy / greedy policies.

States are `(distance_error, angular_error)` pairs (m, rad) or a precomputed state index
(`int`, from `agent.state_index(...)`). Actions are action-grid indices; `wheel_speeds(a)`
gives the (left, right) tile-centre wheel speeds in m/s. No RNG is stored: `act` takes one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from os import PathLike

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formation.learners.gq_lambda import GQLambda
from formation.learners.kernels import EXPLORE, act_first, learn_one_hot, scratch_floats, scratch_ints
from formation.learners.persistence import read_agent_file, write_agent_file
from formation.learners.policies import max_ties, sample_epsilon_greedy
from formation.learners.profiles import PROFILES, Profile

State = tuple[float, float] | ArrayLike | int
"""A continuous (distance_error, angular_error) pair, or a precomputed state index."""


@dataclass(frozen=True)
class AgentConfig:
    """Hyper-parameters of a `GQAgent` (saved with its weights)."""

    alpha: float = 0.1
    """Step size α of θ (one-hot features: one active feature, so no 1/m scaling needed)."""
    eta: float = 1.0
    """Relative step size η of the secondary weights w (β = αη); 0 gives Watkins' Q(λ)."""
    gamma: float = 0.9
    """Default discount γ of non-terminal transitions."""
    lam: float = 0.8
    """Default trace decay λ."""
    epsilon: float = 0.1
    """Exploration rate ε of the ε-greedy behaviour policy."""
    target_epsilon: float = 0.0
    """ε of the target policy; 0 = greedy target (Greedy-GQ(λ)), ties split evenly."""
    trace_threshold: float = 0.0
    """Trace entries with |e_i| <= this are dropped; 0 keeps results exact."""

    def __post_init__(self) -> None:
        for name in ("gamma", "lam", "epsilon", "target_epsilon"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")
        if not (self.alpha >= 0 and self.eta >= 0 and self.trace_threshold >= 0):
            raise ValueError("alpha, eta and trace_threshold must be >= 0")


class GQAgent:
    """One follower's learner: ε-greedy behaviour, greedy (or ε-greedy) target, GQ(λ) updates."""

    def __init__(
        self,
        profile: Profile | str = "full",
        config: AgentConfig | None = None,
        *,
        theta: ArrayLike | None = None,
        w: ArrayLike | None = None,
    ) -> None:
        self.profile = PROFILES[profile] if isinstance(profile, str) else profile
        self.config = AgentConfig() if config is None else config
        self.state_coder = self.profile.state_coder()
        self.action_coder = self.profile.action_coder()
        self.n_states = self.profile.n_states
        self.n_actions = self.profile.n_actions
        cfg = self.config
        self.learner = GQLambda(
            self.profile.n_features, cfg.alpha, cfg.eta, theta=theta, trace_threshold=cfg.trace_threshold
        )
        if w is not None:
            self.learner.w = w
        self._speeds = [self.action_coder.centre(a) for a in range(self.n_actions)]
        self._rows_of: NDArray[np.float64] | None = None
        self._rows: list[NDArray[np.float64]] = []
        self._ties = scratch_ints(self.n_actions)  # scratch of the kernels
        self._values = scratch_floats(self.n_actions)

    # -- encoding ------------------------------------------------------------------------------
    def state_index(self, state: State) -> int:
        """State-grid index of a (distance_error, angular_error) pair, or a checked precomputed index."""
        if isinstance(state, (int, np.integer)):
            if not 0 <= state < self.n_states:
                raise IndexError(f"state index {state} outside [0, {self.n_states})")
            return int(state)
        distance_error, angular_error = state
        return self.state_coder.index(float(distance_error), float(angular_error))

    def wheel_speeds(self, action: int) -> tuple[float, float]:
        """(left, right) wheel speeds (m/s) of an action index (its tile centre)."""
        return self._speeds[action]

    def _row(self, s: int) -> NDArray[np.float64]:
        """θ's slice for state s (a view; rebuilt if `learner.theta` was reassigned)."""
        theta = self.learner.theta
        if self._rows_of is not theta:
            self._rows = list(theta.reshape(self.n_states, self.n_actions))
            self._rows_of = theta
        return self._rows[s]

    # -- acting --------------------------------------------------------------------------------
    def q_values(self, state: State) -> NDArray[np.float64]:
        """Q(state, a) for every action (a copy)."""
        return self._row(self.state_index(state)).copy()

    def greedy_action(self, state: State) -> int:
        """Action with the largest Q; ties go to the lowest index (deterministic)."""
        q = self._row(self.state_index(state)).tolist()
        return q.index(max(q))

    def act(self, state: State, rng: np.random.Generator) -> int:
        """Draw an action from the ε-greedy behaviour policy (ties of the greedy part split evenly)."""
        q = self._row(self.state_index(state)).tolist()
        return sample_epsilon_greedy(q, self.config.epsilon, rng)

    # -- learning ------------------------------------------------------------------------------
    def _probability(self, ties: list[int], action: int, epsilon: float) -> float:
        """ε-greedy probability of `action` given the tied greedy actions."""
        p = epsilon / self.n_actions
        if action in ties:
            p += (1.0 - epsilon) / len(ties)
        return p

    def learn(
        self,
        state: State,
        action: int,
        reward: float,
        next_state: State | None,
        *,
        terminal: bool = False,
        gamma: float | None = None,
        lam: float | None = None,
        interest: float = 1.0,
    ) -> float:
        """One GQ(λ) update for the transition (S, A, R, S'); returns δ.

        ρ = π(A|S)/b(A|S) from the current θ; φ̄ from the target policy at S'. `gamma` and `lam`
        default to the config. Terminal: γ = 0 (S' ignored, may be None) and the traces are reset
        after the update.
        """
        cfg = self.config
        n_actions = self.n_actions
        lam = cfg.lam if lam is None else lam
        gamma = 0.0 if terminal else (cfg.gamma if gamma is None else gamma)
        s = self.state_index(state)
        _, ties = max_ties(self._row(s).tolist())
        behaviour = self._probability(ties, action, cfg.epsilon)
        if behaviour <= 0.0:
            raise ValueError(f"action {action} has behaviour probability 0 in state {s}")
        rho = self._probability(ties, action, cfg.target_epsilon) / behaviour

        bar_idx: list[int] | tuple[int, ...]
        bar_val: list[float] | tuple[float, ...]
        if terminal:
            bar_idx, bar_val = (), ()
        else:
            base = self.state_index(next_state) * n_actions  # type: ignore[arg-type]
            _, next_ties = max_ties(self._row(base // n_actions).tolist())
            if cfg.target_epsilon != 0.0:
                bar_idx = list(range(base, base + n_actions))
                bar_val = [self._probability(next_ties, a, cfg.target_epsilon) for a in range(n_actions)]
            elif len(next_ties) == 1:
                bar_idx, bar_val = (base + next_ties[0],), (1.0,)
            else:
                bar_idx = [base + a for a in next_ties]
                bar_val = [1.0 / len(next_ties)] * len(next_ties)

        delta = self.learner.learn_sparse(
            (s * n_actions + action,), (1.0,), bar_idx, bar_val, lam, gamma, reward, rho, interest
        )
        if terminal:
            self.learner.reset_traces()
        return delta

    # -- fast path for training loops (same results as act / learn) --------------------------
    def act_index(self, s: int, rng: np.random.Generator) -> int:
        """`act` for a state index, unchecked (`kernels.act_first`): draws exactly what `act`
        draws and returns the same action."""
        ties = self._ties
        action = act_first(self.learner.theta, s, self.n_actions, self.config.epsilon, rng.random(), ties)
        if action >= 0:
            return action
        choices = self.n_actions if action == EXPLORE else -action - 1
        pick = min(int(rng.random() * choices), choices - 1)
        return pick if action == EXPLORE else int(ties[pick])

    def learn_index(self, s: int, action: int, reward: float, next_state: int, terminal: bool) -> float:
        """`learn(s, action, reward, next_state, terminal=terminal)` for state indices, unchecked
        except for the action's behaviour probability; default γ, λ and interest
        (`kernels.learn_one_hot`, the same arithmetic as `learn`). Returns δ."""
        cfg = self.config
        learner = self.learner
        delta = learn_one_hot(
            *learner.kernel_arrays(), s, action, reward,
            next_state, terminal, self.n_actions, learner.alpha, learner.eta, cfg.lam, cfg.gamma,
            cfg.epsilon, cfg.target_epsilon, learner.trace_threshold, self._ties, self._values,
        )
        if delta != delta:
            raise ValueError(f"action {action} has behaviour probability 0 in state {s}")
        return delta

    observe = learn
    """Alias of `learn` (one transition)."""

    def reset_episode(self) -> None:
        """Clear the eligibility traces (call at every episode start)."""
        self.learner.reset_traces()

    # -- persistence ---------------------------------------------------------------------------
    def save(self, path: str | PathLike[str]) -> None:
        """Write profile, tiling edges, hyper-parameters, θ and w to an npz file (no pickle)."""
        write_agent_file(
            path,
            profile=asdict(self.profile),
            config=asdict(self.config),
            edges={
                "state_distance_edges": self.state_coder.first.edges,
                "state_angle_edges": self.state_coder.second.edges,
                "action_wheel_edges": self.action_coder.first.edges,
            },
            theta=self.learner.theta,
            w=self.learner.w,
        )

    @classmethod
    def load(cls, path: str | PathLike[str]) -> GQAgent:
        """Read an agent written by `save`; wrong format version, shapes or edges raise ValueError."""
        stored = read_agent_file(path)
        profile = Profile(**stored.profile)
        agent = cls(profile, AgentConfig(**stored.config))
        expected = {
            "state_distance_edges": agent.state_coder.first.edges,
            "state_angle_edges": agent.state_coder.second.edges,
            "action_wheel_edges": agent.action_coder.first.edges,
        }
        for key, edges in expected.items():
            got = stored.edges[key]
            if got.shape != edges.shape or not np.allclose(got, edges, rtol=0.0, atol=1e-12):
                raise ValueError(f"{path}: stored {key} do not match profile {profile.name!r}")
        for name, array in (("theta", stored.theta), ("w", stored.w)):
            if array.shape != (profile.n_features,):
                raise ValueError(
                    f"{path}: {name} has shape {array.shape}, profile {profile.name!r} needs "
                    f"({profile.n_features},)"
                )
        agent.learner.theta = stored.theta
        agent.learner.w = stored.w
        return agent

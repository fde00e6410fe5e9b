"""The buzz-wire GQ(lambda) agent: tiled action values, epsilon-greedy acting, weights file.

Features of (s, a) are ``row * N_ACTIONS + a`` (value 1) for the active rows of a
:class:`buzzwire.tiling.FeatureTiler`, so theta reshaped to ``(n_rows, N_ACTIONS)`` holds Q
per row: ``Q(s, .) = sum of theta2d[rows]``. Learning is :class:`formation.learners.GQLambda`
(sparse traces); ``rho`` and ``phi_bar`` come from the target policy (greedy, ties split, or
epsilon-greedy with ``target_epsilon``). ``excluded_actions`` (e.g. the no-op 13) are never
taken: behaviour and target policies live on the other actions. Randomness only from the
Generator passed to ``act``.

``hit_memory``: the agent's state also holds the action of the previous step if that step hit
(one extra row per action, active only on the step after a hit). Under ``reset_mode:
prev_pos`` a hit leaves the pose, hence the observation, unchanged, so without it a greedy
policy that hits once repeats the same action until the step limit; with it Q can learn that
repeating the action that just hit hits again.
"""

from __future__ import annotations

import math
from os import PathLike

import numpy as np

from buzzwire.actions import N_ACTIONS
from buzzwire.tiling import TILINGS, FeatureTiler
from formation.learners import GQLambda, max_ties

FORMAT = "buzzwire.TiledGQAgent"
"""Value of the weights file's ``format`` key."""
FORMAT_VERSION = 1
"""Version of the weights file layout this code reads and writes."""


class TiledGQAgent:
    """Epsilon-greedy GQ(lambda) over tiled one-hot buzz-wire features."""

    def __init__(
        self,
        tiler: FeatureTiler,
        *,
        alpha: float,
        eta: float,
        gamma: float,
        lam: float,
        target_epsilon: float = 0.0,
        initial_q: float = 0.0,
        tiling_name: str = "",
        excluded_actions: tuple[int, ...] = (),
        hit_memory: bool = False,
    ) -> None:
        if any(not 0 <= a < N_ACTIONS for a in excluded_actions) or len(set(excluded_actions)) >= N_ACTIONS:
            raise ValueError(f"excluded_actions must be distinct actions in [0, {N_ACTIONS}) and leave at least one")
        self.excluded_actions = tuple(sorted(set(excluded_actions)))
        self.actions = [a for a in range(N_ACTIONS) if a not in self.excluded_actions]
        """The actions the agent may take (behaviour and target); the env's other actions never."""
        self.tiler = tiler
        self.tiling_name = tiling_name
        self.n_tilings = len(tiler.tilings)
        self.gamma = float(gamma)
        self.lam = float(lam)
        self.target_epsilon = float(target_epsilon)
        self.hit_memory = bool(hit_memory)
        """Rows tiler.n_rows + a (a = the action that hit on the previous step) exist and are used."""
        n_features = (tiler.n_rows + (N_ACTIONS if self.hit_memory else 0)) * N_ACTIONS
        theta = np.full(n_features, initial_q / self.n_tilings)
        theta[tiler.n_rows * N_ACTIONS :] = 0.0  # the hit-memory rows start neutral: Q(s) = initial_q after a hit too
        self.learner = GQLambda(n_features, alpha / self.n_tilings, eta, theta=theta)
        self._ones = [1.0] * self.n_tilings

    # -- values and actions -----------------------------------------------------------------
    def rows(self, observation: np.ndarray, hit_action: int | None = None) -> list[int]:
        """Active state rows of a one-hot observation; with ``hit_memory`` and ``hit_action`` (the
        action of the previous step, which hit) also the memory row ``tiler.n_rows + hit_action``."""
        rows = self.tiler.rows_of_observation(observation)
        if self.hit_memory and hit_action is not None:
            rows.append(self.tiler.n_rows + hit_action)
        return rows

    def q_values(self, rows: list[int]) -> list[float]:
        """Q(s, a) for all actions of the state with these active rows (-inf for excluded actions)."""
        theta = self.learner.theta  # read each call: assigning learner.theta replaces the array
        if len(rows) == 1:
            start = rows[0] * N_ACTIONS
            q = theta[start : start + N_ACTIONS].tolist()
        else:
            q = theta.reshape(-1, N_ACTIONS)[rows].sum(axis=0).tolist()
        for a in self.excluded_actions:
            q[a] = -math.inf  # never greedy, never in phi_bar
        return q

    def greedy_action(self, rows: list[int]) -> int:
        """Greedy action, ties to the lowest index (deterministic evaluation)."""
        q = self.q_values(rows)
        return q.index(max(q))

    def target_probability(self, ties: list[int], action: int) -> float:
        """pi(action | s) of the target policy given the greedy ties."""
        greedy = 1.0 / len(ties) if action in ties else 0.0
        if action in self.excluded_actions:
            return 0.0
        return self.target_epsilon / len(self.actions) + (1.0 - self.target_epsilon) * greedy

    def act(self, q: list[float], epsilon: float, rng: np.random.Generator) -> tuple[int, float]:
        """Sample the epsilon-greedy behaviour action for values ``q``; return (action, rho)."""
        _, ties = max_ties(q)
        if rng.random() < epsilon:
            action = self.actions[min(int(rng.random() * len(self.actions)), len(self.actions) - 1)]
        elif len(ties) == 1:
            action = ties[0]
        else:
            action = ties[min(int(rng.random() * len(ties)), len(ties) - 1)]
        greedy = 1.0 / len(ties) if action in ties else 0.0
        behaviour = epsilon / len(self.actions) + (1.0 - epsilon) * greedy
        return action, self.target_probability(ties, action) / behaviour

    def expected_next(self, rows: list[int], q: list[float]) -> tuple[list[int], list[float]]:
        """phi_bar = sum_a pi(a | s') phi(s', a) as sparse (indices, values)."""
        _, ties = max_ties(q)
        if self.target_epsilon == 0.0:
            actions = ties
            probs = [1.0 / len(ties)] * len(ties)
        else:
            actions = self.actions
            probs = [self.target_probability(ties, a) for a in actions]
        indices = [r * N_ACTIONS + a for r in rows for a in actions]
        return indices, probs * len(rows)

    # -- learning ---------------------------------------------------------------------------
    def learn(
        self,
        rows: list[int],
        action: int,
        reward: float,
        rho: float,
        next_rows: list[int] | None,
        next_q: list[float] | None,
    ) -> float:
        """One GQ(lambda) step for (s, a, r, s'); ``next_rows=None`` means s' is the finish (gamma 0)."""
        phi = [r * N_ACTIONS + action for r in rows]
        ones = self._ones if len(rows) == self.n_tilings else [1.0] * len(rows)  # + the hit-memory row
        if next_rows is None or next_q is None:
            return self.learner.learn_sparse(phi, ones, [], [], self.lam, 0.0, reward, rho)
        bar_idx, bar_val = self.expected_next(next_rows, next_q)
        return self.learner.learn_sparse(phi, ones, bar_idx, bar_val, self.lam, self.gamma, reward, rho)

    def set_step_size(self, alpha: float) -> None:
        """Set the step size (divided by the number of tilings, as at construction)."""
        self.learner.alpha = alpha / self.n_tilings

    def reset_episode(self) -> None:
        """Clear the eligibility traces (episode start)."""
        self.learner.reset_traces()

    # -- weights file -----------------------------------------------------------------------
    def save(self, path: str | PathLike[str], **extra: str) -> None:
        """Write the versioned npz weights file (no pickle); ``extra`` strings are stored too."""
        tilings = np.full((self.n_tilings, len(self.tiler.sizes)), -1, dtype=np.int64)
        for t, tiling in enumerate(self.tiler.tilings):
            tilings[t, : len(tiling)] = tiling
        with open(path, "wb") as handle:
            np.savez(
                handle,
                format=np.array(FORMAT),
                format_version=np.array(FORMAT_VERSION),
                tiling_name=np.array(self.tiling_name),
                sizes=np.array(self.tiler.sizes, dtype=np.int64),
                tilings=tilings,
                n_actions=np.array(N_ACTIONS),
                excluded_actions=np.array(self.excluded_actions, dtype=np.int64),
                hit_memory=np.array(self.hit_memory),
                alpha=np.array(self.learner.alpha * self.n_tilings),
                eta=np.array(self.learner.eta),
                gamma=np.array(self.gamma),
                lam=np.array(self.lam),
                target_epsilon=np.array(self.target_epsilon),
                theta=self.learner.theta,
                w=self.learner.w,
                **{f"extra.{k}": np.array(v) for k, v in extra.items()},
            )

    @classmethod
    def load(cls, path: str | PathLike[str]) -> tuple[TiledGQAgent, dict[str, str]]:
        """Read a weights file; return the agent and its ``extra`` strings. ValueError if unusable."""
        try:
            data = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as error:
            raise ValueError(f"{path}: not a weights file ({error})") from None
        with data:
            if "format" not in data.files or str(data["format"]) != FORMAT:
                raise ValueError(f"{path}: not a {FORMAT} weights file")
            version = int(data["format_version"])
            if version != FORMAT_VERSION:
                raise ValueError(f"{path}: format version {version}, this code reads version {FORMAT_VERSION}")
            if int(data["n_actions"]) != N_ACTIONS:
                raise ValueError(f"{path}: {int(data['n_actions'])} actions, the env has {N_ACTIONS}")
            sizes = tuple(int(s) for s in data["sizes"])
            tilings = tuple(tuple(int(k) for k in row if k >= 0) for row in data["tilings"])
            tiler = FeatureTiler(sizes, tilings)
            name = str(data["tiling_name"])
            if name in TILINGS and TILINGS[name] != tilings:
                raise ValueError(f"{path}: tiling {name!r} does not match its stored blocks {tilings}")
            agent = cls(
                tiler,
                alpha=float(data["alpha"]),
                eta=float(data["eta"]),
                gamma=float(data["gamma"]),
                lam=float(data["lam"]),
                target_epsilon=float(data["target_epsilon"]),
                tiling_name=name,
                excluded_actions=tuple(int(a) for a in data["excluded_actions"]),
                hit_memory="hit_memory" in data.files and bool(data["hit_memory"]),  # absent: written before it existed
            )
            if data["theta"].shape != agent.learner.theta.shape or data["w"].shape != agent.learner.w.shape:
                raise ValueError(f"{path}: weights of shape {data['theta'].shape}, expected {agent.learner.theta.shape}")
            agent.learner.theta[:] = data["theta"]
            agent.learner.w[:] = data["w"]
            extra = {k.removeprefix("extra."): str(data[k]) for k in data.files if k.startswith("extra.")}
        return agent, extra

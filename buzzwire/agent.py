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

``shield`` (a probability, or None): a learned safety filter beside Q. The agent counts, per
cell of the joint grid d_BD x d_AC x phi (the tiler must contain that tiling) and action, how
often the action was tried there and how often it hit (:meth:`record_outcome`, called by the
training loop); an action whose estimated hit probability ``hits / (tries + SHIELD_PRIOR)``
exceeds ``shield`` is left out of that state's greedy choice and target policy, and so are the
actions that already hit from the current pose (``pose_hits``, kept by the caller: under
``prev_pos`` a hit leaves the pose unchanged, so repeating such a move hits again for
certain); one action always stays. Exploration still draws from every allowed action, so the
counts keep coming in. Q learns the value of the shielded greedy policy; rewards are the env's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from os import PathLike

import numpy as np

from buzzwire.actions import N_ACTIONS
from buzzwire.tiling import TILINGS, FeatureTiler
from formation.learners import GQLambda, max_ties

FORMAT = "buzzwire.TiledGQAgent"
"""Value of the weights file's ``format`` key."""
FORMAT_VERSION = 1
"""Version of the weights file layout this code reads and writes."""
SHIELD_PRIOR = 10.0
"""Pseudo-tries of the shield's hit-probability estimate: one hit in its first try reads 1 / 11."""
SHIELD_TILING = (0, 1, 3)
"""The joint grid d_BD x d_AC x phi whose cells the shield counts in."""


class StepMemory:
    """What the agent remembers of its own last steps: the previous action if it hit
    (``hit_action``, for ``hit_memory``) and the actions that hit from the current pose since
    the loop last moved (``pose_hits``, for the shield). Reset at every episode start."""

    def __init__(self, pose: tuple[float, ...] | None = None) -> None:
        self.reset(pose)

    def reset(self, pose: tuple[float, ...] | None) -> None:
        """Forget everything; ``pose`` is the loop pose at the episode start."""
        self.hit_action: int | None = None
        self.pose_hits: list[int] = []
        self.pose = pose

    def update(self, action: int, hit: bool, pose: tuple[float, ...]) -> None:
        """After a step: ``action`` taken, whether it ``hit``, the loop ``pose`` now (info["loop_pose"])."""
        self.hit_action = action if hit else None
        if pose != self.pose:
            self.pose_hits = []  # moved (or sent back by another reset_mode): a new pose
        elif hit:
            self.pose_hits.append(action)
        self.pose = pose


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
        shield: float | None = None,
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
        self.shield = None if shield is None else float(shield)
        """Hit-probability threshold of the safety filter (None = off)."""
        if self.shield is not None:
            if not 0.0 < self.shield < 1.0:
                raise ValueError(f"shield must be a probability in (0, 1), got {shield}")
            if SHIELD_TILING not in tiler.tilings:
                raise ValueError(f"shield needs the joint tiling {SHIELD_TILING} (d_BD x d_AC x phi) among the tilings")
        self._shield_tiling = tiler.tilings.index(SHIELD_TILING) if self.shield is not None else None
        cells = 0 if self._shield_tiling is None else tiler.tiling_sizes[self._shield_tiling]
        self.shield_tries = np.zeros((cells, N_ACTIONS))
        """Shield counts: how often each action was tried in each joint cell."""
        self.shield_hits = np.zeros((cells, N_ACTIONS))
        """Shield counts: how often that try hit."""

    # -- values and actions -----------------------------------------------------------------
    def rows(self, observation: np.ndarray, hit_action: int | None = None) -> list[int]:
        """Active state rows of a one-hot observation; with ``hit_memory`` and ``hit_action`` (the
        action of the previous step, which hit) also the memory row ``tiler.n_rows + hit_action``."""
        rows = self.tiler.rows_of_observation(observation)
        if self.hit_memory and hit_action is not None:
            rows.append(self.tiler.n_rows + hit_action)
        return rows

    def q_values(self, rows: list[int], pose_hits: Sequence[int] = ()) -> list[float]:
        """Q(s, a) for all actions of the state with these active rows (-inf for excluded and
        shielded actions); ``pose_hits``: the actions that hit from this same pose since the
        loop last moved (the shield leaves them out; ignored without a shield)."""
        theta = self.learner.theta  # read each call: assigning learner.theta replaces the array
        if len(rows) == 1:
            start = rows[0] * N_ACTIONS
            q = theta[start : start + N_ACTIONS].tolist()
        else:
            q = theta.reshape(-1, N_ACTIONS)[rows].sum(axis=0).tolist()
        for a in self.excluded_actions:
            q[a] = -math.inf  # never greedy, never in phi_bar
        if self.shield is not None:
            for a in self.shielded_actions(rows, pose_hits):
                q[a] = -math.inf
        return q

    # -- the shield -------------------------------------------------------------------------
    def _shield_cell(self, rows: list[int]) -> int:
        return rows[self._shield_tiling] - self.tiler.offsets[self._shield_tiling]

    def hit_probabilities(self, rows: list[int]) -> np.ndarray:
        """The shield's estimated hit probability of every action in this state's joint cell."""
        cell = self._shield_cell(rows)
        return self.shield_hits[cell] / (self.shield_tries[cell] + SHIELD_PRIOR)

    def shielded_actions(self, rows: list[int], pose_hits: Sequence[int] = ()) -> list[int]:
        """Allowed actions the shield leaves out here: estimated hit probability above ``shield``,
        and those that already hit from this pose; never all of them (the safest untried one
        stays, else the safest)."""
        p = self.hit_probabilities(rows)
        out = [a for a in self.actions if p[a] > self.shield or a in pose_hits]
        if len(out) == len(self.actions):
            untried = [a for a in self.actions if a not in pose_hits] or self.actions
            out.remove(min(untried, key=lambda a: p[a]))
        return out

    def record_outcome(self, rows: list[int], action: int, hit: bool) -> None:
        """Count one try of ``action`` in the state with these rows, and whether it hit (shield only)."""
        if self.shield is not None:
            cell = self._shield_cell(rows)
            self.shield_tries[cell, action] += 1.0
            self.shield_hits[cell, action] += hit

    def greedy_action(self, rows: list[int], pose_hits: Sequence[int] = ()) -> int:
        """Greedy action, ties to the lowest index (deterministic evaluation)."""
        q = self.q_values(rows, pose_hits)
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
                shield=np.array(np.nan if self.shield is None else self.shield),
                shield_tries=self.shield_tries,
                shield_hits=self.shield_hits,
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
                shield=_optional_float(data, "shield"),
            )
            if data["theta"].shape != agent.learner.theta.shape or data["w"].shape != agent.learner.w.shape:
                raise ValueError(f"{path}: weights of shape {data['theta'].shape}, expected {agent.learner.theta.shape}")
            agent.learner.theta[:] = data["theta"]
            agent.learner.w[:] = data["w"]
            if agent.shield is not None:
                if data["shield_tries"].shape != agent.shield_tries.shape or data["shield_hits"].shape != agent.shield_hits.shape:
                    raise ValueError(f"{path}: shield counts of shape {data['shield_tries'].shape}, expected {agent.shield_tries.shape}")
                agent.shield_tries[:] = data["shield_tries"]
                agent.shield_hits[:] = data["shield_hits"]
            extra = {k.removeprefix("extra."): str(data[k]) for k in data.files if k.startswith("extra.")}
        return agent, extra


def _optional_float(data: np.lib.npyio.NpzFile, key: str) -> float | None:
    """A float entry of a weights file that may be absent (older file) or NaN (off): None then."""
    if key not in data.files:
        return None
    value = float(data[key])
    return None if math.isnan(value) else value

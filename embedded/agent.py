"""`Runtime`: one control step on the robot (calibrate -> estimate -> tile -> act [-> learn]).

Each `step(raw_intensities)`:
1. converts the 8 readings to distances with the file's calibration;
2. estimates (distance_error, angular_error, lost) with the pinned estimator;
3. when learning and a previous (state, action) exists: computes the robot's reward for the
   new state, `phi_bar` under the target policy (gamma = 0 and no phi_bar when lost) and runs one
   sparse GQ(lambda) step with the previous action's rho;
4. lost: ends the episode (traces reset) and returns (0, 0): the robot waits, motors stopped;
   otherwise picks the epsilon-greedy action of the state and returns its wheel speeds (steps/s).
"""

from __future__ import annotations

import copy
import random
from typing import Any, Dict, List, Optional, Sequence, Tuple

from embedded import weights as weights_file
from embedded.calibration import Calibration
from embedded.estimator import Estimator
from embedded.gq import GQLambda
from embedded.policy import choose_action, greedy_action, importance_ratio, target_features
from embedded.reward import reward
from embedded.tiling import StateGrid, tiling_from_spec

TRACE_THRESHOLD = 1e-12
"""Traces at or below this magnitude are dropped on the robot (keeps the trace dict small)."""


class Runtime:
    """The robot-side agent built from a validated weights document (a plain dict)."""

    def __init__(
        self,
        weights_doc: Dict[str, Any],
        *,
        learn: bool = False,
        epsilon: Optional[float] = None,
        rng: Optional[random.Random] = None,
    ):
        doc = weights_file.validate(weights_doc, check_sum=False)  # load() checked the file checksum
        self._doc = doc
        self.learning = learn
        hyper = doc["hyper"]
        self.epsilon = float(hyper["epsilon"] if learn else 0.0) if epsilon is None else float(epsilon)
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError("epsilon must be in [0, 1], got %r" % (self.epsilon,))
        self.rng = rng if rng is not None else random.Random(0)
        self.calibration = Calibration.from_dict(doc["calibration"])
        self.estimator = Estimator.from_dict(doc["estimator"])
        tilings = doc["state_tiling"]
        self.grid = StateGrid(tiling_from_spec(tilings["distance"]), tiling_from_spec(tilings["angle"]))
        self.actions_steps = [(int(l), int(r)) for l, r in doc["actions"]["steps_per_s"]]
        self.n_actions = len(self.actions_steps)
        self.learner = GQLambda(
            self.grid.n_states * self.n_actions,
            hyper["alpha"],
            hyper["eta"],
            theta=doc["theta"],
            w=doc["w"],
            trace_threshold=TRACE_THRESHOLD,
        )
        self.lam = float(hyper["lambda"])
        self.gamma = float(hyper["gamma"])
        self.target = hyper["target"]
        self.target_epsilon = float(hyper["epsilon"])
        """Epsilon of an epsilon-greedy target: the file's, whatever the behaviour's (`--epsilon`)."""
        self._reward_params = dict(doc["reward"])
        self._previous: Optional[Tuple[int, float]] = None
        self.steps = 0
        """Control steps taken."""
        self.lost_steps = 0
        """Steps on which the robot in front was lost."""
        self.updates = 0
        """GQ(lambda) updates made."""
        self.reward_sum = 0.0
        """Sum of the rewards of all updates."""
        self.last: Tuple[float, float, bool, int, int] = (0.0, 0.0, True, -1, -1)
        """(distance_error, angular_error, lost, state, action) of the latest step (-1 when lost)."""

    def action_values(self, state: int) -> List[float]:
        """Q(state, .) as a list (a slice of theta)."""
        base = state * self.n_actions
        return self.learner.theta[base : base + self.n_actions]

    def state_of(self, distances: Sequence[float]) -> Tuple[int, bool]:
        """(state index, lost) of 8 sensor distances (state 0.0-error tile when lost)."""
        distance_error, angular_error, lost = self.estimator(distances)
        return self.grid.index(distance_error, angular_error), lost

    def greedy_action_of(self, distances: Sequence[float]) -> int:
        """Greedy action index for 8 sensor distances (for parity checks with the simulator)."""
        state, _ = self.state_of(distances)
        return greedy_action(self.action_values(state))

    def step(self, raw_intensities: Sequence[float]) -> Tuple[int, int]:
        """One control step from the 8 raw readings; returns (left, right) wheel speeds in steps/s."""
        distances = self.calibration.distances(raw_intensities[:8])
        distance_error, angular_error, lost = self.estimator(distances)
        self.steps += 1
        state = -1 if lost else self.grid.index(distance_error, angular_error)
        if self.learning and self._previous is not None:
            self._learn(distance_error, angular_error, lost, state)
        if lost:
            self.lost_steps += 1
            self._previous = None
            self.learner.reset_traces()
            self.last = (distance_error, angular_error, True, -1, -1)
            return 0, 0
        q = self.action_values(state)
        action = choose_action(q, self.epsilon, self.rng)
        if self.learning:
            self._previous = (state * self.n_actions + action, importance_ratio(q, action, self.epsilon, self.target, self.target_epsilon))
        self.last = (distance_error, angular_error, False, state, action)
        return self.actions_steps[action]

    def _learn(self, distance_error: float, angular_error: float, lost: bool, state: int) -> None:
        feature, rho = self._previous  # type: ignore[misc]
        r = reward(distance_error, angular_error, lost, **self._reward_params)
        if lost:
            phi_bar: Dict[int, float] = {}
            gamma = 0.0
        else:
            phi_bar = target_features(self.action_values(state), state, self.target, self.target_epsilon)
            gamma = self.gamma
        self.learner.learn({feature: 1.0}, phi_bar, self.lam, gamma, r, rho)
        self.updates += 1
        self.reward_sum += r

    def end_episode(self) -> None:
        """Forget the pending transition and the traces (e.g. after the robot was moved by hand)."""
        self._previous = None
        self.learner.reset_traces()

    def document(self) -> Dict[str, Any]:
        """The weights document with the current theta, w and updated provenance (checksummed)."""
        doc = copy.deepcopy({k: v for k, v in self._doc.items() if k not in ("theta", "w", "checksum")})
        doc["theta"] = list(self.learner.theta)
        doc["w"] = list(self.learner.w)
        prov = doc["provenance"]
        prov["robot_steps"] = int(prov.get("robot_steps", 0)) + self.updates
        return weights_file.seal(doc)

    def save(self, path: str) -> Dict[str, Any]:
        """Write `document()` atomically to `path`; returns it."""
        return weights_file.dump(self.document(), path)

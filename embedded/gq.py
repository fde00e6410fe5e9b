"""Sparse GQ(lambda) in pure Python (Maei & Sutton 2010; White & Sutton, arXiv:1705.03967).

One `learn` call is SPEC section 6's per-step procedure (the poster's GQLearn):

    delta <- R + gamma theta.phi_bar - theta.phi
    e     <- rho e + I phi
    theta <- theta + alpha (delta e - gamma (1 - lambda)(w.e) phi_bar)
    w     <- w + alpha eta (delta e - (w.phi) phi)
    e     <- gamma lambda e

Same API as `formation.learners.GQLambda` (issue 3), on plain lists: `theta` and `w` are Python
lists, traces a dict `index -> value` holding only the active entries, so a step costs
O(active traces + nnz(phi) + nnz(phi_bar)). `phi` and `phi_bar` are sparse vectors given as a
dict `{index: value}` or an `(indices, values)` pair.
"""

from __future__ import annotations

from typing import Dict, Iterable, List, Optional, Sequence, Tuple, Union

Sparse = Union[Dict[int, float], Tuple[Sequence[int], Sequence[float]]]
"""A sparse vector: `{index: value}` or `(indices, values)`."""


def sparse_items(vector: Sparse) -> Iterable[Tuple[int, float]]:
    """(index, value) pairs of a sparse vector in either form."""
    if isinstance(vector, dict):
        return vector.items()
    indices, values = vector
    if len(indices) != len(values):
        raise ValueError("sparse vector has %d indices but %d values" % (len(indices), len(values)))
    return zip(indices, values)


class GQLambda:
    """Linear GQ(lambda) with sparse traces; weights are plain lists of floats.

    After the final decay, traces with |e_i| <= `trace_threshold` are dropped; the default 0
    drops only exact zeros, so results equal the dense equations. The robot runtime uses a
    tiny positive threshold so the trace dict stays small when rho never cuts it (epsilon 0).
    """

    def __init__(
        self,
        n_features: int,
        alpha: float,
        eta: float,
        *,
        theta: Optional[Sequence[float]] = None,
        w: Optional[Sequence[float]] = None,
        trace_threshold: float = 0.0,
    ):
        if n_features < 1:
            raise ValueError("n_features must be >= 1")
        self.n_features = n_features
        self.alpha = float(alpha)
        self.eta = float(eta)
        self.trace_threshold = float(trace_threshold)
        self.theta = self._weights(theta, "theta")
        self.w = self._weights(w, "w")
        self._e: Dict[int, float] = {}

    def _weights(self, values: Optional[Sequence[float]], name: str) -> List[float]:
        if values is None:
            return [0.0] * self.n_features
        out = [float(v) for v in values]
        if len(out) != self.n_features:
            raise ValueError("%s has %d entries, expected %d" % (name, len(out), self.n_features))
        return out

    def traces(self) -> Dict[int, float]:
        """A copy of the active traces `{index: e_i}`."""
        return dict(self._e)

    def reset_traces(self) -> None:
        """e <- 0 (episode start)."""
        self._e.clear()

    def learn(
        self,
        phi: Sparse,
        phi_bar: Sparse,
        lam: float,
        gamma: float,
        reward: float,
        rho: float,
        interest: float = 1.0,
    ) -> float:
        """One GQ(lambda) step; `gamma`, `lam` are those of the transition's next state. Returns delta."""
        theta, w, e = self.theta, self.w, self._e
        phi_items = tuple(sparse_items(phi))
        bar_items = tuple(sparse_items(phi_bar))

        # delta <- R + gamma theta.phi_bar - theta.phi
        theta_bar = 0.0
        for i, v in bar_items:
            theta_bar += theta[i] * v
        theta_phi = 0.0
        for i, v in phi_items:
            theta_phi += theta[i] * v
        delta = reward + gamma * theta_bar - theta_phi

        # e <- rho e + I phi
        if rho == 0.0:
            e.clear()
        elif rho != 1.0:
            for i in e:
                e[i] *= rho
        for i, v in phi_items:
            e[i] = e.get(i, 0.0) + interest * v

        # w.e and w.phi with the old w
        w_e = 0.0
        for i, v in e.items():
            w_e += w[i] * v
        w_phi = 0.0
        for i, v in phi_items:
            w_phi += w[i] * v

        # theta <- theta + alpha (delta e - gamma (1 - lambda)(w.e) phi_bar)
        # w     <- w + alpha eta (delta e - (w.phi) phi)
        a_delta = self.alpha * delta
        b_delta = self.alpha * self.eta * delta
        for i, v in e.items():
            theta[i] += a_delta * v
            w[i] += b_delta * v
        correction = self.alpha * gamma * (1.0 - lam) * w_e
        if correction != 0.0:
            for i, v in bar_items:
                theta[i] -= correction * v
        w_correction = self.alpha * self.eta * w_phi
        if w_correction != 0.0:
            for i, v in phi_items:
                w[i] -= w_correction * v

        # e <- gamma lambda e
        decay = gamma * lam
        if decay == 0.0:
            e.clear()
        else:
            threshold = self.trace_threshold
            dead = []
            for i in e:
                x = e[i] * decay
                e[i] = x
                if -threshold <= x <= threshold:
                    dead.append(i)
            for i in dead:
                del e[i]
        return delta

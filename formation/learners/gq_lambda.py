"""GQ(λ) with sparse accumulating traces (Maei & Sutton 2010; White & Sutton, arXiv:1705.03967).

Pinned API (issue 3): `GQLambda(n_features, alpha, eta, *, theta=None)`, attributes `theta`
and `w`, `traces()`, `learn(phi, phi_bar, lam, gamma, reward, rho, interest=1.0) -> delta`,
`reset_traces()`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

SparseVector = tuple[ArrayLike, ArrayLike]
"""A sparse vector as `(indices, values)`: 1-D arrays of equal length, indices unique."""


def as_sparse(vector: SparseVector | NDArray[np.float64], n_features: int) -> tuple[list[int], list[float]]:
    """`(indices, values)` lists of a sparse `(indices, values)` tuple or a dense 1-D array."""
    if isinstance(vector, tuple):
        indices, values = vector
        idx = np.asarray(indices)
        val = np.asarray(values, dtype=np.float64)
        if idx.ndim != 1 or idx.shape != val.shape:
            raise ValueError(
                f"sparse vector needs 1-D indices and values of equal length, got {idx.shape}, {val.shape}"
            )
        if idx.size and idx.dtype.kind not in "iu":
            raise ValueError(f"sparse vector indices must be integers, got dtype {idx.dtype}")
        idx_list = idx.tolist()
        if idx_list and (min(idx_list) < 0 or max(idx_list) >= n_features):
            raise ValueError(f"sparse vector index outside [0, {n_features})")
        if len(set(idx_list)) != len(idx_list):
            raise ValueError("sparse vector indices must be unique")
        return idx_list, val.tolist()
    dense = np.asarray(vector, dtype=np.float64)
    if dense.shape != (n_features,):
        raise ValueError(f"dense feature vector must have shape ({n_features},), got {dense.shape}")
    nonzero = np.flatnonzero(dense)
    return nonzero.tolist(), dense[nonzero].tolist()


class GQLambda:
    """Linear GQ(λ) (Maei & Sutton 2010) exactly as in White & Sutton's quick reference (arXiv:1705.03967).

    One call of `learn` is the per-step procedure of SPEC §6 (the poster's GQLearn):

        δ ← R + γ θᵀφ̄ − θᵀφ
        e ← ρ e + I φ
        θ ← θ + α (δ e − γ (1−λ)(wᵀe) φ̄)
        w ← w + αη (δ e − (wᵀφ) φ)
        e ← γ λ e

    `gamma` and `lam` are γ_{t+1}, λ_{t+1} of the transition; `rho` = π(A_t|S_t)/b(A_t|S_t);
    ρ = 0 cuts the old trace while the current φ is still added. With η = 0 and ρ ∈ {0, 1}
    this is Watkins' Q(λ) with accumulating traces.

    Trace storage: a dict `feature index -> trace value` holding only non-zero entries, so an
    update costs O(active traces + nnz(φ) + nnz(φ̄)), never O(n_features). After the final
    decay, entries with |e_i| <= `trace_threshold` are dropped; the default 0 drops only exact
    zeros (e.g. after γλ = 0), so default results equal the dense equations exactly.
    `theta` and `w` are numpy arrays; scalar access goes through memoryviews of them.
    """

    def __init__(
        self,
        n_features: int,
        alpha: float,
        eta: float,
        *,
        theta: ArrayLike | None = None,
        trace_threshold: float = 0.0,
    ) -> None:
        if int(n_features) != n_features or n_features < 1:
            raise ValueError(f"n_features must be a positive integer, got {n_features}")
        if not alpha >= 0 or not eta >= 0:
            raise ValueError(f"alpha and eta must be >= 0, got alpha={alpha}, eta={eta}")
        if not trace_threshold >= 0:
            raise ValueError(f"trace_threshold must be >= 0, got {trace_threshold}")
        self.n_features = int(n_features)
        self.alpha = float(alpha)
        self.eta = float(eta)
        self.trace_threshold = float(trace_threshold)
        self.theta = np.zeros(self.n_features) if theta is None else theta
        self.w = np.zeros(self.n_features)
        self._e: dict[int, float] = {}

    # -- weights: numpy arrays with memoryviews for fast scalar access ---------------------
    @property
    def theta(self) -> NDArray[np.float64]:
        """Main weights θ (Q = θᵀφ), 1-D float64 of length n_features."""
        return self._theta

    @theta.setter
    def theta(self, value: ArrayLike) -> None:
        self._theta = self._checked_weights(value, "theta")
        self._theta_mv = memoryview(self._theta)

    @property
    def w(self) -> NDArray[np.float64]:
        """Secondary weights w, 1-D float64 of length n_features."""
        return self._w

    @w.setter
    def w(self, value: ArrayLike) -> None:
        self._w = self._checked_weights(value, "w")
        self._w_mv = memoryview(self._w)

    def _checked_weights(self, value: ArrayLike, name: str) -> NDArray[np.float64]:
        array = np.array(value, dtype=np.float64)  # always a private, C-contiguous copy
        if array.shape != (self.n_features,):
            raise ValueError(f"{name} must have shape ({self.n_features},), got {array.shape}")
        return array

    # -- traces ------------------------------------------------------------------------------
    def traces(self) -> NDArray[np.float64]:
        """The eligibility trace e as a dense 1-D array (a copy)."""
        dense = np.zeros(self.n_features)
        if self._e:
            dense[list(self._e)] = list(self._e.values())
        return dense

    @property
    def n_active_traces(self) -> int:
        """Number of stored (non-pruned) trace entries."""
        return len(self._e)

    def set_traces(self, dense: ArrayLike) -> None:
        """Replace e by a dense 1-D array (the inverse of `traces()`, for checkpoints)."""
        values = np.asarray(dense, dtype=np.float64)
        if values.shape != (self.n_features,):
            raise ValueError(f"traces must have shape ({self.n_features},), got {values.shape}")
        nonzero = np.flatnonzero(values)
        self._e = dict(zip(nonzero.tolist(), values[nonzero].tolist()))

    def reset_traces(self) -> None:
        """e ← 0 (episode start)."""
        self._e.clear()

    # -- learning ----------------------------------------------------------------------------
    def learn(
        self,
        phi: SparseVector | NDArray[np.float64],
        phi_bar: SparseVector | NDArray[np.float64],
        lam: float,
        gamma: float,
        reward: float,
        rho: float,
        interest: float = 1.0,
    ) -> float:
        """One GQ(λ) step; `phi`, `phi_bar` are `(indices, values)` tuples or dense arrays. Returns δ."""
        phi_idx, phi_val = as_sparse(phi, self.n_features)
        bar_idx, bar_val = as_sparse(phi_bar, self.n_features)
        return self.learn_sparse(phi_idx, phi_val, bar_idx, bar_val, lam, gamma, reward, rho, interest)

    def learn_sparse(
        self,
        phi_indices: Sequence[int],
        phi_values: Sequence[float],
        phi_bar_indices: Sequence[int],
        phi_bar_values: Sequence[float],
        lam: float,
        gamma: float,
        reward: float,
        rho: float,
        interest: float = 1.0,
    ) -> float:
        """`learn` on Python sequences of ints / floats, unchecked (the fast path). Returns δ."""
        theta, w, e = self._theta_mv, self._w_mv, self._e
        phi = tuple(zip(phi_indices, phi_values))
        phi_bar = tuple(zip(phi_bar_indices, phi_bar_values))

        # δ ← R + γ θᵀφ̄ − θᵀφ
        theta_phi_bar = 0.0
        for i, v in phi_bar:
            theta_phi_bar += theta[i] * v
        theta_phi = 0.0
        for i, v in phi:
            theta_phi += theta[i] * v
        delta = reward + gamma * theta_phi_bar - theta_phi

        # The remaining lines run as ONE pass over the stored trace entries; each entry goes
        # through them in SPEC order. φ's entries are taken out first and done after the pass,
        # so every index is visited once and all reads of w see the old w.
        a_delta = self.alpha * delta
        b_delta = self.alpha * self.eta * delta
        decay = gamma * lam
        threshold = self.trace_threshold
        if rho == 0.0:
            e.clear()  # ρ = 0 cuts the old trace (φ is still added below)
        phi_old = [e.pop(i, 0.0) for i, _ in phi]
        w_e = 0.0
        dropped: list[int] = []
        for i, v in e.items():
            v *= rho  # e ← ρ e + I φ          (entries outside φ)
            w_e += w[i] * v  # wᵀe, old w
            theta[i] += a_delta * v  # θ ← θ + α (δ e ...
            w[i] += b_delta * v  # w ← w + αη (δ e ...
            v *= decay  # e ← γ λ e
            e[i] = v
            if -threshold <= v <= threshold:
                dropped.append(i)
        w_phi = 0.0
        for (i, v), old in zip(phi, phi_old):
            x = rho * old + interest * v  # e ← ρ e + I φ          (φ's entries)
            w_e += w[i] * x  # wᵀe, old w
            w_phi += w[i] * v  # wᵀφ, old w
            theta[i] += a_delta * x  # θ ← θ + α (δ e ...
            w[i] += b_delta * x  # w ← w + αη (δ e ...
            x *= decay  # e ← γ λ e
            e[i] = x
            if -threshold <= x <= threshold:
                dropped.append(i)
        # θ ← θ + α (... − γ (1−λ)(wᵀe) φ̄)
        correction = self.alpha * gamma * (1.0 - lam) * w_e
        if correction != 0.0:
            for i, v in phi_bar:
                theta[i] -= correction * v
        # w ← w + αη (... − (wᵀφ) φ)
        w_correction = self.alpha * self.eta * w_phi
        if w_correction != 0.0:
            for i, v in phi:
                w[i] -= w_correction * v
        if dropped:
            if decay == 0.0:
                e.clear()
            else:
                for i in dropped:
                    del e[i]
        return delta

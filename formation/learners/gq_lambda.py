"""GQ(λ) with sparse accumulating traces (Maei & Sutton 2010; White & Sutton, arXiv:1705.03967).

Pinned API (issue 3): `GQLambda(n_features, alpha, eta, *, theta=None)`, attributes `theta`
and `w`, `traces()`, `learn(phi, phi_bar, lam, gamma, reward, rho, interest=1.0) -> delta`,
`reset_traces()`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formation.learners.kernels import clear_traces, gq_update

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

    Trace storage: a dense array plus the list of stored (non-zero) entries in insertion order,
    so an update costs O(active traces + nnz(φ) + nnz(φ̄)), never O(n_features). After the final
    decay, entries with |e_i| <= `trace_threshold` are dropped; the default 0 drops only exact
    zeros (e.g. after γλ = 0), so default results equal the dense equations exactly.
    The update itself is `formation.learners.kernels.gq_update` (compiled when numba is
    installed, `formation.jit`).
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
        self._e = np.zeros(self.n_features)  # dense trace; only the stored entries are non-zero
        self._order = np.zeros(self.n_features, np.int64)  # stored entries, insertion order
        self._n_active = np.zeros(1, np.int64)

    # -- weights ----------------------------------------------------------------------------
    @property
    def theta(self) -> NDArray[np.float64]:
        """Main weights θ (Q = θᵀφ), 1-D float64 of length n_features."""
        return self._theta

    @theta.setter
    def theta(self, value: ArrayLike) -> None:
        self._theta = self._checked_weights(value, "theta")

    @property
    def w(self) -> NDArray[np.float64]:
        """Secondary weights w, 1-D float64 of length n_features."""
        return self._w

    @w.setter
    def w(self, value: ArrayLike) -> None:
        self._w = self._checked_weights(value, "w")

    def _checked_weights(self, value: ArrayLike, name: str) -> NDArray[np.float64]:
        array = np.array(value, dtype=np.float64)  # always a private, C-contiguous copy
        if array.shape != (self.n_features,):
            raise ValueError(f"{name} must have shape ({self.n_features},), got {array.shape}")
        return array

    # -- traces ------------------------------------------------------------------------------
    def traces(self) -> NDArray[np.float64]:
        """The eligibility trace e as a dense 1-D array (a copy)."""
        return self._e.copy()

    @property
    def n_active_traces(self) -> int:
        """Number of stored (non-pruned) trace entries."""
        return int(self._n_active[0])

    def set_traces(self, dense: ArrayLike) -> None:
        """Replace e by a dense 1-D array (the inverse of `traces()`, for checkpoints); the
        non-zero entries are stored in index order."""
        values = np.asarray(dense, dtype=np.float64)
        if values.shape != (self.n_features,):
            raise ValueError(f"traces must have shape ({self.n_features},), got {values.shape}")
        nonzero = np.flatnonzero(values)
        self._e = values.copy()
        self._order[: nonzero.size] = nonzero
        self._n_active[0] = nonzero.size

    def kernel_arrays(self) -> tuple[NDArray[np.float64], ...]:
        """(θ, w, e, order, n_active): the arrays `formation.learners.kernels` update in place."""
        return self._theta, self._w, self._e, self._order, self._n_active

    def move_into(self, theta: NDArray, w: NDArray, e: NDArray, order: NDArray, n_active: NDArray) -> None:
        """Copy (θ, w, e, order, n_active) into the given arrays and keep using those from now on.

        For a loop that updates several learners with one kernel call over stacked storage
        (`formation.fused`): pass rows of 2-D arrays. Assigning `theta`, `w` or `set_traces`
        later gives the learner private arrays again.
        """
        for target, source, dtype in ((theta, self._theta, np.float64), (w, self._w, np.float64),
                                      (e, self._e, np.float64), (order, self._order, np.int64),
                                      (n_active, self._n_active, np.int64)):
            if target.shape != source.shape or target.dtype != dtype or not target.flags.c_contiguous:
                raise ValueError(f"move_into needs C-contiguous {dtype.__name__} arrays of shape {source.shape}")
            target[...] = source
        self._theta, self._w, self._e, self._order, self._n_active = theta, w, e, order, n_active

    def reset_traces(self) -> None:
        """e ← 0 (episode start)."""
        clear_traces(self._e, self._order, self._n_active)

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
        """`learn` on sequences (or arrays) of ints / floats, unchecked (the fast path). Returns δ."""
        return gq_update(
            self._theta, self._w, self._e, self._order, self._n_active,
            np.asarray(phi_indices, dtype=np.int64), np.asarray(phi_values, dtype=np.float64),
            np.asarray(phi_bar_indices, dtype=np.int64), np.asarray(phi_bar_values, dtype=np.float64),
            self.alpha, self.eta, lam, gamma, reward, rho, interest, self.trace_threshold,
        )

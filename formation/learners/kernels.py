"""GQ(λ) update and ε-greedy acting as compiled loops (`formation.jit`).

`gq_update` is the body of `GQLambda.learn_sparse` (SPEC §6, White & Sutton arXiv:1705.03967)
on array traces: `e` is dense (n_features,), `order[:n_active[0]]` lists the stored entries in
insertion order, the order in which the update visits them (so the sums come out the same
whatever the storage). The other kernels are the one-hot agent's fast path (`GQAgent.act_index`,
`learn_index`): ties of the greedy action, the ε-greedy choice given uniform draws,
ρ and φ̄ of the greedy (or ε-greedy) target, then `gq_update` — fused so that one call does a
whole step. tests/learners/test_learner_kernels.py checks the compiled kernels against the
interpreted ones and `GQAgent.act` / `learn`, which keep their plain-Python policy code.
"""

from __future__ import annotations

import numpy as np

from formation.jit import kernel


@kernel
def clear_traces(e, order, n_active):
    """e ← 0 (only the stored entries are touched)."""
    for p in range(n_active[0]):
        e[order[p]] = 0.0
    n_active[0] = 0


@kernel
def gq_update(theta, w, e, order, n_active, phi_idx, phi_val, bar_idx, bar_val,
              alpha, eta, lam, gamma, reward, rho, interest, threshold):
    """One GQ(λ) step on sparse φ, φ̄ ((indices, values) arrays, indices unique); returns δ.

        δ ← R + γ θᵀφ̄ − θᵀφ
        e ← ρ e + I φ
        θ ← θ + α (δ e − γ (1−λ)(wᵀe) φ̄)
        w ← w + αη (δ e − (wᵀφ) φ)
        e ← γ λ e      (then entries with |e_i| <= threshold are dropped)

    One pass over the stored trace entries does the middle lines for each entry in this order;
    φ's entries are taken out first and done after the pass (and so become the newest entries),
    so every index is visited once and all reads of w see the old w.
    """
    theta_phi_bar = 0.0
    for p in range(bar_idx.shape[0]):
        theta_phi_bar += theta[bar_idx[p]] * bar_val[p]
    theta_phi = 0.0
    for p in range(phi_idx.shape[0]):
        theta_phi += theta[phi_idx[p]] * phi_val[p]
    delta = reward + gamma * theta_phi_bar - theta_phi

    a_delta = alpha * delta
    b_delta = alpha * eta * delta
    decay = gamma * lam
    if rho == 0.0:
        clear_traces(e, order, n_active)  # ρ = 0 cuts the old trace (φ is still added below)
    n_phi = phi_idx.shape[0]
    phi_old = np.empty(n_phi)
    for p in range(n_phi):  # take φ's entries out of the stored ones
        phi_old[p] = e[phi_idx[p]]
    kept = 0
    for p in range(n_active[0]):
        i = order[p]
        in_phi = False
        for q in range(n_phi):
            if phi_idx[q] == i:
                in_phi = True
        if not in_phi:
            order[kept] = i
            kept += 1
    w_e = 0.0
    dropped = 0
    for p in range(kept):
        i = order[p]
        v = e[i] * rho  # e ← ρ e + I φ          (entries outside φ)
        w_e += w[i] * v  # wᵀe, old w
        theta[i] += a_delta * v  # θ ← θ + α (δ e ...
        w[i] += b_delta * v  # w ← w + αη (δ e ...
        v *= decay  # e ← γ λ e
        e[i] = v
        if -threshold <= v <= threshold:
            dropped += 1
    w_phi = 0.0
    for p in range(n_phi):
        i, v = phi_idx[p], phi_val[p]
        x = rho * phi_old[p] + interest * v  # e ← ρ e + I φ          (φ's entries)
        w_e += w[i] * x  # wᵀe, old w
        w_phi += w[i] * v  # wᵀφ, old w
        theta[i] += a_delta * x  # θ ← θ + α (δ e ...
        w[i] += b_delta * x  # w ← w + αη (δ e ...
        x *= decay  # e ← γ λ e
        e[i] = x
        order[kept + p] = i
        if -threshold <= x <= threshold:
            dropped += 1
    n_active[0] = kept + n_phi
    correction = alpha * gamma * (1.0 - lam) * w_e  # θ ← θ + α (... − γ (1−λ)(wᵀe) φ̄)
    if correction != 0.0:
        for p in range(bar_idx.shape[0]):
            theta[bar_idx[p]] -= correction * bar_val[p]
    w_correction = alpha * eta * w_phi  # w ← w + αη (... − (wᵀφ) φ)
    if w_correction != 0.0:
        for p in range(n_phi):
            w[phi_idx[p]] -= w_correction * phi_val[p]
    if dropped:
        if decay == 0.0:
            clear_traces(e, order, n_active)
        else:
            kept = 0
            for p in range(n_active[0]):
                i = order[p]
                if -threshold <= e[i] <= threshold:
                    e[i] = 0.0
                else:
                    order[kept] = i
                    kept += 1
            n_active[0] = kept
    return delta


@kernel
def greedy_ties(theta, base, n_actions, ties):
    """Write the actions tied at max θ[base + a] into `ties` (ascending); returns their count."""
    best = theta[base]
    for a in range(1, n_actions):
        if theta[base + a] > best:
            best = theta[base + a]
    count = 0
    for a in range(n_actions):
        if theta[base + a] == best:
            ties[count] = a
            count += 1
    return count


EXPLORE = -1
"""`act_first` result: explore, a second uniform draw picks one of all actions."""


@kernel
def act_first(theta, s, n_actions, epsilon, u, ties):
    """First half of the ε-greedy draw in state s, given the first uniform `u` of `rng.random()`.

    Returns the action when it is decided (greedy, one tie), `EXPLORE`, or `-(1 + m)` when a
    second uniform must pick one of the m >= 2 tied greedy actions, which are then in `ties`.
    (A numpy Generator passed into a compiled function costs ~20 µs to unbox, so the caller
    draws; `GQAgent.act_index` draws exactly what `policies.sample_epsilon_greedy` draws.)
    """
    n_ties = greedy_ties(theta, s * n_actions, n_actions, ties)
    if u < epsilon:
        return EXPLORE
    if n_ties == 1:
        return ties[0]
    return -(1 + n_ties)


@kernel
def _probability(action, ties, n_ties, epsilon, n_actions):
    """ε-greedy probability of `action` given the tied greedy actions."""
    p = epsilon / n_actions
    for t in range(n_ties):
        if ties[t] == action:
            p += (1.0 - epsilon) / n_ties
    return p


def scratch_ints(n_actions: int) -> np.ndarray:
    """Integer scratch for `act_first` / `learn_one_hot`: the ties, then φ̄'s and φ's indices."""
    return np.empty(2 * n_actions + 1, np.int64)


def scratch_floats(n_actions: int) -> np.ndarray:
    """Float scratch for `learn_one_hot`: φ̄'s values, then φ's."""
    return np.empty(n_actions + 1)


@kernel
def learn_one_hot(theta, w, e, order, n_active, s, action, reward, next_state, terminal,
                  n_actions, alpha, eta, lam, gamma, epsilon, target_epsilon, threshold, ties, values):
    """`GQAgent.learn` for one-hot (state, action) features: ρ from the ties of s, φ̄ of the
    target policy at s' (none when terminal: γ = 0 and the traces are reset after). Returns δ,
    or NaN when the action has behaviour probability 0 (the caller raises). `ties` and `values`
    are scratch (`scratch_ints`, `scratch_floats`): nothing is allocated per call."""
    n_ties = greedy_ties(theta, s * n_actions, n_actions, ties)
    behaviour = _probability(action, ties, n_ties, epsilon, n_actions)
    if behaviour <= 0.0:
        return np.nan
    rho = _probability(action, ties, n_ties, target_epsilon, n_actions) / behaviour
    phi_idx = ties[2 * n_actions : 2 * n_actions + 1]
    phi_idx[0] = s * n_actions + action
    phi_val = values[n_actions : n_actions + 1]
    phi_val[0] = 1.0
    if terminal:
        gamma = 0.0
        bar_idx = ties[n_actions:n_actions]
        bar_val = values[:0]
    else:
        base = next_state * n_actions
        n_next = greedy_ties(theta, base, n_actions, ties)
        if target_epsilon != 0.0:
            bar_idx = ties[n_actions : 2 * n_actions]
            bar_val = values[:n_actions]
            for a in range(n_actions):
                bar_idx[a] = base + a
                bar_val[a] = _probability(a, ties, n_next, target_epsilon, n_actions)
        else:
            bar_idx = ties[n_actions : n_actions + n_next]
            bar_val = values[:n_next]
            for t in range(n_next):
                bar_idx[t] = base + ties[t]
                bar_val[t] = 1.0 / n_next
    delta = gq_update(theta, w, e, order, n_active, phi_idx, phi_val, bar_idx, bar_val,
                      alpha, eta, lam, gamma, reward, rho, 1.0, threshold)
    if terminal:
        clear_traces(e, order, n_active)
    return delta


@kernel
def act_all(theta, states, n_actions, epsilon, uniforms, position, ties, out):
    """`GQAgent.act_index` for several agents in order: row i of `theta` is agent i's θ, `states[i]`
    its state; the uniform draws are taken from `uniforms[position[0]:]` in the order `act_index`
    draws them from its generator, and `position[0]` is advanced past them. Actions into `out`."""
    p = position[0]
    for i in range(states.shape[0]):
        action = act_first(theta[i], states[i], n_actions, epsilon, uniforms[p], ties)
        p += 1
        if action < 0:
            choices = n_actions if action == EXPLORE else -action - 1
            pick = min(int(uniforms[p] * choices), choices - 1)
            p += 1
            action = pick if action == EXPLORE else ties[pick]
        out[i] = action
    position[0] = p


@kernel
def learn_all(theta, w, e, order, n_active, states, actions, rewards, next_states, terminal,
              n_actions, alpha, eta, lam, gamma, epsilon, target_epsilon, threshold, ties, values):
    """`GQAgent.learn_index` for several agents in order (row i of each array is agent i's).
    Returns -1, or the first agent whose action had behaviour probability 0 (the caller raises;
    the agents before it have learned)."""
    for i in range(states.shape[0]):
        delta = learn_one_hot(theta[i], w[i], e[i], order[i], n_active[i], states[i], actions[i], rewards[i],
                              next_states[i], terminal[i], n_actions, alpha, eta, lam, gamma, epsilon,
                              target_epsilon, threshold, ties, values)
        if delta != delta:
            return i
    return -1

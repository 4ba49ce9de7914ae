"""Boltzmann policies and the soft backups of MaxEnt IRL on a :class:`TabularMDP`.

The backward pass is the soft Bellman recursion in log space (values, never partition
functions) with a time-varying policy; the forward pass propagates state-visitation
frequencies; both are sparse matrix-vector products. The default backup is the
maximum-causal-entropy one (``Q = r + E[V']``), the exact gradient of a concave
objective under stochastic dynamics; Ziebart et al.'s (2008) ``Q = r + log E[exp V']`` is
available (``backup="ziebart2008"``). docs/science.md §5, Fig. 13.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from goalbayes._validation import check_choice, check_int, check_real
from goalbayes.irl.mdp import TabularMDP

__all__ = [
    "BACKUPS",
    "boltzmann_log_policy",
    "check_vector",
    "forward_visitation",
    "soft_backward_pass",
]

BACKUPS = ("causal", "ziebart2008")


def check_vector(name: str, v: Any, size: int) -> np.ndarray:
    """A finite float64 array of shape ``(size,)``."""
    arr = np.asarray(v, dtype=np.float64)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite (got NaN or inf)")
    return arr


def boltzmann_log_policy(
    mdp: TabularMDP,
    rewards: Any,
    *,
    discount: float = 0.98,
    rationality: float = 1.0,
    action_cost: Any = None,
    tol: float = 1e-8,
    max_iter: int = 20_000,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Log action probabilities of Boltzmann-rational agents, one per reward column.

    Optimal action values by value iteration on the discounted MDP,
    ``Q(s, a) = r(s) - c(a) + discount * sum_s' P(s' | s, a) max_a' Q(s', a')``, then
    ``log pi(a | s) = beta Q(s, a) - log sum_a' exp(beta Q(s, a'))`` with
    ``beta = rationality`` (Ramachandran & Amir 2007). All reward columns are iterated
    together (one sparse-dense product per sweep).

    Args:
        mdp: The :class:`TabularMDP`.
        rewards: ``(S,)`` or ``(S, K)`` finite per-state rewards (``K`` candidate rewards).
        discount: ``gamma`` in ``[0, 1)``.
        rationality: ``beta > 0``.
        action_cost: Optional ``(A,)`` non-negative cost ``c(a)`` of each action per step
            (an effort penalty); default none.
        tol: Stop when the sup-norm change of ``V`` times ``gamma / (1 - gamma)`` (a bound
            on the remaining error of ``Q``) is below ``tol``.
        max_iter: Maximum sweeps.

    Returns:
        ``(log_policy, q, sweeps)``: ``log_policy`` and ``q`` of shape ``(K, S, A)``
        (``K = 1`` for a 1-D ``rewards``), and the number of sweeps done.

    Raises:
        ValueError: for bad shapes, NaN rewards or out-of-range options, and when value
            iteration has not converged within ``max_iter`` sweeps.
    """
    s, a = mdp.num_states, mdp.num_actions
    r = np.asarray(rewards, dtype=np.float64)
    if r.ndim == 1:
        r = r[:, None]
    if r.ndim != 2 or r.shape[0] != s:
        raise ValueError(f"rewards must have shape ({s},) or ({s}, K), got {r.shape}")
    if not np.isfinite(r).all():
        raise ValueError("rewards must be finite (got NaN or inf)")
    gamma = check_real("discount", discount, min=0.0, max=1.0, closed="left")
    beta = check_real("rationality", rationality, min=0.0, closed="neither")
    tol = check_real("tol", tol, min=0.0, closed="neither")
    max_iter = check_int("max_iter", max_iter, min=1)
    k = r.shape[1]
    rep = np.repeat(r, a, axis=0)  # (S * A, K): r(s) on every row s * A + a
    if action_cost is not None:
        cost = np.asarray(action_cost, dtype=np.float64)
        if cost.shape != (a,) or not np.isfinite(cost).all() or (cost < 0).any():
            raise ValueError(f"action_cost must be {a} finite values >= 0")
        rep = rep - np.tile(cost, s)[:, None]
    v = r.copy()
    bound = gamma / (1.0 - gamma) if gamma > 0 else 0.0
    sweeps, converged = 0, False
    while not converged and sweeps < max_iter:
        q = rep + gamma * (mdp.transitions @ v)
        v_new = q.reshape(s, a, k).max(axis=1)
        converged = float(np.abs(v_new - v).max()) * bound <= tol
        v = v_new
        sweeps += 1
    if not converged:
        raise ValueError(f"value iteration did not converge in {max_iter} sweeps")
    q3 = np.moveaxis(q.reshape(s, a, k), 2, 0)  # (K, S, A)
    z = beta * q3
    zmax = z.max(axis=2, keepdims=True)
    log_pi = z - (np.log(np.exp(z - zmax).sum(axis=2, keepdims=True)) + zmax)
    return log_pi, q3, sweeps


def soft_backward_pass(
    mdp: TabularMDP, reward: Any, horizon: int, *, backup: str = "causal"
) -> tuple[np.ndarray, np.ndarray]:
    """Finite-horizon soft value iteration: the backward pass of MaxEnt IRL, in log space.

    With ``V_{H-1}(s) = r(s)`` and for ``t = H-2, ..., 0``::

        V_t(s)       = log sum_a exp Q_t(s, a),   pi_t(a | s) = exp(Q_t(s, a) - V_t(s))
        "causal":      Q_t(s, a) = r(s) + sum_s' P(s' | s, a) V_{t+1}(s')
        "ziebart2008": Q_t(s, a) = r(s) + log sum_s' P(s' | s, a) exp V_{t+1}(s')

    ``"ziebart2008"`` is Algorithm 1 of Ziebart et al. (2008) (its partition functions
    ``Z = exp V`` kept as logarithms); ``"causal"`` is the maximum-causal-entropy form
    (Ziebart 2010). Both agree when the dynamics are deterministic; with stochastic
    dynamics only the causal form makes ``dV_0 / dr`` the expected visitation of the
    forward pass (so that :func:`maxent_irl` ascends an actual concave objective), and the
    2008 form is optimistic about the noise. Values stay finite for absorbing, unreachable
    and very-low-reward states (the action sum is a shifted log-sum-exp; the 2008
    successor sum uses :meth:`TabularMDP.log_expect_exp`).

    Args:
        mdp: The :class:`TabularMDP`.
        reward: ``(S,)`` finite per-state reward.
        horizon: Number of states per path ``H`` (>= 2).
        backup: ``"causal"`` (default) or ``"ziebart2008"``.

    Returns:
        ``(policy, value0)``: ``policy`` ``(H - 1, S, A)`` time-varying action
        probabilities (rows sum to 1; ``policy[t]`` acts on the state at time ``t``),
        ``value0`` ``(S,)`` the soft value ``V_0``.
    """
    horizon = check_int("horizon", horizon, min=2)
    check_choice("backup", backup, BACKUPS)
    s, a = mdp.num_states, mdp.num_actions
    r = check_vector("reward", reward, s)
    policy = np.empty((horizon - 1, s, a))
    v = r.copy()
    p = mdp.transitions
    for t in range(horizon - 2, -1, -1):
        nxt = p @ v if backup == "causal" else mdp.log_expect_exp(v)
        q = r[:, None] + nxt.reshape(s, a)
        qmax = q.max(axis=1, keepdims=True)
        e = np.exp(q - qmax)
        z = e.sum(axis=1, keepdims=True)
        policy[t] = e / z
        v = (np.log(z) + qmax)[:, 0]
    return policy, v


def forward_visitation(mdp: TabularMDP, policy: np.ndarray, initial: Any) -> np.ndarray:
    """Expected state-visitation counts of the time-varying policy (the forward pass).

    ``D_0 = initial``, ``D_{t+1}(s') = sum_{s, a} D_t(s) pi_t(a | s) P(s' | s, a)``.

    Args:
        mdp: The :class:`TabularMDP`.
        policy: ``(H - 1, S, A)`` from :func:`soft_backward_pass`.
        initial: ``(S,)`` initial-state distribution.

    Returns:
        ``(S,)`` ``sum_{t < H} D_t``; sums to ``H * sum(initial)``.
    """
    s = mdp.num_states
    d = check_vector("initial", initial, s)
    pol = np.asarray(policy, dtype=np.float64)
    if pol.ndim != 3 or pol.shape[1:] != (s, mdp.num_actions):
        raise ValueError(f"policy must have shape (H - 1, {s}, {mdp.num_actions})")
    total = d.copy()
    pt = mdp.transposed
    for t in range(pol.shape[0]):
        d = pt @ (d[:, None] * pol[t]).ravel()
        total += d
    return total

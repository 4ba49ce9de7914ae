"""From a demonstration to tile visits: sampled states, actions and visitation windows.

The long demonstration is sampled every ``every`` simulator steps and cut into windows of
``horizon`` consecutive sampled states (overlapping, every ``stride`` samples); Ziebart's
finite-horizon MaxEnt model is fitted to them: the empirical feature expectation is the
mean count of each tile per window, the initial-state distribution that of the windows'
first states (docs/science.md §5, Fig. 13).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from goalbayes._validation import check_int
from goalbayes.irl.tiles import TileCoding
from goalbayes.sim import Trajectory

__all__ = [
    "discretise_actions",
    "empirical_visitation",
    "observed_state_actions",
    "trajectory_arrays",
    "validate_actions",
]


def validate_actions(actions: Any) -> np.ndarray:
    """``(A,)`` distinct finite torque levels as float64."""
    a = np.asarray(actions, dtype=np.float64)
    if a.ndim != 1 or a.size < 1 or not np.isfinite(a).all():
        raise ValueError(f"actions must be a non-empty finite 1-D sequence, got {actions!r}")
    if np.unique(a).size != a.size:
        raise ValueError("actions must be distinct")
    return a


def trajectory_arrays(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(theta, omega, torque)`` of an unbatched trajectory, each ``(num_trials, steps)``."""
    if not isinstance(trajectory, Trajectory):
        raise ValueError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    if trajectory.batched:
        raise ValueError(
            "trajectory must be unbatched (num_trials, steps); pick one grid point with "
            "trajectory.trial(b, j)"
        )
    th = trajectory.theta.detach().numpy().astype(np.float64)
    om = trajectory.omega.detach().numpy().astype(np.float64)
    tq = trajectory.torque.detach().numpy().astype(np.float64)
    for name, arr in (("theta", th), ("omega", om), ("torque", tq)):
        if arr.ndim != 2:
            raise ValueError(f"trajectory.{name} must have shape (num_trials, steps)")
        if not np.isfinite(arr).all():
            raise ValueError(f"trajectory.{name} contains NaN or inf")
    return th, om, tq


def observed_state_actions(
    trajectory: Trajectory, tiling: TileCoding, actions: Any, *, every: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """Tiles of the sampled states and the discretised control torque taken from each.

    Sample ``k`` of a trial is the state at simulator step ``k * every``; its action is the
    control torque averaged over steps ``k * every ... (k + 1) * every - 1`` (the torque the
    constant-action MDP holds over that interval), rounded to the nearest level. Only
    samples whose whole interval lies in the record are kept.

    Args:
        trajectory: Unbatched :class:`~goalbayes.sim.Trajectory`, ``(num_trials, steps)``.
        tiling: The :class:`TileCoding`.
        actions: ``(A,)`` torque levels.
        every: Subsampling step (>= 1).

    Returns:
        ``(states, action_indices)``, each ``int64`` of shape ``(num_trials, K)`` with
        ``K = steps // every``.
    """
    every = check_int("every", every, min=1)
    acts = validate_actions(actions)
    th, om, tq = trajectory_arrays(trajectory)
    k = th.shape[1] // every
    if k < 1:
        raise ValueError(f"trajectory has {th.shape[1]} steps, fewer than every={every}")
    states = tiling.index(th[:, : k * every : every], om[:, : k * every : every])
    mean_tq = tq[:, : k * every].reshape(th.shape[0], k, every).mean(axis=2)
    act_idx = discretise_actions(mean_tq, acts)
    return states, act_idx


def discretise_actions(torque: Any, actions: Any) -> np.ndarray:
    """Index of the nearest action level for each torque (ties go to the lower level)."""
    acts = validate_actions(actions)
    t = np.asarray(torque, dtype=np.float64)
    if not np.isfinite(t).all():
        raise ValueError("torque contains NaN or inf")
    order = np.argsort(acts)
    srt = acts[order]
    mid = 0.5 * (srt[1:] + srt[:-1])
    return order[np.searchsorted(mid, t, side="left")].astype(np.int64)


def empirical_visitation(
    states: np.ndarray, num_states: int, horizon: int, stride: int = 1
) -> tuple[np.ndarray, np.ndarray, int]:
    """Feature expectations and initial distribution of windows of sampled states.

    Every trial (row of ``states``) is cut into windows of ``horizon`` consecutive states
    starting at ``0, stride, 2 stride, ...``; windows never cross trials.

    Args:
        states: ``(num_trials, K)`` or ``(K,)`` integer tile indices.
        num_states: ``S``.
        horizon: Window length ``H`` (>= 2).
        stride: Distance between window starts (>= 1).

    Returns:
        ``(visitation, initial, num_windows)``: ``visitation`` ``(S,)`` is the mean count
        of each state per window (sums to ``H``), ``initial`` ``(S,)`` the distribution of
        the windows' first states.
    """
    horizon = check_int("horizon", horizon, min=2)
    stride = check_int("stride", stride, min=1)
    st = np.atleast_2d(np.asarray(states))
    if st.ndim != 2 or not np.issubdtype(st.dtype, np.integer):
        raise ValueError("states must be an integer array of shape (num_trials, K)")
    if st.size and (st.min() < 0 or st.max() >= num_states):
        raise ValueError(f"states must lie in [0, {num_states})")
    k = st.shape[1]
    if k < horizon:
        raise ValueError(
            f"each trial has {k} sampled states, fewer than horizon={horizon}; use a "
            "shorter horizon or a longer demonstration"
        )
    starts = np.arange(0, k - horizon + 1, stride)
    windows = st[:, starts[:, None] + np.arange(horizon)]  # (trials, W, H)
    n_win = windows.shape[0] * windows.shape[1]
    visitation = np.bincount(windows.ravel(), minlength=num_states) / n_win
    initial = np.bincount(windows[:, :, 0].ravel(), minlength=num_states) / n_win
    return visitation.astype(np.float64), initial.astype(np.float64), int(n_win)

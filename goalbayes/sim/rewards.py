"""The paper's task rewards and the degree of optimality of a movement (paper eqs. 2.4-2.5).

See docs/science.md §3 for the tasks: *swing up* (reward ``cos theta``) and *swing up
without hitting* the barrier (reward -1 on the closed infeasible region).
"""

from __future__ import annotations

import torch

from goalbayes.sim.body import DTYPE, Param
from goalbayes.sim.dynamics import wrap_angle
from goalbayes.sim.trajectory import Trajectory

__all__ = ["degree_of_optimality", "reward_swing_up", "reward_swing_up_no_hit"]


def reward_swing_up(theta: torch.Tensor) -> torch.Tensor:
    """Swing-up reward ``r = cos(theta)`` (paper eq. 2.4), same shape as ``theta``."""
    return torch.cos(theta)


def reward_swing_up_no_hit(theta: torch.Tensor, theta_min: Param) -> torch.Tensor:
    """Swing-up-no-hit reward (paper eq. 2.5): -1 on the closed region, else ``cos(theta)``.

    Args:
        theta: ``(*batch, steps)`` angles (rad).
        theta_min: Scalar, or ``(B,)`` for a batched ``theta`` of shape ``(B, ..., steps)``.
    """
    tm = torch.as_tensor(theta_min, dtype=DTYPE)
    if tm.ndim == 1:
        tm = tm.reshape(-1, *([1] * (theta.ndim - 1)))
    inside = wrap_angle(theta).abs() <= tm
    return torch.where(inside, torch.full_like(theta, -1.0), torch.cos(theta))


def degree_of_optimality(traj: Trajectory, task: str = "swing_up_no_hit") -> torch.Tensor:
    """Cumulative reward relative to the best trajectory for the task, in ``[0, 1]``.

    ``(R - R_worst) / (R_best - R_worst)`` with ``R`` the trajectory's summed reward,
    ``R_worst = -n`` (every sample at the least reward -1) and ``R_best = n * sup r``:
    ``sup r = 1`` for ``"swing_up"`` (held on top) and ``cos(theta_min)`` for
    ``"swing_up_no_hit"`` (held just outside the bound; the supremum is approached, not
    attained, because the bound itself earns -1).

    Returns:
        ``(*batch,)`` tensor.
    """
    n = traj.num_steps
    if task == "swing_up":
        r = reward_swing_up(traj.theta)
        best = torch.tensor(1.0, dtype=DTYPE)
    elif task == "swing_up_no_hit":
        r = reward_swing_up_no_hit(traj.theta, traj.body.theta_min)
        tm = torch.as_tensor(traj.body.theta_min, dtype=DTYPE)
        best = torch.cos(tm)
        if tm.ndim:
            best = best.reshape(-1, *([1] * (traj.theta.ndim - 2)))
    else:
        raise ValueError(f"task must be 'swing_up' or 'swing_up_no_hit', got {task!r}")
    total = r.sum(-1)
    return (total + n) / (n * (best + 1.0))

"""The kinematic goal model and the composite (DoF + kinematic) model (issue 13).

What the apparent movement shows about G. Each complete swing ``n`` of the demonstration
(the same swings as the DoF model's, bottom passage to bottom passage) is summarised by its
*turning point*: ``apex_n``, the smallest distance ``|wrap(theta)|`` from the top reached in
the swing, and ``hit_n``, whether the swing ended at the barrier
(``apex_n <= theta_min + HIT_TOLERANCE``). Given the goal and the body, a hurdle model::

    hit_n  | G ~ Bernoulli(q(G))
    apex_n | G, not hit_n ~ Normal(mu(G), s(G))

``q(G)`` is the Beta(1, 1)-posterior predictive of a hit among the candidate swings at
``G`` (the same mental simulations as the DoF model); ``mu(G)``, ``s(G)`` the mean and the
predictive standard deviation ``sd * sqrt(1 + 1 / k)`` of the ``k`` non-hit candidate
apexes (the Monte-Carlo uncertainty of the mean in the likelihood; with fewer than two
non-hit candidates the prior's scale ``FALLBACK_SD`` around the grid value). A swing that
turned back before the barrier pins G down (its apex is about G); a swing that hit the
barrier says only that the goal lies beyond it: every G past the barrier predicts the same
clamped turning point, so the kinematic likelihood is flat there.

The composite model has both observed sites (``"transitions"`` of the DoF model and
``"hit"`` / ``"apex"``) inside the one swing plate, so the posterior is near G when the
goal was achieved and "beyond the barrier, exact value unknown" when it failed. Both
programs are in :mod:`goalbayes.models.programs`; this module holds the turning-point
table they read (and the likelihood table builds), so it imports no table module.

Pure: no I/O.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro import poutine

from goalbayes.features import bottom_passages
from goalbayes.models.interpolation import multilinear
from goalbayes.sim import Trajectory, wrap_angle

__all__ = [
    "HIT_TOLERANCE",
    "KinematicTable",
    "kinematic_table",
    "observe_turning_points",
    "turning_points",
]

DTYPE = torch.float64
HIT_TOLERANCE = 0.02
FALLBACK_SD = 0.1


def turning_points(theta: np.ndarray, theta_min: float, n_keep: int | None = None):
    """Apex and barrier hit of every complete swing of one movement.

    Args:
        theta: ``(T,)`` unwrapped angle.
        theta_min: The barrier.
        n_keep: Keep only swings whose segment starts before sample ``n_keep`` ends (the
            DoF model's symbol length), so both models see the same swings.

    Returns:
        ``(apex (n,), hit (n,) bool)``.
    """
    theta = np.asarray(theta, dtype=np.float64).reshape(-1)
    limit = len(theta) if n_keep is None else n_keep
    edges = bottom_passages(theta)
    edges = edges[(edges > 0) & (edges < limit)]
    segs = [s for s in np.split(np.arange(limit), edges)[1:-1] if len(s) >= 2]
    dist_top = np.abs(wrap_angle(theta))
    apex = np.array([dist_top[s].min() for s in segs])
    return apex, apex <= theta_min + HIT_TOLERANCE


@dataclass
class KinematicTable:
    """Turning-point likelihood on the goal grid (a cache of the candidates' apexes).

    Attributes:
        hit_prob: ``(*grid,)`` predictive probability of a barrier hit.
        mu, sd: ``(*grid,)`` location and predictive scale of a non-hit apex.
        apex, hit: ``(n_obs,)`` the demonstration's turning points.
    """

    hit_prob: np.ndarray
    mu: np.ndarray
    sd: np.ndarray
    apex: np.ndarray
    hit: np.ndarray

    def log_lik(self) -> np.ndarray:
        """``(*grid, n_obs)`` per-swing log-likelihoods (``"hit"`` plus ``"apex"``)."""
        hit, apex = self.log_lik_parts()
        return hit + apex

    def log_lik_parts(self) -> tuple[np.ndarray, np.ndarray]:
        """``(*grid, n_obs)`` terms of the sites ``"hit"`` (Bernoulli) and ``"apex"``
        (Normal, 0 where the swing hit the barrier: masked)."""
        q = self.hit_prob[..., None]
        normal = -0.5 * ((self.apex - self.mu[..., None]) / self.sd[..., None]) ** 2 - np.log(
            self.sd[..., None] * np.sqrt(2 * np.pi)
        )
        return np.where(self.hit, np.log(q), np.log1p(-q)), np.where(self.hit, 0.0, normal)

    def at(self, values: Mapping[str, torch.Tensor], axes: Mapping[str, np.ndarray]):
        """Multilinear interpolation of ``(hit_prob, mu, sd)`` at continuous values."""
        out = multilinear(np.stack([self.hit_prob, self.mu, self.sd], -1), axes, values)
        return out[..., 0], out[..., 1], out[..., 2]


def kinematic_table(
    candidates: Trajectory,
    grid_values: Mapping[str, np.ndarray],
    demonstration: Trajectory,
    theta_min: np.ndarray | float,
    n_keep: int,
) -> KinematicTable:
    """Turning points of the candidates ``(B, trials, T)`` on the flattened grid.

    Args:
        candidates: The DoF model's candidate simulations (grid flattened into ``B``).
        grid_values: ``name -> (B,)`` flattened grid (``"G"`` always).
        demonstration: The one-trial demonstration.
        theta_min: The imitator's barrier, scalar or ``(B,)`` (a latent axis).
        n_keep: The DoF model's symbol length (the same swings).
    """
    shape_b = len(grid_values["G"])
    th = candidates.theta.reshape(shape_b, -1, candidates.num_steps).numpy()
    tms = np.broadcast_to(np.asarray(theta_min, dtype=np.float64), (shape_b,))
    q, mu, sd = np.empty(shape_b), np.empty(shape_b), np.empty(shape_b)
    for b in range(shape_b):
        parts = [turning_points(trial, tms[b]) for trial in th[b]]
        apex = np.concatenate([p[0] for p in parts])
        hit = np.concatenate([p[1] for p in parts])
        q[b] = (1.0 + hit.sum()) / (2.0 + hit.size)
        free = apex[~hit]
        if free.size >= 2:
            mu[b] = free.mean()
            sd[b] = max(free.std(ddof=1), 1e-3) * np.sqrt(1.0 + 1.0 / free.size)
        else:
            mu[b], sd[b] = float(grid_values["G"][b]), FALLBACK_SD
    demo_tm = float(demonstration.body.theta_min)
    apex, hit = turning_points(demonstration.theta.reshape(-1).numpy(), demo_tm, n_keep)
    return KinematicTable(q, mu, sd, apex, hit)


def observe_turning_points(kin: KinematicTable, q, mu, sd) -> None:
    """The observed sites ``"hit"`` (Bernoulli) and ``"apex"`` (Normal, masked where the
    swing hit the barrier), to be called inside the swing plate.

    Args:
        kin: The turning-point table (the demonstration's apexes and hits).
        q, mu, sd: The hit probability and the non-hit apex location and scale, each of
            the plate's batch shape.
    """
    hit = torch.as_tensor(kin.hit)
    apex = torch.as_tensor(kin.apex, dtype=DTYPE)
    pyro.sample("hit", dist.Bernoulli(probs=q), obs=hit.to(DTYPE))
    with poutine.mask(mask=~hit):
        pyro.sample("apex", dist.Normal(mu, sd), obs=apex)

"""The Weibull-gamma law of sorted K-NN distances (docs/science.md §4.1; Hidaka & Kashyap 2013).

Near a point ``x`` the measure of a ball is ``mu(B(x, r)) = rho r^d``. With ``N`` reference
points the neighbours of ``x`` form, locally, a Poisson process in ``u = r^d`` with rate
``lambda = N rho``, so the sorted K-NN distances ``r_1 <= ... <= r_K`` have density
``lambda^K d^K prod_k r_k^(d-1) exp(-lambda r_K^d)`` (``u_k = r_k^d`` are the first K
arrival times). A gamma prior ``lambda ~ Gamma(a, b)`` (shape ``a``, rate ``b``) integrates
out to the *Weibull-gamma* law (Burr XII for K = 1)::

    log p(r | d, a, b) = K log d + (d - 1) sum_k log r_k + lgamma(a + K) - lgamma(a)
                         + a log b - (a + K) log(b + r_K^d).

It depends on the data only through ``sum_k log r_k`` and ``log r_K``
(:func:`sufficient_statistics`).

This module holds the law twice: :class:`WeibullGamma`, a Pyro/torch distribution (sampling,
gradients, the Pyro model in :mod:`goalbayes.models.dimension`), and its numpy twin
(:func:`weibull_gamma_log_prob`, and the ``(M, N)`` component-major kernels the EM of
:mod:`goalbayes.dimension.em` runs on). Also here: the parameter guards and the per-point
Hill / Levina-Bickel estimate :func:`local_dimension`.

Guards: ``a`` stays inside :data:`SHAPE_BOUNDS` ``= [1e-3, 1e4]`` and ``log b`` inside
:data:`LOG_RATE_BOUNDS` ``= [-700, 700]`` (``exp`` stays finite and non-zero). The upper
bound on ``a`` is the Poisson limit: a component of a uniform measure has a constant rate,
the likelihood then keeps rising ever more slowly as ``a -> inf`` along
``a / b = E[lambda]``, and at ``a = 1e4`` (a 1 % spread of ``lambda``) the gamma law is
indistinguishable from a point mass for K-NN data (the spread of ``log r_K^d`` from K
neighbours alone is ~30 %).

Shapes: distances are ``(N, K)``, positive and ascending along each row; parameters
``(M,)``; the numpy kernels return ``(M, N)`` (component-major, so reductions over points
run along the contiguous axis) and :func:`weibull_gamma_log_prob` ``(N, M)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from pyro.distributions import TorchDistribution
from scipy.special import gammaln, polygamma
from sklearn.utils.validation import check_array
from torch.distributions import constraints
from torch.distributions.utils import broadcast_all

from goalbayes._validation import check_int

__all__ = [
    "LOG_RATE_BOUNDS",
    "SHAPE_BOUNDS",
    "WeibullGamma",
    "check_distances",
    "component_log_pdf",
    "component_log_pdf_parts",
    "inverse_trigamma",
    "local_dimension",
    "sorted_positive",
    "sufficient_statistics",
    "weibull_gamma_log_prob",
]

#: Guard on the gamma shape ``a``; 1e4 is the Poisson limit (module docstring).
SHAPE_BOUNDS = (1e-3, 1e4)
#: Guard on ``log b``: ``exp`` stays finite and non-zero.
LOG_RATE_BOUNDS = (-700.0, 700.0)


class _SortedPositive(constraints.Constraint):
    """Vectors (last axis) of positive, non-decreasing entries."""

    event_dim = 1

    def check(self, value: torch.Tensor) -> torch.Tensor:
        positive = (value > 0).all(-1)
        ordered = (value[..., 1:] >= value[..., :-1]).all(-1)
        return positive & ordered

    def __repr__(self) -> str:
        return "SortedPositive()"


sorted_positive = _SortedPositive()


class WeibullGamma(TorchDistribution):
    """Law of the sorted K-NN distances ``(r_1, ..., r_K)`` under a Poisson-gamma model.

    ``u_k = r_k^d`` are the first K arrival times of a Poisson process of rate ``lambda``,
    and ``lambda ~ Gamma(shape, rate)``; ``lambda`` is integrated out (module docstring).

    Args:
        dimension: ``d > 0``, tensor of batch shape (broadcast with the others).
        shape: Gamma shape ``a > 0`` (stored as ``concentration``; ``shape`` is a method
            of every Pyro distribution).
        rate: Gamma rate ``b > 0``.
        num_neighbors: ``K >= 1``; the event shape is ``(K,)``.
        validate_args: As in torch.

    ``log_prob(value)`` takes ``(..., K)`` sorted positive vectors and returns the
    broadcast batch shape; ``sample(sample_shape)`` returns ``sample_shape + batch_shape +
    (K,)``, drawn from torch's global generator (seed it with ``torch.manual_seed``).
    """

    arg_constraints = {
        "dimension": constraints.positive,
        "concentration": constraints.positive,
        "rate": constraints.positive,
    }
    has_rsample = True

    def __init__(
        self,
        dimension: torch.Tensor | float,
        shape: torch.Tensor | float,
        rate: torch.Tensor | float,
        num_neighbors: int,
        validate_args: bool | None = None,
    ) -> None:
        self.num_neighbors = check_int("num_neighbors", num_neighbors, min=1)
        self.dimension, self.concentration, self.rate = broadcast_all(dimension, shape, rate)
        super().__init__(
            self.dimension.shape, torch.Size([self.num_neighbors]), validate_args=validate_args
        )

    @constraints.dependent_property(is_discrete=False, event_dim=1)
    def support(self) -> constraints.Constraint:
        return sorted_positive

    def expand(self, batch_shape: torch.Size, _instance: Any = None) -> WeibullGamma:
        new = self._get_checked_instance(WeibullGamma, _instance)
        batch_shape = torch.Size(batch_shape)
        new.dimension = self.dimension.expand(batch_shape)
        new.concentration = self.concentration.expand(batch_shape)
        new.rate = self.rate.expand(batch_shape)
        new.num_neighbors = self.num_neighbors
        super(WeibullGamma, new).__init__(batch_shape, self.event_shape, validate_args=False)
        new._validate_args = self._validate_args
        return new

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        if self._validate_args:
            self._validate_sample(value)
        k = self.num_neighbors
        log_r = value.log()
        sum_log_r = log_r.sum(-1)
        log_r_max = log_r[..., -1]
        d, a = self.dimension, self.concentration
        log_b = self.rate.log()
        t = d * log_r_max - log_b  # log(r_K^d / b)
        return (
            k * (d.log() - log_b)
            + (d - 1.0) * sum_log_r
            + torch.lgamma(a + k)
            - torch.lgamma(a)
            - (a + k) * torch.logaddexp(t, torch.zeros_like(t))
        )

    def rsample(self, sample_shape: torch.Size = torch.Size()) -> torch.Tensor:  # noqa: B008
        shape = self._extended_shape(sample_shape)  # sample + batch + (K,)
        lam = torch.distributions.Gamma(self.concentration, self.rate).rsample(sample_shape)
        gaps = torch.empty(shape, dtype=lam.dtype, device=lam.device).exponential_()
        u = gaps.cumsum(-1) / lam.unsqueeze(-1)  # Poisson arrival times in u = r^d
        return u.pow(1.0 / self.dimension.unsqueeze(-1))


# =========================================================================== numpy twin
# Internally every per-point, per-component array is laid out (M, N), component-major, so
# that the reductions over points run along the contiguous axis.
def sufficient_statistics(distances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sum_k log r_k, log r_K)``, each ``(N,)``, of ``(N, K)`` positive distances."""
    log_r = np.log(distances)
    return log_r.sum(axis=1), np.ascontiguousarray(log_r[:, -1])


def _softplus(t: np.ndarray) -> np.ndarray:
    """``log(1 + exp(t))``, stable (several times faster than ``np.logaddexp(0, t)``)."""
    out = np.exp(-np.abs(t))
    np.log1p(out, out=out)
    out += np.maximum(t, 0.0)
    return out


def component_log_pdf_parts(
    sum_log_r: np.ndarray, log_r_max: np.ndarray, k: int, theta: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(M, N)`` component log-densities and the intermediates the M-step reuses.

    Args:
        sum_log_r, log_r_max: ``(N,)`` sufficient statistics.
        k: K.
        theta: ``(M, 3)`` = (log d, log a, log b).

    Returns:
        ``lp``, ``t = log(r_K^d / b)`` and ``softplus(t) = log(1 + r_K^d / b)``, all (M, N).
    """
    log_d, log_a, log_b = theta[:, 0:1], theta[:, 1:2], theta[:, 2:3]
    d, a = np.exp(log_d), np.exp(log_a)
    t = d * log_r_max - log_b
    sp = _softplus(t)
    lp = sp * -(a + k)
    lp += (d - 1.0) * sum_log_r
    lp += k * (log_d - log_b) + gammaln(a + k) - gammaln(a)
    return lp, t, sp


def component_log_pdf(
    sum_log_r: np.ndarray, log_r_max: np.ndarray, k: int, theta: np.ndarray
) -> np.ndarray:
    """``(M, N)`` component log-densities; ``theta`` is ``(M, 3)`` = (log d, log a, log b)."""
    return component_log_pdf_parts(sum_log_r, log_r_max, k, theta)[0]


def check_distances(distances: Any) -> np.ndarray:
    """Validate ``(N, K)`` K-NN distances: float64, finite, > 0, ascending along each row.

    Raises:
        ValueError: otherwise (zero distances must be floored first).
    """
    dist = check_array(distances, dtype=np.float64, ensure_min_samples=1)
    if (dist <= 0).any():
        raise ValueError("distances must be > 0 (floor zero distances first)")
    if (np.diff(dist, axis=1) < 0).any():
        raise ValueError("distances must be sorted ascending along each row")
    return dist


def weibull_gamma_log_prob(distances: Any, dimension: Any, shape: Any, rate: Any) -> np.ndarray:
    """Component log-densities of K-NN distance vectors (numpy twin of :class:`WeibullGamma`).

    Args:
        distances: ``(N, K)`` positive, row-wise ascending.
        dimension: ``(M,)`` component dimensions ``d``.
        shape: ``(M,)`` gamma shapes ``a``.
        rate: ``(M,)`` gamma rates ``b``.

    Returns:
        ``(N, M)`` float64 ``log p(r_n | d_m, a_m, b_m)``.
    """
    dist = check_distances(distances)
    params = [np.atleast_1d(np.asarray(p, dtype=np.float64)) for p in (dimension, shape, rate)]
    params = np.broadcast_arrays(*params)
    if any((p <= 0).any() or not np.isfinite(p).all() for p in params):
        raise ValueError("dimension, shape and rate must be finite and > 0")
    theta = np.log(np.stack(params, axis=1))
    sum_log_r, log_r_max = sufficient_statistics(dist)
    return component_log_pdf(sum_log_r, log_r_max, dist.shape[1], theta).T


def local_dimension(distances: Any) -> np.ndarray:
    """Per-point Hill / Levina-Bickel estimate ``(K - 1) / sum_k log(r_K / r_k)``.

    Args:
        distances: ``(N, K)`` positive, ascending, ``K >= 2``.

    Returns:
        ``(N,)`` float64; ``inf`` where all K distances tie.
    """
    dist = check_distances(distances)
    k = dist.shape[1]
    if k < 2:
        raise ValueError("the local dimension estimate needs K >= 2 neighbours")
    sum_log_r, log_r_max = sufficient_statistics(dist)
    gap = k * log_r_max - sum_log_r
    with np.errstate(divide="ignore"):
        return np.where(gap > 0, (k - 1) / np.maximum(gap, 1e-300), np.inf)


def inverse_trigamma(v: Any, floor: float = 1e-6) -> np.ndarray:
    """Solve ``polygamma(1, a) = v`` for ``a > 0`` (``v > 0``) by 8 Newton steps.

    The moment estimate of a gamma shape from the variance of a log-gamma variable (used by
    the EM starts and by the Pyro model's initial values).

    Args:
        v: Target trigamma values, any shape, ``> 0``.
        floor: Lower bound kept by every Newton iterate.

    Returns:
        ``a`` of the shape of ``v`` (float64).
    """
    v = np.asarray(v, dtype=np.float64)
    a = 1.0 / v + 0.5  # psi_1(a) ~ 1/a + 1/(2 a^2)
    for _ in range(8):
        a = np.maximum(a - (polygamma(1, a) - v) / polygamma(2, a), floor)
    return a

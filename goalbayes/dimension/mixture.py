"""Weibull-gamma pointwise-dimension estimator (docs/science.md §4.1; Hidaka & Kashyap 2013).

Model
-----
Near a point ``x`` the measure of a ball is ``mu(B(x, r)) = rho r^d``. With ``N`` reference
points the neighbours of ``x`` form, locally, a Poisson process in ``u = r^d`` with rate
``lambda = N rho``, so the sorted K-NN distances ``r_1 <= ... <= r_K`` have density
``lambda^K d^K prod_k r_k^(d-1) exp(-lambda r_K^d)`` (``u_k = r_k^d`` are the first K
arrival times). A gamma prior ``lambda ~ Gamma(a, b)`` (shape ``a``, rate ``b``) integrates
out to the *Weibull-gamma* law (Burr XII for K = 1)::

    log p(r | d, a, b) = K log d + (d - 1) sum_k log r_k + lgamma(a + K) - lgamma(a)
                         + a log b - (a + K) log(b + r_K^d).

It depends on the data only through ``sum_k log r_k`` and ``log r_K``. A mixture of M such
components (weights ``pi_m``) is fitted by EM; M is chosen by AIC with ``4 M - 1`` free
parameters; components are sorted by ``d`` (label order is the dimension order). A point's
*symbol* is ``argmax_m P_m(x)`` and its *pointwise dimension* ``sum_m P_m(x) d_m``
(paper 4.2, eq. 4.1).

EM
--
Responsibilities are computed in log space. The M-step updates the weights in closed form
and ``(log d, log a, log b)`` of *all components at once* by one damped Newton step with
the analytic 3 x 3 Hessian (eigenvalues floored, so the step is an ascent direction even
where the objective is not concave), followed by a vectorised backtracking line search that
only accepts a component's step when its expected complete-data log-likelihood does not
decrease: a generalised EM step. SQUAREM (Varadhan & Roland 2008) extrapolates pairs of
such steps; an extrapolated state is kept only if it beats the plain second step, so the
observed log-likelihood of the accepted states never decreases
(``log_likelihood_history_``). Everything is numpy over ``(M, N)`` arrays; no per-component
optimiser loop.

Guards: ``d`` stays inside ``dimension_bounds`` (default ``[0.01, 100]``), ``a`` inside
``[1e-3, 1e4]`` and ``log b`` inside ``[-700, 700]``. The upper bound on ``a`` is the
Poisson limit: a component of a uniform measure has a constant rate, the likelihood then
keeps rising ever more slowly as ``a -> inf`` along ``a / b = E[lambda]``, and at
``a = 1e4`` (a 1 % spread of ``lambda``) the gamma law is indistinguishable from a point
mass for K-NN data (the spread of ``log r_K^d`` from K neighbours alone is ~30 %).
Components whose expected count falls below ``max(4, 1e-3 N)`` are pruned (a vanishing
component otherwise drifts to a degenerate spike), so a fit asked for M components may end
with fewer; ``n_components_`` is the number actually kept and AIC counts only those.

Starts: the quantile split of the points by their local (Hill / Levina-Bickel) dimension
estimate ``(K - 1) / sum_k log(r_K / r_k)``; ``n_init - 1`` k-means++ starts (from
``random_state``) on the standardised pair (log local dimension, log r_K); and, in the AIC
sweep, every component of the (M-1)-component fit split in two at the median local
dimension of its points (greedy EM). With several starts each gets 10 EM steps and only
the best is run to convergence.

Scale and reference-size convention
-----------------------------------
Distances enter the likelihood *in units of the length scale of their reference set*:
``r~ = r / s(R)``, with ``s(R)`` the RMS distance of the reference points to their
centroid (``scale="rms"``; stored as ``scale_`` for the fit set, recomputed for every new
reference set). Rescaling the data by ``c`` rescales every distance and ``s`` by ``c``, so
``r~`` and with it every fitted parameter, symbol and score is unchanged (exactly, up to
rounding; bitwise for powers of two). Without this normalisation (``scale=None``) the
fitted ``d`` and ``a`` are still unchanged but, since ``r^d ~ Exp(lambda)`` locally,
rescaling by ``c`` maps ``lambda -> lambda / c^d`` and hence the gamma rate
``b -> b c^d``: the rate is the only parameter that carries the length unit, and it carries
it to the power ``d``, different per component, so no single distance unit can be fixed
after the fact. Normalising by the
reference set's own scale is what makes positions twice as large (a pendulum of length 2
tracing the same angles) give the same symbols, which the completion task needs (paper
4.2, first remark: the candidate is scored against its own trajectory).

The rate ``lambda = N rho`` is proportional to the number of reference points ``N``. The
fit stores its effective reference size ``n_reference_`` (``N - 1 - 2 w`` under
self-reference with Theiler window ``w``); a reference set of ``N'`` effective points is
scored with ``b' = b n_reference_ / N'`` (the gamma law of ``lambda N' / N``). Together:
a trajectory scored against a subsample, a longer run of the same process, or the same
data times 2 gets the same symbols as far as its geometry is the same (tests in
``tests/test_dimension.py``; the scale ``s`` of a subsample or longer run of a stationary
process is the same up to sampling noise). "As far as": another reference sample moves
the K-NN distances of every point at random, and a denser reference probes smaller
scales, where a noisy attractor is genuinely higher-dimensional; the correction removes
the systematic shift of the rate, not these (numbers in ``notes/dimension_report.md``).

Zero distances
--------------
Exact repeats give zero distances, whose log is -inf: a clamped pendulum sits on the
barrier with velocity 0, so its 2-D positions (and low-lag embeddings) repeat exactly;
integer data repeat too. In the 40-D delay embedding of the paper (20 lags) a repeat needs
20 identical consecutive samples and none occurs in the demonstrations. Two documented
treatments (``duplicates``):

* ``"exclude"`` (default): neighbours at distance exactly 0 are skipped, so the K
  distances are to the nearest points at *other* locations (the repeated state is
  described by the geometry of the trajectory around it). The effective reference size is
  not reduced for the (few) skipped repeats.
* ``"floor"``: repeats are kept as neighbours at the floor distance.

In both cases scaled distances are floored at ``distance_floor`` (default ``1e-8`` of the
reference set's RMS radius), far below any K-NN distance of a few thousand points. The
floor alone is *not* the default because a point with K or more exact copies then has K
tied distances, which the model reads as the limit ``d -> inf`` (all neighbours at the
same radius): such points form a spurious very-high-dimensional component, limited only
by the parameter bounds (d ~ 38 for the clamped 2-D pendulum positions). A data
set whose points are all identical has ``s = 0`` and is rejected; under ``"exclude"`` a
point without K neighbours at a positive distance is rejected.

Shapes
------
``X`` is ``(N, D)`` (one trajectory or point set, e.g. a delay embedding), ``reference``
``(N', D)``; K-NN distances are ``(N, K)``; per-point outputs are ``(N,)`` or ``(N, M)``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from pyro.distributions import TorchDistribution
from scipy.special import digamma, gammaln, logsumexp, polygamma
from sklearn.base import BaseEstimator, DensityMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_array, check_is_fitted, validate_data
from torch.distributions import constraints
from torch.distributions.utils import broadcast_all

from goalbayes.dimension.neighbors import knn_distances

__all__ = [
    "SHAPE_BOUNDS",
    "MixtureFit",
    "WeibullGamma",
    "WeibullGammaMixture",
    "fit_weibull_gamma_mixture",
    "local_dimension",
    "reference_scale",
    "weibull_gamma_log_prob",
]

# Bounds that keep every component non-degenerate (see the module docstring).
SHAPE_BOUNDS = (1e-3, 1e4)  # guard on the gamma shape a; 1e4 = the Poisson limit (docstring)
_SHAPE_BOUNDS = SHAPE_BOUNDS
_LOG_RATE_BOUNDS = (-700.0, 700.0)  # exp() stays finite and non-zero
_MAX_LOG_STEP = 2.0  # largest Newton move of a log-parameter in one M-step


# =========================================================================== distribution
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
        if (
            isinstance(num_neighbors, bool)
            or not isinstance(num_neighbors, numbers.Integral)
            or num_neighbors < 1
        ):
            raise ValueError(f"num_neighbors must be an integer >= 1, got {num_neighbors!r}")
        self.dimension, self.concentration, self.rate = broadcast_all(dimension, shape, rate)
        self.num_neighbors = int(num_neighbors)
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


# =========================================================================== numpy core
# Internally every per-point, per-component array is laid out (M, N), component-major, so
# that the reductions over points run along the contiguous axis.
def _suff_stats(distances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sum_k log r_k, log r_K)``, each ``(N,)``, of ``(N, K)`` positive distances."""
    log_r = np.log(distances)
    return log_r.sum(axis=1), np.ascontiguousarray(log_r[:, -1])


def _softplus(t: np.ndarray) -> np.ndarray:
    """``log(1 + exp(t))``, stable (several times faster than ``np.logaddexp(0, t)``)."""
    out = np.exp(-np.abs(t))
    np.log1p(out, out=out)
    out += np.maximum(t, 0.0)
    return out


def _log_pdf_parts(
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


def _log_pdf(sum_log_r: np.ndarray, log_r_max: np.ndarray, k: int, theta: np.ndarray) -> np.ndarray:
    """``(M, N)`` component log-densities; ``theta`` is ``(M, 3)`` = (log d, log a, log b)."""
    return _log_pdf_parts(sum_log_r, log_r_max, k, theta)[0]


def _e_step(lp: np.ndarray, log_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Responsibilities ``(M, N)`` and per-point log-likelihoods ``(N,)``."""
    joint = lp + log_w[:, None]
    top = joint.max(axis=0)
    joint -= top
    np.exp(joint, out=joint)
    total = joint.sum(axis=0)
    joint /= total
    return joint, top + np.log(total)


def _check_distances(distances: Any) -> np.ndarray:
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
    dist = _check_distances(distances)
    params = [np.atleast_1d(np.asarray(p, dtype=np.float64)) for p in (dimension, shape, rate)]
    params = np.broadcast_arrays(*params)
    if any((p <= 0).any() or not np.isfinite(p).all() for p in params):
        raise ValueError("dimension, shape and rate must be finite and > 0")
    theta = np.log(np.stack(params, axis=1))
    sum_log_r, log_r_max = _suff_stats(dist)
    return _log_pdf(sum_log_r, log_r_max, dist.shape[1], theta).T


def local_dimension(distances: Any) -> np.ndarray:
    """Per-point Hill / Levina-Bickel estimate ``(K - 1) / sum_k log(r_K / r_k)``.

    Args:
        distances: ``(N, K)`` positive, ascending, ``K >= 2``.

    Returns:
        ``(N,)`` float64; ``inf`` where all K distances tie.
    """
    dist = _check_distances(distances)
    k = dist.shape[1]
    if k < 2:
        raise ValueError("the local dimension estimate needs K >= 2 neighbours")
    sum_log_r, log_r_max = _suff_stats(dist)
    gap = k * log_r_max - sum_log_r
    with np.errstate(divide="ignore"):
        return np.where(gap > 0, (k - 1) / np.maximum(gap, 1e-300), np.inf)


def reference_scale(reference: np.ndarray) -> float:
    """RMS distance of the ``(N, D)`` points to their centroid (the length unit)."""
    centred = reference - reference.mean(axis=0)
    return float(np.sqrt(np.einsum("ij,ij->", centred, centred) / reference.shape[0]))


def _inverse_trigamma(v: np.ndarray) -> np.ndarray:
    """Solve ``polygamma(1, a) = v`` for ``a > 0`` (``v > 0``) by Newton's method."""
    v = np.asarray(v, dtype=np.float64)
    a = 1.0 / v + 0.5  # psi_1(a) ~ 1/a + 1/(2 a^2)
    for _ in range(8):
        a = np.maximum(a - (polygamma(1, a) - v) / polygamma(2, a), 1e-6)
    return a


@dataclass
class MixtureFit:
    """Result of :func:`fit_weibull_gamma_mixture` (components sorted by dimension).

    Attributes:
        weights: ``(M,)`` mixture weights ``pi``.
        dimensions: ``(M,)`` dimensions ``d``, ascending.
        shapes: ``(M,)`` gamma shapes ``a``.
        rates: ``(M,)`` gamma rates ``b``.
        log_likelihood: Total observed log-likelihood of the distances.
        n_iter: EM steps (M-steps) of the best run.
        converged: Whether the best run met ``tol``.
        history: Mean per-point log-likelihood of every accepted state of the best run,
            in order (non-decreasing, except at a pruning, see ``n_pruned``).
        n_pruned: Components pruned in the best run.
        n_components_requested: M asked for.
    """

    weights: np.ndarray
    dimensions: np.ndarray
    shapes: np.ndarray
    rates: np.ndarray
    log_likelihood: float
    n_iter: int
    converged: bool
    history: list[float] = field(default_factory=list)
    n_pruned: int = 0
    n_components_requested: int = 0

    @property
    def n_components(self) -> int:
        """M actually fitted (after pruning)."""
        return int(self.weights.shape[0])

    @property
    def n_parameters(self) -> int:
        """Free parameters, ``4 M - 1``."""
        return 4 * self.n_components - 1

    @property
    def aic(self) -> float:
        """Akaike information criterion ``2 (4 M - 1) - 2 log L``."""
        return 2.0 * self.n_parameters - 2.0 * self.log_likelihood


def _moment_init(
    resp: np.ndarray,
    sum_log_r: np.ndarray,
    log_r_max: np.ndarray,
    k: int,
    log_d_bounds: tuple[float, float],
) -> np.ndarray:
    """``(M, 3)`` starting (log d, log a, log b) from soft assignments ``resp`` ``(M, N)``."""
    w = resp / np.maximum(resp.sum(axis=1, keepdims=True), 1e-300)
    if k >= 2:
        gap = np.maximum(k * log_r_max - sum_log_r, 1e-12)
        d = (k - 1) / (w @ gap)  # pooled Hill estimate
    else:  # spread of log r_1 = spread of log(Gamma(1) / lambda) / d, taking a ~ 10
        var_z = (w * (log_r_max - (w @ log_r_max)[:, None]) ** 2).sum(1)
        d = np.sqrt((polygamma(1, 1.0) + polygamma(1, 10.0)) / np.maximum(var_z, 1e-12))
    log_d = np.clip(np.log(d), *log_d_bounds)
    y = np.exp(log_d)[:, None] * log_r_max  # log u = d log r_K, (M, N)
    mean_y = (w * y).sum(1)
    var_y = (w * (y - mean_y[:, None]) ** 2).sum(1)
    # log u = log Gamma(K, 1) - log lambda: var = psi_1(K) + psi_1(a),
    # mean = psi(K) - psi(a) + log b.
    a = np.clip(_inverse_trigamma(np.maximum(var_y - polygamma(1, k), 1e-3)), *_SHAPE_BOUNDS)
    log_b = mean_y - digamma(k) + digamma(a)
    return np.stack([log_d, np.log(a), np.clip(log_b, *_LOG_RATE_BOUNDS)], axis=1)


def _initial_resp(
    init: int,
    n_components: int,
    sum_log_r: np.ndarray,
    log_r_max: np.ndarray,
    k: int,
    rng: np.random.RandomState,
) -> np.ndarray:
    """Hard ``(M, N)`` initial assignments: quantiles (init 0) or k-means++ (later inits)."""
    n = sum_log_r.shape[0]
    if k >= 2:
        gap = np.maximum(k * log_r_max - sum_log_r, 1e-12)
        feats = np.stack([np.log(k - 1) - np.log(gap), log_r_max], axis=1)
    else:
        feats = log_r_max[:, None]
    feats = (feats - feats.mean(0)) / np.maximum(feats.std(0), 1e-12)
    if init == 0 or n_components == 1:
        order = np.argsort(feats[:, 0], kind="stable")
        labels = np.empty(n, dtype=np.int64)
        labels[order] = np.arange(n) * n_components // n
    else:
        centres = [feats[rng.randint(n)]]
        sq = ((feats - centres[0]) ** 2).sum(1)
        for _ in range(1, n_components):
            total = sq.sum()
            pick = rng.randint(n) if total <= 0 else rng.choice(n, p=sq / total)
            centres.append(feats[pick])
            sq = np.minimum(sq, ((feats - feats[pick]) ** 2).sum(1))
        c = np.array(centres)
        for _ in range(10):  # a few Lloyd iterations
            labels = ((feats[:, None, :] - c[None]) ** 2).sum(2).argmin(1)
            for m in range(n_components):
                if (labels == m).any():
                    c[m] = feats[labels == m].mean(0)
    resp = np.zeros((n_components, n))
    resp[labels, np.arange(n)] = 1.0
    # An empty group would give a degenerate start: hand it a few random points.
    for m in np.flatnonzero(resp.sum(1) == 0):
        idx = rng.choice(n, size=min(n, 5), replace=False)
        resp[:, idx] = 0.0
        resp[m, idx] = 1.0
    return resp


def _newton_m_step(
    theta: np.ndarray,
    parts: tuple[np.ndarray, np.ndarray, np.ndarray],
    resp: np.ndarray,
    counts: np.ndarray,
    sum_log_r: np.ndarray,
    log_r_max: np.ndarray,
    k: int,
    lower: np.ndarray,
    upper: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """One damped Newton step on every component's expected log-likelihood at once.

    Args:
        theta: ``(M, 3)`` current (log d, log a, log b).
        parts: ``(lp, t, softplus(t))`` at ``theta`` (see :func:`_log_pdf_parts`).
        resp: ``(M, N)`` responsibilities; ``counts`` their row sums ``(M,)``.
        sum_log_r, log_r_max: ``(N,)`` sufficient statistics.
        k: K.
        lower, upper: ``(3,)`` box bounds of theta.

    Returns:
        The new ``theta`` and its ``parts``; a component's step is kept only if its
        expected log-likelihood ``sum_n resp_mn lp_mn`` does not decrease (backtracking
        otherwise).
    """
    lp, t, sp = parts
    d = np.exp(theta[:, 0])
    a = np.exp(theta[:, 1])
    dz = d[:, None] * log_r_max  # (M, N)
    q = np.exp(t - sp)  # sigmoid(t)
    wq = resp * q
    wr = wq * (1.0 - q)
    s_l = resp @ sum_log_r
    s_q = wq.sum(1)
    s_qdz = np.einsum("mn,mn->m", wq, dz)
    s_r = wr.sum(1)
    wr *= dz
    s_rdz = wr.sum(1)
    s_rdz2 = np.einsum("mn,mn->m", wr, dz)
    s_sp = np.einsum("mn,mn->m", resp, sp)
    q_old = np.einsum("mn,mn->m", resp, lp)
    ak = a + k
    g_a = a * ((digamma(ak) - digamma(a)) * counts - s_sp)
    grad = np.stack([k * counts + d * s_l - ak * s_qdz, g_a, -k * counts + ak * s_q], axis=1)
    hess = np.empty((theta.shape[0], 3, 3))
    hess[:, 0, 0] = d * s_l - ak * (s_qdz + s_rdz2)
    hess[:, 0, 1] = hess[:, 1, 0] = -a * s_qdz
    hess[:, 0, 2] = hess[:, 2, 0] = ak * s_rdz
    hess[:, 1, 1] = g_a + a * a * (polygamma(1, ak) - polygamma(1, a)) * counts
    hess[:, 1, 2] = hess[:, 2, 1] = a * s_q
    hess[:, 2, 2] = -ak * s_r
    bad = ~(np.isfinite(hess).all(axis=(1, 2)) & np.isfinite(grad).all(axis=1))
    hess[bad], grad[bad] = -np.eye(3), 0.0  # no step for a numerically broken component
    # Ascent direction: |-H| (eigenvalues made positive and floored), a Newton step where
    # the objective is concave and a scaled gradient step where it is not.
    eigval, eigvec = np.linalg.eigh(-hess)
    eigval = np.abs(eigval)
    eigval = np.maximum(eigval, 1e-6 * np.maximum(eigval.max(axis=1, keepdims=True), 1e-12))
    step = np.einsum("mij,mj->mi", eigvec, np.einsum("mji,mj->mi", eigvec, grad) / eigval)
    step *= np.minimum(1.0, _MAX_LOG_STEP / np.maximum(np.abs(step).max(1), 1e-300))[:, None]

    theta_new = theta.copy()
    lp_new, t_new, sp_new = lp.copy(), t.copy(), sp.copy()
    # Components whose first-order gain is lost in the rounding of Q keep their parameters
    # (converged, or pinned at a bound); the others backtrack at most 6 times.
    move = np.clip(theta + step, lower, upper) - theta
    gain = np.einsum("mi,mi->m", grad, move)
    todo = np.flatnonzero(gain > 1e-12 * (np.abs(q_old) + 1.0))
    frac = 1.0
    for _ in range(6):
        trial = np.clip(theta[todo] + frac * step[todo], lower, upper)
        lp_trial, t_trial, sp_trial = _log_pdf_parts(sum_log_r, log_r_max, k, trial)
        q_trial = np.einsum("mn,mn->m", resp[todo], lp_trial)
        ok = np.isfinite(q_trial) & (q_trial >= q_old[todo])
        idx = todo[ok]
        theta_new[idx] = trial[ok]
        lp_new[idx], t_new[idx], sp_new[idx] = lp_trial[ok], t_trial[ok], sp_trial[ok]
        todo = todo[~ok]
        if todo.size == 0:
            break
        frac *= 0.25
    return theta_new, (lp_new, t_new, sp_new)


class _EM:
    """EM for the Weibull-gamma mixture with SQUAREM acceleration (monotone).

    Each EM map ``F`` is an E-step followed by the closed-form weight update and one
    Newton M-step (a generalised EM step). SQUAREM (Varadhan & Roland 2008, step S3)
    extrapolates two EM steps, then applies one stabilising EM step; the extrapolated
    state is kept only if its log-likelihood is at least that of the plain second EM
    step, so the accepted states never decrease the likelihood.
    """

    def __init__(
        self,
        sum_log_r: np.ndarray,
        log_r_max: np.ndarray,
        k: int,
        log_d_bounds: tuple[float, float],
    ) -> None:
        self.s, self.z, self.k = sum_log_r, log_r_max, k
        self.n = sum_log_r.shape[0]
        self.lower = np.array([log_d_bounds[0], math.log(_SHAPE_BOUNDS[0]), _LOG_RATE_BOUNDS[0]])
        self.upper = np.array([log_d_bounds[1], math.log(_SHAPE_BOUNDS[1]), _LOG_RATE_BOUNDS[1]])
        self.min_count = max(4.0, 1e-3 * self.n)
        self.n_steps = 0

    def state(self, theta: np.ndarray, log_w: np.ndarray) -> dict[str, Any]:
        """Evaluate a parameter state: lp, responsibilities, mean log-likelihood."""
        parts = _log_pdf_parts(self.s, self.z, self.k, theta)
        return self._with_parts(theta, log_w, parts)

    def _with_parts(
        self,
        theta: np.ndarray,
        log_w: np.ndarray,
        parts: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> dict[str, Any]:
        resp, ll_point = _e_step(parts[0], log_w)
        return {
            "theta": theta,
            "log_w": log_w,
            "parts": parts,
            "resp": resp,
            "counts": resp.sum(axis=1),
            "ll": float(ll_point.mean()),
        }

    def needs_pruning(self, st: dict[str, Any]) -> bool:
        return bool((st["counts"] < self.min_count).any() and st["counts"].size > 1)

    def prune(self, st: dict[str, Any]) -> tuple[dict[str, Any], int]:
        keep = st["counts"] >= self.min_count
        if not keep.any():
            keep = st["counts"] == st["counts"].max()
        log_w = st["log_w"][keep]
        log_w = log_w - logsumexp(log_w)
        parts = tuple(p[keep] for p in st["parts"])
        return self._with_parts(st["theta"][keep], log_w, parts), int((~keep).sum())

    def step(self, st: dict[str, Any]) -> dict[str, Any]:
        """One generalised EM step from an evaluated state."""
        self.n_steps += 1
        counts = st["counts"]
        log_w = np.log(np.maximum(counts, 1e-300) / self.n)
        theta, parts = _newton_m_step(
            st["theta"],
            st["parts"],
            st["resp"],
            counts,
            self.s,
            self.z,
            self.k,
            self.lower,
            self.upper,
        )
        return self._with_parts(theta, log_w, parts)

    @staticmethod
    def _vec(st: dict[str, Any]) -> np.ndarray:
        return np.concatenate([st["theta"].ravel(), st["log_w"]])

    def extrapolate(
        self, s0: dict[str, Any], s1: dict[str, Any], s2: dict[str, Any]
    ) -> dict[str, Any] | None:
        """SQUAREM-S3 extrapolation plus a stabilising step, or None if it does not help."""
        v0, v1, v2 = self._vec(s0), self._vec(s1), self._vec(s2)
        r = v1 - v0
        v = v2 - 2.0 * v1 + v0
        nv = float(np.linalg.norm(v))
        if not nv > 0:
            return None
        alpha = -float(np.linalg.norm(r)) / nv
        m = s0["theta"].shape[0]
        for _ in range(3):
            if alpha > -1.0 - 1e-3:
                return None
            x = v0 - 2.0 * alpha * r + alpha * alpha * v
            theta = np.clip(x[: 3 * m].reshape(m, 3), self.lower, self.upper)
            log_w = x[3 * m :] - logsumexp(x[3 * m :])
            if np.isfinite(theta).all() and np.isfinite(log_w).all():
                trial = self.state(theta, log_w)
                if np.isfinite(trial["ll"]) and not self.needs_pruning(trial):
                    stab = self.step(trial)
                    if stab["ll"] >= s2["ll"]:
                        return stab
            alpha = 0.5 * (alpha - 1.0)  # back towards the plain EM state (alpha = -1)
        return None

    def start(self, resp0: np.ndarray) -> None:
        """Initialise from ``(M, N)`` responsibilities (moment estimates per component)."""
        log_d_bounds = (self.lower[0], self.upper[0])
        theta = np.clip(
            _moment_init(resp0, self.s, self.z, self.k, log_d_bounds), self.lower, self.upper
        )
        log_w = np.log(np.maximum(resp0.mean(axis=1), 1e-300))
        log_w -= logsumexp(log_w)
        self.st = self.state(theta, log_w)
        self.history = [self.st["ll"]]
        self.n_pruned = 0
        self.converged = False

    def advance(self, max_steps: int, tol: float, accelerate: bool = True) -> None:
        """Run EM cycles until ``n_steps >= max_steps`` or a cycle gains less than tol."""
        history = self.history
        st = self.st
        while self.n_steps < max_steps and not self.converged:
            if self.needs_pruning(st):
                st, p = self.prune(st)
                self.n_pruned += p
                history.append(st["ll"])
            s0 = st
            st = self.step(s0)
            history.append(st["ll"])
            if accelerate and self.n_steps + 2 <= max_steps and not self.needs_pruning(st):
                s1 = st
                st = self.step(s1)
                history.append(st["ll"])
                if not self.needs_pruning(st):
                    s3 = self.extrapolate(s0, s1, st)
                    if s3 is not None:
                        st = s3
                        history.append(st["ll"])
            if abs(st["ll"] - s0["ll"]) < tol:
                self.converged = True
        self.st = st


def _split_resp(
    previous: MixtureFit, sum_log_r: np.ndarray, log_r_max: np.ndarray, k: int
) -> list[np.ndarray]:
    """``(M, N)`` starts made by splitting each component of an (M-1)-component fit.

    The points of the split component (by responsibility) are divided at the weighted
    median of their local dimension estimate (or of ``log r_K`` when ``K = 1``).
    """
    theta = np.log(np.stack([previous.dimensions, previous.shapes, previous.rates], axis=1))
    resp, _ = _e_step(_log_pdf(sum_log_r, log_r_max, k, theta), np.log(previous.weights))
    if k >= 2:
        key = -np.log(np.maximum(k * log_r_max - sum_log_r, 1e-12))
    else:
        key = log_r_max
    order = np.argsort(key, kind="stable")
    out = []
    for j in range(resp.shape[0]):
        cum = np.cumsum(resp[j, order])
        if cum[-1] <= 0:
            continue
        below = np.zeros(key.shape[0], dtype=bool)
        below[order[: np.searchsorted(cum, 0.5 * cum[-1]) + 1]] = True
        new = np.concatenate([resp, resp[j : j + 1] * below], axis=0)
        new[j] *= ~below
        out.append(new)
    return out


def fit_weibull_gamma_mixture(
    distances: Any,
    n_components: int,
    *,
    n_init: int = 1,
    max_iter: int = 500,
    tol: float = 1e-6,
    dimension_bounds: tuple[float, float] = (0.01, 100.0),
    random_state: int | np.random.RandomState | None = None,
    previous: MixtureFit | None = None,
    screen_steps: int = 10,
    accelerate: bool = True,
) -> MixtureFit:
    """Fit an M-component Weibull-gamma mixture to K-NN distance vectors by EM.

    Starting points: the quantile split of the local dimension (always), ``n_init - 1``
    k-means++ starts, and, when ``previous`` (an (M-1)-component fit of the same data)
    is given, one start per component of it, split in two. With more than one start,
    each runs ``screen_steps`` EM steps and only the best is run to convergence.

    Args:
        distances: ``(N, K)`` positive distances, ascending along each row (already in the
            units and with the floor the caller wants; no scaling is applied here).
        n_components: M >= 1.
        n_init: Number of quantile / random starts (see above).
        max_iter: EM steps (M-steps) of the selected run.
        tol: Convergence threshold on the gain of the mean per-point log-likelihood over
            one (accelerated) EM cycle.
        dimension_bounds: ``(d_min, d_max)`` kept by every component.
        random_state: Seed or ``RandomState`` for the k-means++ starts.
        previous: Optional (M-1)-component fit to split (greedy starts).
        screen_steps: EM steps given to every start before choosing one.
        accelerate: SQUAREM acceleration (default); False runs plain generalised EM.

    Returns:
        A :class:`MixtureFit`, components sorted by ascending dimension.

    Raises:
        ValueError: for invalid distances or arguments.
    """
    dist = _check_distances(distances)
    n, k = dist.shape
    if isinstance(n_components, bool) or not isinstance(n_components, numbers.Integral):
        raise ValueError(f"n_components must be an integer >= 1, got {n_components!r}")
    if n_components < 1:
        raise ValueError(f"n_components must be >= 1, got {n_components}")
    if n < n_components:
        raise ValueError(f"{n} distance vectors are too few for {n_components} components")
    d_lo, d_hi = (float(v) for v in dimension_bounds)
    if not 0 < d_lo < d_hi < math.inf:
        raise ValueError(
            f"dimension_bounds must satisfy 0 < low < high < inf, got {dimension_bounds}"
        )
    rng = check_random_state(random_state)
    sum_log_r, log_r_max = _suff_stats(dist)
    starts = [
        _initial_resp(init, n_components, sum_log_r, log_r_max, k, rng)
        for init in range(n_init if n_components > 1 else 1)
    ]
    if previous is not None and n_components > 1:
        if previous.n_components != n_components - 1:
            raise ValueError("previous must be a fit with n_components - 1 components")
        starts += _split_resp(previous, sum_log_r, log_r_max, k)
    runs = []
    for resp0 in starts:
        em = _EM(sum_log_r, log_r_max, k, (math.log(d_lo), math.log(d_hi)))
        em.start(resp0)
        if len(starts) > 1:
            em.advance(min(screen_steps, max_iter), tol, accelerate)
        runs.append(em)
    em = max(runs, key=lambda r: r.st["ll"])
    em.advance(max_iter, tol, accelerate)
    if em.needs_pruning(em.st):  # a component vanished in the last step
        em.st, p = em.prune(em.st)
        em.n_pruned += p
        em.history.append(em.st["ll"])
    st = em.st
    theta, log_w = st["theta"], st["log_w"]
    if not (np.isfinite(theta).all() and np.isfinite(log_w).all() and np.isfinite(st["ll"])):
        raise FloatingPointError("EM produced non-finite parameters; check the distances")
    order = np.argsort(theta[:, 0], kind="stable")
    theta, log_w = theta[order], log_w[order]
    return MixtureFit(
        weights=np.exp(log_w),
        dimensions=np.exp(theta[:, 0]),
        shapes=np.exp(theta[:, 1]),
        rates=np.exp(theta[:, 2]),
        log_likelihood=st["ll"] * n,
        n_iter=em.n_steps,
        converged=em.converged,
        history=em.history,
        n_pruned=em.n_pruned,
        n_components_requested=n_components,
    )


# =========================================================================== estimator
class WeibullGammaMixture(DensityMixin, BaseEstimator):
    """Pointwise-dimension estimator: a Weibull-gamma mixture over K-NN distance vectors.

    Follows the :mod:`sklearn.mixture` API. ``fit(X)`` searches the neighbours of each
    point of ``X`` within ``X`` (self excluded). Every method that takes ``X`` also takes a
    ``reference`` set: ``None`` (default) searches the neighbours of each point of ``X``
    within ``X`` itself (completion, paper 4.2); an ``(N', D)`` array searches them there
    (recognition, paper 3.2; passing ``X`` itself as the reference object means
    self-reference, and with ``duplicates="exclude"`` a query point that also lies in the
    reference set skips its own copy at distance 0). See the module docstring for the
    scale / reference-size convention.

    With ``n_neighbors=1`` only ``log r_1`` is seen and ``d`` is not identified apart from
    the gamma shape (a component is then just a bump in the distribution of ``log r_1``
    of width ~1/d): use K >= 5 (the paper's setting is 10).

    Args:
        n_neighbors: K, the number of neighbour distances per point.
        n_components: ``"aic"`` (choose M in ``1..max_components`` by AIC) or an int M.
        max_components: Largest M tried with ``"aic"``.
        n_init: Quantile / k-means++ starts per M (module docstring, "Starts").
        max_iter: EM steps of the selected start.
        tol: Convergence threshold on the change of the mean per-point log-likelihood.
        theiler: Theiler window (self-reference only): neighbours with ``|i - j| <= w``
            in row index are excluded. 0 (default) excludes only the point itself.
        scale: ``"rms"`` (default: distances divided by the RMS radius of the reference
            set), a positive float (a fixed length unit), or ``None`` (raw distances).
        duplicates: ``"exclude"`` (skip neighbours at distance 0) or ``"floor"`` (keep
            them at the floor); see "Zero distances" in the module docstring.
        distance_floor: Floor of the scaled distances.
        dimension_bounds: ``(d_min, d_max)`` for every component.
        random_state: Seed for the k-means++ restarts.

    Attributes:
        dimensions_: ``(M,)`` component dimensions, ascending (symbol m has ``d_m``).
        weights_: ``(M,)`` mixture weights.
        shapes_: ``(M,)`` gamma shapes ``a``.
        rates_: ``(M,)`` gamma rates ``b``, for distances in units of ``scale_`` and a
            reference set of ``n_reference_`` points.
        n_components_: M of the selected model (after pruning).
        aic_: ``(len(n_components_tried_),)`` AIC of each M tried.
        n_components_tried_: ``(T,)`` the M tried (requested; a fit may prune below).
        converged_, n_iter_: Of the selected model's best run.
        lower_bound_: Mean per-point log-likelihood of the selected model.
        log_likelihood_history_: Mean per-point log-likelihood of every accepted EM state
            of the selected model (non-decreasing, except at a pruning).
        scale_: Length unit of the fit reference set (1.0 when ``scale=None``).
        n_reference_: Effective size of the fit reference set (``N - 1 - 2 theiler``).
        n_features_in_: D.
        fits_: The :class:`MixtureFit` of every M tried.
    """

    def __init__(
        self,
        n_neighbors: int = 10,
        n_components: int | str = "aic",
        max_components: int = 8,
        n_init: int = 1,
        max_iter: int = 500,
        tol: float = 1e-6,
        theiler: int = 0,
        scale: str | float | None = "rms",
        duplicates: str = "exclude",
        distance_floor: float = 1e-8,
        dimension_bounds: tuple[float, float] = (0.01, 100.0),
        random_state: int | np.random.RandomState | None = None,
    ) -> None:
        self.n_neighbors = n_neighbors
        self.n_components = n_components
        self.max_components = max_components
        self.n_init = n_init
        self.max_iter = max_iter
        self.tol = tol
        self.theiler = theiler
        self.scale = scale
        self.duplicates = duplicates
        self.distance_floor = distance_floor
        self.dimension_bounds = dimension_bounds
        self.random_state = random_state

    # ------------------------------------------------------------------ helpers
    def _check_params(self) -> None:
        def _int(name: str, low: int) -> int:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
            return int(v)

        _int("n_neighbors", 1)
        _int("max_components", 1)
        _int("n_init", 1)
        _int("max_iter", 1)
        _int("theiler", 0)
        if self.n_components != "aic":
            _int("n_components", 1)
        if not (isinstance(self.tol, numbers.Real) and self.tol >= 0):
            raise ValueError(f"tol must be a number >= 0, got {self.tol!r}")
        if not (
            self.scale is None
            or self.scale == "rms"
            or (isinstance(self.scale, numbers.Real) and 0 < self.scale < math.inf)
        ):
            raise ValueError(f"scale must be 'rms', a positive float or None, got {self.scale!r}")
        if self.duplicates not in ("exclude", "floor"):
            raise ValueError(f"duplicates must be 'exclude' or 'floor', got {self.duplicates!r}")
        if not (isinstance(self.distance_floor, numbers.Real) and 0 < self.distance_floor < 1):
            raise ValueError(f"distance_floor must be in (0, 1), got {self.distance_floor!r}")

    def _scale_of(self, reference: np.ndarray) -> float:
        if self.scale is None:
            return 1.0
        if self.scale != "rms":
            return float(self.scale)
        s = reference_scale(reference)
        if not s > 0:
            raise ValueError(
                "all points of the reference set are identical: no length scale, no "
                "neighbour distances and no dimension can be estimated"
            )
        return s

    def _distances(self, X: np.ndarray, reference: np.ndarray | None) -> tuple[np.ndarray, int]:
        """Scaled, floored ``(N, K)`` distances and the effective reference size."""
        k = int(self.n_neighbors)
        if reference is None:
            ref, theiler, n_ref = X, int(self.theiler), X.shape[0] - 1 - 2 * int(self.theiler)
            if n_ref < k:
                raise ValueError(
                    f"X has {X.shape[0]} points, too few for n_neighbors={k} with "
                    f"self-exclusion and theiler={self.theiler}: need at least "
                    f"{k + 2 * int(self.theiler) + 1}"
                )
        else:
            ref, theiler, n_ref = reference, 0, reference.shape[0]
            if n_ref < k:
                raise ValueError(
                    f"the reference set has {n_ref} points, fewer than n_neighbors={k}"
                )
        s = self._scale_of(ref)
        dist = knn_distances(
            X, reference, k, theiler=theiler, exclude_zero=self.duplicates == "exclude"
        )
        dist /= s
        np.maximum(dist, float(self.distance_floor), out=dist)
        return dist, n_ref

    def neighbor_distances(self, X: Any, reference: Any = None) -> tuple[np.ndarray, int]:
        """The scaled, floored K-NN distances the likelihood sees.

        Args:
            X: ``(N, D)`` points.
            reference: ``None`` (self-reference) or ``(N', D)``.

        Returns:
            ``(N, K)`` distances in units of the reference set's scale, and its effective
            size (``N - 1 - 2 theiler`` or ``N'``).
        """
        self._check_params()
        X = check_array(X, dtype=np.float64, ensure_min_samples=2)
        ref = self._check_reference(X, reference, X.shape[1])
        return self._distances(X, ref)

    @staticmethod
    def _check_reference(X: Any, reference: Any, n_features: int) -> np.ndarray | None:
        if reference is None:
            return None
        ref = check_array(reference, dtype=np.float64, ensure_min_samples=1)
        if ref.shape[1] != n_features:
            raise ValueError(
                f"the reference set has {ref.shape[1]} features but X has {n_features}"
            )
        return ref

    def _validated(self, X: Any, reference: Any) -> tuple[np.ndarray, np.ndarray | None]:
        check_is_fitted(self)
        self_ref = reference is None or reference is X
        X = validate_data(self, X, reset=False, dtype=np.float64)
        ref = None if self_ref else self._check_reference(X, reference, self.n_features_in_)
        return X, ref

    def _weighted_log_prob(self, X: np.ndarray, reference: np.ndarray | None) -> np.ndarray:
        """``(N, M)`` ``log pi_m + log p(r(x) | component m)`` with the rate adjusted."""
        dist, n_ref = self._distances(X, reference)
        sum_log_r, log_r_max = _suff_stats(dist)
        theta = np.log(np.stack([self.dimensions_, self.shapes_, self.rates_], axis=1))
        theta[:, 2] += math.log(self.n_reference_ / n_ref)  # b' = b N / N'
        out = _log_pdf(sum_log_r, log_r_max, int(self.n_neighbors), theta).T
        out += np.log(self.weights_)
        if not np.isfinite(out).all():
            raise FloatingPointError("non-finite log-probabilities; this is a bug, please report")
        return out

    # ------------------------------------------------------------------ API
    def fit(self, X: Any, y: Any = None) -> WeibullGammaMixture:
        """Fit the mixture to the K-NN distances of ``X`` within itself.

        Args:
            X: ``(N, D)`` points, ``N >= n_neighbors + 1 + 2 theiler``.
            y: Ignored.

        Returns:
            self.
        """
        self._check_params()
        X = validate_data(self, X, dtype=np.float64, ensure_min_samples=2)
        self.scale_ = self._scale_of(X)
        dist, self.n_reference_ = self._distances(X, None)
        n = X.shape[0]
        if self.n_components == "aic":
            tried = list(range(1, min(int(self.max_components), n) + 1))
        else:
            tried = [int(self.n_components)]
        rng = check_random_state(self.random_state)
        fits: list[MixtureFit] = []
        for m in tried:
            prev = fits[-1] if fits and fits[-1].n_components == m - 1 else None
            fits.append(
                fit_weibull_gamma_mixture(
                    dist,
                    m,
                    n_init=int(self.n_init),
                    max_iter=int(self.max_iter),
                    tol=float(self.tol),
                    dimension_bounds=tuple(self.dimension_bounds),
                    random_state=rng,
                    previous=prev,
                )
            )
        aic = np.array([f.aic for f in fits])
        # Smallest AIC; among equal AICs (pruned duplicates), the fewest components.
        best = min(range(len(fits)), key=lambda i: (aic[i], fits[i].n_components))
        fit = fits[best]
        self.fits_ = fits
        self.aic_ = aic
        self.n_components_tried_ = np.array(tried)
        self.n_components_ = fit.n_components
        self.dimensions_ = fit.dimensions
        self.weights_ = fit.weights
        self.shapes_ = fit.shapes
        self.rates_ = fit.rates
        self.converged_ = fit.converged
        self.n_iter_ = fit.n_iter
        self.lower_bound_ = fit.log_likelihood / n
        self.log_likelihood_history_ = np.array(fit.history)
        return self

    def predict_proba(self, X: Any, reference: Any = None) -> np.ndarray:
        """Posterior component probabilities ``P_m(x)``.

        Args:
            X: ``(N, D)`` points.
            reference: ``None`` (neighbours within ``X``) or an ``(N', D)`` reference set.

        Returns:
            ``(N, M)``, rows sum to 1, columns in ascending-dimension order.
        """
        X, ref = self._validated(X, reference)
        wlp = self._weighted_log_prob(X, ref)
        return np.exp(wlp - logsumexp(wlp, axis=1, keepdims=True))

    def predict(self, X: Any, reference: Any = None) -> np.ndarray:
        """Symbols ``s = argmax_m P_m(x)`` (paper eq. 4.1), ``(N,)`` int64 in ``0..M-1``."""
        X, ref = self._validated(X, reference)
        return self._weighted_log_prob(X, ref).argmax(axis=1)

    def fit_predict(self, X: Any, y: Any = None) -> np.ndarray:
        """``fit(X)`` then ``predict(X)``; ``(N,)`` symbols."""
        return self.fit(X).predict(X)

    def pointwise_dimension(self, X: Any, reference: Any = None) -> np.ndarray:
        """Posterior-mean pointwise dimension ``sum_m P_m(x) d_m``, ``(N,)``."""
        return self.predict_proba(X, reference) @ self.dimensions_

    def score_samples(self, X: Any, reference: Any = None) -> np.ndarray:
        """Log-density of each point's scaled K-NN distance vector, ``(N,)``.

        This is a density of the *distances* (in units of the reference scale), not of
        ``X`` itself; it is invariant to rescaling the data.
        """
        X, ref = self._validated(X, reference)
        return logsumexp(self._weighted_log_prob(X, ref), axis=1)

    def score(self, X: Any, y: Any = None, reference: Any = None) -> float:
        """Mean of :meth:`score_samples`."""
        return float(self.score_samples(X, reference).mean())

"""EM for the Weibull-gamma mixture (docs/science.md §4.1).

A mixture of M Weibull-gamma components (:mod:`goalbayes.dimension.distribution`; weights
``pi_m``, ``4 M - 1`` free parameters) is fitted to ``(N, K)`` K-NN distance vectors by
:func:`fit_weibull_gamma_mixture`; components are returned sorted by ``d`` (label order is
the dimension order).

Steps
-----
Responsibilities are computed in log space. The M-step updates the weights in closed form
and ``(log d, log a, log b)`` of *all components at once* by one damped Newton step with
the analytic 3 x 3 Hessian (eigenvalues floored, so the step is an ascent direction even
where the objective is not concave), followed by a vectorised backtracking line search that
only accepts a component's step when its expected complete-data log-likelihood does not
decrease: a generalised EM step. SQUAREM (Varadhan & Roland 2008) extrapolates pairs of
such steps; an extrapolated state is kept only if it beats the plain second step, so the
observed log-likelihood of the accepted states never decreases (``MixtureFit.history``).
Everything is numpy over ``(M, N)`` arrays; no per-component optimiser loop.

Guards: ``d`` stays inside ``dimension_bounds`` (default ``[0.01, 100]``), ``a`` inside
:data:`~goalbayes.dimension.distribution.SHAPE_BOUNDS` and ``log b`` inside
:data:`~goalbayes.dimension.distribution.LOG_RATE_BOUNDS` (the reasons are in that module's
docstring). Components whose expected count falls below ``max(4, 1e-3 N)`` are pruned (a
vanishing component otherwise drifts to a degenerate spike), so a fit asked for M
components may end with fewer; ``MixtureFit.n_components`` is the number actually kept.

Starts
------
The quantile split of the points by their local (Hill / Levina-Bickel) dimension estimate
``(K - 1) / sum_k log(r_K / r_k)``; ``n_init - 1`` k-means++ starts (from ``random_state``)
on the standardised pair (log local dimension, log r_K); and, when the (M-1)-component fit
is passed as ``previous`` (the estimator's sweep over M does), every component of it split
in two at the median local dimension of its points (greedy EM). With several starts each
gets ``screen_steps`` (10) EM steps and only the best is run to convergence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.special import digamma, logsumexp, polygamma
from sklearn.utils import check_random_state

from goalbayes._validation import check_int
from goalbayes.dimension.distribution import (
    LOG_RATE_BOUNDS,
    SHAPE_BOUNDS,
    check_distances,
    component_log_pdf,
    component_log_pdf_parts,
    inverse_trigamma,
    sufficient_statistics,
)

__all__ = ["MixtureFit", "fit_weibull_gamma_mixture"]

_MAX_LOG_STEP = 2.0  # largest Newton move of a log-parameter in one M-step


def _e_step(lp: np.ndarray, log_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Responsibilities ``(M, N)`` and per-point log-likelihoods ``(N,)``."""
    joint = lp + log_w[:, None]
    top = joint.max(axis=0)
    joint -= top
    np.exp(joint, out=joint)
    total = joint.sum(axis=0)
    joint /= total
    return joint, top + np.log(total)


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
    a = np.clip(inverse_trigamma(np.maximum(var_y - polygamma(1, k), 1e-3)), *SHAPE_BOUNDS)
    log_b = mean_y - digamma(k) + digamma(a)
    return np.stack([log_d, np.log(a), np.clip(log_b, *LOG_RATE_BOUNDS)], axis=1)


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
        parts: ``(lp, t, softplus(t))`` at ``theta`` (see :func:`component_log_pdf_parts`).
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
        lp_trial, t_trial, sp_trial = component_log_pdf_parts(sum_log_r, log_r_max, k, trial)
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
        self.lower = np.array([log_d_bounds[0], math.log(SHAPE_BOUNDS[0]), LOG_RATE_BOUNDS[0]])
        self.upper = np.array([log_d_bounds[1], math.log(SHAPE_BOUNDS[1]), LOG_RATE_BOUNDS[1]])
        self.min_count = max(4.0, 1e-3 * self.n)
        self.n_steps = 0

    def state(self, theta: np.ndarray, log_w: np.ndarray) -> dict[str, Any]:
        """Evaluate a parameter state: lp, responsibilities, mean log-likelihood."""
        parts = component_log_pdf_parts(self.s, self.z, self.k, theta)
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
    resp, _ = _e_step(component_log_pdf(sum_log_r, log_r_max, k, theta), np.log(previous.weights))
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
    dist = check_distances(distances)
    n, k = dist.shape
    n_components = check_int("n_components", n_components, min=1)
    if n < n_components:
        raise ValueError(f"{n} distance vectors are too few for {n_components} components")
    d_lo, d_hi = (float(v) for v in dimension_bounds)
    if not 0 < d_lo < d_hi < math.inf:
        raise ValueError(
            f"dimension_bounds must satisfy 0 < low < high < inf, got {dimension_bounds}"
        )
    rng = check_random_state(random_state)
    sum_log_r, log_r_max = sufficient_statistics(dist)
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

"""Choosing the number of mixture components (docs/science.md §4.1).

The estimator fits M = 1, 2, ... components (:mod:`goalbayes.dimension.em`) and keeps the
fit of smallest information criterion:

* ``"aic"``: ``-2 log L + 2 p`` with ``p = 4 M - 1`` free parameters;
* ``"bic"``: ``-2 log L + p log N``.

Both treat the N points as independent. Points of a trajectory are not: consecutive samples
of a delay embedding share most of their K nearest neighbours, so the per-point
log-likelihood terms move together and a log-likelihood gain is counted many times over.
AIC then keeps adding components (M from 4 to 8 over demonstrations of one demonstrator, at
lags 5 / K 10; ``notes/dimension_report.md``).

Effective sample size
---------------------
With an integrated autocorrelation time ``tau`` (in samples) of the per-point terms, a
log-likelihood ratio is ``tau`` times what ``N / tau`` independent points would give (the
quasi-likelihood argument of composite-likelihood criteria: the score variance is inflated by
``tau``). The criteria are then applied to the tempered log-likelihood ``log L / tau`` with
``N_eff = N / tau`` points::

    AIC_eff = -2 log L / tau + 2 p,        BIC_eff = -2 log L / tau + p log(N / tau).

``tau = 1`` gives the plain criteria. :func:`autocorrelation_time` estimates ``tau`` from the
data alone, before any fit, so every M is judged with the same ``tau``: the largest
integrated autocorrelation time of the two sufficient statistics of the Weibull-gamma law,
``log r_K`` and ``log(K log r_K - sum_k log r_k)`` (the log of ``(K - 1) / local
dimension``), each estimated by Geyer's initial monotone sequence (as ``arviz.ess`` does).
The rows must be in time order (one trajectory, or trajectories concatenated).

Shapes: distances ``(N, K)``; per-M arrays ``(T,)`` over the T fits of a sweep.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from goalbayes._validation import check_choice, check_real
from goalbayes.dimension.distribution import check_distances, sufficient_statistics
from goalbayes.dimension.em import MixtureFit

__all__ = [
    "CRITERIA",
    "autocorrelation_time",
    "information_criterion",
    "select_fit",
    "series_autocorrelation_time",
]

#: The selection rules accepted as ``n_components`` by the estimator.
CRITERIA = ("aic", "bic")


def series_autocorrelation_time(series: np.ndarray) -> float:
    """Integrated autocorrelation time ``1 + 2 sum_t rho_t`` of a ``(N,)`` series (``>= 1``).

    Geyer's initial monotone sequence estimator (the one behind ``arviz.ess`` and Stan):
    the autocorrelations ``rho_t`` (by FFT) are summed in pairs ``rho_2k + rho_2k+1`` up to
    the first negative pair, each pair capped by the previous one. Written with numpy
    rather than calling arviz, whose import alone takes seconds; the tests check it against
    ``arviz.ess(method="mean")``. A constant series has no information about its
    correlation and gets ``tau = 1``.
    """
    x = np.asarray(series, dtype=np.float64).reshape(-1)
    n = x.size
    if n < 8 or not np.ptp(x) > 0:
        return 1.0
    x = x - x.mean()
    size = 1 << (2 * n - 1).bit_length()
    spectrum = np.fft.rfft(x, size)
    acov = np.fft.irfft(spectrum * np.conj(spectrum), size)[:n]
    rho = acov / acov[0]
    pairs = rho[: 2 * (n // 2)].reshape(-1, 2).sum(axis=1)
    negative = np.flatnonzero(pairs < 0)
    pairs = pairs[: negative[0] if negative.size else pairs.size]
    pairs = np.minimum.accumulate(pairs)
    tau = -1.0 + 2.0 * float(pairs.sum())
    return float(min(max(tau, 1.0), n))


def autocorrelation_time(distances: np.ndarray) -> float:
    """``tau`` of the K-NN statistics the likelihood sees (module docstring).

    Args:
        distances: ``(N, K)`` positive, ascending K-NN distances, rows in time order.

    Returns:
        The largest autocorrelation time of ``log r_K`` and (for ``K >= 2``) of
        ``log(K log r_K - sum_k log r_k)``; in ``[1, N]``.
    """
    dist = check_distances(distances)
    sum_log_r, log_r_max = sufficient_statistics(dist)
    series = [log_r_max]
    k = dist.shape[1]
    if k >= 2:
        series.append(np.log(np.maximum(k * log_r_max - sum_log_r, 1e-12)))
    return max(series_autocorrelation_time(s) for s in series)


def information_criterion(
    log_likelihood: float,
    n_parameters: int,
    n_points: int,
    criterion: str = "aic",
    autocorrelation_time: float = 1.0,
) -> float:
    """AIC or BIC of a fit, on the tempered log-likelihood ``log L / tau``.

    Args:
        log_likelihood: Total log-likelihood ``log L`` of the N points.
        n_parameters: Free parameters ``p``.
        n_points: N.
        criterion: ``"aic"`` or ``"bic"``.
        autocorrelation_time: ``tau >= 1`` (1: independent points, the plain criteria).

    Returns:
        The criterion (smaller is better).
    """
    check_choice("criterion", criterion, CRITERIA)
    tau = check_real("autocorrelation_time", autocorrelation_time, min=1.0)
    deviance = -2.0 * log_likelihood if tau == 1.0 else -2.0 * (log_likelihood / tau)
    if criterion == "aic":
        return 2.0 * n_parameters + deviance
    return deviance + n_parameters * math.log(n_points / tau)


def select_fit(
    fits: Sequence[MixtureFit],
    n_points: int,
    criterion: str = "aic",
    autocorrelation_time: float = 1.0,
) -> tuple[int, np.ndarray]:
    """The fit of smallest criterion (ties: the fewest components) and every criterion.

    Args:
        fits: The fits of a sweep over M (``T`` of them).
        n_points: N, the points every fit saw.
        criterion: ``"aic"`` or ``"bic"``.
        autocorrelation_time: ``tau`` (see :func:`information_criterion`).

    Returns:
        The index of the selected fit and the ``(T,)`` criterion values.
    """
    values = np.array(
        [
            information_criterion(
                f.log_likelihood, f.n_parameters, n_points, criterion, autocorrelation_time
            )
            for f in fits
        ]
    )
    best = min(range(len(fits)), key=lambda i: (values[i], fits[i].n_components))
    return best, values

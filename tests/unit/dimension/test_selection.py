"""Tests of goalbayes.dimension.selection: criteria and the effective sample size."""

from __future__ import annotations

import math

import numpy as np
import pytest

from goalbayes.dimension import WeibullGammaMixture
from goalbayes.dimension.selection import (
    autocorrelation_time,
    information_criterion,
    select_fit,
    series_autocorrelation_time,
)


def ar1(n: int, phi: float, rng: np.random.Generator) -> np.ndarray:
    """A stationary AR(1) series; its integrated autocorrelation time is (1+phi)/(1-phi)."""
    x = np.empty(n)
    x[0] = rng.normal() / math.sqrt(1 - phi * phi)
    eps = rng.normal(size=n)
    for t in range(1, n):
        x[t] = phi * x[t - 1] + eps[t]
    return x


def test_autocorrelation_time_of_known_series():
    # Seeds 60/61, N = 20000: white noise tau ~ 1 (within 0.2); AR(1) with phi = 0.9 has
    # tau = 19 (within 20 %: the Geyer estimate's sd is ~5 % here).
    rng = np.random.default_rng(60)
    assert series_autocorrelation_time(rng.normal(size=20000)) == pytest.approx(1.0, abs=0.2)
    tau = series_autocorrelation_time(ar1(20000, 0.9, np.random.default_rng(61)))
    assert tau == pytest.approx(19.0, rel=0.2)
    assert series_autocorrelation_time(np.ones(100)) == 1.0


@pytest.mark.crosscheck
def test_autocorrelation_time_agrees_with_arviz():
    # Against arviz.ess(method="mean") on 5000 samples: within 1 % on AR(1) series with
    # phi = 0.5, 0.9 (seeds 65, 66) and a noisy 2.1-s oscillation sampled at 100 Hz (seed
    # 68); within 20 % at phi = 0.98 (seed 67, tau ~ 99, 50 independent samples), where
    # arviz's split halves estimate the variance differently (measured 121 vs 106).
    az = pytest.importorskip("arviz")
    t = np.arange(5000) * 0.01
    noisy = np.sin(2 * np.pi * t / 2.1) + np.random.default_rng(68).normal(0, 0.3, t.size)
    cases = [(ar1(5000, 0.5, np.random.default_rng(65)), 0.01)]
    cases += [(ar1(5000, 0.9, np.random.default_rng(66)), 0.01), (noisy, 0.01)]
    cases += [(ar1(5000, 0.98, np.random.default_rng(67)), 0.2)]
    for x, rel in cases:
        ours = series_autocorrelation_time(x)
        theirs = x.size / float(az.ess(x[None, :], method="mean"))
        assert ours == pytest.approx(theirs, rel=rel), (ours, theirs)


def test_autocorrelation_time_of_distances_follows_row_order():
    # Seed 62: K-NN distances of a smooth curve sampled in order are correlated along the
    # rows; shuffling the rows removes the correlation (tau ~ 1).
    t = np.linspace(0, 20 * np.pi, 4000)
    X = np.column_stack([np.cos(t), np.sin(2 * t)]) + np.random.default_rng(62).normal(
        0, 0.01, (4000, 2)
    )
    dist, _ = WeibullGammaMixture(n_neighbors=5).neighbor_distances(X)
    assert autocorrelation_time(dist) > 5
    perm = np.random.default_rng(63).permutation(len(X))
    assert autocorrelation_time(dist[perm]) < 1.5


def test_criteria_formulas():
    assert information_criterion(-100.0, 7, 1000) == 2 * 7 + 200.0
    assert information_criterion(-100.0, 7, 1000, "bic") == pytest.approx(
        200.0 + 7 * math.log(1000)
    )
    # tempered: log L / tau and N / tau
    assert information_criterion(-100.0, 7, 1000, "bic", 10.0) == pytest.approx(
        20.0 + 7 * math.log(100)
    )
    assert information_criterion(-100.0, 7, 1000, "aic", 4.0) == pytest.approx(50.0 + 14)
    with pytest.raises(ValueError, match="criterion"):
        information_criterion(-1.0, 3, 10, "hqc")
    with pytest.raises(ValueError, match="autocorrelation_time"):
        information_criterion(-1.0, 3, 10, "aic", 0.5)


def test_select_fit_matches_the_estimator():
    # Seed 64: selecting post hoc from a sweep equals the estimator's own selection, for
    # every rule; a larger tau never selects more components.
    X = np.random.default_rng(64).normal(size=(600, 2))
    sweep = WeibullGammaMixture(n_neighbors=5, max_components=4, random_state=0).fit(X)
    previous = math.inf
    for tau in (1.0, 5.0, 50.0):
        for rule in ("aic", "bic"):
            best, values = select_fit(sweep.fits_, len(X), rule, tau)
            est = WeibullGammaMixture(
                n_neighbors=5,
                max_components=4,
                random_state=0,
                n_components=rule,
                autocorrelation_time=None if tau == 1.0 else tau,
            ).fit(X)
            np.testing.assert_array_equal(est.criterion_, values)
            assert est.n_components_ == sweep.fits_[best].n_components
        m = sweep.fits_[select_fit(sweep.fits_, len(X), "bic", tau)[0]].n_components
        assert m <= previous
        previous = m
    # tau = 1, "aic": the AIC of every fit, bit for bit
    np.testing.assert_array_equal(select_fit(sweep.fits_, len(X))[1], sweep.aic_)

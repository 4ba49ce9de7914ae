"""The estimated dispersion model and the surrogate over G (docs/science.md §4.5)."""

from __future__ import annotations

import numpy as np
import pytest

from goalbayes.models.goal_table import (
    estimate_dispersion,
    local_linear_weights,
    predictive_concentration,
    smooth_over_goals,
)

GOALS = np.round(np.arange(19) * 0.05, 10)
BARRIER = 0.39  # pi/8: 8 grid points below, 11 above
SIDE = GOALS < BARRIER
M, T, N_ROW = 8, 20, 560  # real rows: ~560 transitions out of a symbol per 50-s candidate


def _sparse_mean_chain(rng: np.random.Generator) -> np.ndarray:
    """Rows with 93 % self-transitions and the rest on 3 other symbols (as the real ones)."""
    mu = np.zeros((M, M))
    for i in range(M):
        js = rng.choice([j for j in range(M) if j != i], 3, replace=False)
        mu[i, i] = 0.93
        mu[i, js] = rng.dirichlet(np.ones(3)) * 0.07
    return mu


def _dm_trials(rng: np.random.Generator, inflation: float) -> np.ndarray:
    """``(G, T, M, M)`` trials whose rows are overdispersed by ``inflation`` (1: multinomial).

    Each trial's row is ``Dirichlet(kappa mu_i)`` with ``kappa = (n - V) / (V - 1)``, so that
    the variance of its proportions is ``V`` times the multinomial one at its total ``n``.
    """
    mu = _sparse_mean_chain(rng)
    n = rng.poisson(N_ROW, size=(len(GOALS), T, M))
    if inflation == 1:
        p = np.broadcast_to(mu, n.shape + (M,))
    else:
        kappa = (n - inflation) / (inflation - 1)
        p = rng.gamma(np.maximum(mu * kappa[..., None], 1e-12))
        p = p / p.sum(-1, keepdims=True)
    return rng.multinomial(n, p).astype(np.float64)


@pytest.mark.parametrize("inflation", [1.0, 2.0, 4.0])
def test_inflation_is_recovered_within_ten_percent(inflation):
    # seed 22; tolerance 10 % of the known inflation, on each side of the barrier
    trials = _dm_trials(np.random.default_rng(22), inflation)
    fit = estimate_dispersion(trials, GOALS, SIDE, 0.5, bandwidths=[0.0])
    rec = fit.record(SIDE)
    for side in ("below", "above"):
        assert rec[side]["inflation"] == pytest.approx(inflation, rel=0.10), rec
    assert np.isfinite(fit.concentration).all() and (fit.concentration > 0).all()


def test_inflation_estimate_tells_dispersed_from_multinomial_trials():
    # the diagnostic fails when it should: the same chain with and without overdispersion
    rng = np.random.default_rng(23)
    plain = estimate_dispersion(_dm_trials(rng, 1.0), GOALS, SIDE, 0.5, bandwidths=[0.0])
    wide = estimate_dispersion(_dm_trials(rng, 3.0), GOALS, SIDE, 0.5, bandwidths=[0.0])
    assert np.median(wide.inflation) > 2.5 > 1.2 > np.median(plain.inflation)
    # dispersed trials widen the demonstration's predictive (smaller row totals)
    assert np.median(wide.concentration.sum(-1)) < 0.5 * np.median(plain.concentration.sum(-1))


def test_predictive_concentration_matches_the_compound_moments():
    # P ~ Dir(kappa m), m ~ Dir(A mbar): Monte Carlo variance (seed 0, 20 000 compound
    # draws, 5 %)
    rng = np.random.default_rng(0)
    mbar, big_a, kappa = np.array([0.9, 0.07, 0.03]), 300.0, 150.0
    m = rng.dirichlet(big_a * mbar, size=200_000)
    p = np.stack([rng.dirichlet(kappa * row) for row in m[:20_000]])
    # effective size N with row total n gives A = N (1 + kappa) / (n + kappa) + M alpha
    n_row, alpha = 560.0, 0.0
    size = (big_a - 3 * alpha) * (n_row + kappa) / (1 + kappa)
    one = (mbar[None], np.array([size]), kappa, np.array([n_row]), alpha)  # a single row
    a = predictive_concentration(*one)[0]
    np.testing.assert_allclose(a / a.sum(), mbar, rtol=1e-12)
    var_dirichlet = mbar * (1 - mbar) / (a.sum() + 1)
    np.testing.assert_allclose(p.var(0), var_dirichlet, rtol=0.05)
    flat = predictive_concentration(mbar[None], np.array([big_a]), 1e12, np.array([n_row]), 0.0)
    assert flat.sum() == pytest.approx(big_a, rel=1e-6)  # kappa -> inf: the fit's own rows


def test_local_linear_weights_stay_on_their_side_and_reproduce_lines():
    w = local_linear_weights(GOALS, SIDE, 0.2)
    np.testing.assert_allclose(w.sum(1), 1.0, atol=1e-12)
    np.testing.assert_allclose(w @ GOALS, GOALS, atol=1e-12)  # a line is reproduced exactly
    assert np.all(w[np.ix_(SIDE, ~SIDE)] == 0) and np.all(w[np.ix_(~SIDE, SIDE)] == 0)
    np.testing.assert_array_equal(local_linear_weights(GOALS, SIDE, 0.0), np.eye(len(GOALS)))


def test_surrogate_edge_bias_on_a_chain_linear_in_goal():
    """Edge bias below 0.01 rad where the kernel average is biased by ~0.1 rad.

    A 3-symbol chain whose cell (0, 1) grows linearly in G (0.02 + 0.1 G) on both sides.
    The local-linear fit is linear in the counts, so its bias is its value on the expected
    counts; the bias is read in radians through the line's inverse. Seeded trials (seed 5,
    20 trials of 20 000 transitions per row) give the same answer within the same 0.01 rad.
    """

    def chain(g):
        p01 = 0.02 + 0.1 * g
        return np.array([[0.95 - p01, p01, 0.05], [0.05, 0.9, 0.05], [0.05, 0.05, 0.9]])

    expected = np.stack([20_000 * T * chain(g) for g in GOALS])  # (G, 3, 3)
    edges = [0, int(SIDE.sum()) - 1, int(SIDE.sum()), len(GOALS) - 1]

    def goal_read(counts):
        p = counts / counts.sum(-1, keepdims=True)
        return (p[:, 0, 1] - 0.02) / 0.1

    w = local_linear_weights(GOALS, SIDE, 0.2)
    fitted = np.einsum("ik,kmn->imn", w, expected)
    bias = np.abs(goal_read(fitted) - GOALS)[edges]
    assert bias.max() < 0.01, bias
    kernel = smooth_over_goals(expected, GOALS, None, 0.2, side=SIDE)  # the former average
    assert np.abs(goal_read(kernel) - GOALS)[edges].min() > 0.05
    rng = np.random.default_rng(5)
    trials = rng.multinomial(
        20_000, np.broadcast_to(np.stack([chain(g) for g in GOALS])[:, None], (19, T, 3, 3))
    ).astype(np.float64)
    fit = estimate_dispersion(trials, GOALS, SIDE, 0.5, bandwidths=[0.2])
    assert np.abs(goal_read(fit.concentration) - GOALS)[edges].max() < 0.01


def test_bandwidth_is_chosen_by_held_out_trials():
    # a chain flat in G: the held-out trials choose pooling (a bandwidth > 0) on both sides;
    # a chain that jumps between neighbouring goals: no pooling (seeds 6 and 7)
    rng = np.random.default_rng(6)
    flat = rng.multinomial(40, np.broadcast_to([[0.9, 0.1], [0.2, 0.8]], (19, T, 2, 2))).astype(
        np.float64
    )
    rec = estimate_dispersion(flat, GOALS, SIDE, 0.5).record(SIDE)
    assert rec["below"]["bandwidth"] > 0 and rec["above"]["bandwidth"] > 0
    rng = np.random.default_rng(7)
    rows = np.where((np.arange(19) % 2 == 0)[:, None, None], [[0.95, 0.05], [0.05, 0.95]],
                    [[0.6, 0.4], [0.4, 0.6]])  # fmt: skip
    jumpy = rng.multinomial(400, np.broadcast_to(rows[:, None], (19, T, 2, 2))).astype(float)
    rec = estimate_dispersion(jumpy, GOALS, SIDE, 0.5).record(SIDE)
    assert rec["below"]["bandwidth"] == 0 and rec["above"]["bandwidth"] == 0

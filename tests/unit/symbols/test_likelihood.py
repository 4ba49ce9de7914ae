"""The DoF-dynamics likelihood: shapes, both directions, robustness, the completion effect."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from goalbayes.features import bottom_passages, one_swing
from goalbayes.sim import EnergyController, Pendulum, simulate
from goalbayes.symbols.likelihood import (
    DoFLikelihood,
    as_movements,
    simulate_candidates,
    single_swings,
)

PI8 = math.pi / 8


@pytest.fixture(scope="module")
def fitted():
    demo = simulate(
        Pendulum(theta_min=PI8), EnergyController(0.0), duration=40.0, seed=1, backend="numba"
    ).drop(10)
    return DoFLikelihood.fit(
        demo, embedding_lags=20, n_neighbors=10, max_components=6, random_state=0
    )


@pytest.fixture(scope="module")
def candidates():
    return simulate_candidates(
        Pendulum(theta_min=PI8),
        [0.0, 0.2, 0.6, 0.8],
        num_trials=4,
        seed=50,
        duration=40.0,
        common_random_numbers=False,
    )


def test_shapes_and_finiteness(fitted, candidates):
    ll = fitted.log_likelihood(candidates)
    assert ll.shape == (4, 4) and np.isfinite(ll).all()
    raw = fitted.log_likelihood(candidates, normalized=False)
    counts = fitted.counts(candidates)
    np.testing.assert_allclose(raw / counts.sum(axis=(-2, -1)), ll)
    model = fitted.observation_log_likelihood(candidates)
    assert model.shape == (4, 1) and np.isfinite(model).all()
    assert fitted.joint.shape == (fitted.n_symbols, fitted.n_symbols)
    assert np.isclose(fitted.joint.sum(), 1.0)


def test_completion_effect_same_pendulum(fitted, candidates):
    # Seeded (demo seed 1, candidate seed 50, 4 actions per goal, 30 s each). The paper's
    # finding: goals beyond the bound (G < theta_min) score higher than goals at or past
    # it. Measured here: every G < theta_min action beats every G >= theta_min action.
    ll = fitted.log_likelihood(candidates)
    assert ll[:2].min() > ll[2:].max()
    model = fitted.observation_log_likelihood(candidates)[:, 0]
    assert model[:2].min() > model[2:].max()


def test_single_trajectory_and_lists(fitted, candidates):
    one = candidates.trial(0, 0)
    assert fitted.log_likelihood(one).shape == (1,)
    pos = candidates.positions().numpy()
    assert fitted.log_likelihood(pos[0]).shape == (4,)
    ragged = [pos[0, 0, :800], pos[1, 1, :1200]]
    assert fitted.log_likelihood(ragged).shape == (2,)
    assert fitted.log_likelihood(ragged, pooled=True).shape == (2,)


def test_robustness(fitted):
    rng = np.random.default_rng(0)
    # a symbol the demonstration never used, or a candidate stuck on one symbol: finite
    k = fitted.n_symbols
    stuck = np.zeros((1, k, k))
    stuck[0, k - 1, k - 1] = 500
    assert np.isfinite(fitted.mimic_from_counts(stuck)).all()
    assert np.isfinite(fitted.model_from_counts(stuck[None])).all()
    # a noise cloud (no pendulum at all) still gets a finite value
    cloud = rng.normal(size=(400, 2))
    assert np.isfinite(fitted.log_likelihood(cloud)).all()
    with pytest.raises(ValueError, match="samples"):
        fitted.log_likelihood(np.zeros((20, 2)) + rng.normal(size=(20, 2)))
    bad = rng.normal(size=(300, 2))
    bad[10, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fitted.log_likelihood(bad)
    with pytest.raises(ValueError, match=r"\(\.\.\., T, D\)"):
        as_movements(np.zeros(100))
    with pytest.raises(ValueError, match="one number of coordinates"):
        as_movements([np.zeros((100, 2)), np.zeros((100, 4))])
    assert as_movements(np.zeros((3, 100, 4))).series[0].shape == (100, 4)  # e.g. an arm
    with pytest.raises(ValueError, match="identical"):
        fitted.log_likelihood(np.ones((300, 2)))


def test_swings():
    tr = simulate(
        Pendulum(theta_min=PI8), EnergyController(0.0), duration=20.0, num_trials=3, seed=2
    ).drop(10)
    theta = tr.theta[0].numpy()
    passages = bottom_passages(theta)
    assert np.all(np.abs(np.cos(theta[passages]) + 1) < 0.05)  # at the bottom
    sw = one_swing(theta)
    seg = theta[sw]
    # from the bottom up to the bound (G = 0 hits it) and back to the bottom
    assert np.cos(seg[0]) < -0.95 and np.cos(seg[-1]) < -0.95
    assert np.cos(seg).max() >= math.cos(PI8) - 1e-9
    swings = single_swings(tr)
    assert len(swings) == 3 and all(s.shape[1] == 2 for s in swings)
    with pytest.raises(ValueError, match="no complete swing"):
        one_swing(np.full(50, 1.0))


def test_simulate_candidates_independent_vs_common():
    body = Pendulum(theta_min=PI8)
    ind = simulate_candidates(
        body, [0.0, 0.5], num_trials=2, seed=3, duration=12.0, common_random_numbers=False
    )
    crn = simulate_candidates(body, [0.0, 0.5], num_trials=2, seed=3, duration=12.0)
    assert ind.theta.shape == crn.theta.shape == (2, 2, 200)
    # goal 0 of both uses trials 0-1; goal 1 of the independent set uses trials 2-3
    assert torch.allclose(ind.theta[0], crn.theta[0], atol=1e-9)
    assert not torch.allclose(ind.theta[1, :, 0], crn.theta[1, :, 0])

"""The goal models, the likelihood table, priors and infer_goal (small, fast settings)."""

from __future__ import annotations

import math

import numpy as np
import pyro.distributions as dist
import pytest
import torch

from goalbayes.models.goal import (
    LikelihoodTable,
    ScaledBeta,
    build_likelihood_table,
    check_prior,
    infer_goal,
)
from goalbayes.sim.pendulum import EnergyController, Pendulum, simulate

TM = math.pi / 8
GOALS = np.round(np.arange(10) * 0.1, 10)
FAST = dict(num_trials=3, duration=30.0, transient=5.0)


def _demo(goal, seed=3, duration=40.0):
    body = Pendulum(theta_min=TM)
    return simulate(
        body, EnergyController(goal), duration=duration, seed=seed, backend="numba"
    ).drop(5.0)


@pytest.fixture(scope="module")
def failed():
    demo = _demo(0.0)
    return demo, build_likelihood_table(demo, axes={"G": GOALS}, seed=11, **FAST)


def test_table_shape_reproducible_and_tempered(failed):
    demo, tab = failed
    assert isinstance(tab, LikelihoodTable)
    assert tab.log_lik.shape == (len(GOALS), tab.n_obs) and tab.n_obs >= 10
    assert np.isfinite(tab.log_lik).all()
    assert tab.tempering == pytest.approx(1.0 / tab.info["mean_run_length"])
    again = build_likelihood_table(demo, axes={"G": GOALS}, seed=11, **FAST)
    np.testing.assert_array_equal(tab.log_lik, again.log_lik)
    fixed = build_likelihood_table(demo, axes={"G": GOALS}, seed=11, tempering=0.5, **FAST)
    assert fixed.tempering == 0.5
    np.testing.assert_allclose(fixed.tempered(), 0.5 * tab.log_lik)


def test_interpolation_matches_grid_points(failed):
    _, tab = failed
    for i in (0, 3, 9):
        out = tab.interpolate({"G": torch.tensor(GOALS[i], dtype=torch.float64)})
        np.testing.assert_allclose(out.numpy(), tab.tempered()[i], rtol=1e-12)
    mid = tab.interpolate({"G": torch.tensor([[0.05]], dtype=torch.float64)})
    assert mid.shape == (1, tab.n_obs)
    np.testing.assert_allclose(mid[0].numpy(), tab.tempered()[:2].mean(0), rtol=1e-12)


def test_goal_failed_favours_goals_beyond_the_bound(failed):
    demo, tab = failed
    post = infer_goal(demo, table=tab)
    # fast settings (3 short candidates per goal): weaker than the full default, whose
    # >= 0.95 target is checked over 10 seeds in the slow test; prior mass is 0.4
    assert post.prob_below(TM) > 0.6
    assert abs(post.weights.sum() - 1) < 1e-12
    same = infer_goal(demo, table=tab)
    np.testing.assert_array_equal(post.weights, same.weights)


def test_engines_agree_on_goal_model(failed):
    demo, tab = failed
    # reference: the grid engine on the tenfold-refined table (quadrature of the
    # continuous, interpolated model that SVI and importance sampling target)
    grid = infer_goal(demo, table=tab.refine(10))
    for engine in ("importance", "svi"):
        post = infer_goal(demo, table=tab, engine=engine, seed=0, num_samples=2000, svi_steps=300)
        assert abs(post.prob_below(TM) - grid.prob_below(TM)) < 0.05, engine
        assert abs(post.mean() - grid.mean()) < 0.05, engine


def test_priors_checked(failed):
    demo, tab = failed
    g = tab.axes["G"]
    check_prior(dist.Uniform(0.0, 0.9), "G", g)
    check_prior(ScaledBeta(2.0, 5.0, 0.0, 0.9), "G", g)
    check_prior(dist.Categorical(torch.ones(len(g))), "G", g)
    for bad, match in [
        (dist.Normal(0.0, 1.0), "does not fit"),
        (dist.Beta(2.0, 2.0), "outside"),
        (dist.Categorical(torch.ones(3)), "one probability per grid point"),
        ("uniform", "distribution"),
    ]:
        with pytest.raises(ValueError, match=match):
            check_prior(bad, "G", g)
    post = infer_goal(demo, table=tab, prior=ScaledBeta(1.0, 4.0, 0.0, 0.9))
    assert post.prior_weights[0] > post.prior_weights[-1]


def test_user_errors(failed):
    demo, tab = failed
    with pytest.raises(ValueError, match="unknown engine"):
        infer_goal(demo, table=tab, engine="mcmc")
    with pytest.raises(ValueError, match="outside the prior's support"):
        infer_goal(demo, table=tab, prior=dist.Uniform(0.0, 0.5))
    bad = _demo(0.0, duration=20.0)
    bad.theta[0, 10] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        infer_goal(bad, grid=GOALS, **FAST)
    with pytest.raises(ValueError, match="unknown latent axes"):
        build_likelihood_table(demo, axes={"G": GOALS, "gain": [1.0]}, **FAST)


def test_prior_restricts_default_grid():
    demo = _demo(0.0, duration=30.0)
    post = infer_goal(
        demo, prior=dist.Uniform(0.0, 0.3), num_trials=2, duration=20.0, transient=5.0
    )
    assert post.values["G"].max() <= 0.3 + 1e-12


def test_latent_theta_min_axis():
    demo = _demo(0.0, duration=30.0)
    post = infer_goal(
        demo,
        grid={"G": [0.0, 0.2, 0.4, 0.6], "theta_min": [0.2, TM]},
        num_trials=2,
        duration=20.0,
        transient=5.0,
    )
    assert set(post.names) == {"G", "theta_min"}
    assert post.log_lik.shape[0] == 8
    v, p = post.marginal("theta_min")
    np.testing.assert_allclose(v, [0.2, TM])
    assert p.sum() == pytest.approx(1.0)
    assert post.marginal("G")[1].sum() == pytest.approx(1.0)


@pytest.mark.slow
def test_targets_over_ten_seeds(tmp_path):
    """Full default settings, 10 seeds each (about 1-5 min on 2 cores).

    Stated tolerance: every goal-failed seed reaches P(G < theta_min) >= 0.95; for the
    goal-achieved demonstrations at least 8 of 10 seeds reach <= 0.2 (measured with 5 lags:
    10 of 10, max 0.147), and the sampling engines agree with the refined grid within
    0.05 in P(G < theta_min) (measured 0.013 importance, 0.030 SVI).
    """
    from goalbayes.experiments import goal_targets
    from goalbayes.workflow.runs import RunDir

    out = goal_targets.main(goal_targets.Config(), RunDir(tmp_path))
    assert out["goal_failed"]["fraction_met"] == 1.0
    assert out["goal_achieved"]["fraction_met"] >= 0.8
    assert out["agreement_importance_vs_grid_fine"]["max_abs_dp"] < 0.05
    assert out["agreement_svi_vs_grid_fine"]["max_abs_dp"] < 0.05


@pytest.mark.slow
def test_sbc_rank_uniformity(tmp_path):
    """SBC of the grid posterior (auto tempering), 60 replicates on a 10-point grid.

    Test: chi-square on 5 PIT-rank bins at level 0.01 -- a calibrated posterior fails this
    test 1% of the time (seeded, so the outcome is fixed for the default seed).
    """
    from goalbayes.experiments import sbc_goal
    from goalbayes.workflow.runs import RunDir

    out = sbc_goal.main(sbc_goal.Config(), RunDir(tmp_path))
    assert out["results"]["auto"]["p_value"] > 0.01

"""The goal model: observed site, likelihood table, priors, engines, predictive (fast settings)."""

from __future__ import annotations

import math

import numpy as np
import pyro
import pyro.distributions as dist
import pytest
import torch
from scipy.special import gammaln

from goalbayes.inference import enumerate_posterior
from goalbayes.models.goal import (
    LikelihoodTable,
    ScaledBeta,
    TransitionRows,
    build_likelihood_table,
    check_prior,
    goal_model_grid,
    infer_goal,
)
from goalbayes.models.goal_table import sequential_counts, smooth_over_goals, variance_inflation
from goalbayes.models.priors import grid_prior_probs
from goalbayes.sim import EnergyController, Pendulum, Trajectory, simulate

TM = math.pi / 8
GOALS = np.round(np.arange(10) * 0.1, 10)
FAST = dict(num_trials=3, transient=5.0)  # candidates as long as the demonstration


def _demo(goal, seed=3, duration=30.0, num_trials=1):
    body = Pendulum(theta_min=TM)
    return simulate(
        body,
        EnergyController(goal),
        duration=duration,
        seed=seed,
        num_trials=num_trials,
        backend="numba",
    ).drop(5.0)


@pytest.fixture(scope="module")
def failed():
    demo = _demo(0.0)
    return demo, build_likelihood_table(demo, axes={"G": GOALS}, seed=11, **FAST)


@pytest.fixture(scope="module")
def failed_post(failed):
    demo, tab = failed
    return infer_goal(demo, table=tab)


def _dm_joint(conc, obs):
    """Brute-force joint log-probability of the swings under the shared-chain model."""
    total = 0.0
    a = conc.astype(np.float64).copy()
    for h in obs.astype(np.float64):
        n, a0 = h.sum(-1), a.sum(-1)
        total += (
            gammaln(a0) - gammaln(n + a0) + (gammaln(h + a) - gammaln(a)).sum(-1)
            + gammaln(n + 1) - gammaln(h + 1).sum(-1)
        ).sum()  # fmt: skip
        a = a + h
    return total


def test_table_shape_reproducible_untempered(failed):
    demo, tab = failed
    assert isinstance(tab, LikelihoodTable)
    assert tab.log_lik.shape == (len(GOALS), tab.n_obs) and tab.n_obs >= 10
    m = tab.observation_counts.shape[-1]
    assert tab.concentration.shape == (len(GOALS), m, m) and (tab.concentration > 0).all()
    assert np.isfinite(tab.log_lik).all()
    assert tab.tempering == 1.0  # no exponent unless a caller asks
    assert 0 < tab.info["implied_tempering"] <= 1
    assert (np.asarray(tab.info["variance_inflation"]) >= 1).all()
    again = build_likelihood_table(demo, axes={"G": GOALS}, seed=11, **FAST)
    np.testing.assert_array_equal(tab.log_lik, again.log_lik)
    half = tab.with_tempering(0.5)
    np.testing.assert_allclose(half.tempered(), 0.5 * tab.log_lik)
    with pytest.raises(ValueError, match="tempering"):
        build_likelihood_table(demo, axes={"G": GOALS}, tempering="auto", **FAST)


def test_estimated_dispersion_is_an_option_and_the_default_is_the_former_model(failed):
    from goalbayes.models.goal_table import DEFAULT_DISPERSION
    from goalbayes.models.inputs import _table_facts

    _, tab = failed  # the default: alpha + C / V pooled by the 0.2-rad kernel average
    assert DEFAULT_DISPERSION == "inflation" and tab.info["goal_bandwidth"] == 0.2
    # seed 3 demonstration (15 s kept), 3 goals, 2 matched candidates: about 1 s
    demo, goals, kw = _demo(0.0, duration=20.0), np.array([0.0, 0.2, 0.5]), dict(FAST)
    kw |= {"num_trials": 2, "axes": {"G": goals}, "seed": 1}
    former = build_likelihood_table(demo, **kw)
    est = build_likelihood_table(demo, dispersion="estimated", **kw)
    rec = est.info["dispersion"]
    for side in ("below", "above"):
        assert rec[side]["kappa"] >= 1 and rec[side]["inflation"] >= 1
        assert rec[side]["bandwidth"] in rec["bandwidth_candidates"]
    assert np.asarray(est.info["kappa"]).shape == (len(goals),)
    np.testing.assert_array_equal(est.observation_counts, former.observation_counts)
    assert np.isfinite(est.log_lik).all() and not np.array_equal(est.log_lik, former.log_lik)
    settings, constant = _table_facts(est)  # arrays go to constant_data, not the settings
    assert {"kappa", "surrogate_bandwidth", "variance_inflation"} <= set(constant)
    assert "kappa" not in settings and settings["dispersion"] == rec
    with pytest.raises(ValueError, match="dispersion must be one of"):
        build_likelihood_table(demo, dispersion="v", **kw)


def test_variance_inflation_is_one_for_multinomial_trials():
    rng = np.random.default_rng(0)
    p = rng.dirichlet(np.ones(4), size=4)
    trials = np.stack([[rng.multinomial(500, p[i]) for i in range(4)] for _ in range(40)])
    assert variance_inflation(trials, 0.5) == pytest.approx(1.0, abs=0.15)
    clumped = trials.copy()
    clumped[::2] = clumped[::2] * 0
    clumped[::2, :, 0] = 500  # every other trial leaves each symbol to symbol 0 only
    assert variance_inflation(clumped, 0.5) > 5


def test_goal_smoothing_stays_on_its_side_of_the_barrier():
    g = np.round(np.arange(10) * 0.1, 10)
    counts = np.zeros((10, 2, 2))
    counts[:4, 0, 0] = 10.0  # G < 0.35: all mass in cell (0, 0)
    counts[4:, 1, 1] = 10.0
    out = smooth_over_goals(counts, g, np.asarray(0.35), 0.2)
    np.testing.assert_allclose(out[:4, 1, 1], 0.0)
    np.testing.assert_allclose(out[4:, 0, 0], 0.0)
    np.testing.assert_allclose(out.sum((-1, -2)), 10.0)
    np.testing.assert_array_equal(smooth_over_goals(counts, g, np.asarray(0.35), 0.0), counts)


def test_observed_site_gives_the_exact_joint(failed, failed_post):
    _, tab = failed
    obs = tab.observation_counts
    joint = np.array([_dm_joint(tab.concentration[g], obs) for g in range(len(GOALS))])
    expect = np.exp(joint - joint.max())
    np.testing.assert_allclose(failed_post.weights, expect / expect.sum(), rtol=1e-8)
    # exchangeable: the Polya-urn order of the swings does not matter
    perm = np.random.default_rng(1).permutation(len(obs))
    shuffled = LikelihoodTable(tab.axes, tab.concentration, tab.log_lik[:, perm], obs[perm])
    probs = {"G": torch.full((len(GOALS),), 1.0 / len(GOALS), dtype=torch.float64)}
    again = enumerate_posterior(goal_model_grid, shuffled, probs)
    np.testing.assert_allclose(again.weights, failed_post.weights, rtol=1e-8)
    # the saved per-swing terms are the leave-one-swing-out conditionals
    a = tab.concentration[3] + obs.sum(0) - obs[0]
    assert tab.log_lik[3, 0] == pytest.approx(_dm_joint(a, obs[:1]))
    np.testing.assert_allclose(failed_post.log_lik, tab.log_lik)
    assert sequential_counts(obs)[0].sum() == 0


def test_transition_rows_sample_and_log_prob():
    conc = torch.tensor([[5.0, 1.0, 1.0], [1.0, 1.0, 8.0], [2.0, 2.0, 2.0]], dtype=torch.float64)
    totals = torch.tensor([30.0, 7.0, 0.0], dtype=torch.float64)
    d = TransitionRows(conc, totals)
    pyro.set_rng_seed(0)
    x = d.sample((4000,))
    assert x.shape == (4000, 3, 3)
    np.testing.assert_array_equal(x.sum(-1)[0].numpy(), totals.numpy())
    np.testing.assert_allclose(x.mean(0)[0].numpy(), 30 * conc[0] / conc[0].sum(), atol=0.4)
    # log_prob: rows are Pyro's DirichletMultinomial
    y = x[:3]
    ref = sum(
        dist.DirichletMultinomial(conc[i], total_count=totals[i]).log_prob(y[:, i])
        for i in range(3)
    )
    np.testing.assert_allclose(d.log_prob(y).numpy(), ref.numpy(), rtol=1e-10)
    assert d.expand((2, 5)).batch_shape == (2, 5)


def test_interpolation_matches_grid_points(failed):
    _, tab = failed
    for i in (0, 3, 9):
        out = tab.interpolate({"G": torch.tensor(GOALS[i], dtype=torch.float64)})
        np.testing.assert_allclose(out.numpy(), tab.concentration[i], rtol=1e-12)
    mid = tab.interpolate({"G": torch.tensor([[0.05]], dtype=torch.float64)})
    assert mid.shape == (1, 1, *tab.concentration.shape[1:])
    np.testing.assert_allclose(mid[0, 0].numpy(), tab.concentration[:2].mean(0), rtol=1e-12)


def test_goal_failed_favours_goals_beyond_the_bound(failed, failed_post):
    demo, tab = failed
    # fast settings (3 short candidates per goal); the held-out targets use the defaults
    assert failed_post.prob_infeasible() > 0.6
    assert failed_post.prob_infeasible() == pytest.approx(failed_post.prob_below(TM))
    same = infer_goal(demo, table=tab)
    np.testing.assert_array_equal(failed_post.weights, same.weights)


def test_engines_agree_on_goal_model(failed):
    demo, tab = failed
    # reference: the grid engine on the tenfold-refined table (quadrature of the
    # continuous, interpolated model that SVI and importance sampling target)
    grid = infer_goal(demo, table=tab.refine(10))
    for engine in ("importance", "svi"):
        post = infer_goal(demo, table=tab, engine=engine, seed=0, num_samples=2000, svi_steps=300)
        assert abs(post.prob_below(TM) - grid.prob_below(TM)) < 0.05, engine
        assert abs(post.mean() - grid.mean()) < 0.05, engine


def test_every_documented_prior_works_with_every_engine(failed):
    demo, tab = failed
    for engine in ("grid", "importance", "svi"):
        for prior in (None, "uniform", ScaledBeta(1.0, 4.0, 0.0, 0.9), dist.Uniform(0.0, 0.9)):
            post = infer_goal(
                demo, table=tab, prior=prior, engine=engine, num_samples=200, svi_steps=20
            )
            assert 0 <= post.mean() <= 0.9, (engine, prior)
    post = infer_goal(demo, table=tab, prior=ScaledBeta(1.0, 4.0, 0.0, 0.9))
    assert post.prior_weights[0] > post.prior_weights[-1]


def test_uniform_prior_gives_every_grid_point_its_mass():
    g = np.round(np.arange(19) * 0.05, 10)
    p = grid_prior_probs(dist.Uniform(0.0, 0.9), "G", g).numpy()
    np.testing.assert_allclose(p, np.full(19, 1 / 19))
    p = grid_prior_probs(ScaledBeta(1.0, 1.0, 0.0, 0.9), "G", g).numpy()
    np.testing.assert_allclose(p, np.full(19, 1 / 19))


def test_priors_checked(failed):
    demo, tab = failed
    g = tab.axes["G"]
    check_prior(dist.Uniform(0.0, 0.9), "G", g)
    check_prior(ScaledBeta(2.0, 5.0, 0.0, 0.9), "G", g)
    check_prior(dist.Categorical(torch.ones(len(g))), "G", g)
    assert isinstance(check_prior("uniform", "G", g), dist.Uniform)
    for bad, match in [
        (dist.Normal(0.0, 1.0), "does not fit"),
        (dist.Beta(2.0, 2.0), "outside"),
        (dist.Categorical(torch.ones(3)), "one probability per grid point"),
        ("flat", "unknown prior"),
        (3.0, "distribution"),
    ]:
        with pytest.raises(ValueError, match=match):
            check_prior(bad, "G", g)


def test_user_errors(failed):
    demo, tab = failed
    with pytest.raises(ValueError, match="engine"):
        infer_goal(demo, table=tab, engine="mcmc")
    with pytest.raises(ValueError, match="model"):
        infer_goal(demo, table=tab, model="nope")
    with pytest.raises(ValueError, match="outside the parameter's range"):
        infer_goal(demo, table=tab, prior=dist.Uniform(0.0, 1.5))
    with pytest.raises(ValueError, match="svi_steps"):
        infer_goal(demo, table=tab, engine="svi", svi_steps=0)
    with pytest.raises(ValueError, match="num_samples"):
        infer_goal(demo, table=tab, engine="importance", num_samples=0)
    with pytest.raises(ValueError, match="unknown prior"):
        infer_goal(demo, table=tab, prior="flat")
    bad = _demo(0.0, duration=20.0)
    bad.theta[0, 10] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        infer_goal(bad, grid=GOALS, **FAST)
    with pytest.raises(ValueError, match="unknown latent axes"):
        build_likelihood_table(demo, axes={"G": GOALS, "gain": [1.0]}, **FAST)


def test_multi_trial_demonstration_refused_or_picked():
    three = _demo(0.0, duration=20.0, num_trials=3)
    with pytest.raises(ValueError, match="trial"):
        infer_goal(three, grid=[0.0, 0.6], num_trials=2, transient=5.0)
    post = infer_goal(three, trial=1, grid=[0.0, 0.6], num_trials=2, transient=5.0)
    assert isinstance(post.mean(), float)


def test_svi_keeps_the_users_param_store(failed):
    demo, tab = failed
    pyro.clear_param_store()
    pyro.param("user_weight", torch.tensor(3.0))
    infer_goal(demo, table=tab, engine="svi", svi_steps=5, num_samples=50)
    assert float(pyro.param("user_weight")) == 3.0
    assert list(pyro.get_param_store().keys()) == ["user_weight"]
    pyro.clear_param_store()


def test_prior_restricts_default_grid():
    demo = _demo(0.0, duration=20.0)
    post = infer_goal(demo, prior=dist.Uniform(0.0, 0.3), num_trials=2, transient=5.0)
    assert post.values["G"].max() == pytest.approx(0.3)


def test_latent_theta_min_axis():
    demo = _demo(0.0, duration=20.0)
    post = infer_goal(
        demo,
        grid={"G": [0.0, 0.2, 0.4, 0.6], "theta_min": [0.2, TM]},
        num_trials=2,
        transient=5.0,
    )
    assert set(post.names) == {"G", "theta_min"}
    assert post.log_lik.shape[0] == 8
    v, p = post.marginal("theta_min")
    np.testing.assert_allclose(v, [0.2, TM])
    assert p.sum() == pytest.approx(1.0)
    # infeasible region per atom: G below that atom's theta_min
    mask = post.values["G"] < post.values["theta_min"]
    assert post.prob_infeasible() == pytest.approx(post.weights[mask].sum())


def test_predictive_groups_and_plots(failed_post, tmp_path):
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz as az
    idata = failed_post.to_inference_data(num_draws=40, num_chains=2)
    for group in ("posterior_predictive", "prior_predictive", "observed_data"):
        assert hasattr(idata, group), group
    pp = idata.posterior_predictive
    n_obs = failed_post.log_lik.shape[1]
    assert pp["transitions"].shape[:3] == (2, 40, n_obs)
    assert set(pp.data_vars) >= {"transitions", "changes", "hits_per_minute", "mean_energy"}
    # predicted swings keep the observed row totals, and are draws, not the data
    obs = idata.observed_data["transitions"].values
    np.testing.assert_array_equal(pp["transitions"].values[0, 0].sum(-1), obs.sum(-1))
    for group in (pp, idata.prior_predictive):
        assert float(group["changes"].values.std(axis=(0, 1)).min()) > 0
    assert idata.posterior["G_index"].dtype.kind == "i"  # arviz plots bars
    assert "setting_engine" in idata.attrs and not any(
        k.startswith("setting_") for k in idata.constant_data.data_vars
    )
    # one value per recording: not observed_data (plot_ppc would draw an empty panel)
    assert "hits_per_minute" not in idata.observed_data
    assert pp["hits_per_minute"].shape == (2, 40)
    observed = float(idata.constant_data["observed_hits_per_minute"])
    az.plot_posterior(pp, var_names=["hits_per_minute"], ref_val=observed)
    az.plot_loo_pit(idata, y="changes")
    matplotlib.pyplot.close("all")


def test_posterior_refuses_bad_weights(failed_post):
    from goalbayes.inference import GoalPosterior

    p = failed_post
    for bad in (np.full(len(p.weights), np.nan), np.zeros(len(p.weights))):
        with pytest.raises(ValueError, match="weights"):
            GoalPosterior(p.values, bad, p.log_lik, p.prior_values, p.prior_weights, "grid")


def test_demo_is_a_trajectory():
    with pytest.raises(ValueError, match="Trajectory"):
        infer_goal(np.zeros(100), grid=GOALS)
    assert Trajectory  # the face re-exports it


@pytest.mark.slow
def test_held_out_targets():
    """The held-out block of the shared configuration (seeds 11000-11019) at pi/8, default
    settings; see benchmarks/goal_targets_heldout.py and notes/inference_report.md."""
    import importlib.util
    import pathlib

    path = pathlib.Path(__file__).parents[3] / "benchmarks" / "goal_targets_heldout.py"
    spec = importlib.util.spec_from_file_location("heldout", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.run(seeds=range(11000, 11020), theta_mins=(math.pi / 8,), stability=False)
    row = out["theta_min=0.3927"]
    assert row["goal_failed"]["pass_rate"] >= 0.9


def test_kinematic_and_composite_models(failed):
    demo, tab = failed
    kin = tab.kinematic
    assert kin.apex.shape == kin.hit.shape == (tab.n_obs,)
    assert kin.hit.all()  # a goal-failed demonstration hits the barrier on every swing
    for model in ("kinematic", "composite"):
        for engine in ("grid", "importance"):
            post = infer_goal(demo, table=tab, model=model, engine=engine, num_samples=500)
            assert post.prob_infeasible() > 0.6, (model, engine)
    # every goal behind the barrier predicts the same clamped turning points: flat there
    post = infer_goal(demo, table=tab, model="kinematic")
    behind = post.values["G"] < TM
    w = post.weights[behind]
    assert w.max() / w.min() < 3.0
    achieved = _demo(0.7, duration=30.0)
    tab_a = build_likelihood_table(achieved, axes={"G": GOALS}, seed=11, **FAST)
    post = infer_goal(achieved, table=tab_a, model="composite")
    assert abs(post.mean() - 0.7) < 0.05
    assert post.settings["observation_site"] == "swings"
    assert set(post.observed) >= {"transitions", "apex", "hit"}


@pytest.mark.slow
def test_target_experiment_over_ten_seeds(tmp_path):
    """The goal_targets experiment at its defaults (10 held-out seeds; minutes on 2 cores).

    Goal-failed seeds reach P(G < theta_min) >= 0.95 on at least 9 of 10 and the sampling
    engines agree with the refined grid within 0.1 in P (the held-out numbers are in
    notes/inference_report.md). Its former strict xfail (importance 0.861 vs refined grid
    0.104 on goal-achieved seed 0, the continuous model blending the two sides of the
    barrier) is gone: with the split interpolation that case gives 0.107 vs 0.106.
    """
    from goalbayes.experiments import goal_targets
    from goalbayes.workflow import RunDir

    out = goal_targets.main(goal_targets.Config(), RunDir(tmp_path))
    assert out["goal_failed"]["fraction_met"] >= 0.9
    assert out["agreement_importance_vs_grid_fine"]["max_abs_dp"] < 0.1


@pytest.mark.slow
def test_sbc_through_infer_goal_at_the_default_configuration(tmp_path):
    """SBC of infer_goal as it runs, 20 replicates (seeds 12200-12219; ~3 CPU-minutes).

    A configuration a user could run (sbc_goal's defaults, fewer replicates). Bounds fixed
    before the run from the targets: at most 2 of 20 replicates with P(correct side) < 0.05
    (at the 1 % target, P(>= 3 of 20) < 0.002) and 90 % coverage >= 0.7 (a calibrated
    posterior falls below 14 of 20 with probability 0.002). The reported numbers (more
    replicates) are in notes/sbc_goal_report.md.
    """
    from goalbayes.experiments import sbc_goal
    from goalbayes.workflow import RunDir

    config = sbc_goal.Config().replace(num_replicates=20, seed=12200)
    out = sbc_goal.main(config, RunDir(tmp_path))
    assert out["product_default"] == "inflation"
    res = out["results"][out["product_default"]]  # the model infer_goal runs by default
    assert res["num_replicates"] + res["num_skipped"] == 20 and res["num_replicates"] >= 18
    assert res["wrong_side_confident"]["k"] <= 2
    assert res["coverage_90"] >= 0.7
    for side in ("below", "above"):
        assert res["by_side"][side]["n"] > 0


def test_table_records_the_shared_method(failed):
    from goalbayes.symbols import DEFAULT

    _, tab = failed  # FAST overrides only the number of candidates of DEFAULT
    assert tab.info["method"] == DEFAULT.replace(num_actions=3).to_dict()
    assert tab.info["num_trials"] == 3 and tab.info["embedding_lags"] == DEFAULT.embedding_lags


def test_table_takes_a_method_config_and_overrides():
    from goalbayes.models.goal_table import resolve_method
    from goalbayes.symbols import DEFAULT

    # seed 3 demonstration (15 s kept); a 2-goal grid, 2 matched candidates: about 1 s
    demo = _demo(0.0, duration=20.0)
    method = DEFAULT.replace(n_neighbors=5, max_components=3, num_actions=2)
    tab = build_likelihood_table(demo, axes={"G": [0.0, 0.6]}, method=method, transient=5.0, seed=1)
    assert tab.info["method"] == method.to_dict() and tab.info["num_trials"] == 2
    assert tab.observation_counts.shape[-1] <= 3
    assert resolve_method(method, num_actions=4, n_neighbors=None).num_actions == 4
    assert resolve_method(None) is DEFAULT
    with pytest.raises(ValueError, match="method must be a MethodConfig"):
        resolve_method({"n_neighbors": 5})
    with pytest.raises(ValueError, match="n_neighbors must be"):
        resolve_method(method, n_neighbors=0)


def test_smoothing_sides_from_a_bool_array():
    # a per-goal side array pools exactly as the barrier it encodes (seeded counts)
    counts = np.random.default_rng(0).random((10, 3, 3))
    by_barrier = smooth_over_goals(counts, GOALS, np.asarray(TM), 0.2)
    by_side = smooth_over_goals(counts, GOALS, None, 0.2, side=GOALS < TM)
    np.testing.assert_allclose(by_side, by_barrier, rtol=0, atol=0)


def test_candidates_match_the_demonstration_by_default(failed):
    """Matched lengths by default; an override that keeps another length warns (issue 22)."""
    demo, tab = failed
    assert tab.info["matched_length"] and tab.info["candidate_steps"] == demo.num_steps
    assert tab.info["duration"] == pytest.approx(5.0 + demo.num_steps * demo.dt)
    short = _demo(0.0, duration=15.0)  # 10 s kept
    with pytest.warns(UserWarning, match="candidates keep 5 s against the demonstration's 10 s"):
        mism = build_likelihood_table(
            short, axes={"G": [0.0, 0.6]}, num_trials=2, n_neighbors=5, max_components=3,
            duration=10.0, transient=5.0,
        )  # fmt: skip
    assert not mism.info["matched_length"] and mism.info["candidate_steps"] == 500
    with pytest.raises(ValueError, match="omit duration"):
        build_likelihood_table(short, axes={"G": [0.0]}, duration=5.0, transient=5.0)


def test_predictive_draws_come_from_the_joint_and_flag_a_wrong_barrier(failed, failed_post):
    """Predictive swings are simulated (not the data) and a wrong barrier fails the check.

    Seed 3 goal-failed demonstration (theta_min = pi/8), candidates seed 11, 400 posterior
    predictive draws (seed 0) of the total number of symbol changes over the swings: the
    observed total lies inside the central 99 % under the right barrier and outside it
    under the wrong barrier pi/4 (5 goals, same candidates seed).
    """
    demo, _ = failed

    def central_99(post):
        idx = post.sample_indices(400, 0)
        sim = post.predictive({k: v[idx] for k, v in post.values.items()}, 0)
        assert (
            not (sim["transitions"] == post.observed["transitions"][None]).all(axis=(1, 2, 3)).any()
        )
        total = sim["changes"].sum(-1)
        assert total.std() > 0
        return np.quantile(total, [0.005, 0.995]), post.observed["changes"].sum()

    (lo, hi), seen = central_99(failed_post)
    assert lo <= seen <= hi
    wrong = build_likelihood_table(
        demo, body=Pendulum(theta_min=math.pi / 4), axes={"G": [0.0, 0.2, 0.4, 0.6, 0.8]},
        seed=11, **FAST,
    )  # fmt: skip
    (lo, hi), seen = central_99(infer_goal(demo, table=wrong))
    assert not lo <= seen <= hi, (lo, seen, hi)


def test_interpolation_never_blends_the_two_sides(failed):
    """Just below theta_min the chain is the last grid point's below it, at and above it the
    first grid point's at or above it (no hitting/non-hitting blend), for every engine."""
    _, tab = failed
    g = tab.axes["G"]
    below, above = np.flatnonzero(g < TM)[-1], np.flatnonzero(g >= TM)[0]
    at = torch.tensor([TM - 1e-6, TM, TM + 1e-6], dtype=torch.float64)
    conc = tab.interpolate({"G": at}).numpy()
    np.testing.assert_allclose(conc[0], tab.concentration[below], rtol=1e-12)
    np.testing.assert_allclose(conc[2], conc[1], rtol=1e-4)
    assert np.abs(conc[1] - tab.concentration[below]).max() > 1.0  # the sides differ
    assert tab.barrier == pytest.approx(TM)
    np.testing.assert_allclose(conc[1], tab.concentration[above], rtol=0.2)  # interpolated


def test_svi_records_its_elbo_and_warns_when_too_narrow():
    """A heavy-tailed posterior (one Cauchy observation, G ~ Normal(0, 10)) after one SVI
    step (guide sd ~0.3; measured ratio 0.50) is flagged; a conjugate normal one after 100
    steps is not (ratio 1.00; seed 0, 1000 guide draws)."""
    import warnings

    from goalbayes.inference import OBS_PLATE, svi_posterior

    def model(kind):
        g = pyro.sample("G", dist.Normal(0.0, 10.0))
        with pyro.plate(OBS_PLATE, 1):
            fn = dist.Cauchy(g, 1.0) if kind == "cauchy" else dist.Normal(g, 1.0)
            pyro.sample("y", fn, obs=torch.zeros(1))

    with pytest.warns(UserWarning, match="too narrow"):
        post = svi_posterior(model, "cauchy", num_steps=1, seed=0, num_samples=1000)
    assert post.settings["elbo_trace"].shape == (1,) and post.settings["sd_ratio"] < 0.8
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        post = svi_posterior(model, "normal", num_steps=100, seed=0, num_samples=1000)
    assert post.settings["elbo_trace"].shape == (100,) and post.settings["sd_ratio"] > 0.8

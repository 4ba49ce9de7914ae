"""arviz output that means what it shows (issue 27): one chain of i.i.d. draws (no r_hat),
post.loo() (exact on the grid, accepted by az.compare), post.plot(), scalar observables out
of observed_data, a user's program with observed and predictive groups, compare by the hash
of the recording. Model: a user's grid program over 4 goals, a simulated 25-s movement
(seed 3); every check is structural or an identity between two exact computations."""

from __future__ import annotations

import math
import warnings

import matplotlib
import numpy as np
import pyro
import pyro.distributions as dist
import pytest
import torch

from goalbayes.diagnostics import compare, exact_loo
from goalbayes.inference import OBS_PLATE
from goalbayes.models.goal import infer_goal
from goalbayes.sim import EnergyController, Pendulum, simulate

matplotlib.use("Agg")
TM = math.pi / 8
GRID = torch.tensor([0.0, 0.3, 0.6, 0.9], dtype=torch.float64)


def _az():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz as az
    return az


def swing_model(demonstration, scale=0.3):
    """Each sample's |angle| is Normal(G, scale): crude, but a valid user program."""
    y = demonstration.wrapped_theta.reshape(-1)[::50].abs()
    i = pyro.sample(
        "G", dist.Categorical(torch.ones(4) / 4), infer={"enumerate": "parallel", "values": GRID}
    )
    with pyro.plate(OBS_PLATE, len(y)):
        pyro.sample("y", dist.Normal(GRID[i], scale), obs=y)


@pytest.fixture(scope="module")
def demos():
    body = Pendulum(theta_min=TM)
    a = simulate(body, EnergyController(0.0), duration=25.0, seed=3).drop(5.0)
    b = simulate(body, EnergyController(0.0), duration=25.0, seed=4).drop(5.0)
    return a, b


@pytest.fixture(scope="module")
def post(demos):
    return infer_goal(demos[0], model=swing_model)


def test_one_chain_no_r_hat_and_marked(post):
    az = _az()
    idata = post.to_inference_data(num_draws=200)
    assert idata.posterior.sizes["chain"] == 1
    assert "i.i.d." in idata.posterior.attrs["chain_statistics"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = az.summary(idata, var_names=["G"])
    assert np.isnan(table.loc["G", "r_hat"])  # no chains to compare: not a fake 1.0


def test_loo_is_exact_and_compare_takes_it(post, demos):
    az = _az()
    loo = post.loo()
    assert loo["elpd_loo"] == exact_loo(post)["elpd_loo"] and not loo["warning"]
    assert (np.asarray(loo["pareto_k"]) == 0).all()
    other = infer_goal(demos[0], model=swing_model, scale=0.6)
    table = az.compare({"narrow": loo, "wide": other.loo()})
    assert set(table.index) == {"narrow", "wide"} and not table["warning"].any()


def test_user_program_gets_observed_and_predictive_groups(post):
    az = _az()
    idata = post.to_inference_data(num_draws=50)
    n = post.log_lik.shape[1]
    assert idata.observed_data["y"].shape == (n,)
    assert idata.posterior_predictive["y"].shape == (1, 50, n)
    assert idata.prior_predictive["y"].shape == (1, 50, n)
    az.plot_ppc(idata, var_names=["y"], num_pp_samples=10)
    matplotlib.pyplot.close("all")


def test_plot_draws_the_pmf_barrier_and_hdi(post):
    ax = post.plot(bound=TM)
    bars = ax.containers[0]  # the pmf at the grid points, not arviz' comb of kernels
    np.testing.assert_allclose([b.get_height() for b in bars], post.marginal()[1])
    np.testing.assert_allclose([b.get_x() + b.get_width() / 2 for b in bars], GRID.numpy())
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("HDI" in t for t in labels) and any("barrier" in t for t in labels)
    matplotlib.pyplot.close("all")


def test_compare_refuses_other_recordings_only(post, demos):
    other_recording = infer_goal(demos[1], model=swing_model)
    with pytest.raises(ValueError, match="different recordings"):
        compare({"a": post, "b": other_recording})
    # the same recording under two hypotheses compares, with the exact evidence
    wide = infer_goal(demos[0], model=swing_model, scale=0.6)
    table = compare({"narrow": post, "wide": wide})
    assert np.isfinite(table["elpd_loo"]).all()
    p = table["p_model"]
    assert p.sum() == pytest.approx(1.0)
    bf = math.exp(post.log_evidence - wide.log_evidence)
    assert p["narrow"] / p["wide"] == pytest.approx(bf, rel=1e-9)


def test_predictive_draws_show_progress_on_request(post, capsys):
    post.to_inference_data(num_draws=10, progress=True)
    assert "predictive draws" in capsys.readouterr().err
    post.to_inference_data(num_draws=10, progress=False)
    assert "predictive draws" not in capsys.readouterr().err

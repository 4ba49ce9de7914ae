"""Engines on toy models with known posteriors (exact enumeration, importance, SVI)."""

from __future__ import annotations

import math

import numpy as np
import pyro
import pyro.distributions as dist
import pytest
import torch
from scipy import stats

from goalbayes.inference import (
    enumerate_posterior,
    enumeration_marginals,
    importance_posterior,
    svi_posterior,
)

MUS = torch.tensor([-1.0, 0.0, 0.5, 2.0], dtype=torch.float64)
SDS = torch.tensor([0.5, 1.0, 2.0], dtype=torch.float64)
Y = torch.tensor([0.3, 0.8, -0.2, 1.1, 0.4], dtype=torch.float64)


def discrete_model(y):
    mu_i = pyro.sample(
        "mu",
        dist.Categorical(torch.tensor([0.1, 0.2, 0.3, 0.4], dtype=torch.float64)),
        infer={"values": MUS},
    )
    sd_i = pyro.sample(
        "sd", dist.Categorical(torch.ones(3, dtype=torch.float64) / 3), infer={"values": SDS}
    )
    with pyro.plate("observations", len(y)):
        pyro.sample("y", dist.Normal(MUS[mu_i], SDS[sd_i]), obs=y)


def brute_force():
    pm = np.array([0.1, 0.2, 0.3, 0.4])
    lj = np.zeros((4, 3))
    for i in range(4):
        for j in range(3):
            lj[i, j] = np.log(pm[i] / 3) + stats.norm(MUS[i], SDS[j]).logpdf(Y.numpy()).sum()
    return lj


def test_enumeration_is_exact_and_composes_axes():
    post = enumerate_posterior(discrete_model, Y, target="mu")
    lj = brute_force()
    expect = np.exp(lj - np.logaddexp.reduce(lj.ravel()))
    np.testing.assert_allclose(post.weights, expect.ravel(), rtol=1e-10)
    assert post.log_evidence == pytest.approx(np.logaddexp.reduce(lj.ravel()))
    v, p = post.marginal("mu")
    np.testing.assert_allclose(v, MUS.numpy())
    np.testing.assert_allclose(p, expect.sum(1), rtol=1e-10)
    np.testing.assert_allclose(post.marginal("sd")[1], expect.sum(0), rtol=1e-10)
    marg = enumeration_marginals(discrete_model, Y)  # Pyro's own TraceEnum_ELBO marginals
    np.testing.assert_allclose(marg["mu"], expect.sum(1), rtol=1e-6)
    assert post.log_lik.shape == (12, len(Y))
    np.testing.assert_allclose(post.prior_weights.reshape(4, 3).sum(1), [0.1, 0.2, 0.3, 0.4])


def normal_model(y):
    mu = pyro.sample("mu", dist.Normal(torch.tensor(0.0, dtype=torch.float64), 1.0))
    with pyro.plate("observations", len(y)):
        pyro.sample("y", dist.Normal(mu, 1.0), obs=y)


def test_importance_and_svi_on_conjugate_model():
    n = len(Y)
    post_mean, post_sd = float(Y.sum()) / (n + 1), 1 / math.sqrt(n + 1)
    imp = importance_posterior(normal_model, Y, num_samples=20000, seed=0, target="mu")
    assert imp.mean() == pytest.approx(post_mean, abs=0.03)
    assert imp.sd() == pytest.approx(post_sd, abs=0.03)
    assert 1000 < imp.ess < 20000
    evidence = stats.multivariate_normal(np.zeros(n), np.eye(n) + np.ones((n, n))).logpdf(Y.numpy())
    assert imp.log_evidence == pytest.approx(evidence, abs=0.05)
    svi = svi_posterior(normal_model, Y, num_steps=400, num_samples=4000, seed=0, target="mu")
    assert svi.mean() == pytest.approx(post_mean, abs=0.05)
    assert svi.sd() == pytest.approx(post_sd, abs=0.06)
    assert svi.log_lik.shape == (4000, n)
    again = importance_posterior(normal_model, Y, num_samples=20000, seed=0, target="mu")
    np.testing.assert_array_equal(imp.weights, again.weights)


def test_grid_engine_rejects_continuous_latents():
    with pytest.raises(ValueError, match="enumerable"):
        enumerate_posterior(normal_model, Y)


def test_sampling_engines_refuse_empty_runs_and_keep_param_store():
    with pytest.raises(ValueError, match="num_samples"):
        importance_posterior(normal_model, Y, num_samples=0)
    with pytest.raises(ValueError, match="num_steps"):
        svi_posterior(normal_model, Y, num_steps=0)
    pyro.clear_param_store()
    pyro.param("mine", torch.tensor(1.5))
    post = svi_posterior(normal_model, Y, num_steps=5, num_samples=10)
    assert np.isfinite(post.log_evidence)
    assert list(pyro.get_param_store().keys()) == ["mine"]
    pyro.clear_param_store()


def test_target_defaults_to_the_models_first_latent():
    post = enumerate_posterior(discrete_model, Y)
    assert post.target == "mu"
    imp = importance_posterior(normal_model, Y, num_samples=50)
    assert imp.target == "mu"

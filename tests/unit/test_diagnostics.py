"""arviz objects, exact LOO, compare, SBC test."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pyro
import pyro.distributions as dist
import pytest
import torch
from scipy.special import logsumexp

from goalbayes.diagnostics import compare, exact_loo, sbc, sbc_uniformity, to_inference_data
from goalbayes.inference import enumerate_posterior

VALUES = torch.tensor([-1.0, 0.0, 0.5, 1.5], dtype=torch.float64)
Y = torch.tensor([0.3, 0.8, -0.2, 1.1, 0.4, 2.5], dtype=torch.float64)


def model(y, probs, scale=1.0):
    i = pyro.sample("G", dist.Categorical(probs), infer={"values": VALUES})
    with pyro.plate("observations", len(y)):
        pyro.sample("y", dist.Normal(VALUES[i], scale), obs=y)


def posterior(probs=None, scale=1.0):
    probs = torch.full((4,), 0.25, dtype=torch.float64) if probs is None else probs
    post = enumerate_posterior(model, Y, probs, scale)
    post.constant_data["observation_counts"] = Y.numpy()
    return post


def _az():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import arviz as az
    return az


def test_inference_data_groups_summary_and_netcdf(tmp_path):
    az = _az()
    idata = to_inference_data(posterior(), num_draws=200, num_chains=2)
    for group in ("posterior", "prior", "log_likelihood", "observed_data", "constant_data"):
        assert hasattr(idata, group), group
    assert idata.log_likelihood["y"].shape == (2, 200, len(Y))
    assert idata.posterior["G_index"].dtype.kind == "i"  # discrete for arviz
    assert idata.constant_data["atom_log_lik"].shape == (4, len(Y))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = az.summary(idata)
    assert "G" in table.index
    path = tmp_path / "post.nc"
    idata.to_netcdf(str(path))
    back = az.from_netcdf(str(path))
    np.testing.assert_array_equal(back.posterior["G"].values, idata.posterior["G"].values)
    np.testing.assert_allclose(back.constant_data["grid_posterior"].values, posterior().weights)
    # exact LOO from the saved file equals the one from the posterior object
    a, b = exact_loo(posterior()), exact_loo(back)
    assert a["elpd_loo"] == pytest.approx(b["elpd_loo"])


def test_exact_loo_equals_refitting():
    post = posterior()
    loo = exact_loo(post)
    expect = []
    for i in range(len(Y)):
        keep = torch.tensor([j for j in range(len(Y)) if j != i])
        sub = enumerate_posterior(model, Y[keep], torch.full((4,), 0.25, dtype=torch.float64))
        pred = dist.Normal(VALUES, 1.0).log_prob(Y[i]).numpy()
        expect.append(logsumexp(np.log(sub.weights) + pred))
    np.testing.assert_allclose(np.asarray(loo["loo_i"]), expect, rtol=1e-8)
    assert loo["elpd_loo"] == pytest.approx(sum(expect))


def test_compare_ranks_better_model_first():
    good = posterior()
    bad = posterior(scale=0.3)
    table = compare({"good": good, "bad": bad})
    assert list(table.index) == ["good", "bad"]
    psis = compare({"good": good, "bad": bad}, exact=False)
    assert set(psis.index) == {"good", "bad"}


def test_compare_refuses_different_data_and_shows_warnings():
    good = posterior()
    other = posterior()
    other.constant_data["observation_counts"] = Y.numpy() + 1.0
    with pytest.raises(ValueError, match="observe different data: 'y' differs"):
        compare({"good": good, "other": other})
    short = posterior()
    short.constant_data["observation_counts"] = Y.numpy()[:3]
    with pytest.raises(ValueError, match=r"shape \(6,\) in 'good' but \(3,\)"):
        compare({"good": good, "short": short})
    # PSIS on resampled grid atoms warns; compare must not hide it
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        compare({"good": good, "bad": posterior(scale=0.3)}, exact=False)
    assert any(
        "pareto" in str(w.message).lower() or "loo" in str(w.message).lower() for w in caught
    )


def test_sbc_of_an_exact_posterior_is_uniform():
    rng = np.random.default_rng(3)
    probs = torch.full((4,), 0.25, dtype=torch.float64)
    truths = VALUES.numpy()[rng.integers(4, size=120)]

    def simulate(truth, r):
        g = np.random.default_rng(r)
        return torch.as_tensor(g.normal(truth, 1.0, size=3))

    def infer(y, r):
        return enumerate_posterior(model, y, probs)

    out = sbc(simulate, infer, truths, bound=0.2, num_bins=4, seed=0)
    assert out["num_replicates"] == 120 and out["num_skipped"] == 0
    assert out["uniformity"]["p_value"] > 0.01
    assert out["indicator_uniformity"]["p_value"] > 0.01
    for side in ("below", "above"):
        assert 0.8 <= out["by_side"][side]["coverage_90"] <= 1.0


def test_exact_loo_needs_grid():
    post = dataclasses.replace(posterior(), engine="svi")  # a posterior is frozen
    with pytest.raises(ValueError, match="grid"):
        exact_loo(post)


def test_sbc_uniformity():
    rng = np.random.default_rng(0)
    ok = sbc_uniformity(rng.integers(0, 10, size=500), 10)
    assert ok["p_value"] > 0.01 and sum(ok["counts"]) == 500
    bad = sbc_uniformity(np.zeros(100, dtype=int), 10)
    assert bad["p_value"] < 1e-6

"""Tests of goalbayes.models.dimension: the Pyro form of the Weibull-gamma mixture."""

from __future__ import annotations

import numpy as np
import pyro
import pytest
import torch
from pyro import poutine
from pyro.infer import TraceEnum_ELBO
from scipy.special import logsumexp

from goalbayes.dimension import (
    WeibullGamma,
    WeibullGammaMixture,
    fit_weibull_gamma_mixture,
    weibull_gamma_log_prob,
)
from goalbayes.models.dimension import default_init, fit_map, weibull_gamma_mixture

F64 = torch.float64


def _mixture_ll(r, weights, dims, shapes, rates):
    return float(
        logsumexp(weibull_gamma_log_prob(r, dims, shapes, rates) + np.log(weights), axis=1).sum()
    )


def _sampled_mixture(seed: int) -> np.ndarray:
    """400 distance vectors (K = 10): 240 from (d, a, b) = (1, 3, 2), 160 from (2.5, 6, 0.5)."""
    torch.manual_seed(seed)
    parts = [
        WeibullGamma(torch.tensor(1.0, dtype=F64), 3.0, 2.0, 10).sample((240,)),
        WeibullGamma(torch.tensor(2.5, dtype=F64), 6.0, 0.5, 10).sample((160,)),
    ]
    return torch.cat(parts).numpy()


def test_map_agrees_with_em_on_sampled_mixture():
    # torch seed 0, N = 400 (a small set). Both find the same maximum of the same
    # likelihood: parameters within rtol 1e-4, log-likelihood within 1e-3 nats. Pyro starts
    # from its own data-driven init (default_init), not from the EM solution.
    r = _sampled_mixture(0)
    em = fit_weibull_gamma_mixture(r, 2, tol=1e-12, max_iter=5000)
    mp = fit_map(r, 2)
    for key, ref in [
        ("dimensions", em.dimensions),
        ("weights", em.weights),
        ("shapes", em.shapes),
        ("rates", em.rates),
    ]:
        np.testing.assert_allclose(mp[key], ref, rtol=1e-4, err_msg=key)
    ll_map = _mixture_ll(r, mp["weights"], mp["dimensions"], mp["shapes"], mp["rates"])
    assert ll_map == pytest.approx(em.log_likelihood, abs=1e-3)
    # flat prior: loss = -log L + M log((d_hi - d_lo)(a_hi - a_lo))
    const = 2 * np.log((100.0 - 0.01) * (1e4 - 1e-3))
    assert mp["loss"] == pytest.approx(-ll_map + const, abs=1e-6)


def _point_cloud_fit():
    """Seed 1: circle + flat 2-torus (300 + 300 points), the EM fit and its distances."""
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 2 * np.pi, size=(300, 3))
    circle = np.column_stack([np.cos(a[:, 0]), np.sin(a[:, 0]), np.zeros((300, 2))]) + [5, 0, 0, 0]
    tor = np.column_stack([np.cos(a[:, 1]), np.sin(a[:, 1]), np.cos(a[:, 2]), np.sin(a[:, 2])])
    X = np.vstack([circle, tor])
    est = WeibullGammaMixture(n_components=2, tol=1e-12).fit(X)
    r, _ = est.neighbor_distances(X)
    return est, r, est.lower_bound_ * len(X)


def test_em_fit_of_point_cloud_is_a_map_optimum():
    # Point cloud of _point_cloud_fit. MAP started at the EM solution stays there: d and
    # weights within rtol 1e-4 (EM's circle component sits on the bound a = 1e4, which the
    # open uniform prior only approaches), log L within 1e-3 nats.
    est, r, ll_em = _point_cloud_fit()
    init = {
        "weights": est.weights_,
        "dimension": est.dimensions_,
        "shape": est.shapes_,
        "rate": est.rates_,
    }
    mp = fit_map(r, 2, init=init)
    np.testing.assert_allclose(mp["dimensions"], est.dimensions_, rtol=1e-4)
    np.testing.assert_allclose(mp["weights"], est.weights_, rtol=1e-4)
    ll_map = _mixture_ll(r, mp["weights"], mp["dimensions"], mp["shapes"], mp["rates"])
    assert ll_map == pytest.approx(ll_em, abs=1e-3)


@pytest.mark.slow
def test_map_from_own_init_on_point_cloud():
    # Point cloud of _point_cloud_fit (about 20 s: L-BFGS crawls along a plateau). The
    # 2-torus component lies on a flat ridge in the gamma shape a (near the Poisson
    # limit) with two local maxima: EM reaches (d, a) = (2.050, 58), L-BFGS from the
    # model's own init the plateau at the bound a = 1e4 with d = 2.019, 1.8 nats lower.
    # Stated tolerances: d within 0.04, weights within 0.01, log L within 2.5 nats.
    est, r, ll_em = _point_cloud_fit()
    mp = fit_map(r, 2)
    np.testing.assert_allclose(mp["dimensions"], est.dimensions_, atol=0.04)
    np.testing.assert_allclose(mp["weights"], est.weights_, atol=0.01)
    ll_map = _mixture_ll(r, mp["weights"], mp["dimensions"], mp["shapes"], mp["rates"])
    assert ll_map == pytest.approx(ll_em, abs=2.5)


def test_enumerated_model_is_the_mixture_likelihood():
    # At fixed parameters the TraceEnum_ELBO loss of the model (flat priors, parameters
    # conditioned) is minus the engine's mixture log-likelihood, with rate_scale applied
    # to every rate, plus the constant log-volume of the uniform priors. Tolerance 1e-8.
    r = _sampled_mixture(2)[:100]
    values = {
        "weights": torch.tensor([0.3, 0.7], dtype=F64),
        "dimension": torch.tensor([1.2, 2.0], dtype=F64),
        "shape": torch.tensor([2.0, 5.0], dtype=F64),
        "rate": torch.tensor([1.5, 0.4], dtype=F64),
    }
    for scale in (1.0, 0.25):
        model = poutine.condition(weibull_gamma_mixture, data=values)

        def guide(*args, **kwargs):
            pass

        loss = TraceEnum_ELBO(max_plate_nesting=1).loss(
            model, guide, torch.as_tensor(r), 2, rate_scale=scale
        )
        ref = _mixture_ll(
            r,
            values["weights"].numpy(),
            values["dimension"].numpy(),
            values["shape"].numpy(),
            scale * values["rate"].numpy(),
        )
        const = 2 * np.log((100.0 - 0.01) * (1e4 - 1e-3))
        assert -loss == pytest.approx(ref - const, abs=1e-8)


def test_model_sites_and_prior_sampling():
    pyro.set_rng_seed(3)  # seed 3; the lognormal prior can be sampled end to end
    tr = poutine.trace(weibull_gamma_mixture).get_trace(
        None, 3, num_points=20, num_neighbors=4, prior="lognormal"
    )
    assert tr.nodes["weights"]["value"].shape == (3,)
    for site in ("dimension", "shape", "rate"):
        assert tr.nodes[site]["value"].shape == (3,)
    obs = tr.nodes["obs"]["value"]
    assert obs.shape == (20, 4) and bool((obs > 0).all()) and bool((obs.diff(dim=-1) >= 0).all())
    assert tr.nodes["assignment"]["value"].shape == (20,)


def test_default_init_and_errors():
    r = _sampled_mixture(4)
    init = default_init(r, 3)
    assert set(init) == {"weights", "dimension", "shape", "rate"}
    assert bool(torch.all(init["dimension"].diff() > 0))
    with pytest.raises(ValueError, match="prior"):
        weibull_gamma_mixture(torch.as_tensor(r), 2, prior="cauchy")
    with pytest.raises(ValueError, match=r"\(N, K\)"):
        weibull_gamma_mixture(torch.as_tensor(r[0]), 2)
    with pytest.raises(ValueError, match="sampling"):
        weibull_gamma_mixture(None, 2)
    with pytest.raises(ValueError, match="optimizer"):
        fit_map(r, 2, optimizer="sgd")


@pytest.mark.slow
def test_map_with_adam_svi_agrees_with_em():
    # torch seed 0, N = 400, 3000 Adam SVI steps (lr 0.02): d within 0.02, weights within
    # 0.02 of EM (Adam stops short of the exact optimum that L-BFGS reaches).
    r = _sampled_mixture(0)
    em = fit_weibull_gamma_mixture(r, 2, tol=1e-12, max_iter=5000)
    mp = fit_map(r, 2, optimizer="adam", num_steps=3000)
    np.testing.assert_allclose(mp["dimensions"], em.dimensions, atol=0.02)
    np.testing.assert_allclose(mp["weights"], em.weights, atol=0.02)


def test_fit_map_leaves_the_global_param_store_alone():
    # A user's parameter survives a MAP fit, and no fit parameter leaks into the store.
    pyro.clear_param_store()
    pyro.param("user_weight", torch.tensor(3.0))
    fit_map(_sampled_mixture(1), 1, num_steps=5)
    assert set(pyro.get_param_store().keys()) == {"user_weight"}
    assert float(pyro.param("user_weight").detach()) == 3.0
    pyro.clear_param_store()

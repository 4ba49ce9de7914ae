"""Tests of goalbayes.dimension.distribution: the Weibull-gamma law and its numpy twin.

Every statistical test states its seed and tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy import integrate, stats

from goalbayes.dimension import (
    WeibullGamma,
    fit_weibull_gamma_mixture,
    local_dimension,
    weibull_gamma_log_prob,
)

F64 = torch.float64


def _wg(d, a, b, k):
    return WeibullGamma(
        torch.tensor(d, dtype=F64), torch.tensor(a, dtype=F64), torch.tensor(b, dtype=F64), k
    )


def test_log_prob_matches_numpy_twin():
    torch.manual_seed(0)  # seed 0; exact agreement up to 1e-10
    r = _wg(1.7, 2.5, 0.8, 6).sample((50,))
    d = torch.tensor([0.5, 1.7, 3.0], dtype=F64)
    a = torch.tensor([1.0, 2.5, 9.0], dtype=F64)
    b = torch.tensor([0.1, 0.8, 4.0], dtype=F64)
    lp_torch = WeibullGamma(d, a, b, 6).log_prob(r[:, None, :])  # (50, 3)
    lp_np = weibull_gamma_log_prob(r.numpy(), d.numpy(), a.numpy(), b.numpy())
    np.testing.assert_allclose(lp_torch.numpy(), lp_np, rtol=1e-10, atol=1e-10)


def test_k1_is_burr_xii():
    # K = 1: Weibull-gamma is Burr XII with c = d, shape a, scale b^(1/d). Tolerance 1e-10.
    r = np.linspace(0.01, 5.0, 40)
    for d, a, b in [(0.7, 1.3, 0.5), (2.0, 4.0, 3.0)]:
        lp = _wg(d, a, b, 1).log_prob(torch.tensor(r[:, None], dtype=F64)).numpy()
        ref = stats.burr12(c=d, d=a, scale=b ** (1 / d)).logpdf(r)
        np.testing.assert_allclose(lp, ref, rtol=1e-10, atol=1e-10)


def test_density_integrates_to_one_k2():
    # Numerical integral over 0 < r1 <= r2 (scipy dblquad); tolerance 1e-6.
    for d, a, b in [(2.5, 5.0, 0.3)]:
        dist = _wg(d, a, b, 2)

        def pdf(r1, r2, dist=dist):
            v = torch.tensor([[r1, r2]], dtype=F64)
            return float(dist.log_prob(v).exp())

        total, _ = integrate.dblquad(pdf, 0.0, np.inf, lambda _: 0.0, lambda r2: r2)
        assert total == pytest.approx(1.0, abs=1e-6)


def test_sample_goodness_of_fit():
    # torch seed 1, 20000 draws. KS tests (p > 0.01) of three implied laws:
    #   r_1:  P(r_1 > r) = (b / (b + r^d))^a;   r_K^d / b ~ BetaPrime(K, a);
    #   (r_1 / r_K)^d ~ Beta(1, K - 1)  (uniform order statistics of the Poisson process).
    torch.manual_seed(1)
    d, a, b, k = 1.7, 2.5, 0.8, 5
    r = _wg(d, a, b, k).sample((20000,)).numpy()
    assert r.shape == (20000, k) and (r > 0).all() and (np.diff(r, axis=1) >= 0).all()
    p1 = stats.kstest(r[:, 0], lambda x: 1.0 - (b / (b + x**d)) ** a).pvalue
    p2 = stats.kstest(r[:, -1] ** d / b, stats.betaprime(k, a).cdf).pvalue
    p3 = stats.kstest((r[:, 0] / r[:, -1]) ** d, stats.beta(1, k - 1).cdf).pvalue
    assert min(p1, p2, p3) > 0.01, (p1, p2, p3)


def test_sample_then_fit_recovers_parameters():
    # torch seed 2, 20000 draws, M = 1 EM: d within 2 %, a and b within 10 %.
    torch.manual_seed(2)
    d, a, b = 2.2, 3.0, 0.5
    r = _wg(d, a, b, 10).sample((20000,)).numpy()
    f = fit_weibull_gamma_mixture(r, 1)
    assert f.dimensions[0] == pytest.approx(d, rel=0.02)
    assert f.shapes[0] == pytest.approx(a, rel=0.10)
    assert f.rates[0] == pytest.approx(b, rel=0.10)


def test_em_recovers_a_sampled_mixture():
    # torch seed 4: 2400 + 1600 draws of two Weibull-gamma laws; EM (M = 2): d within 3 %,
    # weights within 0.03.
    torch.manual_seed(4)
    r = torch.cat([_wg(1.0, 3.0, 2.0, 10).sample((2400,)), _wg(2.5, 6.0, 0.5, 10).sample((1600,))])
    f = fit_weibull_gamma_mixture(r.numpy(), 2)
    np.testing.assert_allclose(f.dimensions, [1.0, 2.5], rtol=0.03)
    np.testing.assert_allclose(f.weights, [0.6, 0.4], atol=0.03)


def test_distribution_shapes_expand_and_rsample():
    wg = WeibullGamma(torch.tensor([1.0, 2.0, 3.0], dtype=F64), 2.0, 1.0, 4)
    assert wg.batch_shape == (3,) and wg.event_shape == (4,)
    x = wg.sample((5,))
    assert x.shape == (5, 3, 4) and wg.log_prob(x).shape == (5, 3)
    assert wg.expand((2, 3)).sample().shape == (2, 3, 4)
    assert bool(wg.support.check(x).all())
    assert not bool(wg.support.check(torch.tensor([2.0, 1.0, 3.0, 4.0], dtype=F64)))
    d = torch.tensor(1.5, dtype=F64, requires_grad=True)
    torch.manual_seed(3)
    WeibullGamma(d, 2.0, 1.0, 3).rsample((10,)).sum().backward()
    assert d.grad is not None and torch.isfinite(d.grad)
    with pytest.raises(ValueError, match="num_neighbors"):
        WeibullGamma(1.0, 1.0, 1.0, 0)


def test_local_dimension_and_log_prob_validation():
    r = np.array([[1.0, 2.0, 4.0]])
    assert local_dimension(r)[0] == pytest.approx(2 / (np.log(4) + np.log(2)))
    with pytest.raises(ValueError, match="sorted"):
        local_dimension(np.array([[2.0, 1.0]]))
    with pytest.raises(ValueError, match="> 0"):
        weibull_gamma_log_prob(np.array([[0.0, 1.0]]), 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="finite"):
        weibull_gamma_log_prob(r, -1.0, 1.0, 1.0)

"""The posterior object: statistics, grid pmf/map, validation of weights."""

from __future__ import annotations

import math

import numpy as np
import pytest

from goalbayes.inference import GoalPosterior, weighted_hdi


def test_posterior_statistics():
    post = GoalPosterior(
        values={"G": np.array([0.0, 0.1, 0.2, 0.3])},
        weights=np.array([0.1, 0.2, 0.3, 0.4]),
        log_lik=np.zeros((4, 2)),
        prior_values={"G": np.array([0.0, 0.1, 0.2, 0.3])},
        prior_weights=np.full(4, 0.25),
        engine="grid",
    )
    assert post.cdf(0.1) == pytest.approx(0.3)
    assert post.prob_below(0.1) == pytest.approx(0.1)
    assert post.mean() == pytest.approx(0.2)
    assert post.sd() == pytest.approx(math.sqrt(0.01 * (4 * 0.1 + 1 * 0.2 + 0 + 1 * 0.4)))
    assert post.hdi(0.75) == (0.1, 0.3)
    assert post.hdi(0.7) == (0.2, 0.3)
    s = post.sample(4000, seed=1)
    assert abs(np.mean(s == 0.3) - 0.4) < 0.03
    np.testing.assert_array_equal(s, post.sample(4000, seed=1))
    table = post.summary(bounds={"G": 0.25})
    assert table.loc["G", "mean"] == pytest.approx(0.2)
    assert table.loc["G", "P(<0.25)"] == pytest.approx(0.6)
    with pytest.raises(ValueError):
        post.mean("nope")


def test_weighted_hdi_continuous():
    rng = np.random.default_rng(0)
    x = rng.normal(size=20000)
    lo, hi = weighted_hdi(x, np.ones_like(x), 0.9)
    assert lo == pytest.approx(-1.645, abs=0.06) and hi == pytest.approx(1.645, abs=0.06)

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


def _grid_post():
    return GoalPosterior(
        values={"G": np.array([0.0, 0.1, 0.2, 0.3])},
        weights=np.array([1.0, 2.0, 3.0, 4.0]),  # normalised on construction
        log_lik=np.zeros((4, 2)),
        prior_values={"G": np.array([0.0, 0.1, 0.2, 0.3])},
        prior_weights=np.full(4, 0.25),
        engine="grid",
        infeasible=lambda v: v["G"] < 0.15,
    )


def test_pmf_log_prob_map_and_infeasible():
    post = _grid_post()
    assert post.pmf(0.2) == pytest.approx(0.3)
    np.testing.assert_allclose(post.pmf(np.array([0.1, 0.15])), [0.2, 0.0])
    assert post.log_prob(0.3) == pytest.approx(np.log(0.4))
    assert post.log_prob(0.15) == -np.inf
    assert post.map() == 0.3
    assert post.prob_infeasible() == pytest.approx(0.3)
    assert post.target == "G"  # the first latent when none is named
    assert post.summary().attrs["effective_grid_points"] == pytest.approx(1 / 0.3)
    draws = GoalPosterior(
        values={"G": np.random.default_rng(0).normal(0.5, 0.1, 4000)},
        weights=np.ones(4000),
        log_lik=np.zeros((4000, 1)),
        prior_values={"G": np.zeros(4)},
        prior_weights=np.ones(4),
        engine="svi",
    )
    assert draws.map() == pytest.approx(0.5, abs=0.03)
    with pytest.raises(ValueError, match="grid"):
        draws.pmf(0.5)
    with pytest.raises(ValueError, match="infeasible region"):
        draws.prob_infeasible()


@pytest.mark.parametrize(
    "weights, match",
    [
        (np.array([np.nan, 1.0, 1.0, 1.0]), "NaN"),
        (np.zeros(4), "all zero"),
        (np.array([1.0, -1.0, 1.0, 1.0]), "non-negative"),
        (np.ones(3), "3 weights"),
    ],
)
def test_refuses_bad_weights(weights, match):
    with pytest.raises(ValueError, match=match):
        GoalPosterior(
            values={"G": np.arange(4.0)},
            weights=weights,
            log_lik=np.zeros((len(weights), 2)),
            prior_values={"G": np.arange(4.0)},
            prior_weights=np.ones(4),
            engine="grid",
        )

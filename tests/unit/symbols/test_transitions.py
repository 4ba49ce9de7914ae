"""Transition counts, smoothed probabilities and the multinomial / Markov likelihoods."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from goalbayes.symbols.transitions import (
    conditional_probabilities,
    joint_probabilities,
    markov_log_likelihood,
    multinomial_log_likelihood,
    transition_counts,
)


def test_counts_of_a_known_sequence():
    h = transition_counts([0, 1, 1, 2, 0, 1], 3)
    expected = np.zeros((3, 3), int)
    for i, j in [(0, 1), (1, 1), (1, 2), (2, 0), (0, 1)]:
        expected[i, j] += 1
    np.testing.assert_array_equal(h, expected)
    assert h.sum() == 5


def test_counts_batched_and_ragged():
    rng = np.random.default_rng(0)
    s = rng.integers(0, 4, size=(2, 3, 50))
    h = transition_counts(s, 4)
    assert h.shape == (2, 3, 4, 4)
    np.testing.assert_array_equal(h[1, 2], transition_counts(s[1, 2], 4))
    ragged = transition_counts([s[0, 0], s[0, 1, :10]], 4)
    assert ragged.shape == (2, 4, 4) and ragged[1].sum() == 9
    assert transition_counts(np.array([3]), 4).sum() == 0


@pytest.mark.parametrize(
    ("symbols", "k", "msg"),
    [
        ([0, 4], 4, "lie in"),
        ([0, -1], 4, "lie in"),
        ([0.5, 1], 4, "integers"),
        ([0, 1], 0, "n_states"),
    ],
)
def test_counts_bad_input(symbols, k, msg):
    with pytest.raises(ValueError, match=msg):
        transition_counts(symbols, k)


def test_probabilities_are_normalised_and_positive():
    h = np.array([[5, 0], [1, 0]])
    q = joint_probabilities(h, 0.5)
    assert np.isclose(q.sum(), 1) and (q > 0).all()
    np.testing.assert_allclose(q, (h + 0.5) / (6 + 2.0))
    p = conditional_probabilities(h, 0.5)
    np.testing.assert_allclose(p.sum(-1), 1)
    np.testing.assert_allclose(p[1], [1.5 / 2, 0.5 / 2])
    np.testing.assert_allclose(conditional_probabilities(np.zeros((2, 2)), 1.0), 0.5)
    with pytest.raises(ValueError, match="pseudocount"):
        joint_probabilities(h, 0.0)


def test_multinomial_matches_scipy():
    rng = np.random.default_rng(1)
    q = joint_probabilities(rng.integers(0, 20, size=(3, 3)), 0.5)
    h = rng.integers(0, 7, size=(3, 3))
    want = stats.multinomial(n=h.sum(), p=q.ravel()).logpmf(h.ravel())
    assert np.isclose(multinomial_log_likelihood(h, q), want, rtol=1e-12)
    assert np.isclose(multinomial_log_likelihood(h, q, normalized=True), want / h.sum())
    no_coef = multinomial_log_likelihood(h, q, coefficient=False)
    assert np.isclose(no_coef, (h * np.log(q)).sum())
    assert multinomial_log_likelihood(np.zeros((3, 3)), q, normalized=True) == 0.0
    with pytest.raises(ValueError, match="> 0"):
        multinomial_log_likelihood(h, np.zeros((3, 3)))


def test_markov_likelihood_equals_the_sequence_probability():
    rng = np.random.default_rng(2)
    p = conditional_probabilities(rng.integers(0, 9, size=(3, 3)), 0.5)
    s = rng.integers(0, 3, size=200)
    direct = np.log(p[s[:-1], s[1:]]).sum()
    h = transition_counts(s, 3)
    assert np.isclose(markov_log_likelihood(h, p), direct)
    assert np.isclose(markov_log_likelihood(h, p, normalized=True), direct / 199)
    batched = markov_log_likelihood(h[None], np.stack([p, p])[:, None])
    assert batched.shape == (2, 1)

"""goalbayes.symbols.completion: cells, shared symbolisation, the t-test."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from goalbayes.symbols.completion import (
    CompletionConfig,
    candidate_cells,
    candidate_seed,
    completion_cells,
    counts_cell,
    demo_likelihood,
    shared_counts_cell,
    split_test,
)
from goalbayes.workflow import Timer

SMALL = CompletionConfig(seed=3).smoke().replace(duration=8.0, transient=2.0, goal_step=0.45)


@pytest.fixture(scope="module")
def likelihoods():
    timer = Timer()
    return {
        f"G={g:g}": demo_likelihood(SMALL, timer, None, goal=g)["likelihood"] for g in (0.0, 0.2)
    }


def test_shared_counts_equal_separate_counts(likelihoods):
    (key, cell), *_ = candidate_cells(SMALL, None, "same", candidate_seed(SMALL, "same", 0.3))
    shared = shared_counts_cell(likelihoods, cell)
    for name, lik in likelihoods.items():
        alone = counts_cell(lik, cell)["counts"]
        np.testing.assert_array_equal(shared[f"counts_{name}"], alone)
        assert alone.shape == (SMALL.num_actions, lik.n_symbols, lik.n_symbols)


def test_cells_are_reproducible_alone(likelihoods):
    lik = likelihoods["G=0"]
    cells = completion_cells(SMALL, None)
    assert [k for k, _ in cells][:2] == ["same-b000", "same-b001"]
    assert len(cells) == len(SMALL.goals) * len(SMALL.conditions)
    _, cell = cells[1]
    again = dataclasses.replace(cell)
    np.testing.assert_array_equal(
        counts_cell(lik, cell)["counts"], counts_cell(lik, again)["counts"]
    )


def test_split_test_by_hand():
    goals = np.array([0.0, 0.2, 0.4, 0.6])
    values = np.array([[3.0, 5.0], [4.0, 4.0], [1.0, 2.0], [0.0, 1.0]])
    rec = split_test(values, goals, 0.3)
    assert rec["n_below"] == rec["n_above"] == 4 and rec["df"] == 6
    assert rec["mean_below"] == 4.0 and rec["mean_above"] == 1.0
    assert rec["t"] == pytest.approx(5.1962, abs=1e-4) and rec["correct_sign"]
    assert rec["best_goal"] == 0.0
    one_side = split_test(values, goals, 0.0)
    assert one_side["t"] is None and not one_side["correct_sign"]

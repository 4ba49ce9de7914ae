"""goalbayes.studies.completion: cells, shared symbolisation, the t-test."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from goalbayes.studies.completion import (
    CompletionConfig,
    CompletionStudyConfig,
    candidate_cells,
    candidate_seed,
    completion_cells,
    completion_study,
    counts_cell,
    demo_likelihood,
    shared_counts_cell,
    split_test,
)
from goalbayes.workflow import ConfigError, RunDir, Timer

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


# ---------------------------------------------------------------- body invariance
TINY = CompletionStudyConfig(
    **{f.name: getattr(SMALL, f.name) for f in dataclasses.fields(CompletionConfig)},
    body_invariance="none",
).replace(conditions=("same", "length2"), max_components=2)


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    root = tmp_path_factory.mktemp("studies")
    return {
        mode: completion_study(TINY.replace(body_invariance=mode), RunDir(root / mode), Timer())
        for mode in ("none", "different")
    }


def test_body_invariance_none_is_todays_study(studies, tmp_path):
    plain = CompletionConfig(**{f.name: getattr(TINY, f.name) for f in dataclasses.fields(SMALL)})
    base = completion_study(plain, RunDir(tmp_path), Timer())
    for cond in TINY.conditions:
        np.testing.assert_array_equal(studies["none"]["mimic"][cond], base["mimic"][cond])
    assert studies["none"]["invariance"] == {"same": None, "length2": None}


def test_body_invariance_different_keeps_the_same_body(studies):
    none, diff = studies["none"], studies["different"]
    np.testing.assert_array_equal(diff["mimic"]["same"], none["mimic"]["same"])
    assert diff["invariance"]["same"] is None and diff["likelihoods"]["same"] is diff["likelihood"]
    plan = diff["invariance"]["length2"]
    assert plan["measures"] == ["alphabet", "noise", "time"]
    assert plan["sample_step"] == pytest.approx(TINY.dt * 2**0.5)
    assert plan["num_samples"] == TINY.demo_actions().num_steps
    assert plan["body"]["noise_std"] == plan["noise_factor"] > 1.0
    pooled = diff["likelihoods"]["length2"]
    assert pooled.info["alphabet"] == "pooled"
    assert pooled.info["candidate_rows"] == pooled.info["demonstration_rows"]
    assert diff["mimic"]["length2"].shape == (len(TINY.goals), TINY.num_actions)
    assert not np.array_equal(diff["mimic"]["length2"], none["mimic"]["length2"])


def test_body_invariance_settings_are_checked():
    default = CompletionStudyConfig()  # issue 14's decision: the measures for other bodies
    assert default.body_invariance == "different"
    assert default.invariance_measures_of("same") == frozenset()
    assert default.invariance_measures_of("length2") == {"alphabet", "noise", "time"}
    assert TINY.invariance_measures_of("mass4") == frozenset()
    some = TINY.replace(body_invariance="different", invariance_measures=("noise",))
    assert some.invariance_measures_of("mass4") == {"noise"}
    assert some.invariance_measures_of("same") == frozenset()
    assert TINY.replace(body_invariance="all").invariance_measures_of("same") == {
        "alphabet",
        "noise",
        "time",
    }
    with pytest.raises(ConfigError, match="body_invariance"):
        TINY.replace(body_invariance="yes")
    with pytest.raises(ConfigError, match="invariance_measures"):
        TINY.replace(invariance_measures=("colour",))
    with pytest.raises(ConfigError, match="invariance_measures"):
        TINY.replace(invariance_measures=())

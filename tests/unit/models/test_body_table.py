"""The DoF goal model of any Body (models/body_table.py, infer_goal(demo, body=...)).

Small runs: an arm demonstration of 7 s (seed 3, 1 s dropped: three reach cycles, two
complete), 4 goals x 2 candidate actions of 6 s (seed 5); a pendulum demonstration of 20 s
(seed 5, 12 s) against 3 goals x 2 candidates of 8 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from goalbayes.inference import GoalPosterior
from goalbayes.models.body_table import (
    build_body_table,
    cycle_observations,
    cycle_starts,
    feasibility_boundary,
    one_movement,
)
from goalbayes.models.goal import infer_goal
from goalbayes.models.goal_table import build_likelihood_table
from goalbayes.sim import (
    EnergyController,
    PendulumBody,
    ReachController,
    TwoLinkArm,
    simulate,
)
from goalbayes.symbols.method import DEFAULT

ARM = TwoLinkArm(goal_grid=(0.34, 0.46, 4))
SMALL = {"num_trials": 2, "transient": 1.0, "seed": 5}  # matched: 7-s candidates


@pytest.fixture(scope="module")
def arm_demo():
    return simulate(ARM, ReachController(goal=0.5), duration=7.0, seed=3, drop=1.0)


@pytest.fixture(scope="module")
def arm_table(arm_demo):
    return build_body_table(arm_demo, ARM, **SMALL)


@pytest.fixture(scope="module")
def arm_post(arm_demo, arm_table):
    return infer_goal(arm_demo, body=ARM, table=arm_table)


def test_importance_engine_on_the_arm_table(arm_demo, arm_table, arm_post):
    """The continuous model (concentrations interpolated between the 4 goals) agrees with
    the grid on P(beyond the wall): 400 importance samples, seed 0, tolerance 0.05."""
    post = infer_goal(arm_demo, body=ARM, table=arm_table, engine="importance", num_samples=400)
    goals = post.values["G"]
    assert goals.min() >= 0.34 - 1e-12 and goals.max() <= 0.46 + 1e-12
    assert abs(post.prob_infeasible() - arm_post.prob_infeasible()) < 0.05


def test_arm_posterior_has_the_goal_posterior_api(arm_post):
    post = arm_post
    assert isinstance(post, GoalPosterior)
    goals, probs = post.marginal()
    np.testing.assert_allclose(goals, ARM.default_goals().numpy())
    assert math.isclose(probs.sum(), 1.0, rel_tol=1e-12)
    # P(beyond the wall) is the mass of the goals the arm flags infeasible (> 0.4 m)
    assert math.isclose(post.prob_infeasible(), probs[goals > ARM.wall_x].sum(), rel_tol=1e-12)
    assert post.map() in goals
    assert post.log_lik.shape == (4, 2)  # (goals, complete reach cycles)
    assert post.settings["model"] == "dof" and post.settings["goal_name"] == "goal"
    assert post.settings["method"]["n_neighbors"] == DEFAULT.n_neighbors
    lo, hi = post.hdi(0.9)
    assert goals[0] <= lo <= hi <= goals[-1]


def test_arm_goal_failed_demo_points_beyond_the_wall(arm_post):
    # seed 3, goal 0.5: measured P(beyond the wall) = 1 - 6e-9 with these small settings
    assert arm_post.prob_infeasible() >= 0.95


def test_arm_predictive_draws_transitions(arm_post):
    draws = {"G": np.array([0.34, 0.46])}
    out = arm_post.predictive(draws, 0)
    m = arm_post.observed["transitions"].shape[-1]
    assert out["transitions"].shape == (2, 2, m, m)
    rows = arm_post.observed["transitions"].sum(-1)  # the row totals are conditioned on
    np.testing.assert_array_equal(out["transitions"].sum(-1)[0], rows)


def test_arm_cycle_starts_are_the_reach_cycles(arm_demo):
    starts = cycle_starts(ARM, arm_demo)
    period = arm_demo.controller.period / ARM.dt
    assert len(starts) == 3 and np.all(np.diff(starts) == int(period))


def test_pendulum_body_table_equals_the_pendulum_builder():
    """The body-generic builder on PendulumBody reproduces build_likelihood_table exactly."""
    body = PendulumBody()
    demo = simulate(body.pendulum, EnergyController(0.0), duration=12.0, num_trials=1, seed=5).drop(
        2.0
    )
    goals = np.array([0.0, 0.3, 0.6])
    kw = {"num_trials": 2, "transient": 2.0, "seed": 1}
    ref = build_likelihood_table(demo, axes={"G": goals}, **kw)
    got = build_body_table(demo, body, goals=goals, **kw)  # one default bandwidth for both
    np.testing.assert_array_equal(got.concentration, ref.concentration)
    np.testing.assert_array_equal(got.log_lik, ref.log_lik)
    np.testing.assert_array_equal(got.observation_counts, ref.observation_counts)
    assert got.info["implied_tempering"] == ref.info["implied_tempering"]
    # the sensor model records how a pendulum angle is recorded: the pendulum table only
    shared = set(ref.info) - {"body", "demo_body", "goal_name", "method", "sensor"}
    arrays = {"variance_inflation", "kappa", "surrogate_bandwidth"}
    assert {k: got.info[k] for k in shared - arrays} == {k: ref.info[k] for k in shared - arrays}
    assert set(arrays) & set(got.info) == set(arrays) & set(ref.info)
    for k in set(arrays) & set(ref.info):
        np.testing.assert_array_equal(got.info[k], ref.info[k])


def test_precomputed_candidates_give_the_same_posterior(arm_demo, arm_post):
    goals = ARM.default_goals()
    cand = simulate(ARM, ReachController(goal=goals), duration=7.0, num_trials=2, seed=5, drop=1.0)
    post = infer_goal(arm_demo, body=ARM, candidates=ARM.positions(cand), **SMALL)
    # the same posterior as the table that simulated its candidates itself (arm_table)
    np.testing.assert_array_equal(post.marginal()[1], arm_post.marginal()[1])
    with pytest.raises(ValueError, match="candidates must be"):
        build_body_table(arm_demo, ARM, candidates=ARM.positions(cand)[:2], **SMALL)


def test_feasibility_boundary():
    g = np.array([0.3, 0.4, 0.5])
    assert feasibility_boundary(g, np.array([False, False, True])) == pytest.approx(0.45)
    assert feasibility_boundary(g, np.zeros(3, bool)) == math.inf
    with pytest.raises(ValueError, match="one feasibility boundary"):
        feasibility_boundary(g, np.array([True, False, True]))


def test_refusals(arm_demo):
    with pytest.raises(ValueError, match="model='dof'"):
        infer_goal(arm_demo, body=ARM, model="kinematic")
    with pytest.raises(ValueError, match="only the latent axis G"):
        infer_goal(arm_demo, body=ARM, grid={"G": [0.3, 0.5], "theta_min": [0.1]})
    with pytest.raises(ValueError, match="Pendulum or follow"):
        infer_goal(arm_demo, body=object())
    two = simulate(ARM, ReachController(goal=0.5), duration=2.0, num_trials=2, seed=3)
    with pytest.raises(ValueError, match="pass trial=N"):
        one_movement(two)
    assert torch.equal(one_movement(two, 1).q[0], two.q[1])


def test_cycle_observations_need_two_cycles(arm_demo):
    from goalbayes.symbols.likelihood import DoFLikelihood

    lik = DoFLikelihood.fit(ARM.positions(arm_demo), method=DEFAULT, random_state=0)
    assert cycle_observations(lik, np.zeros(0, np.int64)).shape[0] == 1  # no cycles: one
    with pytest.raises(ValueError, match="complete cycle"):
        cycle_observations(lik, np.array([300]))


def test_arm_candidates_match_the_demonstration(arm_demo, arm_table):
    assert arm_table.info["matched_length"]
    assert arm_table.info["candidate_steps"] == ARM.positions(arm_demo).shape[-2]
    assert arm_table.info["goal_bandwidth"] == 0.0  # no value chosen in metres
    with pytest.warns(UserWarning, match="omit duration to match"):
        build_body_table(arm_demo, ARM, goals=[0.34, 0.46], duration=6.0, **SMALL)

"""Tests of the Bayesian-IRL goal model (goalbayes.models.irl)."""

from __future__ import annotations

import math

import numpy as np
import pyro
import pytest
import torch
from pyro import poutine

import goalbayes.irl as irl
from goalbayes.models import irl as birl
from goalbayes.sim import EnergyController, Pendulum, simulate

PI8 = math.pi / 8
# irl_goal_posterior and enumerated_goal_posterior are deprecated (test_registry.py checks
# their warnings); here they are independent routes to the numbers infer_goal's must equal
pytestmark = pytest.mark.filterwarnings("ignore:.*is deprecated:FutureWarning")


@pytest.fixture(scope="module")
def small_mdp():
    """A 16 x 16 tile pendulum MDP with 5 torque levels (seed 0)."""
    body = Pendulum(theta_min=PI8)
    tc = irl.TileCoding((16, 16))
    return irl.build_pendulum_mdp(
        body, np.linspace(-2.0, 2.0, 5), tiling=tc, samples_per_tile=16, seed=0
    )


@pytest.fixture(scope="module")
def demo_states(small_mdp):
    """Tiles of a 25-s goal-failed demonstration (seed 1), sampled every 3 steps."""
    tr = simulate(Pendulum(theta_min=PI8), EnergyController(0.0), duration=30.0, seed=1)
    tr = tr.drop(5.0)
    return small_mdp.tiling.index(tr.theta.numpy()[0, ::3], tr.omega.numpy()[0, ::3])


def test_goal_reward_shape_peak_and_symmetry():
    tc = irl.TileCoding((64, 64))
    r = birl.goal_reward(tc, [0.0, PI8, 0.9], theta_min=PI8)
    assert r.shape == (4096, 3)
    grid = r.reshape(64, 64, 3)
    feasible = np.abs(tc.angle_centers) > PI8
    assert (r >= 0).all() and (grid[feasible] <= 1 + 1e-12).all()
    np.testing.assert_allclose(grid[feasible].max(axis=(0, 1)), 1.0)
    assert grid[~feasible][:, :, 0].max() > 1.0  # G = 0 peaks inside the barrier
    # the peak of the G = 0.9 reward: |angle| nearest 0.9, the velocity tiles next to 0
    i, j = np.unravel_index(np.argmax(grid[:, :, 2]), (64, 64))
    assert abs(abs(tc.angle_centers[i]) - 0.9) <= math.pi / 64 + 1e-12
    assert abs(tc.velocity_centers[j]) < 0.2
    # mirror symmetry theta -> -theta
    np.testing.assert_allclose(grid[::-1, :, :], grid, atol=1e-12)
    with pytest.raises(ValueError, match="concentration"):
        birl.goal_reward(tc, [0.1], concentration=0.0)
    with pytest.raises(ValueError, match="goals"):
        birl.goal_reward(tc, [-0.1])


def test_policy_log_probs_normalised():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(7, 5))
    lp = birl.policy_log_probs(q, np.linspace(-1, 1, 5), 3.0, 2.0)
    np.testing.assert_allclose(np.exp(lp).sum(axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("true_goal", [0.0, 0.6])
def test_posterior_recovers_the_goal_of_a_boltzmann_demonstrator(small_mdp, demo_states, true_goal):
    # Well-specified check: actions at the demonstration's 834 states are drawn (seed 0)
    # from the model's own policy with G in the grid, beta = 30, lambda = 1. Measured
    # posteriors: G = 0 -> 0.84 on 0 (0.16 on 0.2); G = 0.6 -> 1.0 on 0.6. Asserted:
    # the MAP is the true goal with probability > 0.7, and Pyro's enumeration of the
    # model gives the exact-sum posterior (atol 1e-10).
    grid = [0.0, 0.2, 0.4, 0.6, 0.8]
    acts = small_mdp.action_values
    reward = birl.goal_reward(small_mdp.tiling, [true_goal], theta_min=PI8)
    _, q, _ = irl.boltzmann_log_policy(small_mdp, reward)
    p = np.exp(birl.policy_log_probs(q[0], acts, 30.0, 1.0))[demo_states]
    rng = np.random.default_rng(0)
    a = (p.cumsum(axis=1) < rng.random(len(demo_states))[:, None]).sum(axis=1)
    ev = birl.pairs_log_likelihood(small_mdp, demo_states, a, grid, theta_min=PI8)
    post = birl.irl_goal_posterior(None, evidence=ev)
    assert post.probs.sum() == pytest.approx(1.0)
    assert post.map == true_goal
    assert post.probs[grid.index(true_goal)] > 0.7
    np.testing.assert_allclose(birl.enumerated_goal_posterior(ev), post.probs, atol=1e-10)


def test_pyro_model_sites_and_enumeration_match_exact_sum(small_mdp):
    # A synthetic table (seed 3): the Pyro program has the named sites and its enumerated
    # posterior (with a non-uniform prior) equals the exact summation (atol 1e-12).
    rng = np.random.default_rng(3)
    table = rng.normal(scale=5.0, size=(4, 3, 2))
    ev = birl.IRLEvidence(
        grid=np.array([0.0, 0.1, 0.5, 0.8]),
        rationality=np.array([0.5, 1.0, 2.0]),
        action_prior=np.array([0.0, 1.0]),
        log_likelihood=table,
        num_pairs=10,
        theta_min=PI8,
        mdp=small_mdp,
        sweeps=0,
    )
    prior = np.array([0.4, 0.3, 0.2, 0.1])
    tr = poutine.trace(birl.bayesian_irl_model).get_trace(ev, prior)
    assert {"G", "rationality", "action_prior", "policy_likelihood"} <= set(tr.nodes)
    assert isinstance(tr.nodes["G"]["fn"], pyro.distributions.Categorical)
    want = np.exp(
        np.log(prior) + np.log(np.exp(table - table.max()).mean(axis=(1, 2))) + table.max()
    )
    want /= want.sum()
    post = birl.irl_goal_posterior(None, evidence=ev, prior=prior)
    np.testing.assert_allclose(post.probs, want, atol=1e-12)
    np.testing.assert_allclose(birl.enumerated_goal_posterior(ev, prior), want, atol=1e-12)
    assert post.prob_below(0.5) == pytest.approx(want[:2].sum())
    assert post.prob_below_theta_min == pytest.approx(want[:2].sum())  # 0.0, 0.1 < pi/8
    assert post.mean == pytest.approx(float(want @ ev.grid))
    assert post.rationality_posterior().sum() == pytest.approx(1.0)
    assert post.action_prior_posterior().shape == (2,)
    torch.testing.assert_close(
        torch.as_tensor(birl.enumerated_goal_posterior(ev, prior)), torch.as_tensor(want)
    )


def test_goal_posterior_on_a_demonstration_is_a_distribution():
    # Smoke run of the full path on a pendulum demonstration (16 x 16 tiles, 3 goals):
    # finite, normalised, and enumeration agrees (atol 1e-10).
    tr = simulate(Pendulum(theta_min=PI8), EnergyController(0.0), duration=20.0, seed=2)
    post = birl.irl_goal_posterior(
        tr.drop(5.0),
        [0.0, PI8, 0.8],
        tiles=(16, 16),
        samples_per_tile=8,
        rationality=[1.0, 10.0],
        action_prior=[0.0, 1.0],
    )
    assert np.isfinite(post.log_marginal).all()
    assert post.probs.sum() == pytest.approx(1.0)
    assert post.evidence.log_likelihood.shape == (3, 2, 2)
    assert 0.0 <= post.mean <= 0.8
    np.testing.assert_allclose(
        birl.enumerated_goal_posterior(post.evidence), post.probs, atol=1e-10
    )


def test_bad_input_raises(small_mdp, demo_states):
    acts = np.zeros(len(demo_states), dtype=np.int64)
    with pytest.raises(ValueError, match="rationality"):
        birl.pairs_log_likelihood(
            small_mdp, demo_states, acts, [0.0], theta_min=PI8, rationality=[0.0]
        )
    with pytest.raises(ValueError, match="action_prior"):
        birl.pairs_log_likelihood(
            small_mdp, demo_states, acts, [0.0], theta_min=PI8, action_prior=[-1.0]
        )
    with pytest.raises(ValueError, match="same length"):
        birl.pairs_log_likelihood(small_mdp, demo_states, acts[:-1], [0.0], theta_min=PI8)
    with pytest.raises(ValueError, match="actions must lie"):
        birl.pairs_log_likelihood(small_mdp, demo_states, acts + 7, [0.0], theta_min=PI8)
    with pytest.raises(ValueError, match="grid"):
        birl.pairs_log_likelihood(small_mdp, demo_states, acts, [float("nan")], theta_min=PI8)
    with pytest.raises(ValueError, match="trajectory or an evidence"):
        birl.irl_goal_posterior(None)
    ev = birl.pairs_log_likelihood(
        small_mdp,
        demo_states,
        acts,
        [0.0, 0.5],
        theta_min=PI8,
        rationality=1.0,
        action_prior=0.0,
    )
    with pytest.raises(ValueError, match="prior"):
        birl.irl_goal_posterior(None, evidence=ev, prior=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="cannot be used"):
        birl.irl_goal_posterior(None, evidence=ev, discount=0.5)

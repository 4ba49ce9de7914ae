"""Tests of the tile coding, the tabular MDPs and MaxEnt IRL (goalbayes.irl)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.sparse as sp
import torch
from scipy.special import logsumexp

import goalbayes.irl as irl
from goalbayes.sim import EnergyController, Pendulum, ZeroController, simulate
from goalbayes.sim.dynamics import step, step_constants

PI8 = math.pi / 8


# ----------------------------------------------------------------------------- helpers
def gridworld(n: int = 5, slip: float = 0.2) -> irl.TabularMDP:
    """An n x n gridworld; actions stay/N/S/E/W; with prob ``slip`` a uniformly random
    action is taken instead; moves off the grid stay put."""
    moves = [(0, 0), (-1, 0), (1, 0), (0, 1), (0, -1)]
    a = len(moves)
    s = n * n
    rows, cols, vals = [], [], []
    for i in range(n):
        for j in range(n):
            for k in range(a):
                for m, (di, dj) in enumerate(moves):
                    p = (1.0 - slip) * (m == k) + slip / a
                    ii = min(max(i + di, 0), n - 1)
                    jj = min(max(j + dj, 0), n - 1)
                    rows.append((i * n + j) * a + k)
                    cols.append(ii * n + jj)
                    vals.append(p)
    mat = sp.coo_matrix((vals, (rows, cols)), shape=(s * a, s)).tocsr()
    mat.sum_duplicates()
    return irl.TabularMDP(mat, a)


def true_reward(n: int = 5) -> np.ndarray:
    r = np.zeros(n * n)
    r[n * n - 1] = 1.0  # goal in the far corner
    r[n * (n // 2) + n // 2] = -1.0  # a pit in the middle
    return r - r.mean()


def sample_paths(mdp, reward, initial, horizon, num, seed):
    """Sample state paths from the MaxEnt (soft-optimal) policy of ``reward``."""
    rng = np.random.default_rng(seed)
    policy, _ = irl.soft_backward_pass(mdp, reward, horizon)
    p = mdp.transitions.toarray().reshape(mdp.num_states, mdp.num_actions, mdp.num_states)
    states = np.empty((num, horizon), dtype=np.int64)
    states[:, 0] = rng.choice(mdp.num_states, size=num, p=initial)
    for t in range(horizon - 1):
        cur = states[:, t]
        u = rng.random(num)[:, None]
        act = (np.cumsum(policy[t][cur], axis=1) < u).sum(axis=1)
        act = np.minimum(act, mdp.num_actions - 1)
        u2 = rng.random(num)[:, None]
        nxt = (np.cumsum(p[cur, act], axis=1) < u2).sum(axis=1)
        states[:, t + 1] = np.minimum(nxt, mdp.num_states - 1)
    return states


# ----------------------------------------------------------------------------- tiles
def test_tile_edges_and_indices():
    tc = irl.TileCoding()
    assert tc.num_tiles == 4096
    np.testing.assert_allclose(tc.angle_edges[[0, 32, 64]], [-math.pi, 0.0, math.pi])
    np.testing.assert_allclose(tc.velocity_edges[[0, 32, 64]], [-2 * math.pi, 0.0, 2 * math.pi])
    # right-closed at theta = 0 and omega = 0: the tile (-w, 0]
    assert tc.tile_of(0.0, 0.0) == (31, 31)
    assert tc.tile_of(1e-6, 1e-6) == (32, 32)
    # the bound pi/8 is an edge (4 tiles of pi/32): clamped states go toward the top
    assert tc.tile_of(PI8, 0.0) == (35, 31)
    assert tc.tile_of(-PI8, 0.0) == (28, 31)
    # ... also when the clamp is off by rounding
    assert tc.tile_of(PI8 * (1 + 1e-15), 0.0) == (35, 31)
    assert tc.tile_of(-PI8 * (1 - 1e-15), 0.0) == (28, 31)
    right = irl.TileCoding(angle_edge_rule="right")
    assert right.tile_of(-PI8, 0.0) == (27, 31)
    assert right.tile_of(PI8, 0.0) == (35, 31)
    # wrapping: pi is in the last tile, -pi wraps onto it, angles are unwrapped mod 2 pi
    assert tc.tile_of(math.pi, 0.0)[0] == 63
    assert tc.tile_of(-math.pi, 0.0)[0] == 63
    assert tc.tile_of(0.3 + 4 * math.pi, 0.0) == tc.tile_of(0.3, 0.0)
    # velocities beyond +-2 pi go to the edge tiles
    assert tc.tile_of(0.3, 100.0)[1] == 63 and tc.tile_of(0.3, -100.0)[1] == 0


def test_tile_index_is_mirror_symmetric_off_edges():
    # (theta, omega) -> (-theta, -omega) maps tile (i, j) to (63 - i, 63 - j) except on
    # velocity edges; seed 0, 10 000 random states.
    rng = np.random.default_rng(0)
    th = rng.uniform(-3.1, 3.1, 10_000)
    om = rng.uniform(-6.2, 6.2, 10_000)
    tc = irl.TileCoding()
    i, j = np.divmod(tc.index(th, om), 64)
    mi, mj = np.divmod(tc.index(-th, -om), 64)
    assert (mi == 63 - i).all() and (mj == 63 - j).all()


def test_sample_uniform_stays_in_tile():
    tc = irl.TileCoding((8, 6))
    th, om = tc.sample_uniform(5, torch.Generator().manual_seed(0))
    assert th.shape == (48, 5)
    idx = tc.index(th.numpy(), om.numpy())
    assert (idx == np.arange(48)[:, None]).all()


def test_interpolation_weights_sum_to_one_and_hit_centres():
    tc = irl.TileCoding((16, 8))
    rng = np.random.default_rng(1)
    th, om = rng.uniform(-4, 4, 500), rng.uniform(-8, 8, 500)
    tiles, w = tc.interpolation_weights(th, om)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-12)
    assert (w >= -1e-15).all() and tiles.min() >= 0 and tiles.max() < tc.num_tiles
    # a tile centre puts all its weight on its own tile
    ta, tv = tc.angle_centers[5], tc.velocity_centers[3]
    tiles, w = tc.interpolation_weights([ta], [tv])
    assert tiles[0, np.argmax(w[0])] == 5 * 8 + 3 and w[0].max() == pytest.approx(1.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"tiles": (0, 64)},
        {"tiles": (64,)},
        {"tiles": (64.5, 64)},
        {"tiles": (True, 64)},
        {"tiles": "64"},
        {"angle_range": (1.0, -1.0)},
        {"velocity_range": (0.0, float("nan"))},
        {"angle_edge_rule": "left"},
    ],
)
def test_tile_coding_rejects_bad_input(kwargs):
    with pytest.raises(ValueError):
        irl.TileCoding(**kwargs)


def test_tile_index_rejects_nan_and_shape_mismatch():
    tc = irl.TileCoding()
    with pytest.raises(ValueError, match="finite"):
        tc.index([0.1, float("nan")], [0.0, 0.0])
    with pytest.raises(ValueError, match="shape"):
        tc.index([0.1, 0.2], [0.0])


# ----------------------------------------------------------------------------- MDP
def test_tabular_mdp_validation():
    good = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0], [0.0, 1.0]])  # 2 states, 2 actions
    mdp = irl.TabularMDP(good, 2)
    assert mdp.num_states == 2 and mdp.transposed.shape == (2, 4)
    with pytest.raises(ValueError, match="shape"):
        irl.TabularMDP(good[:3], 2)
    with pytest.raises(ValueError, match="sum to 1"):
        irl.TabularMDP(good * 0.9, 2)
    with pytest.raises(ValueError, match="finite"):
        irl.TabularMDP(np.where(good == 0.5, np.nan, good), 2)
    with pytest.raises(ValueError, match="num_actions"):
        irl.TabularMDP(good, 0)


def test_log_expect_exp_is_stable_and_exact():
    # Values spread over 3000 nats: the fast global shift underflows for some rows and the
    # row-wise fallback must give scipy's logsumexp (rtol 1e-12). Seed 0.
    mdp = gridworld(4)
    rng = np.random.default_rng(0)
    v = rng.uniform(-3000.0, 0.0, mdp.num_states)
    v[0] = 0.0
    got = mdp.log_expect_exp(v)
    dense = mdp.transitions.toarray()
    want = np.array([logsumexp(v, b=row) for row in dense])
    assert np.isfinite(got).all()
    np.testing.assert_allclose(got, want, rtol=1e-12)
    got2 = mdp.log_expect_exp(np.stack([v, v - 5.0], axis=1))
    np.testing.assert_allclose(got2[:, 1], want - 5.0, rtol=1e-12)


def test_constant_torque_step_is_the_simulators_step():
    # The MDP steps with goalbayes.sim.dynamics.step, the function the eager simulator runs:
    # zero torque and zero noise reproduce simulate() bit for bit, barrier clamp included,
    # for states near and far from the bound.
    body = Pendulum(theta_min=PI8, noise_std=0.0)
    theta0 = torch.tensor([0.45, -0.45, 2.0, -3.0, 0.40, -0.41], dtype=torch.float64)
    omega0 = torch.tensor([-3.0, 3.0, 1.0, -6.0, -0.5, 0.2], dtype=torch.float64)
    steps = 40
    tr = simulate(
        body,
        ZeroController(),
        duration=steps * 0.01,
        num_trials=6,
        initial_state=(theta0, omega0),
        backend="eager",
    )
    assert tr.clamped.any()  # the test does exercise the barrier
    args = step_constants(body, ZeroController()).step_args()
    th, om = theta0.clone(), omega0.clone()
    zero = torch.zeros(6, dtype=torch.float64)
    for t in range(1, steps):
        th, om, _, _ = step(th, om, torch.cos(th), zero, *args, 0.01)
        assert torch.equal(th[0], tr.theta[:, t]) and torch.equal(om[0], tr.omega[:, t])
    # a torque tau adds dt * tau / (m l^2) to omega (away from the bound)
    one = torch.ones(1, dtype=torch.float64)
    _, om1, _, _ = step(2.0 * one, one, torch.cos(2.0 * one), 1.5 * one, *args, 0.01)
    _, om0, _, _ = step(2.0 * one, one, torch.cos(2.0 * one), 0.0 * one, *args, 0.01)
    assert float(om1 - om0) == pytest.approx(0.015, abs=1e-12)


def test_pendulum_mdp_is_stochastic_and_respects_the_barrier():
    body = Pendulum(theta_min=PI8)
    tc = irl.TileCoding((32, 32))
    mdp = irl.build_pendulum_mdp(body, [-1.0, 0.0, 1.0], tiling=tc, samples_per_tile=8, seed=3)
    assert mdp.transitions.shape == (32 * 32 * 3, 32 * 32)
    sums = np.asarray(mdp.transitions.sum(axis=1)).ravel()
    np.testing.assert_allclose(sums, 1.0, atol=1e-12)
    # no transition ends strictly inside the infeasible region: only the two bound tiles
    # (whose closed edge is the bound) among the tiles within [-theta_min, theta_min]
    reached = np.asarray(mdp.transitions.sum(axis=0)).ravel().reshape(32, 32).sum(axis=1) > 0
    centres = tc.angle_centers
    inside = np.flatnonzero(np.abs(centres) < PI8)
    bound_tiles = {tc.tile_of(PI8, 0.0)[0], tc.tile_of(-PI8, 0.0)[0]}
    assert {int(i) for i in inside if reached[i]} <= bound_tiles
    # the same seed gives the same MDP
    again = irl.build_pendulum_mdp(body, [-1.0, 0.0, 1.0], tiling=tc, samples_per_tile=8, seed=3)
    assert (mdp.transitions != again.transitions).nnz == 0


def test_build_pendulum_mdp_rejects_bad_input():
    body = Pendulum(theta_min=PI8)
    with pytest.raises(ValueError, match="every"):
        irl.build_pendulum_mdp(body, [0.0], every=0)
    with pytest.raises(ValueError, match="actions"):
        irl.build_pendulum_mdp(body, [0.0, float("nan")])
    with pytest.raises(ValueError, match="distinct"):
        irl.build_pendulum_mdp(body, [0.0, 0.0])
    with pytest.raises(ValueError, match="scalar"):
        irl.build_pendulum_mdp(Pendulum(theta_min=torch.tensor([0.1, 0.2])), [0.0])
    with pytest.raises(ValueError, match="successors"):
        irl.build_pendulum_mdp(body, [0.0], successors="nearest")


def test_discretise_actions_nearest_level():
    acts = np.array([-1.0, 0.0, 1.0])
    got = irl.discretise_actions([-5.0, -0.6, -0.4, 0.4, 0.6, 7.0], acts)
    assert got.tolist() == [0, 0, 1, 1, 2, 2]


def test_empirical_visitation_windows():
    states = np.array([[0, 1, 2, 3, 4]])
    f, d0, n = irl.empirical_visitation(states, 6, horizon=3, stride=1)
    assert n == 3
    np.testing.assert_allclose(f, [1 / 3, 2 / 3, 1, 2 / 3, 1 / 3, 0])
    np.testing.assert_allclose(d0, [1 / 3, 1 / 3, 1 / 3, 0, 0, 0])
    with pytest.raises(ValueError, match="fewer than horizon"):
        irl.empirical_visitation(states, 6, horizon=6)
    with pytest.raises(ValueError, match="horizon"):
        irl.empirical_visitation(states, 6, horizon=1)


# ----------------------------------------------------------------------------- MaxEnt
def test_backward_pass_no_nan_for_absorbing_and_unreachable_states():
    # State 0 absorbing, state 2 unreachable, extreme rewards: finite values, stochastic
    # policies, conserved visitation.
    p = np.zeros((3 * 2, 3))
    p[0, 0] = p[1, 0] = 1.0  # state 0: both actions stay
    p[2, 0] = 1.0  # state 1, action 0 -> 0
    p[3, 1] = 1.0  # state 1, action 1 -> 1
    p[4, 1] = p[5, 0] = 1.0  # state 2 -> 1 or 0
    mdp = irl.TabularMDP(p, 2)
    for backup in irl.BACKUPS:
        policy, v0 = irl.soft_backward_pass(mdp, [-1e4, 1e4, 0.0], 50, backup=backup)
        assert np.isfinite(policy).all() and np.isfinite(v0).all()
        np.testing.assert_allclose(policy.sum(axis=2), 1.0, atol=1e-12)
        d = irl.forward_visitation(mdp, policy, [0.5, 0.5, 0.0])
        assert np.isfinite(d).all() and d.sum() == pytest.approx(50.0)
        assert d[2] == 0.0


def test_objective_gradient_matches_finite_differences():
    # The causal objective's analytic gradient vs central differences (seed 2, h = 1e-5,
    # relative tolerance 1e-6) on a 4 x 4 slippery gridworld with l2 = 0.01.
    mdp = gridworld(4, slip=0.3)
    rng = np.random.default_rng(2)
    h = 8
    d0 = rng.dirichlet(np.ones(16))
    f = rng.dirichlet(np.ones(16)) * h
    l2 = 0.01

    def objective(r):
        _, v0 = irl.soft_backward_pass(mdp, r, h)
        return (r @ f - d0 @ v0) / h - 0.5 * l2 * r @ r

    r = rng.normal(size=16)
    res = irl.maxent_irl(mdp, d0, f, horizon=h, l2=l2, max_iter=1, reward0=r, method="gradient")
    grad = (
        np.asarray(
            res.empirical_visitation
            - irl.forward_visitation(mdp, irl.soft_backward_pass(mdp, r, h)[0], d0)
        )
        / h
        - l2 * r
    )
    for _ in range(3):
        d = rng.normal(size=16)
        fd = (objective(r + 1e-5 * d) - objective(r - 1e-5 * d)) / 2e-5
        assert fd == pytest.approx(grad @ d, rel=1e-6)


def test_maxent_recovers_known_reward_from_exact_expectations():
    # Feature expectations generated by the true reward itself (infinite data): MaxEnt
    # IRL with l2 = 0 matches them within tol = 1e-7 and recovers the reward up to its
    # additive constant (max abs error 1e-4 after centring).
    mdp = gridworld(5)
    r_true = true_reward(5)
    h = 12
    d0 = np.full(25, 1 / 25)
    policy, _ = irl.soft_backward_pass(mdp, r_true, h)
    f = irl.forward_visitation(mdp, policy, d0)
    res = irl.maxent_irl(mdp, d0, f, horizon=h, tol=1e-7, max_iter=500)
    assert res.converged and res.residual <= 1e-7
    assert res.feature_mismatch <= 1e-7
    np.testing.assert_allclose(res.reward - res.reward.mean(), r_true, atol=1e-4)
    assert res.reward.mean() == pytest.approx(0.0, abs=1e-9)  # zero-sum updates from 0


def test_maxent_recovers_goal_from_sampled_demonstrations():
    # 3000 demonstrations of 12 states sampled (seed 4) from the soft-optimal policy of
    # the true reward: the empirical feature expectations are matched within tol = 1e-4,
    # the goal gets the highest reward, the pit the lowest, and the fitted reward
    # correlates with the truth (r > 0.9).
    mdp = gridworld(5)
    r_true = true_reward(5)
    h = 12
    d0 = np.full(25, 1 / 25)
    paths = sample_paths(mdp, r_true, d0, h, 3000, seed=4)
    f, d0_emp, _ = irl.empirical_visitation(paths, 25, h, stride=h)
    res = irl.maxent_irl(mdp, d0_emp, f, horizon=h, tol=1e-4)
    assert res.converged and res.feature_mismatch <= 1e-4
    np.testing.assert_allclose(res.expected_visitation / h, f / h, atol=1e-4)
    assert int(np.argmax(res.reward)) == 24
    assert int(np.argmin(res.reward)) == 12
    assert np.corrcoef(res.reward, r_true)[0, 1] > 0.9


def test_gradient_ascent_agrees_with_lbfgs():
    # Ziebart's fixed-step ascent (step 5; measured: converges in ~190 steps, steps of 10
    # or more oscillate) reaches the same reward as L-BFGS (atol 1e-4; measured 3e-5) on
    # exact expectations with l2 = 1e-3 (a strictly concave objective).
    mdp = gridworld(4)
    r_true = true_reward(4)
    h = 10
    d0 = np.full(16, 1 / 16)
    f = irl.forward_visitation(mdp, irl.soft_backward_pass(mdp, r_true, h)[0], d0)
    a = irl.maxent_irl(mdp, d0, f, horizon=h, l2=1e-3, tol=1e-8)
    b = irl.maxent_irl(
        mdp,
        d0,
        f,
        horizon=h,
        l2=1e-3,
        tol=1e-6,
        method="gradient",
        learning_rate=5.0,
        max_iter=2000,
    )
    assert a.converged and b.converged
    np.testing.assert_allclose(a.reward, b.reward, atol=1e-4)


def test_ziebart2008_backup_equals_causal_when_deterministic():
    mdp = gridworld(4, slip=0.0)
    r = true_reward(4)
    pc, vc = irl.soft_backward_pass(mdp, r, 9, backup="causal")
    pz, vz = irl.soft_backward_pass(mdp, r, 9, backup="ziebart2008")
    np.testing.assert_allclose(pc, pz, atol=1e-12)
    np.testing.assert_allclose(vc, vz, atol=1e-12)
    with pytest.raises(ValueError, match="gradient"):
        irl.maxent_irl(
            mdp, np.full(16, 1 / 16), np.full(16, 9 / 16), horizon=9, backup="ziebart2008"
        )


def test_maxent_irl_rejects_bad_input():
    mdp = gridworld(3)
    d0 = np.full(9, 1 / 9)
    f = np.full(9, 5 / 9)
    with pytest.raises(ValueError, match="initial"):
        irl.maxent_irl(mdp, d0 * 2, f, horizon=5)
    with pytest.raises(ValueError, match="visitation"):
        irl.maxent_irl(mdp, d0, f * 2, horizon=5)
    with pytest.raises(ValueError, match="shape"):
        irl.maxent_irl(mdp, d0[:4], f, horizon=5)
    with pytest.raises(ValueError, match="finite"):
        irl.maxent_irl(mdp, d0, np.where(f > 0, np.nan, f), horizon=5)
    with pytest.raises(ValueError, match="method"):
        irl.maxent_irl(mdp, d0, f, horizon=5, method="newton")
    with pytest.raises(ValueError, match="tol"):
        irl.maxent_irl(mdp, d0, f, horizon=5, tol=0.0)


# ----------------------------------------------------------------------------- pendulum
@pytest.fixture(scope="module")
def goal_failed_demo():
    """The goal-failed demonstrator (G = 0, theta_min = pi/8), 60 s, first 10 s dropped."""
    body = Pendulum(theta_min=PI8)
    return simulate(body, EnergyController(0.0), duration=60.0, seed=1, backend="eager").drop(10.0)


def test_fit_maxent_irl_rejects_bad_input(goal_failed_demo):
    tr = goal_failed_demo
    with pytest.raises(ValueError, match="tiles"):
        irl.fit_maxent_irl(tr, tiles=(64, 0))
    with pytest.raises(ValueError, match="tiles"):
        irl.fit_maxent_irl(tr, tiles=(64.0, 64))
    with pytest.raises(ValueError, match="every"):
        irl.fit_maxent_irl(tr, every=0)
    with pytest.raises(ValueError, match="horizon"):
        irl.fit_maxent_irl(tr.select(slice(0, 30)), horizon=60, tiles=(8, 8))
    with pytest.raises(ValueError, match="start_states"):
        irl.fit_maxent_irl(tr, start_states="random")
    theta = tr.theta.clone()
    theta[0, 5] = float("nan")
    bad = dataclasses.replace(tr, theta=theta)
    with pytest.raises(ValueError, match="NaN"):
        irl.fit_maxent_irl(bad, tiles=(8, 8))
    batched = simulate(
        Pendulum(theta_min=torch.tensor([0.1, 0.2])), EnergyController(0.0), duration=2.0
    )
    with pytest.raises(ValueError, match="unbatched"):
        irl.fit_maxent_irl(batched)


def test_unregularised_fit_of_a_pendulum_stays_finite(goal_failed_demo):
    # l2 = 0 on a demonstration the tile MDP cannot reproduce exactly: the objective is
    # unbounded and the reward grows, but nothing becomes NaN or inf (16 x 16 tiles,
    # 40 iterations).
    res = irl.fit_maxent_irl(
        goal_failed_demo, tiles=(16, 16), horizon=20, l2=0.0, max_iter=40, samples_per_tile=8
    )
    assert np.isfinite(res.reward).all() and np.isfinite(res.expected_frequency).all()
    assert res.empirical_frequency.sum() == pytest.approx(1.0)
    assert res.expected_frequency.sum() == pytest.approx(1.0)


def test_fig13_on_32_tiles_highest_reward_at_the_bounds(goal_failed_demo):
    # The Fig. 13 claim on a 32 x 32 grid (16 start states per tile), the default-suite
    # version of the full-size test below. Measured over demonstration seeds 0-3: the
    # argmax is always the tile (pi/8, 3 pi/16] x (-1.57, -1.18], just outside the bound and
    # heading for it; Spearman rho 0.81-0.85; the goal tile keeps 0, ranked 88-94 of 1024.
    from scipy.stats import spearmanr

    res = irl.fit_maxent_irl(goal_failed_demo, tiles=(32, 32), samples_per_tile=16)
    assert res.reward.shape == (32, 32) and res.converged
    best = res.argmax()
    wa = 2 * math.pi / 32
    assert PI8 < abs(best["angle"]) < PI8 + wa
    assert abs(best["velocity"]) <= 2.0 and best["angle"] * best["velocity"] < 0
    visited = res.empirical_frequency > 0
    assert spearmanr(res.empirical_frequency[visited], res.reward[visited]).correlation > 0.75
    goal = res.rank_of(0.0, 0.0)
    assert goal["reward"] == 0.0 and goal["rank"] > 50


@pytest.mark.slow
def test_fig13_highest_reward_at_the_bounds(goal_failed_demo):
    # Paper Fig. 13 on one 50-s goal-failed demonstration (seed 1), default settings.
    # Measured over demonstration seeds 0-7: the argmax is always a tile touching the
    # bound from outside, |angle| in (pi/8, 3 pi/16], entered toward the barrier at about
    # the impact speed sqrt(2 g (1 - cos theta_min)) = 1.22 rad/s, i.e. (0.44, -1.28),
    # (0.54, -1.67) or their mirror images; the Spearman correlation of reward and visit
    # frequency over visited tiles is 0.86-0.93 (frequency matching). Asserted: the
    # argmax is one of the two angle tiles just outside +-theta_min, |omega| <= 2 rad/s and
    # moving toward the barrier; correlation > 0.8; the true goal's tile (0, 0) is never
    # reached and keeps the prior reward 0, ranked below the top 100 tiles.
    from scipy.stats import spearmanr

    res = irl.fit_maxent_irl(goal_failed_demo)
    assert res.reward.shape == (64, 64)
    assert res.angle_edges.shape == (65,) and res.velocity_edges.shape == (65,)
    assert res.converged and res.n_iter >= 1
    assert np.isfinite(res.reward).all()
    best = res.argmax()
    wa = 2 * math.pi / 64
    assert PI8 < abs(best["angle"]) < PI8 + 2 * wa  # one of the two tiles outside
    assert abs(best["velocity"]) <= 2.0
    assert best["angle"] * best["velocity"] < 0  # heading for the barrier
    visited = res.empirical_frequency > 0
    rho = spearmanr(res.empirical_frequency[visited], res.reward[visited]).correlation
    assert rho > 0.8
    goal = res.rank_of(0.0, 0.0)
    assert goal["reward"] == 0.0 and res.reward_at(0.0, 0.0) == 0.0
    assert res.expected_frequency[goal["tile"]] == 0.0
    assert goal["rank"] > 100

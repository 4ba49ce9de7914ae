"""goalbayes.symbols.invariance: the observed noise, natural time, the pooled alphabet."""

from __future__ import annotations

import math

import numpy as np
import pytest

from goalbayes.dimension import WeibullGammaMixture
from goalbayes.features import delay_embed
from goalbayes.sim import EnergyController, Pendulum, ZeroController, simulate
from goalbayes.symbols import DoFLikelihood
from goalbayes.symbols.invariance import (
    angles_from_positions,
    angular_noise,
    calibration_trajectory,
    draw_rows,
    natural_step,
    natural_time,
    noise_factor,
    pooled_likelihood,
    row_distances,
)

THETA_MIN = math.pi / 8


def test_angular_noise_of_a_double_random_walk():
    # theta = sigma * (doubly summed white noise): its 4th difference is the 2nd difference
    # of sigma * white noise, sd sigma * sqrt(6). Seed 0, 40 000 samples: within 2 %.
    sigma = 0.003
    eps = np.random.default_rng(0).standard_normal(40_000)
    theta = np.cumsum(np.cumsum(sigma * eps))
    assert angular_noise(theta) == pytest.approx(sigma * math.sqrt(6), rel=0.02)
    with pytest.raises(ValueError, match="at least 5"):
        angular_noise(np.zeros(4))
    with pytest.raises(ValueError, match="noiseless"):
        angular_noise(np.arange(10.0))


def test_angles_from_positions_unwraps():
    theta = np.linspace(-7.0, 7.0, 500)
    pos = 2.0 * np.stack([np.sin(theta), np.cos(theta)], axis=-1)
    got = angles_from_positions(pos)
    np.testing.assert_allclose(got - got[0], theta - theta[0], atol=1e-12)
    assert got[0] == pytest.approx(theta[0] + 2 * math.pi)


def test_mass4_at_noise4_is_the_demonstrators_pendulum():
    # The premise of the noise match: torque / (m l^2) does not depend on m, so at the same
    # seed a mass-4 body with torque noise 4 has the demonstrator's angles (to rounding).
    kw = dict(duration=6.0, dt=0.01, seed=11, num_trials=2)
    light = simulate(Pendulum(theta_min=THETA_MIN), EnergyController(0.3), **kw)
    heavy = simulate(
        Pendulum(mass=4.0, theta_min=THETA_MIN, noise_std=4.0), EnergyController(0.3), **kw
    )
    np.testing.assert_allclose(heavy.theta.numpy(), light.theta.numpy(), atol=1e-9)


def test_noise_factor_recovers_the_mass():
    # Demonstrator (1, 1) at noise 1, seed 5; imitator mass 4 at noise 1, one action per
    # goal 0..0.9 (step 0.15), seed 7: the exact match is 4; estimate within 8 %.
    demo = simulate(
        Pendulum(theta_min=THETA_MIN), EnergyController(0.0), duration=30.0, seed=5
    ).drop(5.0)
    cal = calibration_trajectory(
        Pendulum(mass=4.0, theta_min=THETA_MIN, noise_std=2.5),  # noise_std is replaced by 1
        np.arange(0.0, 0.91, 0.15),
        seed=7,
        duration=30.0,
        transient=5.0,
        dt=0.01,
    )
    assert cal.body.noise_std == 1.0 and cal.batch_shape == (7, 1)
    factor = noise_factor(
        angles_from_positions(demo.positions()), angles_from_positions(cal.positions())
    )
    assert factor == pytest.approx(4.0, rel=0.08)


def test_natural_time_matches_the_length1_period():
    # A free, noiseless length-2 pendulum sampled every dt sqrt(2) swings with the same
    # period in samples as the length-1 one sampled every dt (within 1 %).
    start = (math.pi - 0.5, 0.0)
    kw = dict(dt=0.01, initial_state=start)
    short = simulate(Pendulum(theta_min=0.0, noise_std=0.0), ZeroController(), duration=20.0, **kw)
    long_ = simulate(
        Pendulum(length=2.0, theta_min=0.0, noise_std=0.0),
        ZeroController(),
        duration=20.0 * math.sqrt(2) + 0.05,
        **kw,
    )
    step = natural_step(0.01, 2.0, 1.0)
    assert step == pytest.approx(0.01 * math.sqrt(2))
    resampled = natural_time(long_, step, short.num_steps)
    assert resampled.num_steps == short.num_steps and resampled.dt == step

    def period(theta):
        x = theta - math.pi
        up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
        return np.diff(up).mean()

    assert period(resampled.theta.numpy()[0]) == pytest.approx(
        period(short.theta.numpy()[0]), rel=0.01
    )
    with pytest.raises(ValueError, match="need"):
        natural_time(long_, step, 3 * long_.num_steps)


def test_natural_time_interpolates_a_smooth_curve():
    traj = simulate(
        Pendulum(theta_min=0.0, noise_std=0.0),
        ZeroController(),
        duration=4.0,
        dt=0.01,
        initial_state=(math.pi - 0.2, 0.0),
    )
    half = natural_time(traj, 0.02, 150)  # every second sample: exact at the knots
    np.testing.assert_allclose(half.theta.numpy(), traj.theta.numpy()[:, :299:2], atol=1e-12)


def test_draw_rows_is_seeded_and_uniform():
    a = draw_rows(np.random.default_rng(3), [5, 0, 7], 12)
    b = draw_rows(np.random.default_rng(3), [5, 0, 7], 12)
    np.testing.assert_array_equal(a, b)
    assert sorted(map(tuple, a)) == [(0, i) for i in range(5)] + [(2, i) for i in range(7)]
    c = draw_rows(np.random.default_rng(4), [100, 100], 50)
    assert (c[:, 1] < 100).all() and len(set(map(tuple, c))) == 50
    with pytest.raises(ValueError):
        draw_rows(np.random.default_rng(0), [3], 4)


def _movement(seed, goal, noise=1.0, duration=12.0):
    body = Pendulum(theta_min=THETA_MIN, noise_std=noise)
    traj = simulate(body, EnergyController(goal), duration=duration, seed=seed).drop(2.0)
    return traj.positions().numpy()[0]


def test_row_distances_equal_the_self_reference_rows():
    mix = WeibullGammaMixture(n_neighbors=8)
    x = delay_embed(_movement(1, 0.2), 5)
    full, n_ref = mix.neighbor_distances(x)
    rows = np.array([0, 17, 400, len(x) - 1])
    part, n_part = row_distances(mix, x, rows)
    np.testing.assert_array_equal(part, full[rows])
    assert n_part == n_ref == len(x) - 1
    one, _ = row_distances(mix, x, np.array([17]))  # a single row (pooled draws hit this)
    np.testing.assert_array_equal(one, full[[17]])


def test_fit_distances_equals_fit_on_a_movement():
    x = delay_embed(_movement(2, 0.0), 5)
    fitted = WeibullGammaMixture(n_neighbors=8, max_components=3, random_state=0).fit(x)
    dist, n_ref = fitted.neighbor_distances(x)
    again = WeibullGammaMixture(n_neighbors=8, max_components=3, random_state=0).fit_distances(
        dist,
        n_ref,
        n_features=x.shape[1],
        scale=fitted.scale_,
    )
    for name in ("dimensions_", "weights_", "shapes_", "rates_", "aic_", "bic_"):
        np.testing.assert_array_equal(getattr(again, name), getattr(fitted, name))
    assert again.n_components_ == fitted.n_components_
    np.testing.assert_array_equal(again.predict(x), fitted.predict(x))


def test_pooled_alphabet_uses_both_sources():
    demo = _movement(3, 0.0)
    lik = DoFLikelihood.fit(demo, embedding_lags=5, n_neighbors=8, max_components=3)
    cand = [delay_embed(_movement(s, 0.6, noise=3.0), 5) for s in (4, 5)]
    n_rows = len(demo) - 5 + 1
    picks = draw_rows(np.random.default_rng(0), [len(c) for c in cand], n_rows)
    rows = [row_distances(lik.mixture, cand[m], picks[picks[:, 0] == m, 1]) for m in (0, 1)]
    dist = np.concatenate([r[0] for r in rows])
    pooled = pooled_likelihood(lik, demo, dist, rows[0][1])
    assert pooled.info["demonstration_rows"] == pooled.info["candidate_rows"] == n_rows
    assert pooled.info["alphabet"] == "pooled" and lik.info.get("alphabet") is None
    assert pooled.demo_counts.sum() == n_rows - 1
    # The pooled mixture saw the noisier candidates: its dimensions differ from the demo's.
    assert not np.allclose(pooled.mixture.dimensions_[:1], lik.mixture.dimensions_[:1])
    # Demonstration-only rows give back the demonstration's own fit.
    own, n_own = lik.mixture.neighbor_distances(delay_embed(demo, 5))
    alone = WeibullGammaMixture(n_neighbors=8, max_components=3, random_state=0).fit_distances(
        own,
        n_own,
        n_features=10,
        scale=1.0,
    )
    np.testing.assert_array_equal(alone.dimensions_, lik.mixture.dimensions_)
    # Same inputs, same numbers.
    twice = pooled_likelihood(lik, demo, dist, rows[0][1])
    np.testing.assert_array_equal(twice.joint, pooled.joint)
    with pytest.raises(ValueError, match="reference size"):
        pooled_likelihood(lik, demo, dist, rows[0][1] + 1)

"""Tests of the batched pendulum simulator against physics and its own contracts."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from goalbayes.sim import (
    EnergyController,
    Pendulum,
    Trajectory,
    ZeroController,
    degree_of_optimality,
    reward_swing_up,
    reward_swing_up_no_hit,
    simulate,
)

PI8 = math.pi / 8


def bottom_crossings(traj: Trajectory) -> torch.Tensor:
    """Passages through the bottom (the wrapped angle jumps across +-pi)."""
    w = traj.wrapped_theta
    return ((w[..., 1:] * w[..., :-1] < 0) & (w[..., 1:].abs() > 2.0)).sum(-1)


# ----------------------------------------------------------------------------- physics
def test_free_pendulum_conserves_energy():
    # Noise-free, uncontrolled, 60 s from theta = 2 rad at rest. Semi-implicit Euler is
    # symplectic: the energy error oscillates with amplitude O(dt) but does not drift.
    # Measured: max |E - E0| = 0.084 (E0 = -13.88, 0.4% of the 19.6 energy range 2mgl)
    # and a drift of 0.0015 between the first and last 10 s. Tolerances: 0.15 and 0.01.
    tr = simulate(Pendulum(noise_std=0.0), ZeroController(), initial_state=(2.0, 0.0))
    energy = tr.energy()[0]
    assert (energy - energy[0]).abs().max() < 0.15
    assert abs(energy[-1000:].mean() - energy[:1000].mean()) < 0.01


@pytest.mark.parametrize("goal", [0.0, 0.3, 0.6])
def test_energy_controller_reaches_target_energy(goal):
    # No barrier, no noise, start at 2.5 rad at rest: the controller drives E to
    # E(G, 0) = mgl (cos G - 1). What it settles to is the integrator's discrete energy,
    # off by O(dt): measured mean offsets over the last 10 s are -0.052..-0.054 at
    # dt = 0.01 and -0.005..-0.006 at dt = 0.001 (first order in dt). Tolerances: 0.08 at
    # dt = 0.01, 0.01 at dt = 0.001, and the error must shrink at least 5x.
    target = 9.8 * (math.cos(goal) - 1.0)
    errors = {}
    for dt, tol in ((0.01, 0.08), (0.001, 0.01)):
        tr = simulate(
            Pendulum(noise_std=0.0),
            EnergyController(goal),
            initial_state=(2.5, 0.0),
            duration=30.0,
            dt=dt,
        )
        tail = tr.energy()[0, -int(round(10.0 / dt)) :]
        errors[dt] = abs(float(tail.mean()) - target)
        assert errors[dt] < tol, (dt, errors[dt])
        assert float((tail - target).abs().max()) < 20 * tol
    assert errors[0.001] < errors[0.01] / 5


def test_noisy_controller_tracks_target_on_average():
    # sigma = 1, 10 trials of 50 s after the transient (seed 3): mean energy within 0.1
    # of the target (measured bias -0.05: noise pumps the energy around the target).
    tr = simulate(Pendulum(noise_std=1.0), EnergyController(0.3), num_trials=10, seed=3)
    target = 9.8 * (math.cos(0.3) - 1.0)
    assert abs(float(tr.drop(10).energy().mean()) - target) < 0.1


def test_goal_failed_hits_barrier_once_per_swing():
    # G = 0 with theta_min = pi/8, sigma = 1, 10 trials (seed 5). Measured: 29-30 hits
    # against 30 bottom passages per trial (ratio 0.99). The wrapped angle never enters
    # the open region.
    tr = simulate(Pendulum(theta_min=PI8), EnergyController(0.0), num_trials=10, seed=5).drop(10)
    assert float(tr.wrapped_theta.abs().min()) >= PI8 - 1e-12
    ratio = tr.hits.double() / bottom_crossings(tr).double()
    assert ratio.min() >= 0.8 and ratio.max() <= 1.2


def test_goal_achieved_rarely_hits_barrier():
    # G = theta_min: measured 0-4 hits in 26 swings per trial (mean ratio 0.07).
    tr = simulate(Pendulum(theta_min=PI8), EnergyController(PI8), num_trials=10, seed=5).drop(10)
    assert float(tr.wrapped_theta.abs().min()) >= PI8 - 1e-12
    ratio = tr.hits.double().sum() / bottom_crossings(tr).double().sum()
    assert ratio < 0.2


def test_clamp_sets_velocity_to_zero_at_the_bound():
    tr = simulate(Pendulum(theta_min=PI8), EnergyController(0.0), num_trials=2, seed=0)
    assert tr.clamped.any()
    assert torch.all(tr.omega[tr.clamped] == 0)
    assert torch.allclose(
        tr.wrapped_theta[tr.clamped].abs(), torch.tensor(PI8, dtype=torch.float64)
    )


def test_initial_state_is_the_papers_random_start():
    tr = simulate(Pendulum(theta_min=PI8), EnergyController(0.0), duration=0.05, num_trials=500)
    th0 = tr.theta[:, 0]
    assert torch.all(tr.omega[:, 0] == 0)
    assert th0.abs().min() >= PI8 and th0.abs().max() < math.pi
    assert 0.4 < float((th0 > 0).double().mean()) < 0.6  # both signs (binomial, 500 draws)


# ----------------------------------------------------------------------------- batching
def test_batch_equals_loop():
    goals = torch.tensor([0.0, 0.2, 0.5])
    masses = torch.tensor([1.0, 4.0, 1.0])
    body = Pendulum(mass=masses, theta_min=PI8)
    batch = simulate(body, EnergyController(goals), duration=5.0, num_trials=4, seed=7)
    assert batch.theta.shape == (3, 4, 500)
    for b in range(3):
        single = simulate(
            Pendulum(mass=float(masses[b]), theta_min=PI8),
            EnergyController(float(goals[b])),
            duration=5.0,
            num_trials=4,
            seed=7,
        )
        assert torch.equal(batch.theta[b], single.theta)
        assert torch.equal(batch.omega[b], single.omega)
        assert torch.equal(batch.clamped[b], single.clamped)


def test_trial_is_the_same_whatever_the_batch():
    body = Pendulum(theta_min=PI8)
    full = simulate(body, EnergyController(0.1), duration=3.0, num_trials=10, seed=11)
    part = simulate(body, EnergyController(0.1), duration=3.0, num_trials=4, seed=11, first_trial=6)
    assert torch.equal(full.theta[6:], part.theta)


def test_shorter_run_is_a_prefix_of_a_longer_one():
    body = Pendulum(theta_min=PI8)
    short = simulate(body, EnergyController(0.0), duration=2.0, num_trials=3, seed=4)
    long = simulate(body, EnergyController(0.0), duration=30.0, num_trials=3, seed=4)
    assert torch.equal(short.theta, long.theta[:, :200])


def test_seeded_determinism():
    body = Pendulum(theta_min=PI8)
    a = simulate(body, EnergyController(0.0), duration=3.0, num_trials=3, seed=42)
    b = simulate(body, EnergyController(0.0), duration=3.0, num_trials=3, seed=42)
    c = simulate(body, EnergyController(0.0), duration=3.0, num_trials=3, seed=43)
    assert torch.equal(a.theta, b.theta)
    assert not torch.equal(a.theta, c.theta)


def test_shapes_and_broadcasting():
    tr = simulate(Pendulum(), EnergyController(0.0), duration=1.0, num_trials=3)
    assert tr.theta.shape == (3, 100) and tr.time.shape == (100,)
    assert tr.positions().shape == (3, 100, 2) and tr.hits.shape == (3,)
    body = Pendulum(length=torch.tensor([1.0, 2.0]))
    tr = simulate(
        body,
        ZeroController(),
        duration=1.0,
        num_trials=3,
        initial_state=(torch.tensor([[1.0], [2.0]]), 0.0),
    )
    assert tr.theta.shape == (2, 3, 100)
    assert torch.all(tr.theta[0, :, 0] == 1.0) and torch.all(tr.theta[1, :, 0] == 2.0)
    pos = tr.positions()
    assert pos.shape == (2, 3, 100, 2)
    radius = pos.norm(dim=-1)
    assert torch.allclose(radius[1], torch.full_like(radius[1], 2.0))
    assert tr.energy().shape == (2, 3, 100)
    one = tr.trial(1, 2)
    assert one.theta.shape == (1, 100) and one.body.length == 2.0


def test_paper_default_lengths():
    # 60 s at dt = 0.01 with the first 10 s dropped keeps 5000 samples (paper 3.2).
    tr = simulate(Pendulum(), EnergyController(0.0), duration=60.0, num_trials=1).drop(10.0)
    assert tr.num_steps == 5000 and math.isclose(float(tr.time[0]), 10.0)


def test_save_load_round_trip(tmp_path):
    body = Pendulum(mass=torch.tensor([1.0, 4.0]), theta_min=PI8)
    tr = simulate(body, EnergyController(torch.tensor([0.0, 0.3])), duration=1.0, num_trials=2)
    path = tr.save(tmp_path / "traj.npz")
    back = Trajectory.load(path)
    assert torch.equal(back.theta, tr.theta) and torch.equal(back.clamped, tr.clamped)
    assert back.body == tr.body and back.controller == tr.controller and back.dt == tr.dt
    assert not list(tmp_path.glob(".tmp-*"))


# ----------------------------------------------------------------------------- rewards
def test_rewards():
    theta = torch.tensor(
        [0.0, 0.2, PI8, 1.0, math.pi, -0.1, 2 * math.pi + 0.1], dtype=torch.float64
    )
    assert torch.allclose(reward_swing_up(theta), torch.cos(theta))
    r = reward_swing_up_no_hit(theta, PI8)
    expected = torch.where(torch.tensor([1, 1, 1, 0, 0, 1, 1]).bool(), -1.0, torch.cos(theta))
    assert torch.allclose(r, expected)


def test_degree_of_optimality_prefers_the_matching_controller():
    # Swing-up-no-hit task: G = theta_min is its optimal energy controller, G = 0 is not.
    body = Pendulum(theta_min=PI8)
    goals = torch.tensor([0.0, PI8])
    tr = simulate(body, EnergyController(goals), num_trials=5, seed=2).drop(10)
    opt = degree_of_optimality(tr)
    assert opt.shape == (2, 5)
    assert torch.all((opt >= 0) & (opt <= 1))
    assert opt[1].mean() > opt[0].mean()


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: Pendulum(mass=-1.0), "mass"),
        (lambda: Pendulum(mass=0.0), "mass"),
        (lambda: Pendulum(length=-2.0), "length"),
        (lambda: Pendulum(theta_min=math.pi), "theta_min"),
        (lambda: Pendulum(theta_min=-0.1), "theta_min"),
        (lambda: Pendulum(noise_std=float("nan")), "noise_std"),
        (lambda: Pendulum(gravity=float("inf")), "gravity"),
        (lambda: Pendulum(mass=torch.ones(2, 2)), "mass"),
        (lambda: Pendulum(mass=torch.ones(2), length=torch.ones(3)), "length"),
        (lambda: EnergyController(float("nan")), "goal"),
        (lambda: EnergyController(0.0, gain=-1.0), "gain"),
        (lambda: simulate(Pendulum(), ZeroController(), dt=0.0), "dt"),
        (lambda: simulate(Pendulum(), ZeroController(), dt=-0.1), "dt"),
        (lambda: simulate(Pendulum(), ZeroController(), duration=0.001), "duration"),
        (lambda: simulate(Pendulum(), ZeroController(), num_trials=0), "num_trials"),
        (lambda: simulate(Pendulum(), ZeroController(), seed=-1), "seed"),
        (
            lambda: simulate(Pendulum(mass=torch.ones(2)), EnergyController(torch.zeros(3))),
            "batch length",
        ),
        (
            lambda: simulate(
                Pendulum(), ZeroController(), num_trials=3, initial_state=(torch.zeros(4), 0.0)
            ),
            "initial_state",
        ),
        (
            lambda: simulate(Pendulum(), ZeroController(), initial_state=(float("nan"), 0.0)),
            "initial_state",
        ),
        (lambda: simulate(Pendulum(), ZeroController(), backend="gpu"), "backend"),
        (lambda: simulate("pendulum", ZeroController()), "body"),
    ],
)
def test_invalid_input_names_the_parameter(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_drop_rejects_bad_seconds():
    tr = simulate(Pendulum(), ZeroController(), duration=1.0)
    with pytest.raises(ValueError, match="seconds"):
        tr.drop(5.0)
    with pytest.raises(ValueError, match="seconds"):
        tr.drop(-1.0)


def test_params_accept_numpy_and_lists():
    body = Pendulum(mass=np.float32(2.0), length=[1.0, 2.0])
    assert body.mass == 2.0 and body.batch_size == 2


def test_numba_backend_matches_eager():
    # The numba kernel performs the same operations in the same order; libm and SLEEF
    # may differ in the last ulp of cos/sin, so agreement is to 1e-9 over 20 s (measured
    # 2e-13 over 60 s), with identical collision steps.
    body = Pendulum(theta_min=PI8, mass=torch.tensor([1.0, 4.0, 1.0, 1.0]))
    ctrl = EnergyController(torch.tensor([0.0, 0.3, 0.39, 0.9]))
    a = simulate(body, ctrl, duration=20.0, num_trials=3, seed=1, backend="eager")
    b = simulate(body, ctrl, duration=20.0, num_trials=3, seed=1, backend="numba")
    assert torch.allclose(a.theta, b.theta, atol=1e-9, rtol=0)
    assert torch.allclose(a.omega, b.omega, atol=1e-8, rtol=0)
    assert torch.equal(a.clamped, b.clamped)
    c = simulate(Pendulum(), ZeroController(), duration=2.0, num_trials=2, backend="numba")
    ref = simulate(Pendulum(), ZeroController(), duration=2.0, num_trials=2, backend="eager")
    assert torch.allclose(c.theta, ref.theta, atol=1e-9)
    # the default backend is the fast one every production caller uses
    d = simulate(Pendulum(), ZeroController(), duration=2.0, num_trials=2)
    assert torch.equal(d.theta, c.theta)


@pytest.mark.slow
def test_compiled_backend_matches_eager():
    # torch.compile'd steps (one-off compilation of tens of seconds) agree with eager to
    # rounding over a short noisy run with the barrier; longer runs may diverge at a
    # collision because of the chaotic clamping, so 2 s is compared at 1e-9.
    body = Pendulum(theta_min=PI8)
    ctrl = EnergyController(torch.linspace(0, 0.9, 4))
    a = simulate(body, ctrl, duration=2.0, num_trials=3, seed=1, backend="eager")
    b = simulate(body, ctrl, duration=2.0, num_trials=3, seed=1, backend="compiled")
    assert torch.allclose(a.theta, b.theta, atol=1e-9)


def test_torque_is_the_control_law_that_moved_the_state():
    # Noise-free: omega_{t+1} = omega_t + dt (mgl sin theta_t + f_t) / (m l^2) between
    # unclamped samples, so the derived torque must reproduce the velocity increments.
    body = Pendulum(mass=2.0, length=1.5, noise_std=0.0)
    tr = simulate(body, EnergyController(0.2), duration=3.0, initial_state=(2.0, 0.5))
    th, om, f = tr.theta[0], tr.omega[0], tr.torque[0]
    mgl, ml2 = 2.0 * 9.8 * 1.5, 2.0 * 1.5**2
    predicted = om[:-1] + 0.01 * (mgl * torch.sin(th[:-1]) + f[:-1]) / ml2
    assert torch.allclose(predicted, om[1:], atol=1e-12)
    assert torch.all(simulate(body, ZeroController(), duration=1.0).torque == 0)


def test_numba_kernel_cache_key_is_the_same_in_every_process():
    # numba keys its disk cache on the pickled closure variables of the kernel; a
    # dispatcher among them pickles differently in every process, so each process would
    # recompile (about 4 s). Only modules may be closed over.
    import types

    from goalbayes.sim import dynamics

    kernel = dynamics.numba_kernel()
    cells = [c.cell_contents for c in kernel.py_func.__closure__ or ()]
    assert all(isinstance(c, types.ModuleType) for c in cells), cells


@pytest.mark.slow
def test_numba_kernel_is_loaded_from_the_disk_cache():
    # The kernel compiles once per machine; a fresh process must load it from numba's
    # cache (a closure variable in the cache key once made every process recompile, ~4 s).
    import subprocess
    import sys

    simulate(Pendulum(), ZeroController(), duration=0.1, backend="numba")  # writes the cache
    code = (
        "from goalbayes.sim import Pendulum, ZeroController, simulate, dynamics\n"
        "simulate(Pendulum(), ZeroController(), duration=0.1, backend='numba')\n"
        "k = dynamics.numba_kernel()\n"
        "print(sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values()))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    hits, misses = (int(v) for v in out.stdout.split())
    assert hits == 1 and misses == 0

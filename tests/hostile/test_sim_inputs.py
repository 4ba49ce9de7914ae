"""Hostile inputs to the simulator: unstable steps, overflowing parameters, huge sizes.

Each case raises ValueError with a one-line message naming the problem (issue 15).
"""

from __future__ import annotations

import math

import pytest
import torch

from goalbayes.sim import EnergyController, Pendulum, ZeroController, one_trial, simulate


def _one_line_error(call, match):
    with pytest.raises(ValueError, match=match) as info:
        call()
    assert "\n" not in str(info.value)
    return str(info.value)


# ----------------------------------------------------------------------------- stability
def test_simulate_refuses_a_step_too_coarse_for_the_body():
    # dt = 0.2 s returned hundreds of NaN silently; sqrt(l/g) = 0.32 s for the paper's body.
    msg = _one_line_error(
        lambda: simulate(Pendulum(), EnergyController(0.0), dt=0.2), "too coarse for the body"
    )
    assert "dt <=" in msg


def test_simulate_refuses_a_step_too_coarse_for_a_short_pendulum():
    # dt = 0.03 s is fine for l = 1 m but not for l = 1 cm (sqrt(l/g) = 0.032 s).
    simulate(Pendulum(), EnergyController(0.0), dt=0.03, duration=1.0)
    _one_line_error(
        lambda: simulate(Pendulum(length=0.01), ZeroController(), dt=0.03), "too coarse"
    )


def test_simulate_refuses_a_step_that_makes_the_controller_diverge():
    # gain 5 at dt = 0.03 s diverged to NaN (measured); the controller's relaxation rate
    # gain * 4 g / l makes explicit Euler unstable.
    _one_line_error(
        lambda: simulate(Pendulum(), EnergyController(0.0, gain=5.0), dt=0.03),
        "energy controller diverge",
    )


@pytest.mark.parametrize(
    ("body", "controller", "match"),
    [
        (Pendulum(mass=1e308), EnergyController(0.0), "overflow"),
        (Pendulum(length=1e200), ZeroController(), "overflow"),
        (Pendulum(noise_std=1e300), EnergyController(0.0), "noise_std"),
        (Pendulum(mass=1e-300), ZeroController(), "noise_std"),
        (Pendulum(), EnergyController(0.0, gain=1e300), "gain"),
        (Pendulum(), EnergyController(torch.tensor([0.0, 0.1]), gain=1e300), "gain"),
    ],
)
def test_simulate_refuses_extreme_parameters_that_give_nan(body, controller, match):
    _one_line_error(lambda: simulate(body, controller), match)


def test_simulate_reports_a_diverged_integration():
    # No gravity means no body time scale to check against; a huge gain with a fast start
    # still overflows: the result is refused, not returned as NaN.
    _one_line_error(
        lambda: simulate(
            Pendulum(gravity=0.0),
            EnergyController(0.0, gain=1e12),
            initial_state=(2.0, 5.0),
            duration=1.0,
            backend="eager",
        ),
        "diverged",
    )


# ----------------------------------------------------------------------------- sizes
@pytest.mark.parametrize(
    "kwargs",
    [
        {"num_trials": 10**9},
        {"duration": 1e12},
        {"num_trials": 10**6, "duration": 1e6},
    ],
)
def test_simulate_refuses_impossible_sizes_before_allocating(kwargs):
    # Used to raise RuntimeError/TypeError from torch.empty (or run out of memory).
    msg = _one_line_error(lambda: simulate(Pendulum(), ZeroController(), **kwargs), "GiB")
    assert "would fit" in msg


def test_simulate_size_message_says_what_would_fit():
    msg = _one_line_error(
        lambda: simulate(Pendulum(), ZeroController(), num_trials=10**9), "num_trials <="
    )
    fit = int(msg.split("num_trials <= ")[1].split()[0])
    assert fit >= 1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_trials": 2.5}, "num_trials"),
        ({"num_trials": "3"}, "num_trials"),
        ({"num_trials": True}, "num_trials"),
        ({"duration": float("inf")}, "duration"),
        ({"dt": float("nan")}, "dt"),
        ({"seed": 1.0}, "seed"),
        ({"first_trial": -1}, "first_trial"),
    ],
)
def test_simulate_bad_types_are_value_errors(kwargs, match):
    _one_line_error(lambda: simulate(Pendulum(), ZeroController(), **kwargs), match)


# ----------------------------------------------------------------------------- demonstrations
def test_one_trial_refuses_a_multi_trial_demonstration():
    # infer_goal on three trials fitted all rows and scored row 0 (issue 15): a helper that
    # refuses unless the trial is named.
    tr = simulate(
        Pendulum(theta_min=math.pi / 8), EnergyController(0.0), duration=1.0, num_trials=3
    )
    _one_line_error(lambda: one_trial(tr, what="demonstration"), "3 trials.*trial=N")
    picked = one_trial(tr, 2)
    assert picked.theta.shape == (1, tr.num_steps)
    assert torch.equal(picked.theta[0], tr.theta[2])
    _one_line_error(lambda: one_trial(tr, 3), "trial must be in")
    _one_line_error(lambda: one_trial(tr, True), "trial must be an integer")
    assert one_trial(tr.trial(1)).theta.shape == (1, tr.num_steps)


def test_one_trial_refuses_a_batched_demonstration_and_picks_by_flat_index():
    tr = simulate(
        Pendulum(theta_min=math.pi / 8),
        EnergyController(torch.tensor([0.0, 0.3])),
        duration=1.0,
        num_trials=2,
    )
    _one_line_error(lambda: one_trial(tr), "4 trials")
    picked = one_trial(tr, 3)  # grid point 1, trial 1
    assert torch.equal(picked.theta[0], tr.theta[1, 1])
    assert picked.controller.goal == pytest.approx(0.3)
    _one_line_error(lambda: one_trial("traj"), "must be a Trajectory")

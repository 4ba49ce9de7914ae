"""Arguments of ``infer_goal`` that gave a confident wrong answer, ran past any budget or
ended in a traceback (issue 26). Every case is refused before anything is simulated, with
one line; a demonstration outside the model's reach says so."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from goalbayes.sim import Trajectory
from goalbayes.sim.io import as_demonstration, check_infer_arguments, outside_reach


def _swing(n=600, dt=0.01, amplitude=1.5):
    t = np.arange(n) * dt
    return t, np.pi + amplitude * np.sin(2 * np.pi * t / 1.8)


@pytest.fixture(scope="module")
def demo() -> Trajectory:
    return as_demonstration(*_swing())


def _refused(demo, match, **kwargs):
    from models.goal import infer_goal

    with pytest.raises(ValueError, match=match) as info:
        infer_goal(demo, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 400, msg
    return msg


@pytest.mark.parametrize("grid", [[5, 6, 7], [-3, -1], [0.1, math.pi], [0.1, float("nan")]])
def test_goals_outside_0_pi_are_refused(demo, grid):
    """`grid=[5, 6, 7]` gave P(infeasible) = 0 with MAP 6.0; `grid=[-3, -1]` gave 1."""
    _refused(demo, "grid of G", grid=grid)


def test_a_theta_min_axis_outside_0_pi_is_refused(demo):
    _refused(demo, "grid of theta_min", grid={"G": [0.1, 0.5], "theta_min": [-0.2, 0.3]})


def test_importance_beyond_the_work_budget_is_refused(demo):
    """`engine="importance", num_samples=10**9` ran past minutes."""
    _refused(demo, "work budget", engine="importance", num_samples=10**9)
    _refused(demo, "work budget", engine="svi", svi_steps=10**9)


@pytest.mark.parametrize("seed", [99999999999999999999, -1, 1.5, True])
def test_seeds_out_of_range_say_so(demo, seed):
    """seed 99999999999999999999 gave "Overflow when unpacking long long"."""
    msg = _refused(demo, "seed must be", seed=seed)
    assert "Overflow" not in msg


def test_a_huge_engine_string_is_not_echoed(demo):
    """A 1-MB engine string was echoed in a 1-MB line."""
    msg = _refused(demo, "engine must be one of", engine="x" * 2**20)
    assert "1,048,576 characters" in msg


def test_num_trials_below_two_is_refused(demo):
    """`num_trials = 1` was accepted where the docstring asks >= 2."""
    _refused(demo, "num_trials must be an int >= 2", num_trials=1)


def _traj(demo, **arrays):
    import dataclasses

    return dataclasses.replace(demo, **arrays)


@pytest.mark.parametrize("dtype", [torch.int64, torch.float16, torch.complex128])
def test_a_trajectory_gets_the_checks_a_file_gets(demo, dtype):
    """int64 / float16 angles were accepted (P 0.42 / 0.70 against 0.57 for float64), a
    complex demonstration a NotImplementedError traceback."""
    theta = demo.theta.to(dtype) if dtype != torch.int64 else demo.theta.round().to(dtype)
    _refused(_traj(demo, theta=theta), "whole numbers|float16|complex")


def test_a_trajectory_in_degrees_or_with_huge_times_is_refused(demo):
    _refused(_traj(demo, theta=demo.theta * 180 / math.pi), "degrees")
    msg = _refused(_traj(demo, time=demo.time * 1e300), "not the seconds")
    assert "NaN" not in msg  # it said "contains NaN"
    _refused(_traj(demo, time=demo.time.to(torch.float16)), "float16")


def test_arguments_that_are_fine_pass(demo):
    check_infer_arguments(demo, grid=[0.0, 0.45, 0.9], num_samples=2000, seed=2**63 - 1)
    check_infer_arguments(demo, grid={"G": [0.0, 0.3], "theta_min": [0.2, 0.4]}, engine="svi")


# ----------------------------------------------------------------------------- reach
def test_a_demonstration_no_candidate_resembles_is_named():
    """A pure sine of +-0.5 rad about the bottom got P(infeasible) = 0.976, no warning.
    (The rule on the candidates' turning points; the whole path is the slow test below.)"""
    mu = np.linspace(0.0, 0.9, 7)  # candidate turning points, rad from the top
    sd = np.full(7, 0.02)
    sine = np.full(28, math.pi - 0.5)
    msg = outside_reach(sine, np.zeros(28, bool), mu, sd)
    assert msg is not None and "outside the model's reach" in msg and "28 of 28" in msg
    inside = np.r_[np.full(20, 0.5), np.full(8, 2.0)]  # most swings within reach
    assert outside_reach(inside, np.zeros(28, bool), mu, sd) is None
    assert outside_reach(np.full(5, 0.3), np.ones(5, bool), mu, sd) is None  # barrier hits


@pytest.mark.slow
def test_a_pure_sine_about_the_bottom_warns_through_infer_goal():
    from models.goal import infer_goal

    t = np.arange(3000) * 0.01
    demo = as_demonstration(t, np.pi + 0.5 * np.sin(2 * np.pi * t / 2.0))
    with pytest.warns(UserWarning, match="outside the model's reach"):
        infer_goal(demo, grid=np.arange(0, 0.91, 0.15), num_trials=3, duration=20.0, transient=5.0)

"""One ``simulate(body, controller, ...)`` for every body, and the trajectory base class
every body's trajectory shares (select, drop, trial with its index check, save)."""

from __future__ import annotations

import math

import pytest
import torch

from goalbayes.sim import (
    ArmTrajectory,
    EnergyController,
    Pendulum,
    PendulumBody,
    ReachController,
    Trajectory,
    TwoLinkArm,
    simulate,
)
from goalbayes.sim.arm import simulate_arm
from goalbayes.sim.simulator import simulate_pendulum

PENDULUM = Pendulum(theta_min=math.pi / 8)
ARM = TwoLinkArm()


def same(a, b, names) -> bool:
    return all(torch.equal(getattr(a, n), getattr(b, n)) for n in names)


def test_the_pendulum_through_simulate_is_the_pendulum_simulator_bit_for_bit():
    ctrl = EnergyController(torch.tensor([0.0, 0.3], dtype=torch.float64))
    for backend in ("numba", "eager"):
        run = {"duration": 0.5, "num_trials": 2, "seed": 3, "backend": backend}
        ref = simulate_pendulum(PENDULUM, ctrl, **run)
        new = simulate(PENDULUM, ctrl, **run)
        assert same(new, ref, ("time", "theta", "omega", "clamped")) and new.meta == ref.meta
        cut = simulate(PENDULUM, ctrl, **run, drop=0.2)
        assert same(cut, ref.drop(0.2), ("time", "theta"))
    body = PendulumBody(pendulum=PENDULUM)
    via_body = simulate(body, body.controller(0.2), duration=1.0, num_trials=2, seed=4, drop=0.2)
    direct = body.simulate(body.controller(0.2), duration=1.0, num_trials=2, seed=4, drop=0.2)
    assert same(via_body, direct, ("time", "theta", "omega", "clamped"))


def test_the_arm_through_simulate_and_the_deprecated_simulate_arm_agree_bit_for_bit():
    ctrl = ReachController(goal=torch.tensor([0.35, 0.5], dtype=torch.float64))
    new = simulate(ARM, ctrl, duration=1.0, num_trials=2, seed=5, drop=0.2)
    with pytest.warns(DeprecationWarning, match=r"goalbayes\.sim\.simulate"):
        old = simulate_arm(ARM, ctrl, duration=1.0, num_trials=2, seed=5, drop=0.2)
    assert isinstance(new, ArmTrajectory)
    assert same(new, old, ("time", "q", "qd", "contact", "offset")) and new.meta == old.meta
    start = (torch.tensor([0.2, 1.2], dtype=torch.float64), torch.zeros(2, dtype=torch.float64))
    free = simulate(ARM, None, duration=0.1, initial_state=start)
    assert torch.equal(free.q[0, 0], start[0])
    assert simulate(ARM, None, duration=0.1, dt=ARM.dt).num_steps == free.num_steps


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: simulate(ARM, None, duration=0.1, dt=0.02), "dt"),
        (lambda: simulate(ARM, None, duration=0.1, backend="eager"), "backend"),
        (lambda: simulate("pendulum", None), "body must be a Pendulum or a goalbayes.sim.Body"),
        (lambda: simulate(PENDULUM, EnergyController(0.1), drop=-1.0), "drop"),
    ],
)
def test_simulate_refuses_what_a_body_does_not_take(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_both_trajectories_share_one_base_and_its_trial_index_check(tmp_path):
    pend = simulate(PENDULUM, EnergyController(0.1), duration=0.5, num_trials=3, seed=1)
    arm = simulate(ARM, ReachController(goal=0.5), duration=0.5, num_trials=3, seed=1)
    assert type(pend).trial is type(arm).trial and type(pend).save is type(arm).save
    for traj in (pend, arm):
        with pytest.raises(ValueError, match="trial index 0"):
            traj.trial(3)
        with pytest.raises(ValueError, match="index needs 1 integers"):
            traj.trial(0, 0)
        assert traj.select(slice(2, 5)).num_steps == 3 and traj.num_trials == 3
    last = arm.trial(-1)  # a negative index keeps its trial's phase (it lost it before)
    assert torch.equal(last.offset, arm.offset[2:]) and torch.equal(last.q[0], arm.q[2])
    assert torch.equal(pend.trial(-1).theta[0], pend.theta[2])
    loaded = ArmTrajectory.load(arm.save(tmp_path / "arm.npz"))
    assert same(loaded, arm, ("time", "q", "qd", "contact", "offset"))
    assert same(Trajectory.load(pend.save(tmp_path / "p.npz")), pend, ("theta", "clamped"))

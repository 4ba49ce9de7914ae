"""Tests of the two-link arm (goalbayes.sim.arm): physics, the wall, batching, contracts."""

from __future__ import annotations

import math

import pytest
import torch

from goalbayes.sim import ArmTrajectory, ReachController, TwoLinkArm, simulate
from goalbayes.sim.arm_control import min_jerk_cycle
from goalbayes.sim.protocol import Body, check_body

WALL = 0.4  # the default wall
FAILED, ACHIEVED = 0.5, WALL  # goal beyond the wall / at the wall


# ----------------------------------------------------------------------------- physics
def _free_energy(duration: float) -> torch.Tensor:
    """Energy of the free, noise-free arm with gravity and no wall, from a swing at rest."""
    arm = TwoLinkArm(noise_std=0.0, wall_x=None, gravity=9.8, dt=0.01)
    q0 = torch.tensor([-math.pi / 2 + 0.8, 0.5], dtype=torch.float64)
    tr = simulate(arm, None, duration=duration, initial_state=(q0, torch.zeros(2)))
    return tr.energy()[0]


@pytest.mark.slow
def test_free_arm_conserves_energy_over_60_s():
    # RK4 at dt = 0.01 s, 6000 steps, no noise, no control, no wall, g = 9.8, from
    # q = (-pi/2 + 0.8, 0.5) at rest (E0 = -4.883 J, joint speeds up to 8.4 rad/s).
    # Measured: max |E - E0| = 4.1e-5 J, drift (last 10 s mean - first 10 s mean) -3.4e-5 J.
    # Tolerances 1e-4 J for both. About 2-4 s, hence slow; the 10-s test below runs always.
    energy = _free_energy(60.0)
    assert float((energy - energy[0]).abs().max()) < 1e-4
    assert abs(float(energy[-1000:].mean() - energy[:1000].mean())) < 1e-4


def test_free_arm_conserves_energy_over_10_s():
    # Same set-up, 10 s (1000 steps); measured max |E - E0| = 7.6e-6 J; tolerance 2e-5 J.
    energy = _free_energy(10.0)
    assert float((energy - energy[0]).abs().max()) < 2e-5


def test_kinematics_link_lengths_and_inverse():
    arm = TwoLinkArm(link1=0.3, link2=0.25)
    q = torch.tensor([[0.1, 0.7], [-1.0, 2.0]], dtype=torch.float64)
    pos = arm.forward_kinematics(q)
    assert pos.shape == (2, 4)
    hand, elbow = pos[:, :2], pos[:, 2:]
    assert torch.allclose(elbow.norm(dim=-1), torch.full((2,), 0.3, dtype=torch.float64))
    assert torch.allclose((hand - elbow).norm(dim=-1), torch.full((2,), 0.25, dtype=torch.float64))
    back = arm.inverse_kinematics(hand[:, 0], hand[:, 1])
    assert torch.allclose(back, q, atol=1e-12)
    with pytest.raises(ValueError, match="goal out of reach"):
        arm.inverse_kinematics(0.6, 0.0, name="goal")


def test_reference_turns_around_at_the_target():
    arm = TwoLinkArm()
    ctrl = ReachController(goal=torch.tensor([0.35, 0.5]))
    t = torch.tensor([0.0, ctrl.period / 2, ctrl.period], dtype=torch.float64)
    q_ref, qd_ref = ctrl.reference(arm, t)
    pos = arm.forward_kinematics(q_ref)
    assert q_ref.shape == (2, 3, 2)
    assert torch.allclose(pos[:, 1, 0], ctrl.goal)  # at the target at period / 2
    assert torch.allclose(pos[:, 0, :2], torch.tensor([ctrl.home, ctrl.height]).double())
    assert torch.allclose(pos[:, 2, :2], pos[:, 0, :2])  # periodic
    assert torch.allclose(qd_ref[:, 1], torch.zeros(2, 2, dtype=torch.float64))
    s, ds = min_jerk_cycle(torch.linspace(0, 4, 401, dtype=torch.float64), 2.0)
    assert float(s.min()) >= 0.0 and float(s.max()) <= 1.0
    fd = (s[2:] - s[:-2]) / 0.02
    assert torch.allclose(fd, ds[1:-1], atol=1e-3)


# ----------------------------------------------------------------------------- the wall
@pytest.fixture(scope="module")
def demos() -> ArmTrajectory:
    """Goal-achieved (0.4) and goal-failed (0.5), default arm (noise 0.5 N m), 4 trials of
    20 s with the first 4 s dropped, seed 5."""
    ctrl = ReachController(goal=torch.tensor([ACHIEVED, FAILED]))
    return simulate(TwoLinkArm(), ctrl, duration=20.0, num_trials=4, seed=5, drop=4.0)


def test_goal_failed_hits_the_wall_on_every_reach(demos):
    # Seed 5, 4 trials of 16 s (8 reaches each). Measured: contacts in 8, 8, 9, 8 reach
    # cycles (a partial cycle at the window's edge may add one), 9-15 touches (hits) per
    # trial. Tolerance: a contact in >= 0.9 of the reaches.
    ratio = demos.contact_reaches[1].double() / demos.reaches.double()
    assert float(ratio.min()) >= 0.9


def test_goal_achieved_rarely_hits_the_wall(demos):
    # Same run, goal at the wall: measured 0 contacts in 32 reaches, the hand's largest x
    # 0.3972 m (8.5 mm short of the wall without noise; the default noise, 0.5 N m per joint,
    # scatters the turning point by a few mm). Tolerance: contacts in <= 0.1 of the reaches.
    ratio = demos.contact_reaches[0].double().sum() / demos.reaches.double().sum()
    assert float(ratio) <= 0.1


def test_hand_never_crosses_the_wall():
    # Noise 2 N m per joint (4x the default), goal far beyond the wall, 4 trials of 10 s
    # (seed 9): the hand stays at x <= wall_x + 1e-9 (measured: largest x - wall_x = 1.1e-16
    # over 1042 contact samples), and after every contact its x-velocity is not into the wall.
    arm = TwoLinkArm(noise_std=2.0)
    tr = simulate(arm, ReachController(goal=0.52), duration=10.0, num_trials=4, seed=9)
    hand_x = tr.positions()[..., 0]
    assert float(hand_x.max()) <= WALL + 1e-9
    assert tr.contact.sum() > 100
    q1, q12 = tr.q[..., 0], tr.q[..., 0] + tr.q[..., 1]
    vx = -(
        arm.link1 * torch.sin(q1) * tr.qd[..., 0]
        + arm.link2 * torch.sin(q12) * (tr.qd[..., 0] + tr.qd[..., 1])
    )
    assert float(vx[tr.contact].max()) <= 1e-9
    assert torch.allclose(hand_x[tr.contact], torch.tensor(WALL, dtype=torch.float64), atol=1e-12)


def test_infeasible_region_and_grid():
    arm = TwoLinkArm()
    goals = arm.default_goals()
    assert goals.shape == (12,) and bool((goals[1:] > goals[:-1]).all())
    flags = arm.is_infeasible(goals)
    assert torch.equal(flags, goals > WALL)
    assert bool(arm.is_infeasible(0.45)) and not bool(arm.is_infeasible(WALL))
    assert not TwoLinkArm(wall_x=None).is_infeasible(goals).any()


# ----------------------------------------------------------------------------- batching
def test_batch_equals_loop():
    # Seed 7, 3 goals x 3 trials of 3 s, goal 0.5 touches the wall: bit-for-bit equal.
    goals = torch.tensor([0.35, 0.4, 0.5], dtype=torch.float64)
    arm = TwoLinkArm(noise_std=1.0)
    batch = simulate(arm, ReachController(goal=goals), duration=3.0, num_trials=3, seed=7)
    assert batch.q.shape == (3, 3, 300, 2) and batch.positions().shape == (3, 3, 300, 4)
    assert batch.contact[2].any()
    for b, g in enumerate(goals.tolist()):
        single = simulate(arm, ReachController(goal=g), duration=3.0, num_trials=3, seed=7)
        assert single.q.shape == (3, 300, 2)
        assert torch.equal(batch.q[b], single.q)
        assert torch.equal(batch.qd[b], single.qd)
        assert torch.equal(batch.contact[b], single.contact)


def test_trial_is_the_same_whatever_the_split_and_length():
    arm, ctrl = TwoLinkArm(), ReachController(goal=0.5)
    full = simulate(arm, ctrl, duration=2.0, num_trials=5, seed=11)
    part = simulate(arm, ctrl, duration=2.0, num_trials=2, seed=11, first_trial=3)
    assert torch.equal(full.q[3:], part.q)
    short = simulate(arm, ctrl, duration=1.0, num_trials=2, seed=11)
    assert torch.equal(short.q, full.q[:2, :100])


def test_seeded_determinism():
    arm, ctrl = TwoLinkArm(), ReachController(goal=0.45)
    a = simulate(arm, ctrl, duration=1.0, num_trials=2, seed=3)
    b = simulate(arm, ctrl, duration=1.0, num_trials=2, seed=3)
    c = simulate(arm, ctrl, duration=1.0, num_trials=2, seed=4)
    assert torch.equal(a.q, b.q) and torch.equal(a.offset, b.offset)
    assert not torch.equal(a.q, c.q)


def test_drop_trial_and_save_load(tmp_path):
    ctrl = ReachController(goal=torch.tensor([0.4, 0.5]))
    tr = simulate(TwoLinkArm(), ctrl, duration=2.0, num_trials=2, seed=1, drop=0.5)
    assert tr.num_steps == 150 and float(tr.time[0]) == pytest.approx(0.5)
    one = tr.trial(1, 0)
    assert one.q.shape == (1, 150, 2) and one.controller.goal == 0.5
    assert torch.equal(one.q[0], tr.q[1, 0])
    back = ArmTrajectory.load(tr.save(tmp_path / "arm.npz"))
    assert torch.equal(back.q, tr.q) and torch.equal(back.contact, tr.contact)
    assert back.arm == tr.arm and back.controller == tr.controller and back.meta == tr.meta
    free = simulate(TwoLinkArm(), None, duration=0.2)
    assert ArmTrajectory.load(free.save(tmp_path / "free.npz")).controller is None


def test_arm_is_a_body():
    arm = TwoLinkArm()
    assert isinstance(arm, Body) and arm.goal_name == "goal" and arm.dt == 0.01
    check_body(arm)


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: TwoLinkArm(link1=0.0), "link1"),
        (lambda: TwoLinkArm(link2=-1.0), "link2"),
        (lambda: TwoLinkArm(mass1=float("nan")), "mass1"),
        (lambda: TwoLinkArm(mass2="1"), "mass2"),
        (lambda: TwoLinkArm(gravity=-9.8), "gravity"),
        (lambda: TwoLinkArm(wall_x=0.2), "wall_x"),  # must exceed link1 = 0.3
        (lambda: TwoLinkArm(noise_std=-0.1), "noise_std"),
        (lambda: TwoLinkArm(noise_std=(0.1, 0.2, 0.3)), "noise_std"),
        (lambda: TwoLinkArm(dt=0.0), "dt"),
        (lambda: TwoLinkArm(goal_grid=(0.3, 0.2, 5)), "goal_grid"),
        (lambda: ReachController(goal=-0.1), "goal"),
        (lambda: ReachController(goal=[[0.4]]), "goal"),
        (lambda: ReachController(period=0.0), "period"),
        (lambda: ReachController(frequency=-1.0), "frequency"),
        (lambda: ReachController(damping=0.0), "damping"),
        (lambda: ReachController(home=True), "home"),
        (lambda: simulate(TwoLinkArm(), ReachController(0.7)), "goal"),  # out of reach
        (lambda: simulate(TwoLinkArm(), ReachController(), num_trials=0), "num_trials"),
        (lambda: simulate(TwoLinkArm(), ReachController(), seed=-1), "seed"),
        (lambda: simulate(TwoLinkArm(), ReachController(), duration=0.0), "duration"),
        (lambda: simulate(TwoLinkArm(), ReachController(), drop=-1.0), "drop"),
        (lambda: simulate(TwoLinkArm(), "reach"), "controller"),
    ],
)
def test_invalid_parameters_name_the_parameter(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_noise_std_pair_and_batch_size():
    arm = TwoLinkArm(noise_std=(0.1, 0.3))
    assert arm.noise_std == (0.1, 0.3) and TwoLinkArm(noise_std=0.2).noise_std == (0.2, 0.2)
    assert ReachController(goal=0.4).batch_size is None
    assert ReachController(goal=[0.3, 0.4]).batch_size == 2

"""goalbayes.sim: the bodies (the controlled pendulum, the reaching two-link arm), their
simulators, rewards and trajectory files.

What the pipeline needs from any body is written down once in :mod:`~goalbayes.sim.protocol`
(:class:`Body`; :class:`PendulumBody` presents the pendulum through it) with the one entry point
:func:`simulate` for every body. The pendulum, one
module each: :mod:`~goalbayes.sim.body` (the body and its torque laws),
:mod:`~goalbayes.sim.dynamics` (the one step rule), :mod:`~goalbayes.sim.simulator` (batched
simulation), :mod:`~goalbayes.sim.trajectory` (the states and their file, and the file and
time-axis helpers both bodies share), :mod:`~goalbayes.sim.rewards` (task rewards) and
:mod:`~goalbayes.sim.io` (a user's own angle series). The arm: :mod:`~goalbayes.sim.arm`
(:class:`TwoLinkArm`, its dynamics and wall),
:mod:`~goalbayes.sim.arm_control` (:class:`ReachController`) and
:mod:`~goalbayes.sim.arm_trajectory` (:class:`ArmTrajectory`). Units: seconds, radians,
kilograms, metres (docs/science.md §3).
"""

from goalbayes.sim import body, dynamics, rewards, simulator, trajectory
from goalbayes.sim.arm import ArmTrajectory, ReachController, TwoLinkArm, simulate_arm
from goalbayes.sim.body import (
    DTYPE,
    Controller,
    EnergyController,
    Param,
    Pendulum,
    ZeroController,
)
from goalbayes.sim.dynamics import energy, step, wrap_angle
from goalbayes.sim.protocol import Body, PendulumBody, check_body, simulate
from goalbayes.sim.rewards import degree_of_optimality, reward_swing_up, reward_swing_up_no_hit
from goalbayes.sim.simulator import BACKENDS, check_step_size, trial_generator
from goalbayes.sim.trajectory import Trajectory, one_trial

#: The modules whose source determines the pendulum's simulated numbers (for cache keys).
SOURCE_MODULES = (body, dynamics, simulator, trajectory, rewards)

__all__ = [
    "BACKENDS",
    "DTYPE",
    "SOURCE_MODULES",
    "ArmTrajectory",
    "Body",
    "Controller",
    "EnergyController",
    "Param",
    "Pendulum",
    "PendulumBody",
    "ReachController",
    "Trajectory",
    "TwoLinkArm",
    "ZeroController",
    "check_body",
    "check_step_size",
    "degree_of_optimality",
    "energy",
    "one_trial",
    "reward_swing_up",
    "reward_swing_up_no_hit",
    "simulate",
    "simulate_arm",
    "step",
    "trial_generator",
    "wrap_angle",
]

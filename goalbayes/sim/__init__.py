"""goalbayes.sim: the controlled pendulum, its simulator, rewards and trajectory files.

The pipeline, one module each: :mod:`~goalbayes.sim.body` (the body and its torque laws),
:mod:`~goalbayes.sim.dynamics` (the one step rule), :mod:`~goalbayes.sim.simulator`
(batched simulation), :mod:`~goalbayes.sim.trajectory` (the states and their file),
:mod:`~goalbayes.sim.rewards` (task rewards) and :mod:`~goalbayes.sim.io` (a user's own
angle series). Units: seconds, radians, kilograms, metres (docs/science.md §3).
"""

from goalbayes.sim import body, dynamics, rewards, simulator, trajectory
from goalbayes.sim.body import (
    DTYPE,
    Controller,
    EnergyController,
    Param,
    Pendulum,
    ZeroController,
)
from goalbayes.sim.dynamics import energy, step, wrap_angle
from goalbayes.sim.rewards import degree_of_optimality, reward_swing_up, reward_swing_up_no_hit
from goalbayes.sim.simulator import BACKENDS, check_step_size, simulate, trial_generator
from goalbayes.sim.trajectory import Trajectory, one_trial

#: The modules whose source determines simulated numbers (for cache keys).
SOURCE_MODULES = (body, dynamics, simulator, trajectory, rewards)

__all__ = [
    "BACKENDS",
    "DTYPE",
    "SOURCE_MODULES",
    "Controller",
    "EnergyController",
    "Param",
    "Pendulum",
    "Trajectory",
    "ZeroController",
    "check_step_size",
    "degree_of_optimality",
    "energy",
    "one_trial",
    "reward_swing_up",
    "reward_swing_up_no_hit",
    "simulate",
    "step",
    "trial_generator",
    "wrap_angle",
]

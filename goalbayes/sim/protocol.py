"""What the pipeline needs from a body: the :class:`Body` protocol (docs/design.md §1).

The DoF pipeline (embedding, dimension mixture, symbols, likelihood, posterior) never looks
inside a body. It asks a body for five things, written down here once:

1. a *controller family* indexed by one goal parameter, :meth:`Body.controller`
   (a 1-D tensor of goals gives one batched controller);
2. *batched simulation* of that family with common random numbers,
   :meth:`Body.simulate`: trial ``j`` of seed ``s`` is the same movement whatever the batch
   of goals, the number of trials or the ``first_trial`` split it is simulated in, and every
   goal of a batch sees the same random numbers trial by trial;
3. the *observed positions* the pipeline delay-embeds, :meth:`Body.positions`, shaped
   ``(..., T, D)``: time on the second-to-last axis, ``D`` observed coordinates last
   (the pendulum's mass: ``D = 2``; the two-link arm's hand and elbow: ``D = 4``);
4. the *goal parameter*: its name (:attr:`Body.goal_name`), its default grid
   (:meth:`Body.default_goals`) and which goals are infeasible for this body
   (:meth:`Body.is_infeasible`: the pendulum's goals inside its barrier, the arm's targets
   beyond its wall), so that a posterior can report ``P(goal infeasible)``;
5. the sampling interval :attr:`Body.dt` of the simulated and observed series.

One member is optional: ``cycle_starts(traj) -> (n,) int array``, the samples of a one-trial
trajectory at which the body's periodic movement begins a new cycle (the arm's reach
cycles). The goal models observe a demonstration cycle by cycle
(:mod:`goalbayes.models.body_table`, which cuts the pendulum's trajectories at their bottom
passages itself); another body without it is observed as one whole movement.

The protocol is structural (:func:`typing.runtime_checkable`): any object with these
members is a body; ``isinstance(obj, Body)`` checks that the members exist (not their
signatures). :func:`check_body` also runs a tiny simulation and checks the shapes.

The bodies: :class:`goalbayes.sim.arm.TwoLinkArm` implements the protocol itself;
:class:`PendulumBody` presents the pendulum (:class:`~goalbayes.sim.body.Pendulum`, the
energy controllers and :func:`~goalbayes.sim.simulator.simulate_pendulum`) through it
without changing a number.

:func:`simulate` is the one entry point for every body: the pendulum itself, and any
:class:`Body` (the arm, :class:`PendulumBody`, a body of one's own).

A body of one's own needs nothing but these members. A point on a line relaxing toward its
goal, stopped at a wall at ``x = 1`` (goals beyond it are infeasible)::

    class Slider:
        goal_name, dt = "target", 0.1

        def default_goals(self):
            return torch.linspace(0.0, 2.0, 5, dtype=torch.float64)

        def is_infeasible(self, goal):
            return torch.as_tensor(goal, dtype=torch.float64) > 1.0

        def controller(self, goal):
            return torch.as_tensor(goal, dtype=torch.float64)  # the goal is the controller

        def simulate(self, goal, *, duration, num_trials, seed, first_trial=0, drop=0.0):
            steps = int(round(duration / self.dt))
            noise = torch.stack([  # trial j's own stream: common random numbers
                torch.randn(steps, generator=trial_generator(seed, first_trial + j),
                            dtype=torch.float64) for j in range(num_trials)])
            g = goal.reshape(-1, 1) if goal.ndim else goal
            x, out = torch.zeros(num_trials, dtype=torch.float64), []
            for t in range(steps):
                x = torch.clamp(x + self.dt * (g - x) + 0.05 * noise[:, t], max=1.0)
                out.append(x)
            return torch.stack(out, dim=-1)[..., int(round(drop / self.dt)):]

        def positions(self, traj):
            return traj[..., None]  # (..., T, 1)

    check_body(Slider())  # passes (tests/unit/sim/test_protocol.py runs a body like it)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import torch

from goalbayes._validation import check_int, check_real
from goalbayes.names import BACKENDS, DEFAULT_BACKEND
from goalbayes.sim.body import EnergyController, Pendulum
from goalbayes.sim.simulator import simulate_pendulum
from goalbayes.sim.trajectory import Trajectory

__all__ = ["Body", "PendulumBody", "check_body", "simulate"]


@runtime_checkable
class Body(Protocol):
    """A simulated body with a one-parameter controller family (see the module docstring).

    Attributes:
        goal_name: Name of the goal parameter (``"goal"`` for the arm's target distance,
            in metres; the pendulum's goal angle ``G``, in radians).
        dt: Sampling interval (s) of every trajectory the body simulates.
    """

    goal_name: str
    dt: float

    def default_goals(self) -> torch.Tensor:
        """The default grid of the goal parameter.

        Returns:
            ``(G,)`` float64 tensor, increasing.
        """
        ...

    def is_infeasible(self, goal: Any) -> torch.Tensor:
        """Which goals this body cannot attain.

        Args:
            goal: A float or a tensor of goals, any shape.

        Returns:
            Bool tensor of the same shape as ``goal``.
        """
        ...

    def controller(self, goal: Any) -> Any:
        """The member(s) of the body's controller family with goal ``goal``.

        Args:
            goal: A float (one controller) or a ``(B,)`` tensor (a batched controller).

        Returns:
            A controller that :meth:`simulate` accepts.
        """
        ...

    def simulate(
        self,
        controller: Any,
        *,
        duration: float,
        num_trials: int,
        seed: int,
        first_trial: int = 0,
        drop: float = 0.0,
    ) -> Any:
        """Simulate ``num_trials`` noisy trials of a (possibly batched) controller.

        Args:
            controller: From :meth:`controller`.
            duration: Length of each run (s).
            num_trials: Trials per goal.
            seed: Non-negative integer; trial ``j`` draws everything from the stream of
                ``(seed, first_trial + j)``.
            first_trial: Index of the first trial.
            drop: Seconds removed from the start of each run (the transient).

        Returns:
            A trajectory accepted by :meth:`positions`; its batch shape is
            ``(B, num_trials)`` for a batched controller and ``(num_trials,)`` otherwise.
        """
        ...

    def positions(self, traj: Any) -> torch.Tensor:
        """The observed coordinates of a trajectory.

        Args:
            traj: A trajectory from :meth:`simulate`.

        Returns:
            ``(*batch, T, D)`` float64 tensor.
        """
        ...


def check_body(body: Any, *, duration: float | None = None, seed: int = 0) -> None:
    """Check that ``body`` satisfies :class:`Body`, including shapes and common random numbers.

    Simulates the first two grid goals for two trials (and the second goal alone), so keep
    ``duration`` short. The default is 20 samples.

    Raises:
        TypeError: if a member of the protocol is missing.
        ValueError: naming the member whose output has the wrong shape, dtype or values.
    """
    if not isinstance(body, Body):
        missing = [m for m in ("goal_name", "dt", *_METHODS) if not hasattr(body, m)]
        raise TypeError(f"{type(body).__name__} is not a Body: missing {', '.join(missing)}")
    if not isinstance(body.goal_name, str) or not body.goal_name:
        raise ValueError(f"goal_name must be a non-empty string, got {body.goal_name!r}")
    dt = float(body.dt)
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {body.dt!r}")
    grid = body.default_goals()
    if not isinstance(grid, torch.Tensor) or grid.ndim != 1 or grid.numel() < 2:
        raise ValueError("default_goals() must return a 1-D tensor of at least 2 goals")
    if not bool((grid[1:] > grid[:-1]).all()):
        raise ValueError("default_goals() must be increasing")
    flags = body.is_infeasible(grid)
    if (
        not isinstance(flags, torch.Tensor)
        or flags.dtype != torch.bool
        or flags.shape != grid.shape
    ):
        raise ValueError("is_infeasible(goals) must return a bool tensor shaped like goals")
    duration = 20 * dt if duration is None else float(duration)
    goals = grid[:2].clone()
    both = body.simulate(body.controller(goals), duration=duration, num_trials=2, seed=seed)
    pos = body.positions(both)
    if not isinstance(pos, torch.Tensor) or pos.ndim != 4 or tuple(pos.shape[:2]) != (2, 2):
        shape = tuple(pos.shape) if isinstance(pos, torch.Tensor) else type(pos).__name__
        raise ValueError(f"positions() of a 2-goal, 2-trial run must be (2, 2, T, D), got {shape}")
    one = body.simulate(
        body.controller(float(goals[1])), duration=duration, num_trials=1, seed=seed, first_trial=1
    )
    if not torch.equal(body.positions(one)[0], pos[1, 1]):
        raise ValueError("simulate() is not batch-invariant: trial 1 of goal 1 differs")


_METHODS = ("default_goals", "is_infeasible", "controller", "simulate", "positions")


@dataclass(frozen=True)
class PendulumBody:
    """The pendulum as a :class:`Body` (docs/science.md §3).

    The goal is the energy controller's goal angle ``G``; the infeasible goals are those
    strictly inside the barrier, ``|G| < theta_min`` (wrapped), so ``P(infeasible)`` is the
    paper's ``P(G < theta_min)``. :meth:`simulate` is :func:`~goalbayes.sim.simulate` with
    this body's ``dt`` and ``backend``, then ``drop``: the same numbers.

    Args:
        pendulum: The body (scalar or batched parameters).
        dt: Time step (s), > 0.
        gain: The energy controllers' gain ``k`` (the paper's 1).
        backend: Simulator backend (:data:`goalbayes.sim.BACKENDS`).
        goal_grid: Default goal grid ``(start, stop, num)``: the paper's ``0, 0.05, ..., 0.9``.
    """

    pendulum: Pendulum = field(default_factory=lambda: Pendulum(theta_min=math.pi / 8))
    dt: float = 0.01
    gain: float = 1.0
    backend: str = DEFAULT_BACKEND
    goal_grid: tuple[float, float, int] = (0.0, 0.9, 19)

    goal_name: ClassVar[str] = "G"

    def __post_init__(self) -> None:
        name = type(self).__name__
        if not isinstance(self.pendulum, Pendulum):
            raise ValueError(f"{name}: pendulum must be a Pendulum; got {self.pendulum!r}")
        object.__setattr__(
            self, "dt", check_real("dt", self.dt, min=0.0, closed="neither", caller=name)
        )
        object.__setattr__(self, "gain", check_real("gain", self.gain, min=0.0, caller=name))
        if self.backend not in BACKENDS:
            raise ValueError(f"{name}: backend must be one of {BACKENDS}; got {self.backend!r}")
        start, stop, num = self.goal_grid
        check_real("goal_grid start", start, caller=name)
        check_real("goal_grid stop", stop, min=start, closed="neither", caller=name)
        check_int("goal_grid num", num, min=2, caller=name)

    def default_goals(self) -> torch.Tensor:
        """``(G,)`` goal angles (rad), evenly spaced over :attr:`goal_grid`."""
        start, stop, num = self.goal_grid
        return torch.linspace(float(start), float(stop), int(num), dtype=torch.float64)

    def is_infeasible(self, goal: Any) -> torch.Tensor:
        """True for goals strictly inside the barrier, ``|wrap(G)| < theta_min``."""
        g = torch.as_tensor(goal, dtype=torch.float64)
        wrapped = torch.remainder(g + math.pi, 2.0 * math.pi) - math.pi
        return wrapped.abs() < torch.as_tensor(self.pendulum.theta_min, dtype=torch.float64)

    def controller(self, goal: Any) -> EnergyController:
        """``EnergyController(goal, gain)``; a ``(B,)`` goal gives a batched controller."""
        return EnergyController(goal=goal, gain=self.gain)

    def simulate(
        self,
        controller: Any,
        *,
        duration: float,
        num_trials: int,
        seed: int,
        first_trial: int = 0,
        drop: float = 0.0,
    ) -> Trajectory:
        """:func:`~goalbayes.sim.simulate` of this body, then :meth:`Trajectory.drop`."""
        traj = simulate_pendulum(
            self.pendulum,
            controller,
            duration=duration,
            dt=self.dt,
            num_trials=num_trials,
            seed=seed,
            first_trial=first_trial,
            backend=self.backend,
        )
        return traj.drop(drop) if drop > 0 else traj

    def positions(self, traj: Trajectory) -> torch.Tensor:
        """``(*batch, T, 2)`` position of the mass, :meth:`Trajectory.positions`."""
        return traj.positions()


def simulate(
    body: Any,
    controller: Any,
    *,
    duration: float = 60.0,
    num_trials: int = 1,
    seed: int = 0,
    first_trial: int = 0,
    drop: float = 0.0,
    initial_state: tuple[Any, Any] | None = None,
    dt: float | None = None,
    backend: str | None = None,
) -> Any:
    """Simulate ``num_trials`` noisy trials of a (possibly batched) controller on any body.

    Trial ``j`` of seed ``s`` is the same movement whatever the batch of goals, the number
    of trials or the ``first_trial`` split (common random numbers, :class:`Body`).

    Args:
        body: A :class:`~goalbayes.sim.Pendulum` (any parameter may be a ``(B,)`` tensor),
            or any :class:`Body`: :class:`~goalbayes.sim.TwoLinkArm`, :class:`PendulumBody`,
            a body of one's own.
        controller: The pendulum's :class:`~goalbayes.sim.EnergyController` or
            :class:`~goalbayes.sim.ZeroController`; for a :class:`Body`, what its
            ``controller(goal)`` returns (the arm: a
            :class:`~goalbayes.sim.ReachController` or None for the free arm).
        duration: Length of each run (s); ``round(duration / dt)`` samples from time 0.
        num_trials: Trials per goal (>= 1).
        seed: Non-negative integer; trial ``j`` draws from the stream of
            ``(seed, first_trial + j)``.
        first_trial: Index of the first trial (>= 0).
        drop: Seconds removed from the start of each run (the transient, >= 0).
        initial_state: The start (the pendulum's ``(theta, omega)``, the arm's
            ``(q, q')``); None: the body's random start. Passed on to a :class:`Body`'s
            ``simulate`` only when given.
        dt: The pendulum's integration step (s; None: 0.01). A :class:`Body` has its own
            ``dt``: None or that value.
        backend: The pendulum's simulator backend (:data:`goalbayes.sim.BACKENDS`; None:
            ``"numba"``). A :class:`Body` chooses its own (:class:`PendulumBody` has a
            ``backend`` field): None.

    Returns:
        The body's trajectory (the pendulum's :class:`~goalbayes.sim.Trajectory`, the arm's
        :class:`~goalbayes.sim.ArmTrajectory`); batch shape ``(B, num_trials)`` for a
        batched controller or body and ``(num_trials,)`` otherwise.

    Raises:
        ValueError: naming the argument, for invalid arguments (see
            :func:`~goalbayes.sim.simulator.simulate_pendulum` and the body's own
            ``simulate``), a ``dt`` or ``backend`` given for a body that sets its own, or a
            ``body`` that is neither a Pendulum nor a Body.
    """
    if isinstance(body, Pendulum):
        drop = check_real("drop", drop, min=0.0)
        traj = simulate_pendulum(
            body,
            controller,
            duration=duration,
            dt=0.01 if dt is None else dt,
            num_trials=num_trials,
            seed=seed,
            initial_state=initial_state,
            first_trial=first_trial,
            backend=DEFAULT_BACKEND if backend is None else backend,
        )
        return traj.drop(drop) if drop > 0 else traj
    if not isinstance(body, Body):
        raise ValueError(
            f"body must be a Pendulum or a goalbayes.sim.Body (e.g. TwoLinkArm), "
            f"got {type(body).__name__}"
        )
    kind = type(body).__name__
    if dt is not None and float(dt) != float(body.dt):
        raise ValueError(f"dt: a {kind} simulates at its own dt={body.dt}; leave dt unset")
    if backend is not None:
        raise ValueError(f"backend applies to a Pendulum; a {kind} sets its own, leave it unset")
    extra = {} if initial_state is None else {"initial_state": initial_state}
    return body.simulate(
        controller,
        duration=duration,
        num_trials=num_trials,
        seed=seed,
        first_trial=first_trial,
        drop=drop,
        **extra,
    )

"""A planar two-link arm reaching toward a wall: the second body (docs/science.md §3, §5).

Conventions:

* The shoulder is at the origin; ``q1`` is the upper arm's angle from the +x axis
  (counter-clockwise), ``q2`` the elbow's angle relative to the upper arm. The elbow is at
  ``l1 (cos q1, sin q1)`` and the hand at the elbow plus ``l2 (cos(q1+q2), sin(q1+q2))``.
* Point masses: ``mass1`` at the elbow and ``mass2`` at the hand (massless links), so the
  mass matrix is ``M11 = (m1+m2) l1^2 + m2 l2^2 + 2 m2 l1 l2 cos q2``,
  ``M12 = m2 l2^2 + m2 l1 l2 cos q2``, ``M22 = m2 l2^2``.
* Gravity ``g`` pulls along -y; the default ``g = 0`` is a reach in the horizontal plane (on a
  table). The potential is ``V = g ((m1+m2) l1 sin q1 + m2 l2 sin(q1+q2))``.
* The equation of motion, per joint as the pendulum's ``m l^2 theta'' ... = f + eps``, is
  ``M(q) q'' + c(q, q') + grad V(q) = tau + eps`` with ``eps`` drawn i.i.d. from
  ``N(0, noise_std_i^2)`` for joint ``i`` at every step and held for that step (not scaled by
  ``sqrt(dt)``), and the control torque ``tau`` held over the step (zero-order hold).
* Integration: one classical Runge-Kutta (RK4) step of ``dt`` with the held torques, then the
  wall. RK4 is not symplectic, but its error is O(dt^4): with no noise, control or wall
  (g = 9.8) the mechanical energy ``0.5 q'^T M q' + V`` of a swing from rest at
  ``q = (-pi/2 + 0.8, 0.5)`` stays within 4.1e-5 J of its start over 60 s at ``dt = 0.01``
  (tests/unit/sim/test_arm.py); fast chaotic motions (joint speeds of 30 rad/s and more)
  need a smaller ``dt``.
* The wall is the vertical line ``x = wall_x``; only the hand can reach it (``wall_x > l1``).
  When a step ends with the hand beyond it (``x > wall_x``), the contact is inelastic and
  frictionless: the joints are moved along ``M^-1 J^T`` (``J = dx/dq``, the impulse direction
  of a force normal to the wall) until the hand is on the wall (three Newton steps, residual
  below 1e-12 m), and the joint velocity loses its component along the same direction,
  ``q' <- q' - M^-1 J^T (J q') / (J M^-1 J^T)`` when ``J q' > 0``, so the hand's x-velocity
  into the wall is zero and its velocity along the wall is kept. ``wall_x = None``: no wall.
* :class:`ReachController` makes repeated reaches from the home posture to a target at
  horizontal distance ``goal`` (at height ``height``) and back: a periodic minimum-jerk
  reference in joint space (out in ``period / 2`` s, back in ``period / 2`` s) tracked by
  ``tau = M(q) (wn^2 (q_ref - q) - 2 zeta wn q') + grad V(q)``. With ``zeta >= 1`` and no
  velocity or acceleration feed-forward the joints follow a smoothed copy of the reference
  (a weighted average of its past values, up to the small Coriolis terms), which never
  overshoots it: the hand turns back just short of the target (8.5 mm short with the
  defaults and no noise). A target beyond the wall is infeasible: the hand hits the wall on
  every reach and is pressed there by the controller until the reference comes back.

Randomness: trial ``j`` of seed ``s`` draws from :func:`goalbayes.sim.simulator.trial_generator`
``(s, j)``: first its phase ``u ~ U[0, 1)`` (the run starts on the reference at time
``u * period``, at the reference's velocity), then its noise in blocks of
``2 * NOISE_BLOCK`` values, so a shorter run is a prefix of a longer one, a trial is the same
whatever batch it is in, and all goals of a batch share the random numbers trial by trial.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
import torch

from goalbayes._validation import check_int, check_real
from goalbayes.sim.arm_control import ReachController, min_jerk_cycle
from goalbayes.sim.arm_trajectory import ArmTrajectory, register_body
from goalbayes.sim.simulator import NOISE_BLOCK, trial_generator

__all__ = ["ArmTrajectory", "ReachController", "TwoLinkArm", "simulate_arm"]

DTYPE = torch.float64
#: Newton iterations of the wall projection.
WALL_ITERATIONS = 3


# --------------------------------------------------------------------------- body
@register_body
@dataclass(frozen=True)
class TwoLinkArm:
    """A planar shoulder-elbow arm with point masses, torque noise and a wall.

    Every parameter is a scalar (goals are batched through the controller).

    Args:
        link1: Upper-arm length ``l1 > 0`` (m).
        link2: Forearm length ``l2 > 0`` (m).
        mass1: Point mass at the elbow (kg), ``> 0``.
        mass2: Point mass at the hand (kg), ``> 0``.
        gravity: Acceleration along -y (m/s^2), ``>= 0``; 0 (default) is a horizontal plane.
        wall_x: The wall's x (m), ``l1 < wall_x``; ``None`` for no wall.
        noise_std: Torque-noise standard deviation (N m) per step: one value for both
            joints or a pair ``(shoulder, elbow)``, each ``>= 0``.
        dt: Time step (s), ``> 0``.
        goal_grid: Default goal grid ``(start, stop, num)`` of
            :meth:`default_goals` (m).

    Raises:
        ValueError: naming the parameter, for a non-finite, out-of-range or ill-typed value.
    """

    link1: float = 0.3
    link2: float = 0.3
    mass1: float = 1.0
    mass2: float = 1.0
    gravity: float = 0.0
    wall_x: float | None = 0.4
    noise_std: float | tuple[float, float] = 0.5
    dt: float = 0.01
    goal_grid: tuple[float, float, int] = (0.30, 0.52, 12)

    goal_name: ClassVar[str] = "goal"

    def __post_init__(self) -> None:
        name = type(self).__name__
        for key in ("link1", "link2", "mass1", "mass2", "dt"):
            check_real(key, getattr(self, key), min=0.0, closed="neither", caller=name)
            object.__setattr__(self, key, float(getattr(self, key)))
        object.__setattr__(
            self, "gravity", check_real("gravity", self.gravity, min=0.0, caller=name)
        )
        if self.wall_x is not None:
            wall = check_real("wall_x", self.wall_x, min=self.link1, closed="neither", caller=name)
            object.__setattr__(self, "wall_x", wall)
        noise = self.noise_std
        if isinstance(noise, (list, tuple)):
            if len(noise) != 2:
                raise ValueError(f"{name}: noise_std must be a number or a pair; got {noise!r}")
            pair = tuple(check_real("noise_std", v, min=0.0, caller=name) for v in noise)
        else:
            pair = (check_real("noise_std", noise, min=0.0, caller=name),) * 2
        object.__setattr__(self, "noise_std", pair)
        grid = self.goal_grid
        if not isinstance(grid, (list, tuple)) or len(grid) != 3:
            raise ValueError(f"{name}: goal_grid must be (start, stop, num); got {grid!r}")
        start = check_real("goal_grid start", grid[0], min=0.0, closed="neither", caller=name)
        stop = check_real("goal_grid stop", grid[1], min=start, closed="neither", caller=name)
        num = check_int("goal_grid num", grid[2], min=2, caller=name)
        object.__setattr__(self, "goal_grid", (start, stop, num))

    # -- Body protocol ------------------------------------------------------------------
    def default_goals(self) -> torch.Tensor:
        """``(G,)`` evenly spaced target distances (m) from :attr:`goal_grid`."""
        start, stop, num = self.goal_grid
        return torch.linspace(start, stop, num, dtype=DTYPE)

    def is_infeasible(self, goal: Any) -> torch.Tensor:
        """True for a target strictly beyond the wall (``goal > wall_x``); same shape as goal."""
        g = torch.as_tensor(goal, dtype=DTYPE)
        if self.wall_x is None:
            return torch.zeros(g.shape, dtype=torch.bool)
        return g > self.wall_x

    def controller(self, goal: Any) -> ReachController:
        """The default :class:`ReachController` with target distance ``goal``."""
        return ReachController(goal=goal)

    def simulate(self, controller: ReachController | None, **kwargs: Any) -> ArmTrajectory:
        """Simulate this arm (the :class:`Body` member behind :func:`goalbayes.sim.simulate`;
        keywords as :func:`_simulate_arm`'s)."""
        return _simulate_arm(self, controller, **kwargs)

    def positions(self, traj: ArmTrajectory) -> torch.Tensor:
        """``(*batch, T, 4)`` hand and elbow coordinates, see :meth:`ArmTrajectory.positions`."""
        return traj.positions()

    def cycle_starts(self, traj: ArmTrajectory) -> np.ndarray:
        """The samples of a one-trial run at which a new reach cycle begins.

        Cycle ``k`` holds the samples whose reference time ``time + offset`` lies in
        ``[k period, (k + 1) period)``: it starts at home, turns at the target in its middle
        (the cycles of :attr:`ArmTrajectory.contact_reaches`).

        Returns:
            ``(n,)`` int64 sample indices (empty for the free arm).
        """
        if traj.controller is None:
            return np.zeros(0, dtype=np.int64)
        t = (traj.time + traj.offset.reshape(-1)[0]).numpy()
        cycle = np.floor(t / traj.controller.period)
        return (np.flatnonzero(np.diff(cycle)) + 1).astype(np.int64)

    # -- helpers ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": type(self).__name__}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TwoLinkArm:
        kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items() if k != "type"}
        return cls(**kw)

    def forward_kinematics(self, q: torch.Tensor) -> torch.Tensor:
        """``(..., 2)`` joint angles -> ``(..., 4)`` ``(hand x, hand y, elbow x, elbow y)`` (m)."""
        q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
        ex, ey = self.link1 * torch.cos(q1), self.link1 * torch.sin(q1)
        hx, hy = ex + self.link2 * torch.cos(q12), ey + self.link2 * torch.sin(q12)
        return torch.stack([hx, hy, ex, ey], dim=-1)

    def energy(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """``(...)`` mechanical energy ``0.5 q'^T M(q) q' + V(q)`` (J) of ``(..., 2)`` states."""
        plant = _Plant.of(self)
        m11, m12, m22 = plant.mass(q[..., 1])
        w1, w2 = qd[..., 0], qd[..., 1]
        kinetic = 0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2)
        q12 = q[..., 0] + q[..., 1]
        potential = plant.g1 * torch.sin(q[..., 0]) + plant.g2 * torch.sin(q12)
        return kinetic + potential

    def inverse_kinematics(self, x: Any, y: Any, *, name: str = "target") -> torch.Tensor:
        """Joint angles putting the hand at ``(x, y)``, elbow branch ``0 < q2 < pi``.

        Args:
            x, y: Floats or tensors broadcasting together.
            name: Named in the error message.

        Returns:
            ``(*shape, 2)`` angles ``(q1, q2)``.

        Raises:
            ValueError: if a point is out of reach (``|l1 - l2| < r < l1 + l2`` is needed).
        """
        x, y = torch.broadcast_tensors(
            torch.as_tensor(x, dtype=DTYPE), torch.as_tensor(y, dtype=DTYPE)
        )
        l1, l2 = self.link1, self.link2
        r2 = x * x + y * y
        c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if not bool((c2.abs() < 1.0).all()):
            raise ValueError(
                f"{name} out of reach: the hand reaches {abs(l1 - l2):g} < r < {l1 + l2:g} m"
            )
        q2 = torch.acos(c2)
        q1 = torch.atan2(y, x) - torch.atan2(l2 * torch.sin(q2), l1 + l2 * torch.cos(q2))
        return torch.stack([q1, q2], dim=-1)


# --------------------------------------------------------------------------- dynamics
@dataclass
class _Plant:
    """The constant coefficients of the equations of motion (floats), and their terms."""

    arm: TwoLinkArm
    a: float  # (m1 + m2) l1^2 + m2 l2^2
    b: float  # m2 l1 l2
    d: float  # m2 l2^2
    g1: float  # g (m1 + m2) l1
    g2: float  # g m2 l2

    @classmethod
    def of(cls, arm: TwoLinkArm) -> _Plant:
        l1, l2, m1, m2, g = arm.link1, arm.link2, arm.mass1, arm.mass2, arm.gravity
        return cls(
            arm,
            (m1 + m2) * l1 * l1 + m2 * l2 * l2,
            m2 * l1 * l2,
            m2 * l2 * l2,
            g * (m1 + m2) * l1,
            g * m2 * l2,
        )

    def mass(self, q2):
        c2 = torch.cos(q2)
        return self.a + 2.0 * self.b * c2, self.d + self.b * c2, self.d

    def gravity(self, q1, q2):
        c12 = torch.cos(q1 + q2)
        return self.g1 * torch.cos(q1) + self.g2 * c12, self.g2 * c12

    def accel(self, q1, q2, w1, w2, f1, f2):
        """Joint accelerations under the (held) generalised forces ``f``."""
        c2, s2 = torch.cos(q2), torch.sin(q2)
        m11 = self.a + 2.0 * self.b * c2
        m12 = self.d + self.b * c2
        h = self.b * s2
        r1 = f1 + h * (2.0 * w1 + w2) * w2
        r2 = f2 - h * w1 * w1
        if self.g1 or self.g2:
            c12 = torch.cos(q1 + q2)
            r1 = r1 - self.g1 * torch.cos(q1) - self.g2 * c12
            r2 = r2 - self.g2 * c12
        det = m11 * self.d - m12 * m12
        return (self.d * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

    def rk4(self, q1, q2, w1, w2, f1, f2, dt: float):
        a1, a2 = self.accel(q1, q2, w1, w2, f1, f2)
        h = 0.5 * dt
        b1, b2 = self.accel(q1 + h * w1, q2 + h * w2, w1 + h * a1, w2 + h * a2, f1, f2)
        u1, u2 = w1 + h * a1, w2 + h * a2
        c1, c2 = self.accel(q1 + h * u1, q2 + h * u2, w1 + h * b1, w2 + h * b2, f1, f2)
        v1, v2 = w1 + h * b1, w2 + h * b2
        z1, z2 = w1 + dt * c1, w2 + dt * c2
        d1, d2 = self.accel(q1 + dt * v1, q2 + dt * v2, z1, z2, f1, f2)
        k = dt / 6.0
        q1n = q1 + k * (w1 + 2.0 * u1 + 2.0 * v1 + z1)
        q2n = q2 + k * (w2 + 2.0 * u2 + 2.0 * v2 + z2)
        w1n = w1 + k * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        w2n = w2 + k * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        return q1n, q2n, w1n, w2n

    def wall(self, q1, q2, w1, w2, wall_x: float):
        """The inelastic wall contact (module docstring); returns the new state and contact."""
        l1, l2 = self.arm.link1, self.arm.link2
        x = l1 * torch.cos(q1) + l2 * torch.cos(q1 + q2)
        contact = x > wall_x
        if not bool(contact.any()):
            return q1, q2, w1, w2, contact
        for _ in range(WALL_ITERATIONS):
            s12 = torch.sin(q1 + q2)
            j1, j2 = -l1 * torch.sin(q1) - l2 * s12, -l2 * s12
            n1, n2, gain = self._impulse(q2, j1, j2)
            r = (x - wall_x) * gain
            q1, q2 = torch.where(contact, q1 - n1 * r, q1), torch.where(contact, q2 - n2 * r, q2)
            x = l1 * torch.cos(q1) + l2 * torch.cos(q1 + q2)
        s12 = torch.sin(q1 + q2)
        j1, j2 = -l1 * torch.sin(q1) - l2 * s12, -l2 * s12
        n1, n2, gain = self._impulse(q2, j1, j2)
        vx = j1 * w1 + j2 * w2
        push = contact & (vx > 0.0)
        v = vx * gain
        return (
            q1,
            q2,
            torch.where(push, w1 - n1 * v, w1),
            torch.where(push, w2 - n2 * v, w2),
            contact,
        )

    def _impulse(self, q2, j1, j2):
        """``n = M^-1 J^T`` and ``1 / (J M^-1 J^T)`` for the row ``J = (j1, j2)``."""
        m11, m12, m22 = self.mass(q2)
        det = m11 * m22 - m12 * m12
        n1 = (m22 * j1 - m12 * j2) / det
        n2 = (m11 * j2 - m12 * j1) / det
        return n1, n2, 1.0 / (j1 * n1 + j2 * n2)


# --------------------------------------------------------------------------- simulate
def _draw(seed: int, first: int, num: int, steps: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-trial phase ``(num,)`` and standard-normal noise ``(num, steps - 1, 2)``."""
    phase = torch.empty(num, dtype=DTYPE)
    noise = torch.zeros(num, max(steps - 1, 0), 2, dtype=DTYPE)
    blocks = -(-(steps - 1) // NOISE_BLOCK)
    for j in range(num):
        gen = trial_generator(seed, first + j)
        phase[j] = torch.rand(1, generator=gen, dtype=DTYPE)[0]
        if blocks:
            draws = [
                torch.randn(2 * NOISE_BLOCK, generator=gen, dtype=DTYPE) for _ in range(blocks)
            ]
            noise[j] = torch.cat(draws).reshape(-1, 2)[: steps - 1]
    return phase, noise


def simulate_arm(arm: TwoLinkArm, controller: ReachController | None, **kwargs: Any):
    """Deprecated: ``goalbayes.sim.simulate(arm, controller, ...)``, the one entry point for
    every body (the same numbers; keywords as :func:`_simulate_arm`'s)."""
    warnings.warn(
        "simulate_arm is deprecated; use goalbayes.sim.simulate(arm, controller, ...)",
        DeprecationWarning,
        stacklevel=2,
    )
    return _simulate_arm(arm, controller, **kwargs)


def _simulate_arm(
    arm: TwoLinkArm,
    controller: ReachController | None,
    *,
    duration: float = 60.0,
    num_trials: int = 1,
    seed: int = 0,
    first_trial: int = 0,
    drop: float = 0.0,
    initial_state: tuple[Any, Any] | None = None,
) -> ArmTrajectory:
    """Simulate ``num_trials`` noisy runs of the arm for each goal of the controller.

    Args:
        arm: The :class:`TwoLinkArm`.
        controller: A :class:`ReachController` (its goal may be ``(B,)``), or None for the
            free arm (no control torque).
        duration: Run length (s); ``round(duration / arm.dt)`` samples from time 0.
        num_trials: Trials per goal, ``>= 1``.
        seed: ``>= 0``; trial ``j`` uses the generator of ``(seed, first_trial + j)``.
        first_trial: Index of the first trial, ``>= 0``.
        drop: Seconds removed from the start (``ArmTrajectory.drop``), ``>= 0``.
        initial_state: ``(q, q')`` broadcastable to ``(*batch, 2)``; default: on the
            reference at the trial's random phase (for the free arm: at rest at
            ``q = (0, pi / 2)``). A start with the hand beyond the wall is put on the wall
            by the contact rule (and counts as a contact at sample 0).

    Returns:
        An :class:`ArmTrajectory`; its batch shape is ``(B, num_trials)`` for a batched
        goal and ``(num_trials,)`` otherwise.

    Raises:
        ValueError: naming the argument, for invalid arguments or an unreachable target.
    """
    if not isinstance(arm, TwoLinkArm):
        raise ValueError(f"arm must be a TwoLinkArm, got {type(arm).__name__}")
    if controller is not None and not isinstance(controller, ReachController):
        raise ValueError(
            f"controller must be a ReachController or None, got {type(controller).__name__}"
        )
    dt = arm.dt
    duration = check_real("duration", duration, min=dt)
    drop = check_real("drop", drop, min=0.0)
    n = check_int("num_trials", num_trials, min=1)
    seed = check_int("seed", seed, min=0)
    first_trial = check_int("first_trial", first_trial, min=0)
    steps = max(int(round(duration / dt)), 1)
    batch = controller.batch_size if controller is not None else None
    shape = (batch or 1, n)
    phase, noise = _draw(seed, first_trial, n, steps)
    period = controller.period if controller is not None else 1.0
    offset = phase * period  # (n,)
    if controller is not None:
        q_ref, qd_ref = controller.reference(arm, offset)  # (B?, n, 2)
        q_home, q_goal = controller.endpoints(arm)
        delta = (q_goal - q_home).reshape(-1, 1, 2).expand(shape[0], 1, 2)
        q0, qd0 = torch.broadcast_to(q_ref, (*shape, 2)), torch.broadcast_to(qd_ref, (*shape, 2))
    else:
        q0 = torch.broadcast_to(torch.tensor([0.0, math.pi / 2], dtype=DTYPE), (*shape, 2))
        qd0 = torch.zeros(*shape, 2, dtype=DTYPE)
    if initial_state is not None:
        q0, qd0 = _initial(initial_state, shape, batch)
    plant = _Plant.of(arm)
    sig1, sig2 = arm.noise_std
    eps1, eps2 = (
        noise[..., 0].T.contiguous() * sig1,
        noise[..., 1].T.contiguous() * sig2,
    )  # (steps-1, n)
    q_hist = torch.empty(steps, *shape, 2, dtype=DTYPE)
    w_hist = torch.empty_like(q_hist)
    contact = torch.zeros(steps, *shape, dtype=torch.bool)
    q1, q2 = q0[..., 0].clone(), q0[..., 1].clone()
    w1, w2 = qd0[..., 0].clone(), qd0[..., 1].clone()
    if arm.wall_x is not None:  # a start beyond the wall is put on it
        q1, q2, w1, w2, contact[0] = plant.wall(q1, q2, w1, w2, arm.wall_x)
    q_hist[0, ..., 0], q_hist[0, ..., 1] = q1, q2
    w_hist[0, ..., 0], w_hist[0, ..., 1] = w1, w2
    if controller is not None:
        kp = controller.frequency**2
        kd = 2.0 * controller.damping * controller.frequency
        d1, d2 = delta[..., 0], delta[..., 1]  # (B, 1)
        h1, h2 = float(q_home[0]), float(q_home[1])
        s_all = min_jerk_cycle(offset + (torch.arange(steps, dtype=DTYPE) * dt)[:, None], period)[0]
        ref1, ref2 = h1 + d1 * s_all[:, None], h2 + d2 * s_all[:, None]  # (steps, B, n)
    zero = torch.zeros(shape, dtype=DTYPE)
    with torch.no_grad():
        for i in range(steps - 1):
            if controller is not None:
                v1 = kp * (ref1[i] - q1) - kd * w1
                v2 = kp * (ref2[i] - q2) - kd * w2
                m11, m12, m22 = plant.mass(q2)
                f1 = m11 * v1 + m12 * v2 + eps1[i]
                f2 = m12 * v1 + m22 * v2 + eps2[i]
                if plant.g1 or plant.g2:  # gravity compensation
                    g1, g2 = plant.gravity(q1, q2)
                    f1, f2 = f1 + g1, f2 + g2
            else:
                f1, f2 = zero + eps1[i], zero + eps2[i]
            q1, q2, w1, w2 = plant.rk4(q1, q2, w1, w2, f1, f2, dt)
            if arm.wall_x is not None:
                q1, q2, w1, w2, contact[i + 1] = plant.wall(q1, q2, w1, w2, arm.wall_x)
            q_hist[i + 1, ..., 0], q_hist[i + 1, ..., 1] = q1, q2
            w_hist[i + 1, ..., 0], w_hist[i + 1, ..., 1] = w1, w2

    if not (torch.isfinite(q_hist).all() and torch.isfinite(w_hist).all()):
        raise ValueError(
            "the simulation diverged (NaN or inf states): reduce dt, noise_std or frequency"
        )

    def arrange(x: torch.Tensor) -> torch.Tensor:
        x = x.movedim(0, 2).contiguous()  # (B, n, steps, ...)
        return x if batch is not None else x[0]

    traj = ArmTrajectory(
        time=torch.arange(steps, dtype=DTYPE) * dt,
        q=arrange(q_hist),
        qd=arrange(w_hist),
        contact=arrange(contact),
        offset=offset,
        arm=arm,
        controller=controller,
        meta={"seed": seed, "first_trial": first_trial, "duration": duration},
    )
    return traj.drop(drop) if drop > 0 else traj


def _initial(state: tuple[Any, Any], shape: tuple[int, int], batch: int | None):
    if len(state) != 2:
        raise ValueError("initial_state must be a pair (q, qd)")
    out = []
    want = (*shape, 2) if batch is not None else (shape[1], 2)
    for name, v in zip(("q", "qd"), state, strict=True):
        t = torch.as_tensor(v, dtype=DTYPE)
        if not bool(torch.isfinite(t).all()):
            raise ValueError(f"initial_state {name} must be finite")
        try:
            t = torch.broadcast_to(t, want)
        except RuntimeError as exc:
            raise ValueError(
                f"initial_state {name} of shape {tuple(t.shape)} does not broadcast to {want}"
            ) from exc
        out.append(torch.broadcast_to(t, (*shape, 2)).clone())
    return out[0], out[1]

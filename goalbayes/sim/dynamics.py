"""The one step rule of the pendulum: semi-implicit Euler, the barrier clamp, the energy.

Conventions (docs/science.md §3):

* The angle ``theta`` is 0 at the top and ``pi`` at the bottom; ``omega`` is its time
  derivative. The equation of motion is ``m l^2 theta'' - m g l sin(theta) = f + eps``.
* The mechanical energy is ``E = 0.5 m l^2 omega^2 + m g l (cos theta - 1)``, zero at rest
  on top.
* The energy-based controller of Astrom & Furuta is ``f_G = -k (E - E(G, 0)) omega``.
* The infeasible region is the closed wrapped-angle interval ``[-theta_min, theta_min]``
  around the top. A step that would end strictly inside it is stopped at the bound the
  pendulum came from: the angle is clamped to that bound and the velocity set to 0
  (an inelastic collision). ``theta_min = 0`` means no barrier.
* Integration is semi-implicit (symplectic) Euler with step ``dt``; ``eps`` is an
  external torque held for the step (the per-step torque noise of the simulator, or the
  noise plus a constant action in the IRL's MDP).

The rule is written once, in :func:`make_step`, over five primitives (``sin``, ``cos``,
an elementwise ``select``, round-half-to-even and a conditional cosine), and instantiated
for torch tensors (:func:`step`, used by the eager and compiled simulators and by the
IRL's MDP) and for scalars (compiled by numba into :func:`numba_kernel`, the simulator's
fast backend). Both
perform the same operations in the same order; they can differ only in the last ulp of
``sin``/``cos`` (libm against SLEEF).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from goalbayes.sim.body import DTYPE, Controller, EnergyController, Param, Pendulum, ZeroController

__all__ = [
    "StepConstants",
    "energy",
    "make_step",
    "numba_kernel",
    "step",
    "step_constants",
    "wrap_angle",
]


def wrap_angle(theta: Any) -> Any:
    """Angles wrapped to ``[-pi, pi)`` (0 at the top), same shape.

    A torch tensor gives a tensor; anything else a float64 numpy array.
    """
    if isinstance(theta, torch.Tensor):
        return torch.remainder(theta + math.pi, 2.0 * math.pi) - math.pi
    arr = np.asarray(theta, dtype=np.float64)
    return np.remainder(arr + math.pi, 2.0 * math.pi) - math.pi


def energy(theta: Any, omega: Any, mgl: Any, ml2: Any) -> Any:
    """Mechanical energy ``0.5 m l^2 omega^2 + m g l (cos theta - 1)`` (paper eq. 2.2).

    Args:
        theta, omega: Angles (rad) and angular velocities (rad/s), broadcastable.
        mgl: ``m g l``; ml2: ``m l^2`` (scalars or broadcastable arrays).

    Returns:
        Torch tensors give a tensor, numpy input a numpy array, of the broadcast shape.
    """
    cos = torch.cos if isinstance(theta, torch.Tensor) else np.cos
    return 0.5 * ml2 * omega * omega + mgl * (cos(theta) - 1.0)


def make_step(
    sin: Callable, cos: Callable, select: Callable, rint: Callable, cos_where: Callable
) -> Callable[..., tuple[Any, Any, Any, Any]]:
    """The step rule over the given primitives (torch functions, or scalar ones for numba).

    Args:
        sin, cos: Elementwise sine and cosine.
        select: ``select(condition, if_true, if_false)``, elementwise.
        rint: Round half to even.
        cos_where: ``cos_where(condition, theta, other)``: ``cos(theta)`` where
            ``condition`` holds, else ``other`` (the scalar form computes the cosine only
            when needed).

    Returns:
        ``step(theta, omega, cos_theta, eps, mgl, inv_ml2, half_ml2, theta_min, cos_min,
        gain, target, dt) -> (theta_new, omega_new, cos_new, clamped)``; all arguments
        broadcast. ``cos_theta = cos(theta)`` is carried from step to step (one cosine
        per step). ``gain * (target - E) * omega`` is the energy controller's torque
        (``gain = 0`` for none); ``cos_min = cos(theta_min)``. A step ends strictly inside
        the region when ``cos(theta_new) > cos(theta_min)`` (no wrapping needed); it is
        then clamped to the bound on the side it came from, the sign of ``sin(theta)``
        before the step (the region is centred on the top, so the previous angle lies in
        ``[theta_min, pi)`` or ``(-pi, -theta_min]`` modulo 2 pi), on the nearest turn
        ``2 pi round(theta / 2 pi)``, with velocity 0.
    """

    def step_rule(
        theta, omega, cos_theta, eps, mgl, inv_ml2, half_ml2, theta_min, cos_min, gain, target, dt
    ):
        sin_theta = sin(theta)
        energy_now = half_ml2 * omega * omega + mgl * (cos_theta - 1.0)
        torque = gain * (target - energy_now) * omega
        omega_new = omega + (dt * inv_ml2) * (mgl * sin_theta + torque + eps)
        theta_new = theta + dt * omega_new
        cos_new = cos(theta_new)
        clamped = cos_new > cos_min
        bound = select(sin_theta >= 0.0, theta_min, -theta_min)
        turn = rint(theta_new * (0.5 / math.pi)) * (2.0 * math.pi)
        theta_new = select(clamped, turn + bound, theta_new)
        omega_new = select(clamped, 0.0, omega_new)
        cos_new = cos_where(clamped, theta_new, cos_new)
        return theta_new, omega_new, cos_new, clamped

    return step_rule


def _torch_cos_where(condition, theta, other):
    return torch.where(condition, torch.cos(theta), other)


#: The step on torch tensors (vectorised over any broadcast shape).
step = make_step(torch.sin, torch.cos, torch.where, torch.round, _torch_cos_where)


@dataclass(frozen=True)
class StepConstants:
    """Per-batch constants of the step as ``(B, 1)`` float64 tensors (B = 1 unbatched)."""

    mgl: torch.Tensor
    ml2: torch.Tensor
    theta_min: torch.Tensor
    noise_std: torch.Tensor
    gain: torch.Tensor
    target_energy: torch.Tensor

    def step_args(self) -> tuple[torch.Tensor, ...]:
        """``(mgl, inv_ml2, half_ml2, theta_min, cos_min, gain, target)`` for :func:`step`."""
        return (
            self.mgl,
            1.0 / self.ml2,
            0.5 * self.ml2,
            self.theta_min,
            torch.cos(self.theta_min),
            self.gain,
            self.target_energy,
        )


def _col(value: Param, size: int) -> torch.Tensor:
    t = torch.as_tensor(value, dtype=DTYPE)
    return (t.expand(size) if t.ndim == 0 else t).reshape(size, 1).clone()


def step_constants(body: Pendulum, controller: Controller, size: int = 1) -> StepConstants:
    """The :class:`StepConstants` of a body and its controller for a batch of ``size``."""
    m, l_, g = _col(body.mass, size), _col(body.length, size), _col(body.gravity, size)
    mgl = m * g * l_
    if isinstance(controller, EnergyController):
        gain = _col(controller.gain, size)
        target = mgl * (torch.cos(_col(controller.goal, size)) - 1.0)
    elif isinstance(controller, ZeroController):
        gain = torch.zeros(size, 1, dtype=DTYPE)
        target = torch.zeros(size, 1, dtype=DTYPE)
    else:
        raise ValueError(
            f"controller must be an EnergyController or a ZeroController, got {controller!r}"
        )
    return StepConstants(
        mgl=mgl,
        ml2=m * l_ * l_,
        theta_min=_col(body.theta_min, size),
        noise_std=_col(body.noise_std, size),
        gain=gain,
        target_energy=target,
    )


_NUMBA_KERNEL: list[Any] = []
_scalar_step: Any = None  # the scalar step rule, compiled by numba_kernel()


def numba_kernel() -> Callable[..., None]:
    """The whole integration as one numba loop (parallel over trajectories), built lazily.

    The kernel applies the scalar instance of :func:`make_step` at every step. It lives in
    this module so that numba's on-disk cache (keyed by this file) is invalidated whenever
    the step rule changes; compiled once per machine (about a second the first time).

    Returns:
        ``kernel(theta0, omega0, eps, mgl, inv_ml2, half_ml2, theta_min, gain, target,
        dt, th_out, om_out, cl_out)``: ``theta0``/``omega0`` ``(B, N)``, ``eps``
        ``(B, N, steps - 1)``, the constants ``(B,)``, the outputs ``(B, N, steps)``
        filled in place.
    """
    global _scalar_step
    if _NUMBA_KERNEL:
        return _NUMBA_KERNEL[0]
    import numba

    @numba.njit(inline="always")
    def select(condition, if_true, if_false):  # pragma: no cover - compiled
        return if_true if condition else if_false

    @numba.njit(inline="always")
    def cos_where(condition, theta, other):  # pragma: no cover - compiled
        return math.cos(theta) if condition else other

    # A module global, not a closure variable: numba keys its disk cache on the pickled
    # closure variables, and a dispatcher pickles differently in every process.
    _scalar_step = numba.njit(inline="always")(
        make_step(math.sin, math.cos, select, round, cos_where)
    )

    @numba.njit(parallel=True, cache=True)
    def kernel(
        theta0, omega0, eps, mgl, inv_ml2, half_ml2, tmin, gain, target, dt, th_out, om_out, cl_out
    ):  # pragma: no cover - compiled
        size, n = theta0.shape
        steps = th_out.shape[2]
        for flat in numba.prange(size * n):
            b = flat // n
            j = flat % n
            cos_min = math.cos(tmin[b])
            th = theta0[b, j]
            om = omega0[b, j]
            cos = math.cos(th)
            th_out[b, j, 0] = th
            om_out[b, j, 0] = om
            for i in range(steps - 1):
                th, om, cos, clamped = _scalar_step(
                    th,
                    om,
                    cos,
                    eps[b, j, i],
                    mgl[b],
                    inv_ml2[b],
                    half_ml2[b],
                    tmin[b],
                    cos_min,
                    gain[b],
                    target[b],
                    dt,
                )
                th_out[b, j, i + 1] = th
                om_out[b, j, i + 1] = om
                cl_out[b, j, i + 1] = clamped

    _NUMBA_KERNEL.append(kernel)
    return kernel

"""Batched simulator of the controlled single-link pendulum (paper sections 2.3-2.5).

The step rule is :mod:`goalbayes.sim.dynamics`; this module draws the random numbers,
checks the request, and runs the time loop on one of three backends.

* A run of ``duration`` seconds records ``round(duration / dt)`` samples, the initial state
  included, at times ``0, dt, 2 dt, ...``. The paper's 60-s runs with the first 10 s
  dropped keep 5000 samples at ``dt = 0.01``.
* The torque noise ``eps`` is drawn i.i.d. from ``N(0, noise_std^2)`` at every step and
  held for that step (a per-step torque perturbation, as in the paper; it is *not* scaled
  by ``sqrt(dt)``).

Randomness: trial ``j`` of a call with seed ``s`` draws its initial angle and its whole
noise sequence from its own generator, seeded from ``(s, j)``. A trial is therefore the
same whatever batch it is simulated in (any batch of parameters, any ``num_trials``,
any ``first_trial`` split), and all grid points of a parameter batch share the same
random numbers trial by trial (common random numbers), which makes simulated statistics
smooth in the parameters (docs/science.md §3).

Before anything is allocated, :func:`simulate` refuses a step ``dt`` too coarse for the
body or the controller (the explicit part of the step would diverge) and a request whose
arrays would not fit in memory (docs/design.md §2).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch

from goalbayes._memory import available_memory, gib
from goalbayes._validation import check_choice, check_int
from goalbayes.names import BACKENDS, DEFAULT_BACKEND
from goalbayes.sim.body import DTYPE, Controller, EnergyController, Pendulum, _as_param
from goalbayes.sim.dynamics import StepConstants, numba_kernel, step, step_constants
from goalbayes.sim.trajectory import Trajectory

__all__ = [
    "BACKENDS",
    "NOISE_BLOCK",
    "check_step_size",
    "simulation_bytes",
    "simulate_pendulum",
    "trial_generator",
]

COMPILE_CHUNK = 20
NOISE_BLOCK = 1024

#: ``dt * sqrt(g / l)`` above this is refused: at most ~1/30 of a small swing's period
#: (2 pi sqrt(l / g)) per step; the paper's dt = 0.01 s with l = 1 m gives 0.031.
MAX_BODY_STEP = 0.2
#: ``dt * gain * 4 g / l`` above this is refused. The controller relaxes the energy at the
#: rate ``gain * omega^2`` with ``omega^2 <= 4 g / l`` near the target energy, an explicit
#: Euler update stable below 2; measured divergence (NaN) from about 3 (gain 1: dt >= 0.1 s).
MAX_CONTROL_STEP = 2.0
#: The per-step velocity kick of the noise, ``dt * noise_std / (m l^2)``, may be at most
#: this many times the speed scale ``sqrt(g / l)`` of the body.
MAX_NOISE_KICK = 2.0
#: Bytes per sample of one trajectory: theta, omega, noise (float64), clamp (bool) and the
#: backends' working copies (noise scaled to torques, time-major histories).
BYTES_PER_SAMPLE = 8 * 6 + 2


def trial_generator(seed: int, trial: int) -> torch.Generator:
    """The torch generator of trial ``trial`` of a run seeded with ``seed``.

    Seeds are derived through :class:`numpy.random.SeedSequence` from ``(seed, trial)`` so
    that neighbouring seeds and trials give independent streams.
    """
    state = np.random.SeedSequence([int(seed), int(trial)]).generate_state(2, np.uint32)
    gen = torch.Generator()
    gen.manual_seed(int(state[0]) << 32 | int(state[1]))
    return gen


def _draw_trials(seed: int, first: int, num: int, steps: int):
    """Per-trial uniform, sign and standard-normal noise, shapes ``(num,)`` and ``(num, steps-1)``.

    The noise is drawn in fixed blocks of :data:`NOISE_BLOCK` values, so a shorter run is
    exactly a prefix of a longer one with the same seed (torch's sampler may order its
    output differently for different request sizes).
    """
    u = torch.empty(num, dtype=DTYPE)
    sign = torch.empty(num, dtype=DTYPE)
    noise = torch.empty(num, max(steps - 1, 0), dtype=DTYPE)
    blocks = -(-(steps - 1) // NOISE_BLOCK)
    for j in range(num):
        gen = trial_generator(seed, first + j)
        draws = torch.rand(2, generator=gen, dtype=DTYPE)
        u[j] = draws[0]
        sign[j] = 1.0 if draws[1] < 0.5 else -1.0
        if blocks:
            stream = [torch.randn(NOISE_BLOCK, generator=gen, dtype=DTYPE) for _ in range(blocks)]
            noise[j] = torch.cat(stream)[: steps - 1]
    return u, sign, noise


# --------------------------------------------------------------------------- backends
def _run_chunk(theta, omega, cos_theta, eps, *args):
    """Integrate ``eps.shape[0]`` steps; returns the stacked states after each step.

    ``args`` are :meth:`StepConstants.step_args` and ``dt``.
    """
    thetas, omegas, clamps = [], [], []
    for i in range(eps.shape[0]):
        theta, omega, cos_theta, clamped = step(theta, omega, cos_theta, eps[i], *args)
        thetas.append(theta)
        omegas.append(omega)
        clamps.append(clamped)
    return torch.stack(thetas), torch.stack(omegas), torch.stack(clamps)


_COMPILED: dict[int, Any] = {}


def _compiled_chunk():
    """``_run_chunk`` through ``torch.compile`` (inductor), built once per process."""
    if COMPILE_CHUNK not in _COMPILED:
        _COMPILED[COMPILE_CHUNK] = torch.compile(_run_chunk, dynamic=False, fullgraph=True)
    return _COMPILED[COMPILE_CHUNK]


def _integrate_torch(theta0, omega0, eps, args, dt, steps, backend):
    """Time loop in torch (eager: one step at a time; compiled: fused chunks of steps).

    Returns ``(theta, omega, clamped)`` histories shaped ``(size, n, steps)``.
    """
    size, n = theta0.shape
    theta_hist = torch.empty(steps, size, n, dtype=DTYPE)
    omega_hist = torch.empty_like(theta_hist)
    clamp_hist = torch.zeros(steps, size, n, dtype=torch.bool)
    theta_hist[0], omega_hist[0] = theta0, omega0
    theta, omega, cos_theta = theta0, omega0, torch.cos(theta0)
    fn = _compiled_chunk() if backend == "compiled" else None
    i = 0
    while i < steps - 1:
        if fn is None:
            theta, omega, cos_theta, clamped = step(theta, omega, cos_theta, eps[i], *args, dt)
            theta_hist[i + 1], omega_hist[i + 1], clamp_hist[i + 1] = theta, omega, clamped
            i += 1
            continue
        k = min(COMPILE_CHUNK, steps - 1 - i)
        run = fn if k == COMPILE_CHUNK else _run_chunk  # the ragged tail runs eagerly
        th, om, cl = run(theta, omega, cos_theta, eps[i : i + k], *args, dt)
        theta_hist[i + 1 : i + 1 + k], omega_hist[i + 1 : i + 1 + k] = th, om
        clamp_hist[i + 1 : i + 1 + k] = cl
        theta, omega, cos_theta = th[-1], om[-1], torch.cos(th[-1])
        i += k
    return tuple(x.permute(1, 2, 0).contiguous() for x in (theta_hist, omega_hist, clamp_hist))


def _integrate_numba(theta0, omega0, noise, p: StepConstants, dt, steps):
    """The numba kernel on numpy arrays; returns ``(size, n, steps)`` torch histories."""
    size, n = theta0.shape
    eps = (noise[None] * p.noise_std[..., None]).numpy()  # (size, n, steps-1)
    th = np.empty((size, n, steps))
    om = np.empty((size, n, steps))
    cl = np.zeros((size, n, steps), dtype=np.bool_)
    cols = [
        np.ascontiguousarray(v.reshape(-1).numpy())
        for v in (p.mgl, 1.0 / p.ml2, 0.5 * p.ml2, p.theta_min, p.gain, p.target_energy)
    ]
    numba_kernel()(
        np.ascontiguousarray(theta0.numpy()),
        np.ascontiguousarray(omega0.numpy()),
        np.ascontiguousarray(eps),
        *cols,
        float(dt),
        th,
        om,
        cl,
    )
    return torch.from_numpy(th), torch.from_numpy(om), torch.from_numpy(cl)


# --------------------------------------------------------------------------- checks
def _max(value: Any) -> float:
    return float(torch.as_tensor(value, dtype=DTYPE).max())


def _min(value: Any) -> float:
    return float(torch.as_tensor(value, dtype=DTYPE).min())


def check_step_size(body: Pendulum, controller: Controller, dt: float) -> None:
    """Refuse a step ``dt`` (s) too coarse for the body or the controller, or parameters
    whose products overflow.

    Three conditions, each over every grid point of a batched body or controller:
    ``dt sqrt(g / l) <= MAX_BODY_STEP`` (the body's time scale), ``dt gain 4 g / l <=
    MAX_CONTROL_STEP`` (the energy controller's relaxation) and ``dt noise_std / (m l^2)
    <= MAX_NOISE_KICK sqrt(g / l)`` (the noise's velocity kick per step), plus finite
    ``m g l``, ``m l^2`` and ``1 / (m l^2)``.

    Raises:
        ValueError: naming the parameter and the largest ``dt`` (or value) that would do.
    """
    m, l_, g = (torch.as_tensor(v, dtype=DTYPE) for v in (body.mass, body.length, body.gravity))
    with np.errstate(all="ignore"):
        mgl, ml2 = m * g * l_, m * l_ * l_
        inv_ml2 = 1.0 / ml2
    if not all(torch.isfinite(x).all() for x in (mgl, ml2, inv_ml2)):
        raise ValueError(
            "mass, length and gravity overflow in m g l, m l^2 or 1 / (m l^2); use SI values of a "
            "physical pendulum (e.g. mass 1 kg, length 1 m)"
        )
    rate = torch.sqrt(g / l_)  # 1/s; 0 without gravity
    worst = _max(rate)
    if dt * worst > MAX_BODY_STEP:
        raise ValueError(
            f"dt={dt:g} s is too coarse for the body (time scale sqrt(l/g) = {1 / worst:.3g} s);"
            f" use dt <= {MAX_BODY_STEP / worst:.3g} s"
        )
    if isinstance(controller, EnergyController):
        gain_rate = torch.as_tensor(controller.gain, dtype=DTYPE) * 4.0 * g / l_
        worst_gain = _max(gain_rate)
        if dt * worst_gain > MAX_CONTROL_STEP:
            raise ValueError(
                f"gain={_max(controller.gain):g} with dt={dt:g} s makes the energy controller "
                f"diverge (dt * gain * 4 g / l = {dt * worst_gain:.3g} > {MAX_CONTROL_STEP:g});"
                f" use dt <= {MAX_CONTROL_STEP / worst_gain:.3g} s or a smaller gain"
            )
    kick = dt * torch.as_tensor(body.noise_std, dtype=DTYPE) * inv_ml2
    scale = torch.clamp(rate, min=1.0)
    if not torch.isfinite(kick).all() or bool((kick > MAX_NOISE_KICK * scale).any()):
        raise ValueError(
            f"noise_std={_max(body.noise_std):g} N m changes the speed by "
            f"{_max(kick):.3g} rad/s per step, more than {MAX_NOISE_KICK:g} x the body's "
            f"speed scale sqrt(g/l); use a smaller noise_std or dt"
        )


def simulation_bytes(batch: int, num_trials: int, steps: int) -> int:
    """Estimated peak memory (bytes) of :func:`simulate` for ``batch x num_trials x steps``."""
    return int(batch) * int(num_trials) * int(steps) * BYTES_PER_SAMPLE


def _memory_limit() -> int:
    """Half of the memory available now (bytes), the most one simulation may take."""
    return available_memory() // 2


def _check_size(batch: int, num_trials: int, steps: int, dt: float) -> None:
    """Refuse, before allocating, a simulation that would not fit in memory."""
    need, limit = simulation_bytes(batch, num_trials, steps), _memory_limit()
    if need <= limit:
        return
    fit_trials = limit // simulation_bytes(batch, 1, steps)
    fit_steps = limit // simulation_bytes(batch, num_trials, 1)
    options = []
    if fit_trials >= 1:
        options.append(f"num_trials <= {fit_trials}")
    if fit_steps >= 2:
        options.append(f"duration <= {fit_steps * dt:.3g} s")
    what = " or ".join(options) if options else "a smaller batch"
    raise ValueError(
        f"simulate would need about {gib(need)} ({batch} x {num_trials} trials x "
        f"{steps} steps) but at most {gib(limit)} may be used here; {what} would fit"
    )


def _initial_state(initial_state, batch, size, n):
    if len(initial_state) != 2:
        raise ValueError("initial_state must be a pair (theta, omega)")
    shape = (size, n)
    out = []
    for name, v in zip(("theta", "omega"), initial_state, strict=True):
        t = torch.as_tensor(v, dtype=DTYPE)
        if not torch.isfinite(t).all():
            raise ValueError(f"initial_state {name} must be finite")
        try:
            t = torch.broadcast_to(t, (n,) if batch is None else shape)
        except RuntimeError as exc:
            want = f"({n},)" if batch is None else f"({size}, {n})"
            raise ValueError(
                f"initial_state {name} of shape {tuple(t.shape)} does not broadcast to {want}"
            ) from exc
        out.append(torch.broadcast_to(t, shape).clone())
    return out


# --------------------------------------------------------------------------- simulate
def simulate_pendulum(
    body: Pendulum,
    controller: Controller,
    *,
    duration: float = 60.0,
    dt: float = 0.01,
    num_trials: int = 1,
    seed: int = 0,
    initial_state: tuple[Any, Any] | None = None,
    first_trial: int = 0,
    backend: str = DEFAULT_BACKEND,
) -> Trajectory:
    """Simulate a grid of pendulums times ``num_trials`` noisy trials (what
    :func:`goalbayes.sim.simulate` runs for a :class:`Pendulum`).

    Args:
        body: The :class:`Pendulum`; any parameter may be a 1-D tensor of length B.
        controller: :class:`EnergyController` (its goal/gain may be 1-D of length B) or
            :class:`ZeroController`.
        duration: Length of the run (s); ``round(duration / dt)`` samples are recorded.
        dt: Integration step (s), > 0 and fine enough for the body and controller (see
            :func:`check_step_size`).
        num_trials: Number of independent trials per parameter value.
        seed: Non-negative integer; trial ``j`` uses the stream of ``(seed, j)``.
        initial_state: ``(theta, omega)``: scalars or tensors broadcastable to
            ``(num_trials,)`` (unbatched) or ``(B, num_trials)``. ``None`` draws the
            paper's start: ``omega = 0`` and ``theta`` uniform on ``+-[theta_min, pi)``.
        first_trial: Index of the first trial; ``simulate_pendulum(..., num_trials=5,
            first_trial=5)`` reproduces trials 5-9 of a 10-trial call exactly.
        backend: ``"numba"`` (default: the whole time loop in one compiled kernel,
            parallel over trajectories; about a second to compile once, cached on disk),
            ``"eager"`` (plain torch, vectorised over the batch, the loop over time in
            Python; the tested reference) or ``"compiled"`` (chunks of steps fused by
            ``torch.compile``: a one-off compilation of tens of seconds per batch shape).
            Backends agree to rounding (about 1e-13 over 60 s); each is bit-for-bit
            deterministic on its own.

    Returns:
        A :class:`Trajectory`; arrays have shape ``(B, num_trials, steps)`` when any
        parameter is batched and ``(num_trials, steps)`` otherwise.

    Raises:
        ValueError: for invalid arguments, naming the argument and the expected value; for
            a ``dt`` too coarse for the body or controller; for a request that would not
            fit in memory (before allocating; the message says what would fit); and if the
            integration nevertheless produced NaN or inf.
    """
    if not isinstance(body, Pendulum):
        raise ValueError(f"body must be a Pendulum, got {type(body).__name__}")
    if not isinstance(controller, Controller):
        raise ValueError(f"controller must be a Controller, got {type(controller).__name__}")
    dt = float(_as_param("dt", dt, low=0.0, low_open=True, expected="a float > 0"))
    duration = float(_as_param("duration", duration, low=dt, expected=f">= dt ({dt})"))
    n = check_int("num_trials", num_trials, min=1)
    seed = check_int("seed", seed, min=0)
    first_trial = check_int("first_trial", first_trial, min=0)
    check_choice("backend", backend, BACKENDS)

    sizes = {"body": body.batch_size, "controller": controller.batch_size}
    batch = None
    for name, b in sizes.items():
        if b is not None:
            if batch is not None and b != batch:
                raise ValueError(
                    f"{name} parameters have batch length {b} but the body's have {batch}: "
                    "every 1-D parameter must have the same length B"
                )
            batch = b
    size = batch or 1
    check_step_size(body, controller, dt)
    steps = max(int(round(duration / dt)), 1)
    _check_size(size, n, steps, dt)
    p = step_constants(body, controller, size)

    u, sign, noise = _draw_trials(seed, first_trial, n, steps)
    if initial_state is None:
        theta0 = sign * (p.theta_min + u * (math.pi - p.theta_min))  # (size, n)
        omega0 = torch.zeros(size, n, dtype=DTYPE)
    else:
        theta0, omega0 = _initial_state(initial_state, batch, size, n)

    with torch.no_grad():
        if backend == DEFAULT_BACKEND:
            theta_h, omega_h, clamp_h = _integrate_numba(theta0, omega0, noise, p, dt, steps)
        else:
            eps = (noise.T[:, None, :] * p.noise_std[None]).contiguous()  # (steps-1, size, n)
            theta_h, omega_h, clamp_h = _integrate_torch(
                theta0, omega0, eps, p.step_args(), dt, steps, backend
            )
    # numpy's check: torch.isfinite(...).all() costs ~10x more on these (B, n, steps) arrays
    if not (np.isfinite(theta_h.numpy()).all() and np.isfinite(omega_h.numpy()).all()):
        raise ValueError(
            "the simulation diverged (NaN or inf states): the parameters are outside the "
            "range the integrator handles; reduce dt, noise_std or gain"
        )

    def arrange(x: torch.Tensor) -> torch.Tensor:
        return x if batch is not None else x[0]

    return Trajectory(
        time=torch.arange(steps, dtype=DTYPE) * dt,
        theta=arrange(theta_h),
        omega=arrange(omega_h),
        clamped=arrange(clamp_h),
        body=body,
        controller=controller,
        dt=dt,
        meta={"seed": seed, "first_trial": first_trial, "duration": duration},
    )

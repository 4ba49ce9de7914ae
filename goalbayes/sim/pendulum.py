"""Batched torch simulator of the controlled single-link pendulum (paper sections 2.3-2.5).

Conventions (docs/science.md §3):

* The angle ``theta`` is 0 at the top and ``pi`` at the bottom; ``omega`` is its time
  derivative. The equation of motion is ``m l^2 theta'' - m g l sin(theta) = f + eps``.
* The mechanical energy is ``E = 0.5 m l^2 omega^2 + m g l (cos theta - 1)``, zero at rest
  on top.
* The energy-based controller of Astrom & Furuta is ``f_G = -k (E - E(G, 0)) omega``
  (``k = 1`` in the paper).
* The infeasible region is the closed wrapped-angle interval ``[-theta_min, theta_min]``
  around the top. A step that would end strictly inside it is stopped at the bound the
  pendulum came from: the angle is clamped to that bound and the velocity set to 0
  (an inelastic collision). ``theta_min = 0`` means no barrier.
* Integration is semi-implicit (symplectic) Euler with step ``dt``; the torque noise ``eps``
  is drawn i.i.d. from ``N(0, noise_std^2)`` at every step and held for that step (a
  per-step torque perturbation, as in the paper; it is *not* scaled by ``sqrt(dt)``).
* A run of ``duration`` seconds records ``round(duration / dt)`` samples, the initial state
  included, at times ``0, dt, 2 dt, ...``. The paper's 60-s runs with the first 10 s
  dropped keep 5000 samples at ``dt = 0.01``.

Randomness: trial ``j`` of a call with seed ``s`` draws its initial angle and its whole
noise sequence from its own generator, seeded from ``(s, j)``. A trial is therefore the
same whatever batch it is simulated in (any batch of parameters, any ``num_trials``,
any ``first_trial`` split), and all grid points of a parameter batch share the same
random numbers trial by trial (common random numbers), which makes simulated statistics
smooth in the parameters.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

__all__ = [
    "Controller",
    "EnergyController",
    "Pendulum",
    "Trajectory",
    "ZeroController",
    "degree_of_optimality",
    "reward_swing_up",
    "reward_swing_up_no_hit",
    "simulate",
    "trial_generator",
]

Param = float | torch.Tensor
DTYPE = torch.float64


# --------------------------------------------------------------------------- validation
def _as_param(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    expected: str,
) -> Param:
    """Validate a scalar or 1-D parameter; return a float or a 1-D float64 tensor."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number ({expected}), got a bool")
    if isinstance(value, (int, float, np.floating, np.integer)):
        arr = torch.tensor(float(value), dtype=DTYPE)
    else:
        try:
            arr = torch.as_tensor(
                np.asarray(value, dtype=np.float64)
                if not isinstance(value, torch.Tensor)
                else value
            ).to(DTYPE)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be a number or a 1-D tensor ({expected})") from exc
    if arr.ndim > 1:
        raise ValueError(
            f"{name} must be a scalar or a 1-D tensor of length B, got shape {tuple(arr.shape)}"
        )
    if arr.ndim == 1 and arr.numel() == 0:
        raise ValueError(f"{name} must not be empty")
    if not torch.isfinite(arr).all():
        raise ValueError(f"{name} must be finite ({expected}), got {value!r}")
    if low is not None:
        bad = (arr <= low) if low_open else (arr < low)
        if bad.any():
            raise ValueError(f"{name} must be {expected}, got {value!r}")
    if high is not None:
        bad = (arr >= high) if high_open else (arr > high)
        if bad.any():
            raise ValueError(f"{name} must be {expected}, got {value!r}")
    return float(arr) if arr.ndim == 0 else arr.detach().clone()


def _param_to_json(value: Param) -> float | list[float]:
    return value.tolist() if isinstance(value, torch.Tensor) else float(value)


def _batch_size(named: Mapping[str, Param]) -> int | None:
    """The common length B of the 1-D parameters, or None when all are scalars."""
    size: int | None = None
    first = ""
    for name, value in named.items():
        if isinstance(value, torch.Tensor):
            n = int(value.shape[0])
            if size is None:
                size, first = n, name
            elif n != size:
                raise ValueError(
                    f"{name} has batch length {n} but {first} has {size}: every 1-D "
                    "parameter must have the same length B"
                )
    return size


class _ParamsMixin:
    """Equality, JSON and batch helpers shared by the body and the controllers."""

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": type(self).__name__}
        for f in fields(self):  # type: ignore[arg-type]
            out[f.name] = _param_to_json(getattr(self, f.name))
        return out

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self.to_dict() == other.to_dict()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    @property
    def batch_size(self) -> int | None:
        """Length B of the batched (1-D) parameters, None when every parameter is scalar."""
        return _batch_size({f.name: getattr(self, f.name) for f in fields(self)})  # type: ignore[arg-type]


# --------------------------------------------------------------------------- body
@dataclass(frozen=True, eq=False)
class Pendulum(_ParamsMixin):
    """Physical parameters of a pendulum; each may be a float or a 1-D tensor of length B.

    Args:
        mass: Point mass ``m > 0`` (kg).
        length: Link length ``l > 0`` (m).
        gravity: Gravitational acceleration ``g >= 0`` (m/s^2); the paper uses 9.8.
        theta_min: Half-width of the infeasible region around the top, in ``[0, pi)``;
            0 means no barrier. The paper's swing-up-no-hit task uses ``pi / 8``.
        noise_std: Standard deviation ``sigma >= 0`` of the per-step torque noise.

    Raises:
        ValueError: naming the parameter, when a value is non-finite, out of range, of
            rank > 1, or when 1-D parameters disagree in length.
    """

    mass: Param = 1.0
    length: Param = 1.0
    gravity: Param = 9.8
    theta_min: Param = 0.0
    noise_std: Param = 1.0

    def __post_init__(self) -> None:
        checks = {
            "mass": dict(low=0.0, low_open=True, expected="> 0"),
            "length": dict(low=0.0, low_open=True, expected="> 0"),
            "gravity": dict(low=0.0, expected=">= 0"),
            "theta_min": dict(low=0.0, high=math.pi, high_open=True, expected="in [0, pi)"),
            "noise_std": dict(low=0.0, expected=">= 0"),
        }
        for name, kw in checks.items():
            object.__setattr__(self, name, _as_param(name, getattr(self, name), **kw))
        _ = self.batch_size  # validates matching lengths

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Pendulum:
        kw = {
            k: (torch.tensor(v, dtype=DTYPE) if isinstance(v, list) else v)
            for k, v in data.items()
            if k != "type"
        }
        return cls(**kw)

    def replace(self, **changes: Any) -> Pendulum:
        """A copy with some parameters changed (validated again)."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        kw.update(changes)
        return Pendulum(**kw)


# --------------------------------------------------------------------------- controllers
class Controller(_ParamsMixin):
    """A state-feedback torque law ``f(theta, omega)``; the simulator fuses each known law
    into its step, so subclasses are frozen parameter dataclasses."""

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> Controller:
        kind = data.get("type")
        kw = {
            k: (torch.tensor(v, dtype=DTYPE) if isinstance(v, list) else v)
            for k, v in data.items()
            if k != "type"
        }
        if kind == "EnergyController":
            return EnergyController(**kw)
        if kind == "ZeroController":
            return ZeroController()
        raise ValueError(f"unknown controller type {kind!r}")


@dataclass(frozen=True, eq=False)
class EnergyController(Controller):
    """Energy-based swing-up controller ``f_G = -gain * (E - E(G, 0)) * omega`` (paper eq. 2.3).

    Args:
        goal: Goal angle ``G`` (rad), a float or a 1-D tensor of length B. The target
            energy ``E(G, 0) = m g l (cos G - 1)`` is that of rest at angle ``G``.
        gain: Non-negative gain ``k``; the paper uses 1.
    """

    goal: Param = 0.0
    gain: Param = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "goal", _as_param("goal", self.goal, expected="a finite angle"))
        object.__setattr__(self, "gain", _as_param("gain", self.gain, low=0.0, expected=">= 0"))
        _ = self.batch_size


@dataclass(frozen=True, eq=False)
class ZeroController(Controller):
    """No control input: the free (possibly noisy) pendulum."""


# --------------------------------------------------------------------------- physics
@dataclass
class _Physics:
    """Per-batch constants as ``(B, 1)`` tensors (B = 1 for an unbatched call)."""

    mgl: torch.Tensor
    ml2: torch.Tensor
    theta_min: torch.Tensor
    noise_std: torch.Tensor
    gain: torch.Tensor
    target_energy: torch.Tensor
    controlled: bool


def _col(value: Param, size: int) -> torch.Tensor:
    t = torch.as_tensor(value, dtype=DTYPE)
    return (t.expand(size) if t.ndim == 0 else t).reshape(size, 1).clone()


def _physics(body: Pendulum, controller: Controller, size: int) -> _Physics:
    m, l, g = _col(body.mass, size), _col(body.length, size), _col(body.gravity, size)
    mgl = m * g * l
    if isinstance(controller, EnergyController):
        goal = _col(controller.goal, size)
        gain = _col(controller.gain, size)
        target = mgl * (torch.cos(goal) - 1.0)
        controlled = True
    elif isinstance(controller, ZeroController):
        gain = torch.zeros(size, 1, dtype=DTYPE)
        target = torch.zeros(size, 1, dtype=DTYPE)
        controlled = False
    else:
        raise ValueError(
            f"controller must be an EnergyController or a ZeroController, got {controller!r}"
        )
    return _Physics(
        mgl=mgl,
        ml2=m * l * l,
        theta_min=_col(body.theta_min, size),
        noise_std=_col(body.noise_std, size),
        gain=gain,
        target_energy=target,
        controlled=controlled,
    )


def wrap_angle(theta: torch.Tensor) -> torch.Tensor:
    """Wrap angles to ``[-pi, pi)``."""
    return torch.remainder(theta + math.pi, 2.0 * math.pi) - math.pi


def _energy(theta, omega, mgl, ml2):
    return 0.5 * ml2 * omega * omega + mgl * (torch.cos(theta) - 1.0)


def _step(theta, omega, eps, mgl, inv_ml2, half_ml2, theta_min, gain, target, dt: float):
    """One semi-implicit Euler step with the barrier; all tensors broadcast to ``(B, N)``.

    Returns the new ``(theta, omega, clamped)``. A step ends strictly inside the region
    when ``cos(theta_new) > cos(theta_min)`` (no wrapping needed); it is then clamped to
    the bound on the side it came from, the sign of ``sin(theta)`` before the step (the
    region is centred on the top, so the previous angle lies in ``[theta_min, pi)`` or
    ``(-pi, -theta_min]`` modulo 2 pi), on the nearest turn ``2 pi round(theta / 2 pi)``.
    """
    sin = torch.sin(theta)
    energy = half_ml2 * omega * omega + mgl * (torch.cos(theta) - 1.0)
    torque = gain * (target - energy) * omega
    omega_new = omega + (dt * inv_ml2) * (mgl * sin + torque + eps)
    theta_new = theta + dt * omega_new
    clamped = torch.cos(theta_new) > torch.cos(theta_min)
    bound = torch.where(sin >= 0.0, theta_min, -theta_min)
    turn = torch.round(theta_new * (0.5 / math.pi)) * (2.0 * math.pi)
    theta_new = torch.where(clamped, turn + bound, theta_new)
    omega_new = torch.where(clamped, 0.0, omega_new)
    return theta_new, omega_new, clamped


def _run_chunk(theta, omega, eps, mgl, inv_ml2, half_ml2, theta_min, gain, target, dt: float):
    """Integrate ``eps.shape[0]`` steps; returns the stacked states after each step."""
    thetas, omegas, clamps = [], [], []
    for i in range(eps.shape[0]):
        theta, omega, clamped = _step(
            theta, omega, eps[i], mgl, inv_ml2, half_ml2, theta_min, gain, target, dt
        )
        thetas.append(theta)
        omegas.append(omega)
        clamps.append(clamped)
    return torch.stack(thetas), torch.stack(omegas), torch.stack(clamps)


BACKENDS = ("eager", "compiled", "numba")
_COMPILED: dict[int, Any] = {}
COMPILE_CHUNK = 20


def _compiled_chunk():
    """``_run_chunk`` through ``torch.compile`` (inductor), built once per process."""
    if COMPILE_CHUNK not in _COMPILED:
        _COMPILED[COMPILE_CHUNK] = torch.compile(_run_chunk, dynamic=False, fullgraph=True)
    return _COMPILED[COMPILE_CHUNK]


_NUMBA_KERNEL: list[Any] = []


def _numba_kernel():
    """The whole integration as one numba loop (parallel over trajectories), built lazily.

    Same equations and order of operations as :func:`_step`; compiled once per machine
    and cached on disk by numba (about a second the first time).
    """
    if _NUMBA_KERNEL:
        return _NUMBA_KERNEL[0]
    import numba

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
                sin = math.sin(th)
                energy = half_ml2[b] * om * om + mgl[b] * (cos - 1.0)
                torque = gain[b] * (target[b] - energy) * om
                om = om + (dt * inv_ml2[b]) * (mgl[b] * sin + torque + eps[b, j, i])
                th = th + dt * om
                cos = math.cos(th)
                if cos > cos_min:
                    bound = tmin[b] if sin >= 0.0 else -tmin[b]
                    th = round(th * (0.5 / math.pi)) * (2.0 * math.pi) + bound
                    om = 0.0
                    cos = math.cos(th)
                    cl_out[b, j, i + 1] = True
                th_out[b, j, i + 1] = th
                om_out[b, j, i + 1] = om

    _NUMBA_KERNEL.append(kernel)
    return kernel


# --------------------------------------------------------------------------- randomness
def trial_generator(seed: int, trial: int) -> torch.Generator:
    """The torch generator of trial ``trial`` of a run seeded with ``seed``.

    Seeds are derived through :class:`numpy.random.SeedSequence` from ``(seed, trial)`` so
    that neighbouring seeds and trials give independent streams.
    """
    state = np.random.SeedSequence([int(seed), int(trial)]).generate_state(2, np.uint32)
    gen = torch.Generator()
    gen.manual_seed(int(state[0]) << 32 | int(state[1]))
    return gen


NOISE_BLOCK = 1024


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


# --------------------------------------------------------------------------- trajectory
@dataclass(frozen=True, eq=False)
class Trajectory:
    """Simulated states of one call to :func:`simulate`.

    Shapes: ``batch = (B, num_trials)`` for a batched call and ``(num_trials,)`` otherwise;
    ``steps`` samples in time.

    Attributes:
        time: ``(steps,)`` sample times (s).
        theta: ``(*batch, steps)`` unwrapped angle (rad).
        omega: ``(*batch, steps)`` angular velocity (rad/s).
        clamped: ``(*batch, steps)`` True where the sample was clamped at a bound.
        body: The :class:`Pendulum` simulated.
        controller: The :class:`Controller` used.
        dt: Time step (s).
    """

    time: torch.Tensor
    theta: torch.Tensor
    omega: torch.Tensor
    clamped: torch.Tensor
    body: Pendulum
    controller: Controller
    dt: float
    meta: dict[str, Any] = field(default_factory=dict)

    # -- shape ---------------------------------------------------------------
    @property
    def batch_shape(self) -> tuple[int, ...]:
        return tuple(self.theta.shape[:-1])

    @property
    def num_steps(self) -> int:
        return int(self.theta.shape[-1])

    @property
    def batched(self) -> bool:
        return self.theta.ndim == 3

    def _bcast(self, value: Param) -> torch.Tensor:
        """A body parameter shaped to broadcast against ``theta``."""
        t = torch.as_tensor(value, dtype=DTYPE)
        if t.ndim == 0:
            return t
        return t.reshape(-1, *([1] * (self.theta.ndim - 1)))

    # -- derived -------------------------------------------------------------
    @property
    def hits(self) -> torch.Tensor:
        """``(*batch,)`` number of barrier collisions (a clamp not preceded by one)."""
        c = self.clamped
        prev = torch.cat([torch.zeros_like(c[..., :1]), c[..., :-1]], dim=-1)
        return (c & ~prev).sum(-1)

    @property
    def wrapped_theta(self) -> torch.Tensor:
        """Angle wrapped to ``[-pi, pi)``, same shape as ``theta``."""
        return wrap_angle(self.theta)

    def positions(self) -> torch.Tensor:
        """``(*batch, steps, 2)`` Cartesian position of the mass ``l (sin theta, cos theta)``."""
        l_ = self._bcast(self.body.length)
        return torch.stack([l_ * torch.sin(self.theta), l_ * torch.cos(self.theta)], dim=-1)

    @property
    def torque(self) -> torch.Tensor:
        """``(*batch, steps)`` control torque ``f(theta_t, omega_t)`` applied from sample t to
        t + 1 (torque noise excluded); derived from the states, not stored."""
        ctrl = self.controller
        if not isinstance(ctrl, EnergyController):
            return torch.zeros_like(self.theta)
        m, l_, g = (self._bcast(v) for v in (self.body.mass, self.body.length, self.body.gravity))
        target = m * g * l_ * (torch.cos(self._bcast(ctrl.goal)) - 1.0)
        return self._bcast(ctrl.gain) * (target - self.energy()) * self.omega

    def energy(self) -> torch.Tensor:
        """``(*batch, steps)`` mechanical energy (paper eq. 2.2)."""
        m, l_, g = (self._bcast(v) for v in (self.body.mass, self.body.length, self.body.gravity))
        return _energy(self.theta, self.omega, m * g * l_, m * l_ * l_)

    def drop(self, seconds: float) -> Trajectory:
        """The trajectory without its first ``seconds`` (samples with ``time >= seconds``)."""
        seconds = float(seconds)
        if not math.isfinite(seconds) or seconds < 0:
            raise ValueError(f"seconds must be finite and >= 0, got {seconds}")
        start = int(round(seconds / self.dt))
        if start >= self.num_steps:
            raise ValueError(
                f"seconds={seconds} drops every sample of a {self.num_steps * self.dt:g}-s run"
            )
        return self.select(slice(start, None))

    def select(self, index: slice) -> Trajectory:
        """Slice the time axis."""
        return Trajectory(
            time=self.time[index],
            theta=self.theta[..., index],
            omega=self.omega[..., index],
            clamped=self.clamped[..., index],
            body=self.body,
            controller=self.controller,
            dt=self.dt,
            meta=dict(self.meta),
        )

    def trial(self, *index: int) -> Trajectory:
        """One trial (or one grid row) as an unbatched trajectory with a single trial.

        ``traj.trial(j)`` for an unbatched run, ``traj.trial(b, j)`` for a batched one.
        The body and controller parameters are reduced to grid point ``b``.
        """
        if len(index) != len(self.batch_shape):
            raise ValueError(f"index needs {len(self.batch_shape)} integers, got {index}")
        body, controller = self.body, self.controller
        if self.batched:
            b = index[0]
            body = _pick(body, b)
            controller = _pick(controller, b)
        sl = (*index, slice(None))
        return Trajectory(
            time=self.time,
            theta=self.theta[sl][None],
            omega=self.omega[sl][None],
            clamped=self.clamped[sl][None],
            body=body,
            controller=controller,
            dt=self.dt,
            meta=dict(self.meta),
        )

    # -- I/O -----------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write an ``.npz`` file (no pickle) atomically; returns the path."""
        path = Path(path)
        header = json.dumps(
            {
                "body": self.body.to_dict(),
                "controller": self.controller.to_dict(),
                "dt": self.dt,
                "meta": self.meta,
            }
        )
        arrays = {
            "time": self.time.numpy(),
            "theta": self.theta.numpy(),
            "omega": self.omega.numpy(),
            "clamped": self.clamped.numpy(),
            "header": np.array(header),
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez_compressed(fh, **arrays)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Trajectory:
        """Read a file written by :meth:`save`."""
        with np.load(Path(path), allow_pickle=False) as data:
            header = json.loads(str(data["header"]))
            return cls(
                time=torch.from_numpy(data["time"].copy()),
                theta=torch.from_numpy(data["theta"].copy()),
                omega=torch.from_numpy(data["omega"].copy()),
                clamped=torch.from_numpy(data["clamped"].copy()),
                body=Pendulum.from_dict(header["body"]),
                controller=Controller.from_dict(header["controller"]),
                dt=float(header["dt"]),
                meta=header.get("meta", {}),
            )


def _pick(obj: Any, b: int) -> Any:
    kw = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        kw[f.name] = float(v[b]) if isinstance(v, torch.Tensor) else v
    return type(obj)(**kw)


def _integrate_torch(theta0, omega0, eps, args, dt, steps, backend):
    """Time loop in torch (eager: one step at a time; compiled: fused chunks of steps).

    Returns ``(theta, omega, clamped)`` histories shaped ``(size, n, steps)``.
    """
    size, n = theta0.shape
    theta_hist = torch.empty(steps, size, n, dtype=DTYPE)
    omega_hist = torch.empty_like(theta_hist)
    clamp_hist = torch.zeros(steps, size, n, dtype=torch.bool)
    theta_hist[0], omega_hist[0] = theta0, omega0
    theta, omega = theta0, omega0
    fn = _compiled_chunk() if backend == "compiled" else None
    i = 0
    while i < steps - 1:
        if fn is None:
            theta, omega, clamped = _step(theta, omega, eps[i], *args, dt)
            theta_hist[i + 1], omega_hist[i + 1], clamp_hist[i + 1] = theta, omega, clamped
            i += 1
            continue
        k = min(COMPILE_CHUNK, steps - 1 - i)
        run = fn if k == COMPILE_CHUNK else _run_chunk  # the ragged tail runs eagerly
        th, om, cl = run(theta, omega, eps[i : i + k], *args, dt)
        theta_hist[i + 1 : i + 1 + k], omega_hist[i + 1 : i + 1 + k] = th, om
        clamp_hist[i + 1 : i + 1 + k] = cl
        theta, omega = th[-1], om[-1]
        i += k
    return tuple(x.permute(1, 2, 0).contiguous() for x in (theta_hist, omega_hist, clamp_hist))


def _integrate_numba(theta0, omega0, noise, p, dt, steps):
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
    _numba_kernel()(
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


# --------------------------------------------------------------------------- simulate
def simulate(
    body: Pendulum,
    controller: Controller,
    *,
    duration: float = 60.0,
    dt: float = 0.01,
    num_trials: int = 1,
    seed: int = 0,
    initial_state: tuple[Any, Any] | None = None,
    first_trial: int = 0,
    backend: str = "eager",
) -> Trajectory:
    """Simulate a grid of pendulums times ``num_trials`` noisy trials.

    Args:
        body: The :class:`Pendulum`; any parameter may be a 1-D tensor of length B.
        controller: :class:`EnergyController` (its goal/gain may be 1-D of length B) or
            :class:`ZeroController`.
        duration: Length of the run (s); ``round(duration / dt)`` samples are recorded.
        dt: Integration step (s), > 0.
        num_trials: Number of independent trials per parameter value.
        seed: Non-negative integer; trial ``j`` uses the stream of ``(seed, j)``.
        initial_state: ``(theta, omega)``: scalars or tensors broadcastable to
            ``(num_trials,)`` (unbatched) or ``(B, num_trials)``. ``None`` draws the
            paper's start: ``omega = 0`` and ``theta`` uniform on ``+-[theta_min, pi)``.
        first_trial: Index of the first trial; ``simulate(..., num_trials=5,
            first_trial=5)`` reproduces trials 5-9 of a 10-trial call exactly.
        backend: ``"eager"`` (plain torch, vectorised over the batch, the loop over time
            in Python; the reference), ``"compiled"`` (chunks of steps fused by
            ``torch.compile``: a one-off compilation of tens of seconds per batch shape)
            or ``"numba"`` (the whole time loop in one compiled kernel, parallel over
            trajectories; about a second to compile once, cached on disk). Backends agree
            to rounding; each is bit-for-bit deterministic on its own.

    Returns:
        A :class:`Trajectory`; arrays have shape ``(B, num_trials, steps)`` when any
        parameter is batched and ``(num_trials, steps)`` otherwise.

    Raises:
        ValueError: for invalid arguments, naming the argument and the expected value.
    """
    if not isinstance(body, Pendulum):
        raise ValueError(f"body must be a Pendulum, got {type(body).__name__}")
    if not isinstance(controller, Controller):
        raise ValueError(f"controller must be a Controller, got {type(controller).__name__}")
    dt = float(_as_param("dt", dt, low=0.0, low_open=True, expected="a float > 0"))
    duration = float(_as_param("duration", duration, low=dt, expected=f">= dt ({dt})"))
    for name, val, lo in (
        ("num_trials", num_trials, 1),
        ("seed", seed, 0),
        ("first_trial", first_trial, 0),
    ):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
            raise ValueError(f"{name} must be an integer >= {lo}, got {val!r}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")

    sizes = {"body": body.batch_size, "controller": controller.batch_size}
    batch = None
    for name, n in sizes.items():
        if n is not None:
            if batch is not None and n != batch:
                raise ValueError(
                    f"{name} parameters have batch length {n} but the body's have {batch}: "
                    "every 1-D parameter must have the same length B"
                )
            batch = n
    size = batch or 1
    steps = max(int(round(duration / dt)), 1)
    n = int(num_trials)
    p = _physics(body, controller, size)

    u, sign, noise = _draw_trials(int(seed), int(first_trial), n, steps)
    if initial_state is None:
        theta0 = sign * (p.theta_min + u * (math.pi - p.theta_min))  # (size, n)
        omega0 = torch.zeros(size, n, dtype=DTYPE)
    else:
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
        theta0, omega0 = out

    args = (p.mgl, 1.0 / p.ml2, 0.5 * p.ml2, p.theta_min, p.gain, p.target_energy)
    with torch.no_grad():
        if backend == "numba":
            theta_h, omega_h, clamp_h = _integrate_numba(theta0, omega0, noise, p, dt, steps)
        else:
            eps = (noise.T[:, None, :] * p.noise_std[None]).contiguous()  # (steps-1, size, n)
            theta_h, omega_h, clamp_h = _integrate_torch(
                theta0, omega0, eps, args, dt, steps, backend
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
        meta={"seed": int(seed), "first_trial": int(first_trial), "duration": duration},
    )


# --------------------------------------------------------------------------- rewards
def reward_swing_up(theta: torch.Tensor) -> torch.Tensor:
    """Swing-up reward ``r = cos(theta)`` (paper eq. 2.4)."""
    return torch.cos(theta)


def reward_swing_up_no_hit(theta: torch.Tensor, theta_min: Param) -> torch.Tensor:
    """Swing-up-no-hit reward (paper eq. 2.5): -1 on the closed region, else ``cos(theta)``."""
    tm = torch.as_tensor(theta_min, dtype=DTYPE)
    if tm.ndim == 1:
        tm = tm.reshape(-1, *([1] * (theta.ndim - 1)))
    inside = wrap_angle(theta).abs() <= tm
    return torch.where(inside, torch.full_like(theta, -1.0), torch.cos(theta))


def degree_of_optimality(traj: Trajectory, task: str = "swing_up_no_hit") -> torch.Tensor:
    """Cumulative reward relative to the best trajectory for the task, in ``[0, 1]``.

    ``(R - R_worst) / (R_best - R_worst)`` with ``R`` the trajectory's summed reward,
    ``R_worst = -n`` (every sample at the least reward -1) and ``R_best = n * sup r``:
    ``sup r = 1`` for ``"swing_up"`` (held on top) and ``cos(theta_min)`` for
    ``"swing_up_no_hit"`` (held just outside the bound; the supremum is approached, not
    attained, because the bound itself earns -1).

    Returns:
        ``(*batch,)`` tensor.
    """
    n = traj.num_steps
    if task == "swing_up":
        r = reward_swing_up(traj.theta)
        best = torch.tensor(1.0, dtype=DTYPE)
    elif task == "swing_up_no_hit":
        r = reward_swing_up_no_hit(traj.theta, traj.body.theta_min)
        tm = torch.as_tensor(traj.body.theta_min, dtype=DTYPE)
        best = torch.cos(tm)
        if tm.ndim:
            best = best.reshape(-1, *([1] * (traj.theta.ndim - 2)))
    else:
        raise ValueError(f"task must be 'swing_up' or 'swing_up_no_hit', got {task!r}")
    total = r.sum(-1)
    return (total + n) / (n * (best + 1.0))

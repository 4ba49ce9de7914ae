"""Simulated (or observed) states of a pendulum, and their ``.npz`` file (no pickle).

A :class:`Trajectory` holds the angle, velocity and clamp flags of every trial of one call
to :func:`goalbayes.sim.simulate` together with the body and controller that produced
them. Units: seconds and radians.

:class:`TrajectoryBase` holds what every body's trajectory does the same way (the arm's
:class:`~goalbayes.sim.arm_trajectory.ArmTrajectory` too): its shape, cutting the time axis
(:meth:`~TrajectoryBase.select`, :meth:`~TrajectoryBase.drop`), taking one trial
(:meth:`~TrajectoryBase.trial`, index checked) and writing its ``.npz`` file
(:meth:`~TrajectoryBase.save`).
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
import torch

from goalbayes._files import atomic_write_bytes, read_npz
from goalbayes._validation import check_int
from goalbayes.sim.body import DTYPE, Controller, EnergyController, Param, Pendulum
from goalbayes.sim.dynamics import energy, wrap_angle

__all__ = [
    "Trajectory",
    "TrajectoryBase",
    "onsets",
    "one_trial",
    "read_npz",
    "start_index",
    "write_npz",
]


class TrajectoryBase:
    """What every body's trajectory shares: shape, time slicing, one trial, the file.

    A subclass is a frozen dataclass with fields ``time`` (``(steps,)``), ``meta`` and its
    per-sample arrays, and declares:

    - ``SAMPLES``: ``{name: trailing}``, the arrays of shape ``(*batch, steps,
      *trailing_axes)`` with ``trailing`` axes after the time axis; the first one gives the
      batch shape;
    - ``PER_TRIAL``: the arrays of shape ``(num_trials,)`` (one value per trial, kept by
      :meth:`trial`, unchanged by :meth:`select`);
    - :meth:`_reduced` (the body and controller fields of one grid row) and
      :meth:`_header` (the JSON header of the file).

    Shapes: ``batch = (B, num_trials)`` for a batched run and ``(num_trials,)`` otherwise.
    """

    SAMPLES: ClassVar[dict[str, int]] = {}
    PER_TRIAL: ClassVar[tuple[str, ...]] = ()

    time: torch.Tensor
    meta: dict[str, Any]

    # -- shape ---------------------------------------------------------------
    def _first(self) -> tuple[torch.Tensor, int]:
        name, trailing = next(iter(self.SAMPLES.items()))
        return getattr(self, name), trailing

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """``(B, num_trials)`` or ``(num_trials,)``."""
        x, trailing = self._first()
        return tuple(x.shape[: x.ndim - 1 - trailing])

    @property
    def num_steps(self) -> int:
        """Number of samples in time."""
        x, trailing = self._first()
        return int(x.shape[x.ndim - 1 - trailing])

    @property
    def num_trials(self) -> int:
        """Trials per grid point (the last batch axis)."""
        return int(self.batch_shape[-1])

    @property
    def batched(self) -> bool:
        """True for a ``(B, num_trials, ...)`` grid of trajectories."""
        return len(self.batch_shape) == 2

    # -- slicing -------------------------------------------------------------
    def drop(self, seconds: float) -> Self:
        """The trajectory without its first ``seconds`` (samples with ``time >= seconds``)."""
        return self.select(slice(start_index(seconds, self.dt, self.num_steps), None))

    def select(self, index: slice) -> Self:
        """Slice the time axis."""
        cut = {
            name: getattr(self, name)[(..., index, *([slice(None)] * trailing))]
            for name, trailing in self.SAMPLES.items()
        }
        return replace(self, time=self.time[index], meta=dict(self.meta), **cut)

    def trial(self, *index: int) -> Self:
        """One trial (or one grid row) as an unbatched trajectory with a single trial.

        ``traj.trial(j)`` for an unbatched run, ``traj.trial(b, j)`` for a batched one;
        negative indices count from the end. The body and controller parameters are reduced
        to grid point ``b``.

        Raises:
            ValueError: for the wrong number of indices or one out of range.
        """
        shape = self.batch_shape
        if len(index) != len(shape):
            raise ValueError(f"index needs {len(shape)} integers, got {index}")
        index = tuple(
            check_int(f"trial index {i}", k, min=-n, max=n - 1)
            for i, (k, n) in enumerate(zip(index, shape, strict=True))
        )
        j = index[-1] % shape[-1]
        one = {name: getattr(self, name)[index][None] for name in self.SAMPLES}
        one.update({name: getattr(self, name)[j : j + 1] for name in self.PER_TRIAL})
        reduced = self._reduced(index[0]) if self.batched else {}
        return replace(self, meta=dict(self.meta), **one, **reduced)

    def _reduced(self, row: int) -> dict[str, Any]:
        """The fields (body, controller) of grid row ``row`` of a batched trajectory."""
        return {}

    # -- I/O -----------------------------------------------------------------
    def _header(self) -> dict[str, Any]:
        """The JSON header of the file: what :meth:`load` needs besides the arrays."""
        raise NotImplementedError

    def save(self, path: str | os.PathLike) -> Path:
        """Write an ``.npz`` file (no pickle) atomically; returns the path.

        The file gets the permissions of an ordinary ``open()`` (``0666`` less the umask).
        Its arrays: ``time``, the per-sample and per-trial arrays, and a JSON ``header``.
        """
        names = ("time", *self.SAMPLES, *self.PER_TRIAL)
        arrays: dict[str, Any] = {name: getattr(self, name).numpy() for name in names}
        arrays["header"] = np.array(json.dumps(self._header()))
        return write_npz(Path(path), arrays)


def _brief(obj: Any) -> str:
    """``Name(field=value, ...)`` of a parameter dataclass, a batched (tensor) field shown as
    ``<B values lo..hi>``."""
    import dataclasses

    if not dataclasses.is_dataclass(obj):
        return type(obj).__name__
    parts = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, torch.Tensor) and v.numel() > 1:
            lo, hi = float(v.min()), float(v.max())
            parts.append(f"{f.name}=<{v.numel()} values {lo:.4g}..{hi:.4g}>")
        elif isinstance(v, (torch.Tensor, float, int)):
            parts.append(f"{f.name}={float(v):.4g}")
    return f"{type(obj).__name__}({', '.join(parts)})"


@dataclass(frozen=True, eq=False)
class Trajectory(TrajectoryBase):
    """Simulated states of one call to :func:`~goalbayes.sim.simulate`.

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
        meta: Provenance (seed, first trial, duration, source).
    """

    time: torch.Tensor
    theta: torch.Tensor
    omega: torch.Tensor
    clamped: torch.Tensor
    body: Pendulum
    controller: Controller
    dt: float
    meta: dict[str, Any] = field(default_factory=dict)

    SAMPLES: ClassVar[dict[str, int]] = {"theta": 0, "omega": 0, "clamped": 0}

    def _bcast(self, value: Param) -> torch.Tensor:
        """A body parameter shaped to broadcast against ``theta``."""
        t = torch.as_tensor(value, dtype=DTYPE)
        if t.ndim == 0:
            return t
        return t.reshape(-1, *([1] * (self.theta.ndim - 1)))

    def __repr__(self) -> str:
        """One line: shape, dt, time span, body and controller (no tensor dumps)."""
        span = f"{float(self.time[0]):g}..{float(self.time[-1]):g} s" if self.num_steps else "empty"
        return (
            f"Trajectory(batch={self.batch_shape}, steps={self.num_steps}, dt={self.dt:g}, "
            f"time={span}, body={_brief(self.body)}, controller={_brief(self.controller)})"
        )

    # -- derived -------------------------------------------------------------
    @property
    def hits(self) -> torch.Tensor:
        """``(*batch,)`` number of barrier collisions (a clamp not preceded by one)."""
        return onsets(self.clamped)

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
        return energy(self.theta, self.omega, m * g * l_, m * l_ * l_)

    def _reduced(self, row: int) -> dict[str, Any]:
        return {"body": self.body.pick(row), "controller": self.controller.pick(row)}

    # -- I/O -----------------------------------------------------------------
    def _header(self) -> dict[str, Any]:
        return {
            "body": self.body.to_dict(),
            "controller": self.controller.to_dict(),
            "dt": self.dt,
            "meta": self.meta,
        }

    @classmethod
    def load(cls, path: str | os.PathLike) -> Trajectory:
        """Read a file written by :meth:`save`.

        Raises:
            ValueError: naming the file and the problem, when it is missing, a directory,
                not an NPZ archive, truncated, lacks an array or the header, has a header
                that is not valid JSON or describes an invalid body, or holds arrays whose
                shapes disagree, non-finite states, or a ``dt`` that is not > 0.
        """
        path = Path(path)
        arrays = read_npz(path, _ARRAYS + ("header",), what="trajectory file")
        header_text = str(arrays.pop("header"))
        try:
            header = json.loads(header_text)
            body = Pendulum.from_dict(header["body"])
            controller = Controller.from_dict(header["controller"])
            dt = float(header["dt"])
            meta = header.get("meta", {})
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: header is not valid JSON ({_one_line(exc)})") from None
        except (KeyError, TypeError, AttributeError, ValueError) as exc:
            raise ValueError(f"{path}: invalid header ({_one_line(exc)})") from None
        _check_arrays(path, arrays, dt, body, controller, meta)
        return cls(
            time=torch.from_numpy(arrays["time"].astype(np.float64)),
            theta=torch.from_numpy(arrays["theta"].astype(np.float64)),
            omega=torch.from_numpy(arrays["omega"].astype(np.float64)),
            clamped=torch.from_numpy(arrays["clamped"].astype(np.bool_)),
            body=body,
            controller=controller,
            dt=dt,
            meta=meta,
        )


_ARRAYS = ("time", "theta", "omega", "clamped")


def _check_arrays(
    path: Path,
    arrays: dict[str, np.ndarray],
    dt: float,
    body: Pendulum,
    controller: Controller,
    meta: Any,
) -> None:
    """Refuse a trajectory file whose contents cannot be one :class:`Trajectory`."""
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"{path}: dt must be a finite number > 0, got {dt}")
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: invalid header (meta must be a mapping)")
    for name in ("time", "theta", "omega"):
        if arrays[name].dtype.kind not in "fiu":
            raise ValueError(f"{path}: {name} must be numeric, got dtype {arrays[name].dtype}")
    if arrays["clamped"].dtype.kind != "b":
        raise ValueError(f"{path}: clamped must be boolean, got dtype {arrays['clamped'].dtype}")
    time, theta = arrays["time"], arrays["theta"]
    if time.ndim != 1:
        raise ValueError(f"{path}: time must be 1-D, got shape {time.shape}")
    if theta.ndim not in (2, 3) or theta.shape[-1] != time.shape[0] or theta.shape[-1] < 1:
        raise ValueError(
            f"{path}: theta has shape {theta.shape}; expected (num_trials, {time.shape[0]}) "
            f"or (B, num_trials, {time.shape[0]})"
        )
    for name in ("omega", "clamped"):
        if arrays[name].shape != theta.shape:
            raise ValueError(
                f"{path}: {name} has shape {arrays[name].shape} but theta {theta.shape}"
            )
    for name in ("time", "theta", "omega"):
        if not np.isfinite(arrays[name]).all():
            raise ValueError(f"{path}: {name} contains NaN or inf")
    if time.size > 1 and np.any(np.diff(time) <= 0):
        raise ValueError(f"{path}: time is not strictly increasing")
    sizes = {body.batch_size, controller.batch_size} - {None}
    if theta.ndim == 3 and sizes - {theta.shape[0]}:
        raise ValueError(
            f"{path}: the header's batch length {sizes} does not match theta {theta.shape}"
        )
    if theta.ndim == 2 and sizes:
        raise ValueError(f"{path}: a batched header for unbatched arrays {theta.shape}")


def one_trial(
    traj: Trajectory, trial: int | None = None, *, what: str = "trajectory"
) -> Trajectory:
    """One trial of a trajectory as an unbatched ``(1, steps)`` trajectory.

    Use it wherever a single movement is expected (a demonstration): a trajectory with
    several trials, or a batched grid, is refused unless ``trial`` names one explicitly,
    because silently using row 0 (or pooling the rows) changes the result.

    Args:
        traj: A :class:`Trajectory`.
        trial: Index of the trial (for a batched trajectory, the flat index
            ``b * num_trials + j``); None accepts only a one-trial, unbatched trajectory.
        what: How the trajectory is named in the error message.

    Returns:
        An unbatched :class:`Trajectory` with a single trial.

    Raises:
        ValueError: when ``traj`` is not a Trajectory, has several trials (or is batched)
            and ``trial`` is None, or ``trial`` is out of range.
    """
    if not isinstance(traj, Trajectory):
        raise ValueError(f"{what} must be a Trajectory, got {type(traj).__name__}")
    count = int(np.prod(traj.batch_shape))
    if trial is None:
        if count == 1 and not traj.batched:
            return traj
        shape = "x".join(str(n) for n in traj.batch_shape)
        raise ValueError(
            f"{what} holds {count} trials (batch shape {shape}); pass trial=N (0 <= N < "
            f"{count}) to use one of them"
        )
    trial = check_int("trial", trial)
    if not 0 <= trial < count:
        raise ValueError(f"trial must be in [0, {count}) for this {what}, got {trial}")
    index = np.unravel_index(int(trial), traj.batch_shape)
    return traj.trial(*(int(i) for i in index))


def write_npz(path: str | os.PathLike, arrays: Mapping[str, Any]) -> Path:
    """Write a compressed ``.npz`` of ``arrays`` atomically (no pickle); returns the path.

    Goes through :func:`goalbayes._files.atomic_write_bytes` (a temporary file in the same
    folder, then a rename; the permissions of an ordinary ``open()``).

    Raises:
        ValueError: if ``path`` is a directory.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path}: is a directory; give a file name ending in .npz")
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return atomic_write_bytes(path, buf.getvalue())


def start_index(seconds: float, dt: float, num_steps: int) -> int:
    """Index of the first sample kept when the first ``seconds`` of a run are dropped.

    Args:
        seconds: Seconds to drop, finite and ``>= 0``.
        dt: Sampling interval (s).
        num_steps: Samples in the run.

    Returns:
        ``round(seconds / dt)``.

    Raises:
        ValueError: for a negative or non-finite ``seconds``, or one that drops every sample.
    """
    seconds = float(seconds)
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f"seconds must be finite and >= 0, got {seconds}")
    start = int(round(seconds / dt))
    if start >= num_steps:
        raise ValueError(f"seconds={seconds} drops every sample of a {num_steps * dt:g}-s run")
    return start


def onsets(mask: torch.Tensor) -> torch.Tensor:
    """``(*batch,)`` number of runs of True along the last (time) axis of ``mask``: the
    samples that are True and not preceded by a True (collisions, contacts)."""
    prev = torch.cat([torch.zeros_like(mask[..., :1]), mask[..., :-1]], dim=-1)
    return (mask & ~prev).sum(-1)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__

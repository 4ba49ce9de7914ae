"""Loading a user's observed angle series as a demonstration.

Formats: CSV with a header naming the columns ``time`` and ``theta`` (other columns are
ignored), or NPZ with arrays ``time`` and ``theta``. ``theta`` is the angle in radians
(0 = top, pi = bottom), wrapped or unwrapped (it is unwrapped here); ``time`` in seconds,
strictly increasing and uniformly sampled (the step is estimated as the median
difference; a relative spread above 1% is rejected).

Every problem raises :class:`ValueError` with a one-line message (no traceback text), which
the CLI prints with exit code 2.
"""

from __future__ import annotations

import csv
import math
import os
import zipfile
from pathlib import Path

import numpy as np
import torch

from goalbayes.sim.pendulum import EnergyController, Pendulum, Trajectory

__all__ = ["MIN_SAMPLES", "as_demonstration", "load_series"]

#: The shortest series accepted (about two swings at dt = 0.01 s, and enough for a
#: 10-lag embedding with 10 neighbours).
MIN_SAMPLES = 200


def load_series(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read and validate ``(time, theta)`` from a CSV or NPZ file.

    Returns:
        ``time (T,)`` and unwrapped ``theta (T,)``, float64.

    Raises:
        ValueError: file missing/unreadable/malformed, missing columns, NaN/inf,
            non-monotonic or non-uniform time, fewer than :data:`MIN_SAMPLES` samples.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        time, theta = _read_npz(path)
    elif suffix in (".csv", ".txt"):
        time, theta = _read_csv(path)
    else:
        raise ValueError(f"{path}: unsupported format {suffix or '(none)'}; use .csv or .npz")
    return _validate(path, time, theta)


def _read_npz(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in ("time", "theta") if k not in data.files]
            if missing:
                raise ValueError(
                    f"{path}: missing array(s) {', '.join(missing)} (need time, theta)"
                )
            return np.asarray(data["time"]), np.asarray(data["theta"])
    except ValueError as exc:
        if str(exc).startswith(str(path)):
            raise
        raise ValueError(f"{path}: not a valid NPZ file ({_one_line(exc)})") from None
    except (OSError, zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{path}: not a valid NPZ file ({_one_line(exc)})") from None


def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise ValueError(f"{path}: empty file")
            names = [h.strip().lower() for h in header]
            missing = [k for k in ("time", "theta") if k not in names]
            if missing:
                raise ValueError(
                    f"{path}: header must name the columns time and theta, got {header!r}"
                )
            it, ith = names.index("time"), names.index("theta")
            time, theta = [], []
            for line_no, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                try:
                    time.append(float(row[it]))
                    theta.append(float(row[ith]))
                except (IndexError, ValueError):
                    raise ValueError(
                        f"{path}: line {line_no}: cannot read time and theta"
                    ) from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text CSV file") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({_one_line(exc)})") from None
    return np.asarray(time, dtype=np.float64), np.asarray(theta, dtype=np.float64)


def _validate(path: Path, time: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    try:
        time = np.asarray(time, dtype=np.float64).reshape(-1) if np.ndim(time) <= 1 else None
        theta = np.asarray(theta, dtype=np.float64).reshape(-1) if np.ndim(theta) <= 1 else None
    except (TypeError, ValueError):
        raise ValueError(f"{path}: time and theta must be numeric") from None
    if time is None or theta is None:
        raise ValueError(f"{path}: time and theta must be 1-D")
    if time.shape != theta.shape:
        raise ValueError(f"{path}: time ({time.size}) and theta ({theta.size}) differ in length")
    if not (np.isfinite(time).all() and np.isfinite(theta).all()):
        bad = int((~np.isfinite(time)).sum() + (~np.isfinite(theta)).sum())
        raise ValueError(f"{path}: {bad} NaN or infinite value(s)")
    if time.size < MIN_SAMPLES:
        raise ValueError(f"{path}: series too short ({time.size} samples; need >= {MIN_SAMPLES})")
    steps = np.diff(time)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise ValueError(f"{path}: time is not strictly increasing (at sample {i + 1})")
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) > 0.01 * dt:
        raise ValueError(f"{path}: time is not uniformly sampled (step varies beyond 1%)")
    return time, np.unwrap(theta)


def as_demonstration(
    time: np.ndarray,
    theta: np.ndarray,
    *,
    theta_min: float = math.pi / 8,
    mass: float = 1.0,
    length: float = 1.0,
    noise_std: float = 1.0,
) -> Trajectory:
    """Wrap an observed series as a one-trial :class:`Trajectory` usable as a demonstration.

    Args:
        time, theta: ``(T,)`` as returned by :func:`load_series`.
        theta_min, mass, length, noise_std: The observed body (the imitator's default
            body in the same-pendulum condition); the goal is unknown (recorded as NaN-free
            placeholder 0 in ``controller``, never used by inference).

    Returns:
        A Trajectory with arrays ``(1, T)``; ``omega`` is the finite-difference velocity.
    """
    time = np.asarray(time, dtype=np.float64)
    theta = np.asarray(theta, dtype=np.float64)
    dt = float(np.median(np.diff(time)))
    omega = np.gradient(theta, dt)
    body = Pendulum(mass=mass, length=length, theta_min=theta_min, noise_std=noise_std)
    return Trajectory(
        time=torch.as_tensor(time - time[0]),
        theta=torch.as_tensor(theta)[None],
        omega=torch.as_tensor(omega)[None],
        clamped=torch.zeros(1, theta.size, dtype=torch.bool),
        body=body,
        controller=EnergyController(0.0),
        dt=dt,
        meta={"source": "observed series", "goal_unknown": True},
    )


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__

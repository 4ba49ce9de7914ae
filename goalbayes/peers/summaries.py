"""What the simulation-based-inference peers see of a movement, and their simulator.

A peer knows the simulator (the imitator's pendulum driven by the energy controller of
goal ``G``) and sees the demonstration only through a statistic computed the same way from
the demonstration and from every simulation:

* :func:`fixed_summary` -- a hand-chosen summary of the angle series (barrier hits and
  turning points per minute, the turning points' depth, height and speed statistics, the
  spectrum's peak), computed from angles alone (the velocity by finite differences of a
  block-averaged series), so a recording without velocities has it too;
* :func:`downsampled_series` -- the wrapped angle block-averaged to a short series, the
  input of the embedding network of the ``npe_embed`` peer.

:func:`simulate_bank` draws goals from the prior and simulates one movement per goal on
the imitator's body (the peers' simulations; goalbayes' own candidates are simulated on
its goal grid instead).

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from goalbayes.sim import EnergyController, Pendulum, Trajectory, simulate

__all__ = ["SUMMARY_NAMES", "angles", "downsampled_series", "fixed_summary", "simulate_bank"]

#: Names of the columns of :func:`fixed_summary`.
SUMMARY_NAMES = (
    "hits_per_minute",
    "turns_per_minute",
    "near_barrier_fraction",
    "turn_depth_mean",
    "turn_depth_sd",
    "turn_depth_q10",
    "turn_depth_q90",
    "height_mean",
    "height_sd",
    "log_speed2_mean",
    "speed_sd",
    "peak_frequency",
    "peak_power_fraction",
)
#: Margin (rad) within which a turning point counts as a barrier hit.
HIT_MARGIN = 0.02


def _block_mean(x: np.ndarray, factor: int) -> np.ndarray:
    """``(..., T) -> (..., T // factor)``: means of consecutive blocks."""
    n = x.shape[-1] // factor
    return x[..., : n * factor].reshape(*x.shape[:-1], n, factor).mean(-1)


def fixed_summary(theta: Any, dt: float, theta_min: float, *, smooth: int = 5) -> np.ndarray:
    """The fixed summary of angle series (:data:`SUMMARY_NAMES`).

    Args:
        theta: ``(N, T)`` or ``(T,)`` angles (rad, 0 at the top, unwrapped or wrapped).
        dt: Sampling step (s).
        theta_min: The barrier half-width of the body that is simulated (rad).
        smooth: Samples per block of the block mean taken before differencing (so sensor
            noise does not multiply the turning points).

    Returns:
        ``(N, 13)`` float64 summaries (``(1, 13)`` for one series).
    """
    th = np.atleast_2d(np.asarray(theta, dtype=np.float64))
    if th.shape[-1] < 4 * smooth:
        raise ValueError(f"a series of {th.shape[-1]} samples is too short for the summary")
    if not np.isfinite(th).all():
        raise ValueError("the angle series contains NaN or inf")
    # block-mean sin and cos, not the angle, so a wrap at the bottom does not average
    s, c = _block_mean(np.sin(th), smooth), _block_mean(np.cos(th), smooth)
    ang = np.arctan2(s, c)  # 0 at the top, wrapped
    step = dt * smooth
    om = np.diff(np.unwrap(ang, axis=-1), axis=-1) / step
    depth = np.abs(ang[:, 1:-1])
    turn = np.sign(om[:, 1:]) != np.sign(om[:, :-1])
    near = depth <= theta_min + HIT_MARGIN
    minutes = th.shape[-1] * dt / 60.0
    out = np.zeros((th.shape[0], len(SUMMARY_NAMES)))
    out[:, 0] = (turn & near).sum(-1) / minutes
    out[:, 1] = turn.sum(-1) / minutes
    out[:, 2] = (np.abs(ang) <= theta_min + HIT_MARGIN).mean(-1)
    for i in range(th.shape[0]):
        d = depth[i][turn[i]]
        if d.size:
            out[i, 3:7] = d.mean(), d.std(), np.quantile(d, 0.1), np.quantile(d, 0.9)
        else:
            out[i, 3:7] = np.pi
    height = 1.0 + np.cos(ang)  # 0 at the bottom, 2 at the top
    out[:, 7], out[:, 8] = height.mean(-1), height.std(-1)
    out[:, 9] = np.log(np.mean(om**2, -1) + 1e-6)
    out[:, 10] = om.std(-1)
    x = ang - ang.mean(-1, keepdims=True)
    power = np.abs(np.fft.rfft(x * np.hanning(x.shape[-1]), axis=-1)) ** 2
    power[:, 0] = 0.0
    freqs = np.fft.rfftfreq(x.shape[-1], step)
    k = power.argmax(-1)
    out[:, 11] = freqs[k]
    lo, hi = np.maximum(k - 2, 1), k + 3
    band = np.array([power[i, lo[i] : hi[i]].sum() for i in range(len(k))])
    out[:, 12] = band / np.maximum(power.sum(-1), 1e-300)
    return out


def downsampled_series(theta: Any, factor: int) -> np.ndarray:
    """``(N, T) -> (N, T // factor)``: the wrapped angle block-averaged (via sin and cos)."""
    th = np.atleast_2d(np.asarray(theta, dtype=np.float64))
    return np.arctan2(_block_mean(np.sin(th), factor), _block_mean(np.cos(th), factor))


def simulate_bank(
    body: Pendulum,
    goals: np.ndarray,
    *,
    num_steps: int,
    dt: float,
    transient: float,
    seed: int,
    backend: str = "numba",
) -> Trajectory:
    """One movement per goal on ``body``, its transient dropped (``(N, 1, num_steps)``)."""
    duration = transient + num_steps * dt
    traj = simulate(
        body,
        EnergyController(torch.as_tensor(np.asarray(goals), dtype=torch.float64)),
        duration=duration,
        dt=dt,
        num_trials=1,
        seed=int(seed),
        backend=backend,
    ).drop(transient)
    return traj


def angles(traj: Trajectory, num_steps: int | None = None) -> np.ndarray:
    """``(N, T)`` angles of a trajectory's movements (cut to ``num_steps`` if given)."""
    th = traj.theta.reshape(-1, traj.num_steps).numpy().astype(np.float64)
    return th if num_steps is None else th[:, :num_steps]

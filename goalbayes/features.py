"""Observation features of pendulum movements and time-delay embedding (paper 3.2).

Every function takes arrays whose *last* axis (or last two, for multivariate series)
is time, so they apply unchanged to a single trial, a batch of trials or a grid of
trials. Inputs may be numpy arrays or torch tensors; outputs are float64 numpy arrays
(features feed scikit-learn, scipy and the KD-tree) unless stated otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from goalbayes._validation import as_float_array, check_int, check_real
from goalbayes.sim.dynamics import energy

__all__ = [
    "acceleration",
    "bottom_passages",
    "delay_embed",
    "finite_difference",
    "jerk",
    "mechanical_energy",
    "one_swing",
    "spectral_peaks",
    "velocity",
]


def _as_array(x: Any, name: str, min_ndim: int) -> np.ndarray:
    return as_float_array(x, name, min_ndim=min_ndim)


def delay_embed(x: Any, lags: int) -> np.ndarray:
    """Time-delay embedding of a multivariate series.

    Row ``t`` of the output is ``(x_t, x_{t+1}, ..., x_{t+lags-1})`` flattened, the
    paper's ``(x_t, y_t, x_{t+1}, y_{t+1}, ...)`` ordering.

    Args:
        x: ``(..., T, D)`` series (time on the second-to-last axis).
        lags: Number of delays ``k >= 1`` (the paper's k; 20 gives 40-D for positions).

    Returns:
        ``(..., T - lags + 1, D * lags)`` float64 array.

    Raises:
        ValueError: if ``x`` has rank < 2, ``lags < 1`` or ``lags > T``.
    """
    arr = _as_array(x, "x", 2)
    lags = check_int("lags", lags, min=1)
    t, d = arr.shape[-2], arr.shape[-1]
    if lags > t:
        raise ValueError(f"lags={lags} exceeds the series length T={t}")
    windows = np.lib.stride_tricks.sliding_window_view(arr, lags, axis=-2)  # (..., T-k+1, D, k)
    windows = np.swapaxes(windows, -1, -2)  # (..., T-k+1, k, D)
    return np.ascontiguousarray(windows.reshape(*arr.shape[:-2], t - lags + 1, d * lags))


def finite_difference(x: Any, order: int = 1, dt: float = 1.0) -> np.ndarray:
    """Forward differences of ``order`` along the last axis, divided by ``dt**order``.

    Args:
        x: ``(..., T)`` series.
        order: 1 (velocity), 2 (acceleration), 3 (jerk), ...
        dt: Sampling interval; 1 gives the paper's plain differences.

    Returns:
        ``(..., T - order)`` array.
    """
    arr = _as_array(x, "x", 1)
    order = check_int("order", order, min=1)
    if arr.shape[-1] <= order:
        raise ValueError(f"a series of length {arr.shape[-1]} has no difference of order {order}")
    dt = check_real("dt", dt, min=0.0, closed="neither")
    return np.diff(arr, n=order, axis=-1) / dt**order


def velocity(theta: Any, dt: float = 1.0) -> np.ndarray:
    """First difference of the (unwrapped) angle, ``(..., T-1)``."""
    return finite_difference(theta, 1, dt)


def acceleration(theta: Any, dt: float = 1.0) -> np.ndarray:
    """Second difference of the angle, ``(..., T-2)``."""
    return finite_difference(theta, 2, dt)


def jerk(theta: Any, dt: float = 1.0) -> np.ndarray:
    """Third difference of the angle, ``(..., T-3)``."""
    return finite_difference(theta, 3, dt)


def spectral_peaks(
    theta: Any, dt: float, *, window: float = 5.0, num_peaks: int = 1, step: int = 1
) -> np.ndarray:
    """Frequencies of largest power in a moving window (the paper's power-spectrum feature).

    The angle in each window of ``window`` seconds is mean-removed, Hann-tapered and
    Fourier transformed; the ``num_peaks`` spectral peaks (local maxima, DC excluded)
    of largest power,
    in decreasing order of power, form the feature of the window's first sample.
    The series is ``sin``-``cos`` agnostic: pass the angle (unwrapped or wrapped) or a
    position coordinate.

    Args:
        theta: ``(..., T)`` series.
        dt: Sampling interval (s).
        window: Window length (s); the paper uses 5 s.
        num_peaks: How many peak frequencies per window.
        step: Hop between windows, in samples.

    Returns:
        ``(..., (T - w) // step + 1, num_peaks)`` frequencies in Hz, ``w = round(window/dt)``.
    """
    arr = _as_array(theta, "theta", 1)
    dt = check_real("dt", dt, min=0.0, closed="neither")
    w = int(round(window / dt))
    if w < 4 or w > arr.shape[-1]:
        raise ValueError(
            f"window={window} s is {w} samples; it needs 4 <= samples <= T={arr.shape[-1]}"
        )
    num_peaks = check_int("num_peaks", num_peaks, min=1, max=w // 2)
    step = check_int("step", step, min=1)
    frames = np.lib.stride_tricks.sliding_window_view(arr, w, axis=-1)[..., ::step, :]
    frames = frames - frames.mean(-1, keepdims=True)
    power = np.abs(np.fft.rfft(frames * np.hanning(w), axis=-1)) ** 2
    # Peaks are local maxima of the spectrum (so a main lobe's shoulder bins are not
    # counted as further peaks); DC is excluded. Non-peak bins rank below every peak.
    is_peak = np.zeros(power.shape, dtype=bool)
    is_peak[..., 1:-1] = (power[..., 1:-1] > power[..., :-2]) & (power[..., 1:-1] >= power[..., 2:])
    is_peak[..., -1] = power[..., -1] > power[..., -2]
    power = np.where(is_peak, power, -1.0 / (1.0 + power))
    power[..., 0] = -np.inf
    freqs = np.fft.rfftfreq(w, dt)
    idx = np.argsort(-power, axis=-1, kind="stable")[..., :num_peaks]
    return freqs[idx]


def mechanical_energy(
    theta: Any, omega: Any, mass: float = 1.0, length: float = 1.0, gravity: float = 9.8
) -> np.ndarray:
    """``E = 0.5 m l^2 omega^2 + m g l (cos theta - 1)`` (paper eq. 2.2), same shape as theta.

    The numpy face of :func:`goalbayes.sim.energy` (the one energy of the package).
    """
    th = _as_array(theta, "theta", 0)
    om = _as_array(omega, "omega", 0)
    if th.shape != om.shape:
        raise ValueError(f"theta {th.shape} and omega {om.shape} must have the same shape")
    return energy(th, om, mass * gravity * length, mass * length * length)


def bottom_passages(theta: Any) -> np.ndarray:
    """Indices ``t`` at which the pendulum passes the bottom between samples ``t-1`` and ``t``.

    The bottom is ``theta = pi (mod 2 pi)``; a passage is a change of the turn index
    ``floor((theta - pi) / 2 pi)`` of the unwrapped angle.

    Args:
        theta: ``(T,)`` unwrapped angle.

    Returns:
        Sorted int array of sample indices.
    """
    th = _as_array(theta, "theta", 1)
    if th.ndim != 1:
        raise ValueError(f"theta must be 1-D, got shape {th.shape}")
    turn = np.floor((th - np.pi) / (2.0 * np.pi))
    return np.flatnonzero(np.diff(turn) != 0) + 1


def one_swing(theta: Any, start: int = 0) -> slice:
    """The first complete swing at or after sample ``start``.

    A *swing* (the paper's single-shot movement, 4.3) goes from the bottom up to its
    highest point and back to the bottom: the samples from one bottom passage up to
    and including the next.

    Returns:
        The slice of samples of that swing.

    Raises:
        ValueError: if there is no complete swing after ``start``.
    """
    passages = bottom_passages(theta)
    passages = passages[passages >= start]
    if passages.size < 2:
        raise ValueError(f"no complete swing after sample {start}")
    return slice(int(passages[0]), int(passages[1]) + 1)

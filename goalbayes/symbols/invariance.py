"""Body invariance of the DoF-dynamics symbols: completion by a different body.

The imitator scores its own simulated actions against the demonstration's symbols
(:mod:`goalbayes.symbols.likelihood`). When its body differs from the demonstrator's, three
things differ besides the controller, and each can make the alphabet separate the bodies
instead of the goals (measured in ``notes/body_invariance_report.md``; docs/science.md
§4.2):

* **noise**: the torque noise of eq. 2.1 acts on ``theta'' = ... + eps / (m l^2)``, so a
  heavier or longer pendulum with the same torque noise is a less noisy pendulum. The
  imitator estimates the demonstrator's angular noise from what it sees
  (:func:`angular_noise` of the demonstration's angles) and divides it by the same estimate
  on its own body simulated at noise 1 (:func:`calibration_trajectory`): the ratio
  (:func:`noise_factor`) is the torque noise that makes its body as noisy, in angle, as
  the demonstrator's (the estimate never uses the demonstrator's mass; which imitators
  apply the measures is decided by the study's condition labels, see
  :class:`~goalbayes.studies.completion.CompletionStudyConfig`);
* **time**: a pendulum of length ``l`` swings ``sqrt(l / l_demo)`` times slower; the
  imitator samples its actions every ``dt sqrt(l / l_demo)`` (:func:`natural_step`,
  :func:`natural_time`, a cubic spline), so that both movements have the same number
  of samples per swing;
* **alphabet**: the demonstration's mixture is fitted on the demonstration alone; the
  pooled alphabet is fitted on the demonstration's K-NN distance rows plus as many rows
  drawn from the imitator's candidates (:func:`draw_rows`, :func:`row_distances`), each
  row's neighbours still searched within its own movement, and the demonstration's
  transitions are recomputed in that alphabet (:func:`pooled_likelihood`).

Lengths need no measure of their own: the mixture's ``"rms"`` scale divides the distances
by each movement's RMS radius (:mod:`goalbayes.dimension.mixture`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from scipy.interpolate import CubicSpline
from sklearn.base import clone

from goalbayes._validation import as_float_array, check_int, check_real
from goalbayes.dimension import (
    WeibullGammaMixture,
    autocorrelation_time,
)
from goalbayes.features import delay_embed
from goalbayes.sim import EnergyController, Pendulum, Trajectory, simulate
from goalbayes.symbols.likelihood import DoFLikelihood, as_movements
from goalbayes.symbols.transitions import joint_probabilities, transition_counts

__all__ = [
    "MAD_TO_SD",
    "angles_from_positions",
    "angular_noise",
    "calibration_trajectory",
    "draw_rows",
    "natural_step",
    "natural_time",
    "noise_factor",
    "pooled_likelihood",
    "row_distances",
]

#: Median absolute deviation -> standard deviation of a normal law.
MAD_TO_SD = 1.482602218505602


# =========================================================================== noise
def angles_from_positions(positions: Any) -> np.ndarray:
    """The unwrapped angle of ``(..., T, 2)`` positions ``l (sin theta, cos theta)``.

    Returns:
        ``(..., T)`` float64 angles (rad), continuous in time.
    """
    pos = as_float_array(positions, "positions", min_ndim=2, shape="(..., T, 2)")
    if pos.shape[-1] != 2:
        raise ValueError(f"positions must have shape (..., T, 2), got {pos.shape}")
    return np.unwrap(np.arctan2(pos[..., 0], pos[..., 1]), axis=-1)


def angular_noise(angles: Any) -> float:
    """Robust spread of the fourth differences of angle series (the observed noise level).

    At the paper's step the fourth difference of the angle is dominated by the per-step
    torque noise (the smooth dynamics contribute ``dt^4 theta''''``, ~100 times less);
    barrier clamps are rare outliers, which the median absolute deviation ignores.

    Args:
        angles: ``(..., T)`` angles (rad), ``T >= 5``; all series are pooled.

    Returns:
        ``MAD_TO_SD * median |d4 - median d4|`` (rad), > 0.

    Raises:
        ValueError: for fewer than 5 samples or a noiseless (zero-spread) series.
    """
    theta = as_float_array(angles, "angles", min_ndim=1, shape="(..., T)")
    if theta.shape[-1] < 5:
        raise ValueError(f"angles need at least 5 samples in time, got {theta.shape[-1]}")
    d4 = np.diff(theta, n=4, axis=-1).ravel()
    spread = MAD_TO_SD * float(np.median(np.abs(d4 - np.median(d4))))
    if not spread > 0:
        raise ValueError("the angles have no fourth-difference spread (a noiseless movement)")
    return spread


def noise_factor(demonstration_angles: Any, calibration_angles: Any) -> float:
    """Torque noise that makes the imitator as noisy as the demonstrator, in angle.

    Args:
        demonstration_angles: ``(..., T)`` the demonstration's angles.
        calibration_angles: ``(..., T')`` the imitator's own body at torque noise 1, sampled
            as its candidates will be (:func:`calibration_trajectory`).

    Returns:
        ``angular_noise(demonstration) / angular_noise(calibration)``: the angular noise
        scales linearly with the torque noise, so this is the imitator's ``noise_std``.
    """
    return angular_noise(demonstration_angles) / angular_noise(calibration_angles)


def calibration_trajectory(
    body: Pendulum,
    goals: Any,
    *,
    seed: int,
    duration: float,
    transient: float,
    dt: float,
    sample_step: float | None = None,
    num_samples: int | None = None,
    backend: str = "numba",
) -> Trajectory:
    """The imitator's own body at torque noise 1: one action per goal, for :func:`noise_factor`.

    Args:
        body: The imitator's pendulum (its ``noise_std`` is replaced by 1).
        goals: ``(B,)`` goals (the candidate grid).
        seed: Seed of the calibration actions (distinct from the candidates').
        duration, transient, dt: Simulated seconds, seconds dropped, integration step.
        sample_step: Resample every ``sample_step`` s (:func:`natural_time`), or None.
        num_samples: Samples kept after resampling (required with ``sample_step``).
        backend: Simulator backend.

    Returns:
        A Trajectory of shape ``(B, 1, T)``.
    """
    goals = torch.as_tensor(goals, dtype=torch.float64).reshape(-1)
    unit = dataclasses.replace(body, noise_std=1.0)
    traj = simulate(
        unit,
        EnergyController(goals),
        duration=duration,
        dt=dt,
        num_trials=1,
        seed=seed,
        backend=backend,
    ).drop(transient)
    if sample_step is None:
        return traj
    if num_samples is None:
        raise ValueError("num_samples is required with sample_step")
    return natural_time(traj, sample_step, num_samples)


# =========================================================================== time
def natural_step(dt: float, length: float, reference_length: float) -> float:
    """Sampling step of a length-``length`` body in the natural time of the reference.

    A pendulum's time scale is ``sqrt(l / g)``: sampled every ``dt sqrt(l / l_ref)`` it has
    as many samples per swing as the reference sampled every ``dt``.
    """
    dt = check_real("dt", dt, min=0.0, closed="neither")
    length = check_real("length", length, min=0.0, closed="neither")
    ref = check_real("reference_length", reference_length, min=0.0, closed="neither")
    return dt * math.sqrt(length / ref)


def natural_time(traj: Trajectory, step: float, num_samples: int) -> Trajectory:
    """``traj`` resampled every ``step`` s from its first sample, by cubic-spline interpolation.

    A cubic spline (not-a-knot) errs by ``O(dt^4 d^4 theta / dt^4)``, far below the per-step
    noise in the angle's fourth differences; linear interpolation errs by
    ``O(dt^2 d^2 theta / dt^2)``, as large as that noise, and would bias :func:`noise_factor`.

    Args:
        traj: A trajectory ``(*batch, T)`` (e.g. its transient dropped).
        step: The new sampling step (s, > 0).
        num_samples: Samples of the result; ``(num_samples - 1) step`` must not exceed the
            trajectory's span.

    Returns:
        A Trajectory ``(*batch, num_samples)`` with ``dt = step``: angle and velocity
        interpolated (float64), ``clamped`` taken from the sample at or before each new time.

    Raises:
        ValueError: if the trajectory is too short for ``num_samples`` samples.
    """
    step = check_real("step", step, min=0.0, closed="neither")
    n = check_int("num_samples", num_samples, min=2)
    t_old = traj.time.numpy()
    t_new = t_old[0] + step * np.arange(n)
    if t_new[-1] > t_old[-1] + 1e-9 * step:
        raise ValueError(
            f"{n} samples every {step:g} s need {t_new[-1] - t_old[0]:.6g} s, the "
            f"trajectory spans {t_old[-1] - t_old[0]:.6g} s"
        )
    t_new = np.minimum(t_new, t_old[-1])
    shape = traj.batch_shape

    def interp(x: torch.Tensor) -> torch.Tensor:
        out = CubicSpline(t_old, x.numpy(), axis=-1)(t_new)
        return torch.from_numpy(np.ascontiguousarray(out).reshape(*shape, n))

    before = np.searchsorted(t_old, t_new, side="right") - 1
    return Trajectory(
        time=torch.from_numpy(t_new),
        theta=interp(traj.theta),
        omega=interp(traj.omega),
        clamped=traj.clamped[..., torch.from_numpy(before)],
        body=traj.body,
        controller=traj.controller,
        dt=step,
        meta={**traj.meta, "sample_step": step},
    )


# =========================================================================== alphabet
def draw_rows(rng: np.random.Generator, lengths: Sequence[int], num: int) -> np.ndarray:
    """Draw ``num`` rows uniformly (without replacement) from movements of given row counts.

    Args:
        rng: The generator (seeded by the caller).
        lengths: Rows of each movement, ``(n_movements,)``.
        num: Rows to draw, at most ``sum(lengths)``.

    Returns:
        ``(num, 2)`` int64 ``(movement, row)`` pairs, sorted.
    """
    sizes = np.asarray([check_int("length", int(v), min=0) for v in lengths], dtype=np.int64)
    total = int(sizes.sum())
    num = check_int("num", num, min=1, max=total)
    flat = np.sort(rng.choice(total, size=num, replace=False))
    edges = np.cumsum(sizes)
    movement = np.searchsorted(edges, flat, side="right")
    row = flat - (edges[movement] - sizes[movement])
    return np.stack([movement, row], axis=1).astype(np.int64)


def row_distances(
    mixture: WeibullGammaMixture, movement: np.ndarray, rows: np.ndarray
) -> tuple[np.ndarray, int]:
    """K-NN distances of some rows of one embedded movement, searched within the movement.

    Equal to the same rows of ``mixture.neighbor_distances(movement)`` (self-reference,
    the point itself excluded), at the cost of querying only ``rows``.

    Args:
        mixture: A mixture whose neighbour settings apply (``theiler`` must be 0).
        movement: ``(N, D)`` embedded points.
        rows: ``(r,)`` row indices.

    Returns:
        ``(r, K)`` scaled, floored distances and the effective reference size ``N - 1``.
    """
    if int(mixture.theiler) != 0:
        raise ValueError("row_distances needs theiler = 0 (the self-exclusion of fit)")
    if mixture.duplicates != "exclude":
        raise ValueError('row_distances needs duplicates="exclude" (self copy skipped)')
    rows = np.atleast_1d(np.asarray(rows))
    query = movement[np.concatenate([rows, rows[:1]])]  # >= 2 query points (sklearn's check)
    dist, _ = mixture.neighbor_distances(query, reference=movement)
    return dist[: len(rows)], int(movement.shape[0]) - 1


def pooled_likelihood(
    likelihood: DoFLikelihood,
    demonstration: Any,
    candidate_distances: Any,
    candidate_reference: int,
) -> DoFLikelihood:
    """The demonstration's likelihood in the alphabet fitted on demonstration + candidates.

    Args:
        likelihood: The demonstration's own likelihood (its mixture's settings, lags and
            pseudocount are reused; it is not changed).
        demonstration: The demonstration it was fitted on (one movement).
        candidate_distances: ``(R, K)`` distance rows of the imitator's candidates
            (:func:`draw_rows`, :func:`row_distances`), usually ``R`` = the
            demonstration's row count.
        candidate_reference: Their effective reference size; must equal the
            demonstration's (candidates as long as the demonstration), since one mixture's
            rates are fitted for one reference size.

    Returns:
        A new :class:`DoFLikelihood`: the pooled mixture, the demonstration's symbols,
        counts and ``Q`` recomputed in it; ``info["alphabet"] = "pooled"`` and the row
        counts of both sources.
    """
    movements = as_movements(demonstration)
    if len(movements) != 1:
        raise ValueError(
            f"the pooled alphabet takes one demonstration movement, got {len(movements)}"
        )
    embedded = delay_embed(movements.series[0], likelihood.embedding_lags)
    mixture = clone(likelihood.mixture)
    demo_dist, demo_ref = mixture.neighbor_distances(embedded)
    cand = as_float_array(candidate_distances, "candidate_distances", min_ndim=2, shape="(R, K)")
    if int(candidate_reference) != demo_ref:
        raise ValueError(
            f"candidate rows have reference size {candidate_reference}, the demonstration "
            f"{demo_ref}: simulate candidates with as many samples as the demonstration"
        )
    if mixture.autocorrelation_time == "auto":
        # tau of the demonstration's own series: the pooled rows are no one time series
        mixture.set_params(autocorrelation_time=autocorrelation_time(demo_dist))
    mixture.fit_distances(
        np.concatenate([demo_dist, cand]),
        demo_ref,
        n_features=embedded.shape[1],
        scale=mixture._scale_of(embedded),
    )
    symbols = mixture.predict_from_distances(demo_dist, demo_ref)
    k = int(mixture.n_components_)
    counts = transition_counts(symbols, k)[None]
    return DoFLikelihood(
        mixture=mixture,
        embedding_lags=likelihood.embedding_lags,
        pseudocount=likelihood.pseudocount,
        demo_symbols=[symbols],
        demo_counts=counts,
        joint=joint_probabilities(counts.sum(0), likelihood.pseudocount),
        info={
            **likelihood.info,
            "alphabet": "pooled",
            "demonstration_rows": int(demo_dist.shape[0]),
            "candidate_rows": int(cand.shape[0]),
        },
    )

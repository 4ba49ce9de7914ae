"""The observation model of recorded data: a body's movement seen through a sensor.

A demonstration recorded in a lab is not the simulator's state: an encoder reads the angle
at its own sampling instants, adds its own noise and rounds to its resolution. The
:class:`Sensor` states those three things, and :meth:`Sensor.observe` turns a simulated
trajectory into what that sensor would have recorded, so the imitator's candidates can be
seen through the same sensor as the demonstration (docs/science.md §3, "Recorded data").

How a recording is made, and therefore how :meth:`Sensor.observe` works:

1. **The body moves at its own integration step.** The pendulum's torque noise is drawn
   once per step and is not scaled by ``sqrt(dt)`` (:mod:`goalbayes.sim.simulator`), so
   its physics is that of :data:`BODY_STEP` (the paper's 0.01 s); a 20-Hz recording of it
   is *not* a pendulum simulated at 0.05 s. Candidates are simulated at
   :meth:`Sensor.integration_step` (``BODY_STEP``, or the sensor's interval when that is
   finer, the one case where no finer physics is available) and then observed.
2. **Sampling is point sampling (decimation), not averaging.** An encoder latches the
   angle at each sampling instant; it does not low-pass filter the movement between
   instants. When the sensor's interval is an integer multiple of the integration step
   (100 / 50 / 20 Hz from 0.01 s) the recorded samples *are* every ``k``-th simulated
   sample, exactly. Otherwise the instants fall between simulated samples and the angle is
   read from a cubic spline through them (error ``O(dt^4 theta'''')``, far below the
   per-step noise in the fourth differences; linear interpolation would err by
   ``O(dt^2 theta'')``, as large as that noise, see
   :func:`goalbayes.symbols.invariance.natural_time`).
3. **Additive white Gaussian noise** of sd :attr:`Sensor.noise_sd` (rad), independent
   between samples.
4. **Quantisation** to the grid ``q * round(x / q)`` (:attr:`Sensor.quantisation`, rad;
   a ``b``-bit encoder over one turn has ``q = 2 pi / 2^b``).

The observed velocity is the finite-difference velocity of the observed angle
(``numpy.gradient``), as :func:`goalbayes.sim.io.as_demonstration` gives a user's series.

:func:`estimate_sensor` estimates the sensor from a recording (noise level from the
high-frequency residual, quantisation from the value grid); :func:`resolve_sensor` turns
``infer_goal``'s ``sensor=`` argument (a Sensor, ``"estimate"`` or ``None``) into a Sensor.

Pure engine: no I/O; imports only :mod:`goalbayes.sim`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from goalbayes.sim.body import DTYPE, EnergyController, Pendulum
from goalbayes.sim.simulator import simulate_pendulum
from goalbayes.sim.trajectory import Trajectory

__all__ = [
    "BODY_STEP",
    "DIFFERENCE_ORDER",
    "Sensor",
    "SensorEstimate",
    "SensorWarning",
    "bits_to_step",
    "estimate_sensor",
    "resolve_sensor",
]

#: The integration step (s) at which the pendulum's physics is defined (the paper's).
BODY_STEP = 0.01
#: Order of the differences whose spread measures the sensor noise (see estimate_sensor).
DIFFERENCE_ORDER = 4
#: ``sd / MAD`` of a Gaussian.
MAD_TO_SD = 1.482602218505602
#: Relative tolerance within which an interval counts as an integer multiple of the step.
_MULTIPLE_TOL = 1e-6
#: Seed-sequence tag of the sensor's noise stream (distinct from the simulator's streams).
_NOISE_STREAM = 23
#: Differences beyond this many robust sd are dropped from the variance (barrier clamps).
_TRIM = 4.0
#: Variance of a standard normal truncated to +-_TRIM (the trimmed variance's correction).
_TRIM_VAR = 1.0 - 2 * _TRIM * math.exp(-0.5 * _TRIM**2) / math.sqrt(2 * math.pi) / math.erf(
    _TRIM / math.sqrt(2)
)
#: The gap quantile tried as the grid step when the smallest gap is off the grid.
_GRID_QUANTILE = 0.1
#: Blocks of the recording whose spread gives the noise estimate's standard error.
_BLOCKS = 8
#: Differences whose window has a sample within this many radians of the barrier are left
#: out of the noise estimate (the clamps' kinks; chosen on tuning seeds 4100-4119).
BARRIER_MARGIN = 0.02


class SensorWarning(UserWarning):
    """The recording cannot tell the answer (e.g. sensor noise too large for the symbols).

    A subclass of :class:`UserWarning` so that it can be filtered on its own::

        warnings.simplefilter("ignore", goalbayes.sim.sensor.SensorWarning)
    """


def bits_to_step(bits: int, span: float = 2 * math.pi) -> float:
    """The quantisation step (rad) of a ``bits``-bit encoder over ``span`` (one turn)."""
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or not 1 <= bits <= 64:
        raise ValueError(f"bits must be an integer in [1, 64] (e.g. 12), got {bits!r}")
    return float(span) / 2.0 ** int(bits)


def _check_nonnegative(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"Sensor {name} must be a number >= 0 (rad), got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"Sensor {name} must be a finite number >= 0 (rad), got {value!r}")
    return v


@dataclasses.dataclass(frozen=True)
class Sensor:
    """What a sensor does to a movement: sampling interval, additive noise, quantisation.

    ``Sensor()`` is the identity (the simulator's own samples, no noise, no rounding).

    Attributes:
        interval: Sampling interval (s, > 0); ``None``: the interval of the trajectory it
            observes (a demonstration's sensor is always at the demonstration's interval).
        noise_sd: Standard deviation of the additive white Gaussian noise (rad, >= 0).
        quantisation: Step of the value grid (rad, >= 0; 0: no rounding), e.g.
            ``bits_to_step(12)`` for a 12-bit encoder over one turn.
    """

    interval: float | None = None
    noise_sd: float = 0.0
    quantisation: float = 0.0

    def __post_init__(self) -> None:
        if self.interval is not None:
            iv = self.interval
            if isinstance(iv, bool) or not isinstance(iv, (int, float, np.floating, np.integer)):
                raise ValueError(f"Sensor interval must be a number > 0 (s) or None, got {iv!r}")
            if not (math.isfinite(float(iv)) and float(iv) > 0):
                raise ValueError(f"Sensor interval must be a finite number > 0 (s), got {iv!r}")
            object.__setattr__(self, "interval", float(iv))
        object.__setattr__(self, "noise_sd", _check_nonnegative("noise_sd", self.noise_sd))
        object.__setattr__(
            self, "quantisation", _check_nonnegative("quantisation", self.quantisation)
        )

    # ------------------------------------------------------------------ description
    @property
    def is_identity(self) -> bool:
        """No noise and no rounding (the interval alone changes only the sampling)."""
        return self.noise_sd == 0.0 and self.quantisation == 0.0

    def at(self, interval: float) -> Sensor:
        """This sensor at ``interval`` (s); refused if it states another interval.

        Raises:
            ValueError: if :attr:`interval` is set and differs from ``interval`` by more
                than one part in a million.
        """
        interval = float(interval)
        if self.interval is not None and not math.isclose(
            self.interval, interval, rel_tol=_MULTIPLE_TOL
        ):
            raise ValueError(
                f"the sensor samples every {self.interval:g} s but the demonstration every "
                f"{interval:g} s; use Sensor(interval=None) or the demonstration's interval"
            )
        return dataclasses.replace(self, interval=interval)

    def integration_step(self, interval: float | None = None) -> float:
        """The step (s) at which candidates are simulated before this sensor observes them.

        :data:`BODY_STEP`, or the sampling interval when it is finer (then the simulation
        is sampled as it is integrated, as before this model existed).
        """
        iv = self.interval if interval is None else float(interval)
        if iv is None:
            raise ValueError("the sensor has no interval; use sensor.at(demonstration.dt)")
        return min(BODY_STEP, iv)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description (recorded in posterior.settings and the manifest)."""
        return {
            "interval": self.interval,
            "noise_sd": self.noise_sd,
            "quantisation": self.quantisation,
        }

    def describe(self) -> str:
        """One line for the CLI: ``sensor: 50 Hz, noise 2.0 mrad, quantisation 1.53 mrad``."""
        rate = "the recording's rate" if self.interval is None else f"{1 / self.interval:.4g} Hz"
        noise = f"noise {1e3 * self.noise_sd:.3g} mrad" if self.noise_sd else "no noise"
        quant = (
            f"quantisation {1e3 * self.quantisation:.3g} mrad"
            if self.quantisation
            else "no quantisation"
        )
        return f"{rate}, {noise}, {quant}"

    # ------------------------------------------------------------------ observation
    def observe(self, traj: Trajectory, seed: int) -> Trajectory:
        """What this sensor records of a simulated trajectory.

        Args:
            traj: A trajectory ``(*batch, T)`` simulated at the body's integration step
                (:meth:`integration_step`), e.g. candidates ``(B, n, T)``.
            seed: Seed of the sensor noise. Trial ``j`` (the last batch axis) of every grid
                point gets the same noise (common random numbers, like the simulator's),
                drawn from its own generator seeded from ``(seed, j)``: the same numbers
                whatever the batch.

        Returns:
            The recorded trajectory: samples every :attr:`interval` s from the first one
            (:attr:`interval` ``None``: the trajectory's own), angle with noise and
            rounding, finite-difference velocity, ``clamped`` of the sample at or before
            each instant; ``meta["sensor"]`` records the sensor. The identity sensor at
            the trajectory's own interval returns ``traj`` itself.

        Raises:
            ValueError: if the interval is finer than the trajectory's step, or the
                trajectory is too short for two samples.
        """
        interval = traj.dt if self.interval is None else self.interval
        same_rate = math.isclose(interval, traj.dt, rel_tol=_MULTIPLE_TOL)
        if same_rate and self.is_identity:
            return traj
        if interval < traj.dt * (1 - _MULTIPLE_TOL):
            raise ValueError(
                f"a sensor sampling every {interval:g} s cannot observe a trajectory simulated "
                f"every {traj.dt:g} s; simulate at sensor.integration_step()"
            )
        theta, time, before = _sample(traj, interval)
        if self.noise_sd > 0:
            theta = theta + self.noise_sd * _noise(theta.shape, seed)
        if self.quantisation > 0:
            theta = self.quantisation * np.round(theta / self.quantisation)
        omega = np.gradient(theta, interval, axis=-1) if theta.shape[-1] > 1 else 0 * theta
        return Trajectory(
            time=torch.from_numpy(np.ascontiguousarray(time)),
            theta=torch.from_numpy(np.ascontiguousarray(theta)),
            omega=torch.from_numpy(np.ascontiguousarray(omega)),
            clamped=traj.clamped[..., torch.from_numpy(before)],
            body=traj.body,
            controller=traj.controller,
            dt=float(interval),
            meta={**traj.meta, "sensor": self.at(interval).to_dict()},
        )


def _sample(traj: Trajectory, interval: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point samples every ``interval`` s: ``(theta (*batch, n), time (n,), before (n,))``."""
    t_old = traj.time.numpy()
    span = float(t_old[-1] - t_old[0])
    n = int(math.floor(span / interval * (1 + _MULTIPLE_TOL))) + 1
    if n < 2:
        raise ValueError(
            f"the trajectory spans {span:g} s, too short for two samples every {interval:g} s"
        )
    ratio = interval / traj.dt
    k = int(round(ratio))
    theta = traj.theta.numpy()
    if abs(ratio - k) <= _MULTIPLE_TOL * ratio:
        idx = np.arange(n) * k
        idx = idx[idx < t_old.size]
        return theta[..., idx], t_old[idx], idx  # decimation: exact samples
    from scipy.interpolate import CubicSpline

    t_new = np.minimum(t_old[0] + interval * np.arange(n), t_old[-1])
    out = CubicSpline(t_old, theta, axis=-1)(t_new)
    before = np.searchsorted(t_old, t_new, side="right") - 1
    return np.asarray(out, dtype=np.float64), t_new, before


def _noise(shape: tuple[int, ...], seed: int) -> np.ndarray:
    """Standard normal ``shape`` noise; the last batch axis (trial ``j``) seeds the stream."""
    if len(shape) == 1:
        shape = (1, *shape)
        squeeze = True
    else:
        squeeze = False
    trials, steps = shape[-2], shape[-1]
    rows = np.stack(
        [
            np.random.default_rng(
                np.random.SeedSequence([int(seed), _NOISE_STREAM, j])
            ).standard_normal(steps)
            for j in range(trials)
        ]
    )  # (trials, steps)
    out = np.broadcast_to(rows, shape)
    return out[0] if squeeze else out


# =========================================================================== estimation
@dataclasses.dataclass(frozen=True)
class SensorEstimate:
    """The sensor estimated from a recording, with what the estimate rests on.

    Attributes:
        sensor: The estimated :class:`Sensor` (``noise_sd`` 0 when the residual above the
            body's own is not distinguishable from zero).
        raw_noise_sd: The noise estimate before that test (rad; may be 0 when the
            residual is below the body's own).
        noise_se: Standard error of ``raw_noise_sd**2`` (rad^2): the spread over
            :data:`_BLOCKS` blocks of the recording and the body share's variability.
        body_share: Fraction of the difference variance the body's own dynamics explain.
    """

    sensor: Sensor
    raw_noise_sd: float
    noise_se: float
    body_share: float

    def to_dict(self) -> dict[str, Any]:
        return self.sensor.to_dict() | {
            "estimated": True,
            "raw_noise_sd": self.raw_noise_sd,
            "noise_var_se": self.noise_se,
            "body_share": self.body_share,
        }


def _robust_var(x: np.ndarray) -> float:
    """Variance of a 1-D array after dropping values beyond 4 robust sd of its median.

    The robust sd is ``MAD_TO_SD * MAD``; what remains gives the plain variance, divided by
    that of a standard normal truncated at the same point. It is not discrete on quantised
    data (a MAD of rounded values is a multiple of the step), and barrier clamps, rare
    large outliers, do not count. 0 for fewer than 2 values.
    """
    if x.size < 2:
        return 0.0
    med = float(np.median(x))
    scale = MAD_TO_SD * float(np.median(np.abs(x - med)))
    keep = x if scale == 0 else x[np.abs(x - med) <= _TRIM * scale]
    return float(np.var(keep)) / _TRIM_VAR if keep.size > 1 else 0.0


def _away_from_barrier(x: np.ndarray, theta_min: float, order: int) -> np.ndarray:
    """The ``order``-th differences of ``x`` whose window keeps clear of the barrier.

    At the barrier the body is clamped: a kink whose large differences span the ``order +
    1`` samples of every window that touches it. Trimming removes only the largest of
    them; the rest widen the distribution, more so as sensor noise raises the trimming
    point (a goal-failed movement meets the barrier every swing: at 20 Hz a fifth of the
    windows, and the estimate erred by up to 1.35 times the truth on tuning seeds). So
    every window with a sample within :data:`BARRIER_MARGIN` of ``+-theta_min`` (or inside
    it) is left out, in the recording as in the body's calibration. No barrier
    (``theta_min`` 0): every difference is kept.
    """
    d = np.diff(x, n=order)
    if theta_min <= 0 or d.size == 0:
        return d
    near = np.abs((x + np.pi) % (2 * np.pi) - np.pi) < theta_min + BARRIER_MARGIN
    touched = np.convolve(near.astype(np.int64), np.ones(order + 1, np.int64), "valid") > 0
    return d[~touched]


def _white_gain(order: int) -> float:
    """Variance of the ``order``-th difference of unit white noise: ``C(2 order, order)``."""
    return float(math.comb(2 * order, order))


def quantisation_step(theta: np.ndarray) -> float:
    """The step of the value grid of a recording (rad), 0 if the values lie on none.

    The smallest gap between distinct sorted values is the grid-step candidate ``q0``; the
    values lie on a grid when at least 90 % of the gaps are integer multiples of ``q0``
    (within 5 % of it) and the median gap is at most 50 steps (a grid the movement visits
    densely). The step is then refined as the median of ``gap / round(gap / q0)``.
    Unquantised floats fail the test (their gaps are not multiples of the smallest one).
    When the smallest gap fails, the gaps' 10th percentile is tried as ``q0``: a few
    values off the grid (the reader's spline through 1 % dropped samples) split grid gaps
    into arbitrary small ones, and the rest of the recording still lies on its grid.
    """
    v = np.unique(np.asarray(theta, dtype=np.float64).ravel())
    if v.size < 10:
        return 0.0
    scale = max(float(np.max(np.abs(v))), 1.0)
    gaps = np.diff(v)
    gaps = gaps[gaps > 1e-12 * scale]  # float noise of a printed value
    if gaps.size < 10:
        return 0.0
    for q0 in (float(gaps.min()), float(np.quantile(gaps, _GRID_QUANTILE))):
        r = gaps / q0
        on_grid = (np.abs(r - np.round(r)) <= 0.05) & (np.round(r) >= 1)
        if on_grid.mean() >= 0.9 and float(np.median(r)) <= 50:
            return float(np.median(gaps[on_grid] / np.round(r[on_grid])))
    return 0.0


@functools.lru_cache(maxsize=32)
def body_difference_var(
    mass: float,
    length: float,
    gravity: float,
    theta_min: float,
    noise_std: float,
    interval: float,
    order: int = DIFFERENCE_ORDER,
) -> tuple[float, float]:
    """Variance of the ``order``-th differences of the body's own clean movement.

    Calibrated against the clean simulator: the body (its torque noise included, no
    sensor) simulated at :data:`BODY_STEP` (or ``interval`` when finer), observed by the
    identity sensor every ``interval`` s, at the two goals of the paper's demonstrations
    (0 and ``theta_min``; 0 and 0.5 rad without a bound), 4 actions each of 60 s (10 s
    dropped), fixed seed 4023 (a tuning seed): the body's share of a recording's
    high-frequency residual, which is not sensor noise.

    Returns:
        ``(mean, sd)`` over the 8 calibration actions of their trimmed variance
        (:func:`_robust_var`, rad^2): the body's share and how much it varies from one
        movement to another (large at 20 Hz, where the smooth movement's own fourth
        differences and the barrier's clamps are no longer negligible).
    """
    body = Pendulum(
        mass=mass, length=length, gravity=gravity, theta_min=theta_min, noise_std=noise_std
    )
    goals = torch.tensor([0.0, theta_min if theta_min > 0 else 0.5], dtype=DTYPE)
    sensor = Sensor(interval=interval)
    traj = simulate_pendulum(
        body,
        EnergyController(goals),
        duration=70.0,
        dt=sensor.integration_step(),
        num_trials=4,
        seed=4023,
        backend="numba",
    ).drop(10.0)
    obs = sensor.observe(traj, seed=0).theta.numpy()
    per = np.array(
        [
            _robust_var(_away_from_barrier(x, theta_min, order))
            for x in obs.reshape(-1, obs.shape[-1])
        ]
    )
    return float(per.mean()), float(per.std(ddof=1))


def estimate_sensor(demonstration: Trajectory, *, body: Pendulum | None = None) -> SensorEstimate:
    """Estimate the sensor that recorded a demonstration.

    Quantisation: :func:`quantisation_step` of the recorded angles.

    Noise: the recorded angle is ``x = s + e`` (the body's movement ``s``, white sensor
    noise ``e`` of variance ``sigma^2``, rounding error of variance ``q^2 / 12``). Its
    ``k``-th differences (``k`` = :data:`DIFFERENCE_ORDER`) remove the smooth movement;
    what remains is the body's own high-frequency part (the per-step torque noise,
    :func:`body_difference_var`, calibrated on the clean simulator at the recording's
    interval) plus ``C(2k, k) (sigma^2 + q^2 / 12)``. So::

        sigma^2 = (V - V_body) / C(2k, k) - q^2 / 12,

    ``V`` the trimmed variance (:func:`_robust_var`) of the recording's differences. Its
    standard error combines the spread of the same estimate over 8 blocks of the recording
    with how much ``V_body`` varies between calibration movements; an estimate below twice
    that error is not distinguishable from zero and gives
    ``noise_sd = 0`` (clean data stay clean: the identity sensor). The test against known
    truth is in tests/unit/sim/test_sensor.py.

    Args:
        demonstration: A one-trial trajectory (a recording, or a simulated movement).
        body: The body that produced it; ``None``: ``demonstration.body``.

    Returns:
        A :class:`SensorEstimate` whose ``sensor`` has the demonstration's interval.
    """
    body = demonstration.body if body is None else body
    theta = demonstration.theta.reshape(-1).numpy().astype(np.float64)
    dt = float(demonstration.dt)
    q = quantisation_step(theta)
    k = DIFFERENCE_ORDER
    v_body, v_body_sd = body_difference_var(
        float(body.mass),
        float(body.length),
        float(body.gravity),
        float(body.theta_min),
        float(body.noise_std),
        round(dt, 12),
    )
    gain = _white_gain(k)

    tm = float(body.theta_min)

    def sigma2(x: np.ndarray) -> float:
        return (_robust_var(_away_from_barrier(x, tm, k)) - v_body) / gain - q * q / 12.0

    est = sigma2(theta)
    blocks = [b for b in np.array_split(theta, _BLOCKS) if b.size > 4 * k]
    per_block = np.array([sigma2(b) for b in blocks])
    se = float(per_block.std(ddof=1) / math.sqrt(len(per_block))) if len(per_block) > 1 else 0.0
    se = math.sqrt(se**2 + (v_body_sd / gain) ** 2)  # + the body share's own variability
    raw = math.sqrt(max(est, 0.0))
    noise = raw if est > 2.0 * se else 0.0
    v_all = _robust_var(_away_from_barrier(theta, tm, k))
    share = float(v_body / v_all) if v_all > 0 else 1.0
    return SensorEstimate(Sensor(dt, noise, q), raw, se, share)


def resolve_sensor(
    sensor: Sensor | str | None | Mapping[str, Any],
    demonstration: Trajectory,
    *,
    body: Pendulum | None = None,
) -> tuple[Sensor, dict[str, Any]]:
    """The demonstration's sensor from ``infer_goal``'s ``sensor=`` argument.

    Args:
        sensor: ``"estimate"`` (:func:`estimate_sensor`), ``None`` (the identity), a
            :class:`Sensor` (its interval must be the demonstration's, or ``None``), or a
            mapping of Sensor fields.
        demonstration: The one-trial demonstration.
        body: The body that produced it (for the estimate); ``None``: its own.

    Returns:
        ``(sensor at the demonstration's interval, record)``, the record the JSON-friendly
        description for posterior.settings and the manifest (``"estimated"`` says how).

    Raises:
        ValueError: for anything else (one line saying what would work).
    """
    if isinstance(sensor, str):
        if sensor != "estimate":
            raise ValueError(
                f"sensor must be 'estimate', None (the identity) or a Sensor, got {sensor!r}"
            )
        est = estimate_sensor(demonstration, body=body)
        return est.sensor, est.to_dict()
    if sensor is None:
        s = Sensor(demonstration.dt)
    elif isinstance(sensor, Sensor):
        s = sensor.at(demonstration.dt)
    elif isinstance(sensor, Mapping):
        s = Sensor(**dict(sensor)).at(demonstration.dt)
    else:
        raise ValueError(
            f"sensor must be 'estimate', None (the identity) or a Sensor, got "
            f"{type(sensor).__name__}"
        )
    return s, s.to_dict() | {"estimated": False}


# =========================================================================== can it tell?
#: Synthetic demonstrations per kind in :func:`recording_check`.
CHECK_DRAWS = 100
#: A side answer counts as confident at this posterior probability (the targets' level).
CONFIDENT = 0.95


def dm_scores(conc: np.ndarray, totals: np.ndarray) -> np.ndarray:
    """``(D, n_G)`` log p(X_d | G) of aggregated counts ``totals (D, M, M)`` (shared chain).

    Under the table's model every swing is a draw of the one uncertain chain, so the
    aggregated counts are Dirichlet-multinomial per row; the multinomial coefficients do
    not depend on G and are left out.
    """
    from scipy.special import gammaln

    a = conc[None]  # (1, n_G, M, M)
    x = totals[:, None]  # (D, 1, M, M)
    n, a0 = x.sum(-1), a.sum(-1)
    return (gammaln(a0) - gammaln(n + a0) + (gammaln(x + a) - gammaln(a)).sum(-1)).sum(-1)


def recording_check(
    concentration: np.ndarray,
    goals: np.ndarray,
    theta_min: float,
    observation_counts: np.ndarray,
    *,
    seed: int,
    draws: int = CHECK_DRAWS,
) -> dict[str, float]:
    """Can a demonstration of this size, through this sensor, tell the two sides apart?

    A parametric check of the likelihood's own dispersion: synthetic demonstrations of
    the two kinds (goal-failed: the grid's smallest goal; goal-achieved: its first goal at
    or above the barrier) are drawn from the table's model (a chain from the Dirichlet
    of that goal's observed-through-the-sensor candidates, then the demonstration's own
    transition totals out of every symbol), and each is scored on the whole grid (uniform
    prior). ``power_failed`` / ``power_achieved`` are the fractions that get the right
    side with posterior probability >= :data:`CONFIDENT`. When the sensor blurs the
    candidates of the two sides into the same symbol statistics, both fall: the data,
    not a threshold, say that this recording cannot tell.

    Args:
        concentration: ``(n_G, M, M)`` the table's concentrations over the G grid.
        goals: ``(n_G,)`` the grid.
        theta_min: The barrier.
        observation_counts: ``(n_obs, M, M)`` the demonstration's swings.
        seed: Seed of the synthetic draws.
        draws: Synthetic demonstrations per kind.

    Returns:
        ``{"power_failed", "power_achieved", "power"}`` (``power`` the smaller), or an
        empty dict when the grid has goals on one side only.
    """
    conc = np.asarray(concentration, dtype=np.float64)
    g = np.asarray(goals, dtype=np.float64)
    below = g < theta_min - 1e-9
    if conc.ndim != 3 or not below.any() or below.all():
        return {}
    rows = np.asarray(observation_counts).sum(0).sum(-1).astype(np.int64)  # (M,)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), _NOISE_STREAM, 1]))
    out = {}
    for kind, k in (("failed", 0), ("achieved", int(np.flatnonzero(~below)[0]))):
        totals = np.zeros((draws,) + conc.shape[1:])
        for d in range(draws):
            for i, n in enumerate(rows):
                if n > 0:
                    totals[d, i] = rng.multinomial(n, rng.dirichlet(conc[k, i]))
        ll = dm_scores(conc, totals)  # (D, n_G)
        post = np.exp(ll - ll.max(-1, keepdims=True))
        p_below = (post * below).sum(-1) / post.sum(-1)
        right = p_below >= CONFIDENT if kind == "failed" else p_below <= 1 - CONFIDENT
        out[f"power_{kind}"] = float(right.mean())
    out["power"] = min(out["power_failed"], out["power_achieved"])
    return out


def warn_if_cannot_tell(
    p_below: float,
    check: Mapping[str, float],
    sensor: Mapping[str, Any] | None,
    prior_below: float | None = None,
) -> str | None:
    """Warn (:class:`SensorWarning`) when the side answer is vague; returns the message.

    Vague: ``P(G < theta_min)`` between ``1 - CONFIDENT`` and :data:`CONFIDENT` (neither
    side confident). The message names the sensor noise, the check's power (how often a
    demonstration of this size through this sensor gets a confident right side) and what
    would help; when the power is itself confident (>= :data:`CONFIDENT`), it says the
    sensor is not the reason (e.g. an unconverged sampling engine). Also warns when the
    answer is confident but the check's power is below one half: a confident answer the
    sensor cannot support. ``check["power"]`` is the smallest power the check knows of
    (with :func:`goalbayes.models.goal.holdout_check`'s, which also sees the table's own
    sampling error, when ``infer_goal`` ran it). Silent when the
    prior itself puts all its mass on one side (``prior_below`` 0 or 1: the prior, not the
    recording, answers the side question).
    """
    if not check:
        return None
    if prior_below is not None and not 1e-9 < prior_below < 1 - 1e-9:
        return None
    vague = 1 - CONFIDENT < p_below < CONFIDENT
    if not vague and check["power"] >= 0.5:
        return None
    noise = float((sensor or {}).get("noise_sd", 0.0))
    quant = float((sensor or {}).get("quantisation", 0.0))
    sensor_txt = f"noise {1e3 * noise:.2g} mrad, quantisation {1e3 * quant:.2g} mrad"
    power = (
        f"{100 * check['power_failed']:.0f} % (goal-failed) / "
        f"{100 * check['power_achieved']:.0f} % (goal-achieved) of simulated cases"
    )
    if "holdout_trials" in check:  # the table's own sampling error (models.goal.holdout_check)
        n = int(check["holdout_trials"])
        power += (
            f" and {round(n * check['holdout_power_failed'])}/{n} / "
            f"{round(n * check['holdout_power_achieved'])}/{n} held-out candidate trials"
        )
    if check["power"] < CONFIDENT:
        state = f"P(G < theta_min) = {p_below:.2f} is vague" if vague else "a confident side"
        msg = (
            f"{state}: through this sensor ({sensor_txt}) a demonstration of this length gets "
            f"a confident right side in only {power}; a longer recording or a less noisy "
            "sensor would help"
        )
    else:  # vague although such recordings usually are not: not the sensor's doing
        msg = (
            f"P(G < theta_min) = {p_below:.2f} is vague, although through this sensor "
            f"({sensor_txt}) a demonstration of this length gets a confident right side in "
            f"{power}: the sensor is not the reason (check the engine's convergence and the "
            "model's fit)"
        )
    import warnings

    warnings.warn(msg, SensorWarning, stacklevel=3)
    return msg

"""Loading a user's observed angle series as a demonstration (``goalbayes infer FILE``).

Units: ``theta`` in **radians** (0 = top, pi = bottom), ``time`` in **seconds**.

Formats:

* CSV (UTF-8, with or without a byte-order mark) with a header naming the columns
  ``time`` and ``theta`` (other columns are ignored);
* NPZ with 1-D arrays ``time`` and ``theta``;
* an NPZ written by :meth:`goalbayes.sim.Trajectory.save`: one trial is read (pass
  ``trial=N`` when the file holds several).

``theta`` may be wrapped or unwrapped (it is unwrapped here); ``time`` must be strictly
increasing. The sampling interval ``dt`` is the median time step.

Lab files (timestamps with jitter, dropped samples):

* **Jitter.** Every step may differ from ``dt`` by up to :data:`JITTER_TOLERANCE`
  (25 %) of it. A series whose steps all lie within 1 % of ``dt`` is used as it is
  (bit-identical); otherwise it is **resampled onto the uniform grid**
  ``t0, t0 + dt, ...`` by a not-a-knot **cubic spline** through the unwrapped angle
  (:class:`scipy.interpolate.CubicSpline`). Cubic, not linear: a pendulum's angle is
  smooth, and a spline's error falls as ``dt**4`` where linear interpolation's falls as
  ``dt**2`` and flattens every peak, which adds exactly the small-scale error the
  pointwise dimensions are sensitive to (issue 23). The grid's interval is the
  least-squares slope of time against sample number (:func:`sampling_interval`), not the
  median step, and a warning says how large the jitter was.
* **Gaps.** A step of about ``k dt`` (``k >= 2``; more than 1 + the tolerance) is
  ``k - 1`` dropped samples. Gaps of up to :data:`MAX_GAP_SAMPLES` dropped samples are
  filled by the same spline, with a warning naming how many and where. A longer gap is
  refused (naming its row), unless ``segment="longest"`` (``--segment longest``) asks for
  the longest part of the series between such gaps.
* **Another interval.** ``dt=X`` (``--dt X``) resamples the series onto an ``X``-s grid by
  the same spline. Only a coarser interval is accepted (a finer one would invent data).

A row that cannot be used is refused with its line number and the reason (an empty cell,
text that is not a number, a missing column); a file that ends in the middle of its last
row (no final newline and that row shorter than every other) has that row dropped, with a
warning. Columns named twice are refused.

The series must be one the observed body can have produced, since the candidates are
simulated at its sampling interval (docs/science.md §3). Refused, each with a one-line
message: an interval too coarse for the body (e.g. times in milliseconds, or 10-Hz data
the simulator cannot integrate), an interval so fine that the candidate simulations would
not fit in memory, angles that look like degrees or are absurdly large, and angular speeds
or accelerations far beyond what the pendulum can reach.

Every problem raises :class:`ValueError` with a one-line message naming the file (no
traceback text), which the CLI prints with exit code 2.
"""

from __future__ import annotations

import csv
import math
import os
import warnings
from pathlib import Path

import numpy as np
import torch

from goalbayes._files import regular_file
from goalbayes._validation import check_int
from goalbayes.sim.body import EnergyController, Pendulum
from goalbayes.sim.simulator import BYTES_PER_SAMPLE, check_step_size
from goalbayes.sim.trajectory import Trajectory, _one_line, one_trial, read_npz

__all__ = [
    "JITTER_TOLERANCE",
    "MAX_GAP_SAMPLES",
    "MIN_SAMPLES",
    "SEGMENTS",
    "as_demonstration",
    "check_infer_arguments",
    "check_plausible",
    "check_trajectory",
    "outside_reach",
    "load_series",
]

#: The shortest series accepted (about two swings at dt = 0.01 s, and enough for a
#: 10-lag embedding with 10 neighbours).
MIN_SAMPLES = 200
#: ``dt * sqrt(g / l)`` below this is refused: more than ~60000 samples per small swing,
#: and the candidates simulated at that step would need gigabytes per trial-minute.
MIN_BODY_STEP = 1e-4
#: Angles beyond this many radians in absolute value are refused as absurd.
MAX_ABS_ANGLE = 1e4
#: A series whose angles span more than this many radians (about 16 turns) or exceed it in
#: absolute value is taken for degrees: a pendulum held below its barrier cannot turn over.
DEGREES_RANGE = 100.0
#: The 99th percentile of ``|omega|`` may be at most this many times ``sqrt(4 g / l)``,
#: the speed at the bottom of a swing from rest on top.
SPEED_FACTOR = 3.0
#: The 99th percentile of ``|theta''|`` may be at most this many times
#: ``g / l + 4 sqrt(4 g / l) g / l + 4 noise_std / (m l^2)`` (gravity, the energy
#: controller at gain 1, and the noise), which covers every body-made acceleration.
ACCEL_FACTOR = 3.0
#: Each time step may differ from the median step by this fraction of it (timestamp jitter).
JITTER_TOLERANCE = 0.25
#: Steps within this fraction of the median step are a uniform series, used unchanged.
UNIFORM_TOLERANCE = 0.01
#: Gaps of up to this many dropped samples are interpolated (with a warning).
MAX_GAP_SAMPLES = 5
#: What ``segment=`` accepts: ``None`` (the whole series) or ``"longest"``.
SEGMENTS = (None, "longest")
#: The candidate simulation used to state what a too-fine interval would cost.
_CANDIDATE_EXAMPLE = (100, 60.0)  # trials, seconds


def load_series(
    path: str | os.PathLike,
    *,
    trial: int | None = None,
    body: Pendulum | None = None,
    segment: str | None = None,
    dt: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Read and validate ``(time, theta)`` (seconds, radians) from a CSV or NPZ file.

    Args:
        path: The file (``.csv``, ``.txt`` or ``.npz``).
        trial: For an NPZ holding several trials (a :meth:`Trajectory.save` file of a
            multi-trial or batched run, or a 2-D ``theta``), the trial to read (flat
            index); required then, refused as ambiguous otherwise.
        body: The body the series is checked against (:func:`check_plausible`); default
            the paper's pendulum ``Pendulum()`` (m = 1 kg, l = 1 m, g = 9.8, noise 1).
        segment: ``None``: the whole series (a gap longer than :data:`MAX_GAP_SAMPLES`
            is refused); ``"longest"``: the longest part between such gaps.
        dt: Resample onto this interval (s; at least the series' own); default: keep it.

    Returns:
        ``time (T,)`` and unwrapped ``theta (T,)``, float64, uniformly sampled.

    Raises:
        ValueError: file missing, not a regular file, unreadable or malformed (naming
            the line and the reason); missing or repeated columns; NaN/inf; complex
            values; non-monotonic time, jitter beyond :data:`JITTER_TOLERANCE`, a long
            gap; fewer than :data:`MIN_SAMPLES` samples; several trials without
            ``trial``; a series the body cannot have produced (:func:`check_plausible`).
    """
    path = Path(path)
    if segment not in SEGMENTS:
        raise ValueError(f"{path}: segment must be None or 'longest', got {_short(segment)}")
    if dt is not None:
        try:
            dt = check_real_positive("dt", dt)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    try:
        regular_file(path, "data file")
    except ValueError as exc:
        raise ValueError(str(exc).replace("data file ", "", 1)) from None
    suffix = path.suffix.lower()
    if suffix == ".npz":
        time, theta = _read_npz(path, trial)
    elif suffix in (".csv", ".txt"):
        if trial not in (None, 0):
            raise ValueError(f"{path}: a CSV holds one series; trial={trial!r} does not apply")
        time, theta = _read_csv(path)
    else:
        raise ValueError(f"{path}: unsupported format {suffix or '(none)'}; use .csv or .npz")
    time, theta = _validate(path, time, theta)
    time, theta = regularise(time, theta, name=str(path), segment=segment, dt=dt)
    check_plausible(time, theta, body=Pendulum() if body is None else body, name=str(path))
    return time, np.unwrap(theta)


def _short(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_real_positive(name: str, value: object) -> float:
    """``value`` as a positive finite float, or a one-line ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a positive number of seconds, got {_short(value)}")
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive number of seconds, got {_short(value)}")
    return v


def regularise(
    time: np.ndarray,
    theta: np.ndarray,
    *,
    name: str = "series",
    segment: str | None = None,
    dt: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A validated series (strictly increasing time) on a uniform grid (module docstring).

    A series already uniform (every step within 1 % of the median) and no ``dt`` is
    returned unchanged. Otherwise jitter within :data:`JITTER_TOLERANCE` and gaps of up to
    :data:`MAX_GAP_SAMPLES` dropped samples are resampled by a cubic spline (a warning
    names the gaps); a longer gap is refused, or with ``segment="longest"`` the longest
    part between long gaps is kept (a warning says which).

    Args:
        time, theta: ``(T,)`` seconds and radians.
        name: How the series is named in messages.
        segment: ``None`` or ``"longest"``.
        dt: Target interval (s); default the median step.

    Returns:
        ``time (T',)`` and ``theta (T',)`` (the angle unwrapped when resampled).
    """
    steps = np.diff(time)
    step = float(np.median(steps))
    ratio = steps / step
    uniform = bool(np.all(np.abs(ratio - 1.0) <= UNIFORM_TOLERANCE))
    if uniform and (dt is None or math.isclose(dt, step, rel_tol=UNIFORM_TOLERANCE)):
        return time, theta
    short = ratio < 1.0 - JITTER_TOLERANCE
    if np.any(short):
        i = int(np.flatnonzero(short)[0])
        raise ValueError(
            f"{name}: time step at sample {i + 1} is {steps[i]:.3g} s, less than "
            f"{1 - JITTER_TOLERANCE:.0%} of the median {step:.3g} s: timestamps jitter beyond "
            f"the tolerance (+-{JITTER_TOLERANCE:.0%} of the interval); not a uniformly "
            "sampled series"
        )
    gap = ratio > 1.0 + JITTER_TOLERANCE
    missing = np.where(gap, np.maximum(np.rint(ratio) - 1, 1), 0).astype(np.int64)
    long_gap = missing > MAX_GAP_SAMPLES
    theta = np.unwrap(theta)
    if np.any(long_gap):
        where = np.flatnonzero(long_gap)
        if segment != "longest":
            i = int(where[0])
            raise ValueError(
                f"{name}: {int(missing[i])} samples missing after sample {i} (t = "
                f"{time[i]:.6g} s; gaps of up to {MAX_GAP_SAMPLES} are interpolated) and "
                f"{len(where)} such gap(s) in all; use segment='longest' (--segment longest) "
                "for the longest clean part"
            )
        bounds = np.concatenate([[0], where + 1, [time.size]])
        lengths = np.diff(bounds)
        k = int(np.argmax(lengths))
        lo, hi = int(bounds[k]), int(bounds[k + 1])
        warnings.warn(
            f"{name}: using samples {lo} to {hi - 1} (t = {time[lo]:.6g} to "
            f"{time[hi - 1]:.6g} s), the longest part between {len(where)} gap(s) of more "
            f"than {MAX_GAP_SAMPLES} dropped samples",
            UserWarning,
            stacklevel=3,
        )
        time, theta, missing = time[lo:hi], theta[lo:hi], missing[lo : hi - 1]
        if time.size < MIN_SAMPLES:
            raise ValueError(
                f"{name}: the longest part between gaps has {time.size} samples; need >= "
                f"{MIN_SAMPLES}"
            )
    ratio = np.diff(time) / step
    jitter = float(np.max(np.abs(ratio - np.maximum(np.rint(ratio), 1.0))))
    if missing.sum() > 0:
        where = np.flatnonzero(missing)
        first = int(where[0])
        warnings.warn(
            f"{name}: {int(missing.sum())} dropped sample(s) in {len(where)} gap(s) "
            f"interpolated (cubic spline), the first after sample {first} (t = "
            f"{time[first]:.6g} s)",
            UserWarning,
            stacklevel=3,
        )
    target = sampling_interval(time, step) if dt is None else dt
    if target < step * (1 - UNIFORM_TOLERANCE):
        raise ValueError(
            f"{name}: dt = {target:.3g} s is finer than the series' interval {step:.3g} s; "
            "resampling can only coarsen (omit dt, or give dt >= the interval)"
        )
    from scipy.interpolate import CubicSpline

    n = int(math.floor((time[-1] - time[0]) / target + 1e-9)) + 1
    if n < MIN_SAMPLES:
        raise ValueError(
            f"{name}: resampled at dt = {target:.3g} s the series has {n} samples; need >= "
            f"{MIN_SAMPLES}"
        )
    if jitter > UNIFORM_TOLERANCE:
        warnings.warn(
            f"{name}: time steps differ from the interval by up to {jitter:.1%} (timestamp "
            f"jitter); resampled onto a uniform {target:.6g}-s grid (cubic spline)",
            UserWarning,
            stacklevel=3,
        )
    grid = time[0] + target * np.arange(n)
    return grid, CubicSpline(time, theta)(grid)


def sampling_interval(time: np.ndarray, step: float) -> float:
    """The sensor's interval (s) behind timestamps with jitter and gaps: a least-squares fit.

    Each timestamp gets its sample number (every step counts ``max(1, round(step /
    median))`` samples, so a gap counts its dropped samples), and the interval is the slope
    of time against sample number. The median step alone errs by up to the jitter over a
    few samples (0.1 % on a +-1-ms, 50-Hz series), and a grid at that interval drifts
    against the samples by a whole interval within a minute, so the resampled angles are
    read between samples, where the spline averages neighbouring noisy values: the noise
    estimate fell to 0.8 times the truth (tuning seeds 4300-4305). The slope's error falls
    as ``n**-1.5``.

    Args:
        time: ``(T,)`` strictly increasing timestamps (s).
        step: Their median step (s).
    """
    k = np.concatenate([[0.0], np.cumsum(np.maximum(np.rint(np.diff(time) / step), 1.0))])
    if k[-1] < 2:
        return step
    kc, tc = k - k.mean(), time - time.mean()
    return float(np.dot(kc, tc) / np.dot(kc, kc))


def _read_npz(path: Path, trial: int | None) -> tuple[np.ndarray, np.ndarray]:
    arrays = read_npz(path, ("time", "theta"), what="series file (arrays time, theta)")
    for k, v in arrays.items():
        if v.dtype.kind == "c":
            raise ValueError(
                f"{path}: {k} holds complex numbers; an angle series is real (seconds, radians)"
            )
    with np.load(path, allow_pickle=False) as data:
        is_trajectory = {"header", "omega", "clamped"} <= set(data.files)
    if is_trajectory:
        traj = one_trial(Trajectory.load(path), trial, what=f"{path}")
        return traj.time.numpy(), traj.theta[0].numpy()
    time, theta = arrays["time"], arrays["theta"]
    if np.ndim(theta) == 2 and np.ndim(time) == 1:
        rows = theta.shape[0]
        if trial is None and rows != 1:
            raise ValueError(
                f"{path}: theta holds {rows} series (shape {theta.shape}); pass trial=N "
                f"(0 <= N < {rows}) to read one"
            )
        k = 0 if trial is None else check_int("trial", trial)
        if not 0 <= k < rows:
            raise ValueError(f"{path}: trial must be in [0, {rows}), got {trial!r}")
        return time, theta[k]
    if trial not in (None, 0):
        raise ValueError(f"{path}: the file holds one series; trial={trial!r} does not apply")
    return time, theta


def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    line_no = 1
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise ValueError(f"{path}: empty file")
            names = [h.strip().lower() for h in header]
            missing = [k for k in ("time", "theta") if k not in names]
            if missing:
                shown = _one_line(ValueError(repr(header)))[:80]  # a header may be huge
                raise ValueError(
                    f"{path}: header must name the columns time and theta, got {shown}"
                )
            for k in ("time", "theta"):
                cols = [i + 1 for i, n in enumerate(names) if n == k]
                if len(cols) > 1:
                    raise ValueError(
                        f"{path}: column {k} appears {len(cols)} times (columns "
                        f"{', '.join(map(str, cols))}); keep one"
                    )
            it, ith = names.index("time"), names.index("theta")
            time, theta, lengths = [], [], []
            for line_no, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                values = []
                for col, k in ((it, "time"), (ith, "theta")):
                    if col >= len(row):
                        raise ValueError(
                            f"{path}: line {line_no}: no {k} value (the row has {len(row)} "
                            f"column(s), the header {len(names)})"
                        )
                    cell = row[col].strip()
                    if not cell:
                        raise ValueError(f"{path}: line {line_no}: empty cell in column {k}")
                    try:
                        values.append(float(cell))
                    except ValueError:
                        raise ValueError(
                            f"{path}: line {line_no}: {k} value {_short(cell, 30)} is not a number"
                        ) from None
                time.append(values[0])
                theta.append(values[1])
                lengths.append((line_no, len(row[it].strip()), len(row[ith].strip())))
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
    except csv.Error as exc:
        limit = csv.field_size_limit()
        if "field larger than field limit" in str(exc):
            raise ValueError(
                f"{path}: line {line_no + 1}: a field longer than {limit} characters; "
                "not a CSV of numbers"
            ) from None
        raise ValueError(f"{path}: line {line_no + 1}: malformed CSV ({_one_line(exc)})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a UTF-8 text CSV file") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({_one_line(exc)})") from None
    if len(lengths) > 1 and size and not _ends_with_newline(path, size):
        # An unterminated last row may have been cut in the middle of a number: if one of
        # its cells is shorter than that column's median, it is not used (one sample).
        last_line, *last = lengths[-1]
        medians = np.median(np.asarray([n[1:] for n in lengths[:-1]]), axis=0)
        if any(n < m for n, m in zip(last, medians, strict=True)):
            warnings.warn(
                f"{path}: line {last_line}, the last, was not used: the file ends without a "
                "newline and that row's values are shorter than the column's usual, so it "
                "looks cut",
                UserWarning,
                stacklevel=3,
            )
            time, theta = time[:-1], theta[:-1]
    return np.asarray(time, dtype=np.float64), np.asarray(theta, dtype=np.float64)


def _ends_with_newline(path: Path, size: int) -> bool:
    with open(path, "rb") as fh:
        fh.seek(size - 1 if size > 0 else 0)
        return fh.read(1) in (b"\n", b"\r")


def _validate(path: Path, time: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    for k, v in (("time", time), ("theta", theta)):
        kind = np.asarray(v).dtype.kind
        if kind == "c":
            raise ValueError(
                f"{path}: {k} holds complex numbers; an angle series is real (seconds, radians)"
            )
        if kind not in "biuf":
            raise ValueError(f"{path}: {k} must be numeric, got dtype {np.asarray(v).dtype}")
    if np.asarray(time).dtype == np.float16:
        raise ValueError(
            f"{path}: time is stored as float16 (3 significant digits), too coarse for "
            "timestamps; store it as float64 (or float32)"
        )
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
    with np.errstate(over="ignore", invalid="ignore"):
        steps = np.diff(time)
    if not np.isfinite(steps).all():
        raise ValueError(f"{path}: time values too large to difference (seconds expected)")
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise ValueError(f"{path}: time is not strictly increasing (at sample {i + 1})")
    return time, theta


def check_plausible(
    time: np.ndarray, theta: np.ndarray, *, body: Pendulum, name: str = "series"
) -> None:
    """Refuse a series (seconds, radians) that ``body`` cannot have produced.

    Checks, in order: angles absurdly large (> :data:`MAX_ABS_ANGLE` rad); angles that look
    like degrees (a span or magnitude beyond :data:`DEGREES_RANGE` rad); the sampling
    interval against the body's time scale ``sqrt(l / g)`` (too coarse: times in ms, or an
    interval the simulator cannot integrate, :func:`~goalbayes.sim.check_step_size`; too
    fine: below :data:`MIN_BODY_STEP` of it, where the candidate simulations would not fit
    in memory); angular speeds and accelerations (99th percentiles of the finite
    differences of the unwrapped angle) far beyond what the pendulum can reach
    (:data:`SPEED_FACTOR`, :data:`ACCEL_FACTOR`).

    Args:
        time, theta: ``(T,)`` validated series (``theta`` wrapped or not).
        body: The observed body (a scalar :class:`Pendulum`).
        name: How the series is named in messages (the file).

    Raises:
        ValueError: one line naming the problem and the unit expected.
    """
    th = np.asarray(theta, dtype=np.float64)
    top = float(np.max(np.abs(th)))
    if top > MAX_ABS_ANGLE:
        raise ValueError(
            f"{name}: angles up to {top:.3g} are not physical; theta must be in radians"
        )
    span = float(np.ptp(th))
    if span > DEGREES_RANGE or top > DEGREES_RANGE:
        raise ValueError(
            f"{name}: theta spans {th.min():.4g} to {th.max():.4g}, which looks like degrees; "
            "theta must be in radians (multiply degrees by pi/180)"
        )
    if body.batch_size is not None:
        raise ValueError("body must be a scalar Pendulum")
    g, l_ = float(body.gravity), float(body.length)
    ml2 = float(body.mass) * l_ * l_
    dt = float(np.median(np.diff(np.asarray(time, dtype=np.float64))))
    rate = math.sqrt(g / l_) if g > 0 else 0.0
    if rate > 0 and dt * rate < MIN_BODY_STEP:
        minimum = MIN_BODY_STEP / rate
        trials, seconds = _CANDIDATE_EXAMPLE
        need = BYTES_PER_SAMPLE * trials * seconds / dt
        raise ValueError(
            f"{name}: sampling interval {dt:.3g} s is implausibly fine for the body (time "
            f"scale sqrt(l/g) = {1 / rate:.3g} s): simulating {trials} candidate trials of "
            f"{seconds:g} s at this step would need {need / 2**30:.3g} GiB; resample to "
            f"dt >= {minimum:.3g} s"
        )
    try:
        check_step_size(body, EnergyController(0.0), dt)
    except ValueError as exc:
        hint = " (are the times in milliseconds? time must be in seconds)" if dt >= 1.0 else ""
        raise ValueError(
            f"{name}: sampling interval {dt:.3g} s is too coarse to simulate this body{hint}: {exc}"
        ) from None
    wrapped_speed = math.sqrt(4.0 * g / l_) if g > 0 else 1.0
    unwrapped = np.unwrap(th)
    speed = float(np.percentile(np.abs(np.diff(unwrapped)) / dt, 99))
    if speed > SPEED_FACTOR * wrapped_speed:
        raise ValueError(
            f"{name}: angular speeds up to {speed:.3g} rad/s (99th percentile), far beyond what "
            f"this pendulum reaches (about {wrapped_speed:.3g} rad/s); check that theta is in "
            "radians and time in seconds"
        )
    accel_bound = g / l_ + 4.0 * wrapped_speed * g / l_ + 4.0 * float(body.noise_std) / ml2
    accel = float(np.percentile(np.abs(np.diff(unwrapped, n=2)) / dt**2, 99))
    if accel > ACCEL_FACTOR * accel_bound:
        raise ValueError(
            f"{name}: angular accelerations up to {accel:.3g} rad/s^2 (99th percentile), far "
            f"beyond what this pendulum produces (about {accel_bound:.3g} rad/s^2); the series "
            "is too noisy or not a pendulum's angle"
        )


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

    A :class:`Trajectory` with several trials is made a demonstration by
    :func:`goalbayes.sim.one_trial` instead (which refuses to guess the trial).

    Args:
        time, theta: ``(T,)`` seconds and radians, as returned by :func:`load_series`.
        theta_min, mass, length, noise_std: The observed body (the imitator's default
            body in the same-pendulum condition); the goal is unknown (recorded as
            placeholder 0 in ``controller``, never used by inference).

    Returns:
        A Trajectory with arrays ``(1, T)``; ``omega`` is the finite-difference velocity.

    Raises:
        ValueError: when the series is not one this body can have produced
            (:func:`check_plausible`).
    """
    time = np.asarray(time, dtype=np.float64)
    theta = np.asarray(theta, dtype=np.float64)
    body = Pendulum(mass=mass, length=length, theta_min=theta_min, noise_std=noise_std)
    if time.ndim != 1 or time.shape != theta.shape or time.size < 3:
        raise ValueError("time and theta must be 1-D arrays of the same length (>= 3)")
    check_plausible(time, theta, body=body, name="demonstration")
    dt = float(np.median(np.diff(time)))
    omega = np.gradient(theta, dt)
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


#: Largest ``num_samples`` of the sampling engines and ``svi_steps``: each sample is a
#: likelihood evaluation over the table; 10**6 is minutes on one core, 10**9 days.
MAX_ENGINE_SAMPLES = 1_000_000
#: Largest seed (torch and NumPy take 64-bit signed seeds).
MAX_SEED = 2**63 - 1
#: Longest text shown back in a message.
_SHOWN = 40


def _text(value: object) -> str:
    if isinstance(value, str) and len(value) > _SHOWN:
        return f"a string of {len(value):,} characters starting {value[:20]!r}"
    return _short(value, _SHOWN)


def check_infer_arguments(
    demonstration: object,
    *,
    engine: object = "grid",
    grid: object = None,
    num_samples: object = 2000,
    svi_steps: object = 600,
    seed: object = 0,
    table_kwargs: dict | None = None,
    engines: tuple[str, ...] = ("grid", "svi", "importance"),
    body: object = None,
) -> None:
    """Refuse, with one line, arguments of ``infer_goal`` that would crash, hang or give a
    confident wrong answer (issue 26); called first by :func:`goalbayes.models.goal.infer_goal`.

    Checks: ``engine`` a known name (a long string is not echoed); ``seed`` an int in
    ``[0, 2**63 - 1]``; ``num_samples`` and ``svi_steps`` ints in ``[1, 10**6]`` (the work
    budget); a goal ``grid`` of finite values in ``[0, pi)`` (a goal of -1 is the same
    energy goal as +1, and 5 is no angle of the pendulum) and a ``theta_min`` axis in
    ``[0, pi)``; ``num_trials >= 2`` (the dispersion across mental simulations needs two);
    and a :class:`Trajectory` demonstration whose arrays are real floating point of at
    least 32 bits with finite, strictly increasing times in seconds, checked for
    plausibility exactly like a file (:func:`check_plausible`). With another ``body``
    than a :class:`Pendulum` (an arm), the grid is that body's and is not checked here.

    Raises:
        ValueError: one line naming the argument and what would work.
    """
    if not isinstance(engine, str) or engine not in engines:
        raise ValueError(
            f"infer_goal: engine must be one of {', '.join(engines)}; got {_text(engine)}"
        )
    for name, value, top in (
        ("seed", seed, MAX_SEED),
        ("num_samples", num_samples, MAX_ENGINE_SAMPLES),
        ("svi_steps", svi_steps, MAX_ENGINE_SAMPLES),
    ):
        low = 0 if name == "seed" else 1
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(f"infer_goal: {name} must be an int, got {_text(value)}")
        if not low <= int(value) <= top:
            why = " (the work budget: each is a likelihood evaluation)" if name != "seed" else ""
            raise ValueError(
                f"infer_goal: {name} must be in [{low}, {top:,}]{why}, got {int(value):,}"
            )
    if body is None or isinstance(body, Pendulum):
        _check_grid(grid)
    trials = (table_kwargs or {}).get("num_trials")
    if trials is not None and (
        isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 2
    ):
        raise ValueError(
            f"infer_goal: num_trials must be an int >= 2 (the dispersion across mental "
            f"simulations needs two), got {_text(trials)}"
        )
    if isinstance(demonstration, Trajectory):
        check_trajectory(demonstration)


def _check_grid(grid: object) -> None:
    if grid is None:
        return
    axes = dict(grid) if isinstance(grid, dict) else {"G": grid}
    for name, values in axes.items():
        if name not in ("G", "theta_min"):
            continue
        try:
            arr = np.asarray(values, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(
                f"infer_goal: the grid of {name} must be numbers, got {_text(values)}"
            ) from None
        if arr.size == 0:
            raise ValueError(f"infer_goal: the grid of {name} is empty")
        if not np.isfinite(arr).all():
            raise ValueError(f"infer_goal: the grid of {name} holds NaN or infinite values")
        if arr.min() < 0 or arr.max() >= math.pi:
            raise ValueError(
                f"infer_goal: the grid of {name} must lie in [0, pi) (rad; a goal of -1 is "
                f"the same energy goal as +1), got {arr.min():.4g} to {arr.max():.4g}"
            )


def check_trajectory(traj: Trajectory, name: str = "demonstration") -> None:
    """The checks :func:`load_series` makes of a file, for a :class:`Trajectory` passed in
    directly: real float arrays of >= 32 bits, finite values, times in seconds strictly
    increasing and uniform, and a series its body can have produced (every trial).

    Raises:
        ValueError: one line naming the problem.
    """
    for k in ("time", "theta"):
        arr = getattr(traj, k)
        dtype = arr.dtype
        if getattr(dtype, "is_complex", False):
            raise ValueError(f"{name}: {k} holds complex numbers; an angle series is real")
        if not getattr(dtype, "is_floating_point", False):
            raise ValueError(
                f"{name}: {k} is stored as {dtype} (whole numbers); store angles (rad) and "
                "times (s) as float64"
            )
        if dtype in (torch.float16, torch.bfloat16):
            raise ValueError(
                f"{name}: {k} is stored as {dtype} (about 3 significant digits), too coarse; "
                "store it as float64"
            )
    time = traj.time.detach().cpu().numpy().astype(np.float64)
    theta = traj.theta.detach().cpu().numpy().astype(np.float64).reshape(-1, time.size)
    if not np.isfinite(time).all():
        raise ValueError(f"{name}: time holds NaN or infinite values")
    top = float(np.max(np.abs(time))) if time.size else 0.0
    if top > 1e9:
        raise ValueError(
            f"{name}: times up to {top:.3g} s are not the seconds of a recording (time must "
            "be in seconds)"
        )
    if not np.isfinite(theta).all():
        raise ValueError(
            f"{name}: theta holds {int((~np.isfinite(theta)).sum())} NaN or infinite value(s)"
        )
    if time.size < 3:
        return
    steps = np.diff(time)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise ValueError(f"{name}: time is not strictly increasing (at sample {i + 1})")
    body = traj.body
    if not isinstance(body, Pendulum) or body.batch_size is not None:
        return
    for row in theta:
        check_plausible(time, row, body=body, name=name)


#: A swing is beyond the candidates' reach when its turning point lies more than this many
#: predictive standard deviations beyond the farthest candidate goal's mean turning point.
REACH_SDS = 4.0


def outside_reach(
    apex: np.ndarray,
    hit: np.ndarray,
    candidate_mu: np.ndarray,
    candidate_sd: np.ndarray,
    *,
    name: str = "demonstration",
) -> str | None:
    """A one-line warning when no candidate goal resembles the demonstration, else None.

    The check compares turning points (the smallest distance from the top each swing
    reaches, :mod:`goalbayes.models.kinematic`): the demonstration's against the
    candidates' predictive ``mu(G) +- sd(G)`` on the goal grid. A swing is out of reach
    when it did not hit the barrier and turned back more than :data:`REACH_SDS` predictive
    SDs farther from the top than the candidate that swings least (e.g. a small sine about
    the bottom, when every candidate pumps its energy up towards the top). When more than
    half of the swings are out of reach, the posterior compares goals none of which
    explains the data.

    Args:
        apex, hit: ``(n,)`` the demonstration's turning points (rad from the top) and
            barrier hits.
        candidate_mu, candidate_sd: ``(*grid,)`` the candidates' non-hit turning-point
            location and predictive scale.
        name: How the demonstration is named.

    Returns:
        The warning text, or None.
    """
    apex = np.asarray(apex, dtype=np.float64).reshape(-1)
    hit = np.asarray(hit, dtype=bool).reshape(-1)
    if apex.size == 0:
        return None
    mu = np.asarray(candidate_mu, dtype=np.float64).reshape(-1)
    sd = np.asarray(candidate_sd, dtype=np.float64).reshape(-1)
    ok = np.isfinite(mu) & np.isfinite(sd)
    if not ok.any():
        return None
    reach = float(np.max(mu[ok] + REACH_SDS * sd[ok]))
    beyond = (~hit) & (apex > reach)
    if beyond.mean() <= 0.5:
        return None
    return (
        f"{name} is outside the model's reach: {int(beyond.sum())} of {apex.size} swings turn "
        f"back {np.median(apex[beyond]):.3g} rad from the top (median), beyond every candidate "
        f"goal's turning points (at most {reach:.3g} rad, {REACH_SDS:g} SD); no candidate "
        "resembles it, so the posterior over G does not describe its goal"
    )

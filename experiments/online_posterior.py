"""The goal posterior after every swing of one series, as it arrives (issue 25).

``goalbayes infer --online FILE`` (``-``: standard input) runs this job. The series (a CSV of
``time,theta`` rows or an NPZ, read by :func:`goalbayes.sim.io.load_series`; from standard
input, CSV rows as they arrive) is fed to an
:class:`~goalbayes.models.online.OnlineGoalPosterior` of the causal mode
(:func:`~goalbayes.models.online.prepare_causal`: prepared once per body, sensor, grid, seed
and method, and cached); after every completed swing one line gives P(G < theta_min), the
posterior mean and the 90 % interval. Without a series, the built-in goal-failed
demonstration (``demo_goal``) is streamed. The run folder gets ``online.csv`` and
``online.json`` (the sequence), ``online_infeasible.png`` (P(infeasible) against time) and
``posterior_online.nc`` (arviz, a ``swing`` dimension).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Iterator, Mapping
from numbers import Integral, Real
from typing import Any, TextIO

import numpy as np

from goalbayes._validation import interval, one_of
from goalbayes.models.online import DISPERSIONS, OnlineGoalPosterior, decision, prepare_causal
from goalbayes.models.settings import GoalTableConfig
from goalbayes.sim import Pendulum
from goalbayes.sim.io import UNIFORM_TOLERANCE
from goalbayes.sim.sensor import Sensor
from goalbayes.workflow import ConfigError, RunDir, child_seed, report, script_main

NAME = "online_posterior"
DESCRIPTION = "Goal posterior after every swing of an angle series, as it arrives"
#: Standard input as the series.
STDIN = "-"
#: Columns of online.csv.
COLUMNS = ("swing", "time", "sample", "p_infeasible", "mean", "low", "high", "seconds")


@dataclasses.dataclass(frozen=True)
class Config(GoalTableConfig):
    """Settings of the online posterior of one series (the method: the shared DEFAULT).

    Attributes:
        observed_path: A user's angle series (CSV ``time,theta`` or NPZ; ``-``: CSV rows on
            standard input); ``None``: the built-in demonstration of ``demo_goal``.
        observed_mass, observed_length: The pendulum that produced it (> 0).
        observed_dt: Sampling interval of a series without usable times (s; None: from
            the times).
        demo_goal: The built-in demonstration's goal (rad).
        sensor_noise, quantisation: The recording's sensor (rad; None: the identity).
        thresholds: ``(upper, lower)`` of the decision on P(infeasible).
        chunk: Samples per update when the series is a file.
        reference_trials, causal_seconds, fit_rows: The causal preparation.
        dispersion: The swing model (swing, table or mixture).
        goal_bandwidth: Kernel sd (rad) pooling candidate counts over goals.
        causal_seed: Root seed of the preparation (``None``: ``child_seed(seed, "causal")``).
    """

    NEEDS_BOUND = False
    _parameter_constraints = {
        "observed_mass": interval(Real, 0, None, closed="neither"),
        "observed_length": interval(Real, 0, None, closed="neither"),
        "observed_dt": [interval(Real, 0, None, closed="neither"), None],
        "demo_goal": interval(Real, 0, math.pi, closed="left"),
        "sensor_noise": [interval(Real, 0, None, closed="left"), None],
        "quantisation": [interval(Real, 0, None, closed="left"), None],
        "chunk": interval(Integral, 1, None, closed="left"),
        "reference_trials": interval(Integral, 1, None, closed="left"),
        "causal_seconds": interval(Real, 0, None, closed="neither"),
        "fit_rows": interval(Integral, 100, None, closed="left"),
        "dispersion": one_of(*DISPERSIONS),
        "goal_bandwidth": interval(Real, 0, None, closed="left"),
    }
    SMOKE = {
        "n_neighbors": 10,
        "duration": 16.0,
        "transient": 4.0,
        "goal_step": 0.3,
        "num_trials": 2,
        "max_components": 3,
        "reference_trials": 1,
        "causal_seconds": 8.0,
        "fit_rows": 400,
    }

    observed_path: str | None = None
    observed_mass: float = 1.0
    observed_length: float = 1.0
    observed_dt: float | None = None
    demo_goal: float = 0.0
    sensor_noise: float | None = None
    quantisation: float | None = None
    thresholds: tuple[float, float] = (0.95, 0.05)
    chunk: int = 10
    reference_trials: int = 2
    causal_seconds: float = 50.0
    fit_rows: int = 20000
    dispersion: str = "swing"
    goal_bandwidth: float = 0.0
    seed: int = 16000  # the preparation online_decision uses (its cache is shared)

    def validate(self) -> None:
        super().validate()
        if len(self.thresholds) != 2 or not 0 <= self.thresholds[1] < self.thresholds[0] <= 1:
            raise ConfigError(
                f"thresholds must be (upper, lower), lower < upper: {self.thresholds}"
            )

    def body(self) -> Pendulum:
        """The pendulum that produced the series (and the imitator's)."""
        return Pendulum(mass=self.observed_mass, length=self.observed_length,
                        theta_min=self.theta_min, noise_std=self.noise_std)  # fmt: skip

    def sensor(self) -> Sensor | None:
        """The recording's sensor, ``None`` for the identity."""
        if not (self.sensor_noise or self.quantisation):
            return None
        return Sensor(
            noise_sd=float(self.sensor_noise or 0), quantisation=float(self.quantisation or 0)
        )


def _rows(stream: TextIO) -> Iterator[tuple[float, float]]:
    """``(time, theta)`` of every CSV row of a text stream as it arrives (a header, blank and
    ``#`` lines skipped; a malformed row is named with its line number)."""
    for number, line in enumerate(stream, 1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        parts = [p.strip() for p in text.replace(";", ",").split(",")]
        try:
            values = [float(p) for p in parts]
        except ValueError:
            if number == 1:
                continue  # the header
            raise ConfigError(
                f"standard input line {number}: not two numbers: {text[:80]!r}"
            ) from None
        if len(values) < 2 or not all(map(math.isfinite, values[:2])):
            raise ConfigError(f"standard input line {number}: expected time,theta: {text[:80]!r}")
        yield values[0], values[1]


def check_step(i: int, t: float, last: float, dt: float) -> None:
    """Refuse a streamed sample that is not ``dt`` after the one before.

    A stream cannot be resampled as it arrives (a file can: ``load_series`` fits the
    interval and fills gaps), so a jittered or gapped stream would be read at the wrong
    interval.

    Raises:
        ConfigError: The step differs from ``dt`` by more than ``UNIFORM_TOLERANCE``; the
            message names the sample and its time.
    """
    if abs((t - last) - dt) > UNIFORM_TOLERANCE * dt:
        raise ConfigError(
            f"standard input sample {i} (time {t}): {t - last:g} s after the one before, "
            f"the stream's interval is {dt:g} s (+-{100 * UNIFORM_TOLERANCE:g} %); stream "
            "uniformly sampled data, or pass a file to resample it"
        )


def _say(rec: Any, tm: float) -> str:
    return (
        f"swing {rec.swing + 1:3d}  t = {rec.time:7.2f} s  P(G < {tm:.3f}) = "
        f"{rec.p_infeasible:.3f}  mean G = {rec.mean:.3f}  90 % [{rec.low:.3f}, {rec.high:.3f}]"
    )


def main(config: Config, run: RunDir) -> dict:
    """Stream the series into the online posterior, one line per swing; write the sequence."""
    body = config.body()
    rows: Iterator[tuple[float, float]] | None = None
    if config.observed_path == STDIN:
        rows = _rows(sys.stdin)
        first = [next(rows, None), next(rows, None)]
        if None in first:
            raise ConfigError("standard input holds fewer than two samples")
        dt = config.observed_dt or float(first[1][0] - first[0][0])
        if not dt > 0:
            raise ConfigError(
                f"the first two times are not increasing ({first[0][0]}, {first[1][0]})"
            )
        theta = np.array([first[0][1], first[1][1]])
    elif config.observed_path is not None:
        from goalbayes.sim.io import load_series

        t, theta = load_series(config.observed_path, body=body, dt=config.observed_dt)
        # the reader's uniform grid; 12 digits, so that a clean 0.01-s file keys the same
        # cached preparation as a 0.01-s demonstration
        dt = float(f"{np.median(np.diff(t)):.12g}")
    else:
        demo = config.demonstration(config.demo_goal, child_seed(config.seed, "demo")).trial(0)
        theta, dt = demo.theta.reshape(-1).numpy(), float(demo.dt)
    t0 = time.perf_counter()
    alphabet = prepare_causal(
        body, goals=config.goals, dt=dt, seed=child_seed(config.seed, "causal"),
        method=config.method(), sensor=config.sensor(), reference_trials=config.reference_trials,
        candidate_seconds=config.causal_seconds, transient=config.transient,
        fit_rows=config.fit_rows, goal_bandwidth=config.goal_bandwidth, backend=config.backend,
        cache=run.cache,
    )  # fmt: skip
    prep_s = time.perf_counter() - t0
    print(f"preparation: {prep_s:.2f} s here ({alphabet.seconds:.1f} s when computed; cached "
          f"per body, sensor, grid, seed and method)", file=sys.stderr, flush=True)  # fmt: skip
    online = OnlineGoalPosterior(alphabet, body=body, dispersion=config.dispersion)
    tm = float(body.theta_min)

    def feed(x: np.ndarray) -> None:
        before = len(online.records)
        online.update(x)
        for rec in online.records[before:]:
            print(_say(rec, tm), flush=True)

    if rows is not None:
        feed(theta)
        last = first[1][0]
        for i, (t, th) in enumerate(rows, 3):  # one sample at a time, as it arrives
            check_step(i, t, last, dt)
            last = t
            feed(np.array([th]))
    else:
        for i in range(0, len(theta), config.chunk):
            feed(theta[i : i + config.chunk])
    recs = online.records
    d = decision([r.time for r in recs], [r.p_infeasible for r in recs], tuple(config.thresholds))
    run.write_table("online.csv", COLUMNS, [tuple(getattr(r, c) for c in COLUMNS) for r in recs])
    run.write_json("online.json", {"swings": [dict(r.__dict__) for r in recs], "decision": d,
                                   "theta_min": tm, "dt": dt})  # fmt: skip
    _plot(recs, tm, config, run)
    if recs:
        from goalbayes.models.online import OnlineSequence

        seq = OnlineSequence(tuple(online.posteriors), tuple(recs), tm, alphabet.seconds,
                             dict(alphabet.settings), online.busy_seconds)  # fmt: skip
        run.write_netcdf("posterior_online.nc", seq.to_inference_data())
    last = recs[-1] if recs else None
    return {
        "theta_min": tm,
        "swings": len(recs),
        "decision": d,
        "p_goal_below_theta_min": None if last is None else last.p_infeasible,
        "posterior_mean": None if last is None else last.mean,
        "interval_90": None if last is None else [last.low, last.high],
        "preparation_seconds": prep_s,
        "preparation_seconds_when_computed": float(alphabet.seconds),
        "update_ms_per_swing": 1e3 * online.busy_seconds / max(len(recs), 1),
        "learning_rate": online.learning_rate,
        "figure": "online_infeasible.png",
    }


def _plot(recs: list, tm: float, config: Config, run: RunDir) -> None:
    """P(infeasible) against observation time, the two thresholds dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.2), constrained_layout=True)
    ax.plot([r.time for r in recs], [r.p_infeasible for r in recs], "o-", ms=3, c="C3")
    for thr in config.thresholds:
        ax.axhline(thr, ls="--", c="k", lw=0.7)
    ax.set(xlabel="observation time (s)", ylabel=f"P(G < {tm:.3f})", ylim=(-0.03, 1.03),
           title="goal posterior after every swing")  # fmt: skip
    run.save_figure("online_infeasible.png", fig)


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """The final answer and the decision."""
    d = summary.get("decision") or {}
    return [("online decision", "-", f"{d.get('decided')} at {d.get('time')} s")]


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

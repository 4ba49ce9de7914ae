"""The recordings corpus (issue 23): goal inference on recordings made the way labs make them.

Each demonstration is the default body (noise 1.0) simulated at its integration step
(0.01 s, 10 s dropped), then recorded through a :class:`~goalbayes.sim.sensor.Sensor`
(point sampling at 100 / 50 / 20 Hz, additive Gaussian noise 0-5 mrad, 10- / 12- / 16-bit
quantisation over one turn), 20-120 s long; both kinds (goal-failed G = 0, goal-achieved
G = theta_min) and both barriers (pi/8, pi/6). :func:`~goalbayes.models.goal.infer_goal`
runs with its defaults (grid engine, the shared method, ``sensor="estimate"``), so the
sensor is estimated from the recording, as a user's run would.

Lab files (the ``_jitter`` and ``_gaps1pct`` conditions) take the real path of a user's
file: the recording is written as a lab exports it (a CSV ``time,theta`` with the
timestamps of the samples the sensor actually took, in microseconds, and the angle to 9
decimals), read back by :func:`goalbayes.sim.io.load_series` (which resamples jittered
timestamps onto the uniform grid and fills short gaps by a cubic spline, and warns about
the gaps) and wrapped by :func:`goalbayes.sim.io.as_demonstration`:

* **jitter**: sampling instants ``k dt + u_k``, ``u_k`` uniform in +-:data:`JITTER` s
  (+-1 ms: 5 % of a 50-Hz interval), the angle read there from the body's movement
  (cubic spline through its 0.01-s steps) before noise and rounding;
* **gaps**: each sample dropped with probability :data:`DROP` (1 %), independently (so
  gaps of 1, rarely 2 or 3 samples).

Per row (JSON lines, appended as they finish so an interrupted run keeps what it did):
condition, seed, barrier, kind, P(G < theta_min), the estimated sensor, the recording check
and whether a :class:`~goalbayes.sim.sensor.SensorWarning` was raised (and, for lab files,
the reader's own warnings).

Targets: the side answer right (goal-failed P >= 0.95, goal-achieved P <= 0.2) on >= 95 %
for conditions up to 2 mrad, 12-bit, 50 Hz, jitter and gaps; beyond that (5 mrad, 20 Hz)
a confident wrong side (P of the wrong side >= 0.95) on <= 1 %, and the warning wherever
the answer is vague. ``--summary`` prints the table with Wilson 95 % intervals.

Seeds (docs/seeds.md): 13000-13999 is issue 23's held-out block (only reported; 13000-13019
used in the first round, 13100- in the second); settings were chosen on 4000-4999.
Demonstration seed ``s``; sensor noise seed ``s + 700000`` (lab files: the stream
``SeedSequence([s, 700000])``); timing (jitter, drops) ``SeedSequence([s, 800000])``;
candidate seed ``s + 500000``.

Run (in the background): ``nice -n 10 python -m benchmarks.recordings_corpus --seeds
13100-13104 --out benchmarks/results/recordings_corpus.jsonl``; then ``--summary FILE``.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch
from scipy import stats

from goalbayes.sim import EnergyController, Pendulum, simulate
from goalbayes.sim.sensor import Sensor, SensorWarning, bits_to_step

CANDIDATE_OFFSET = 500000
NOISE_OFFSET = 700000
TIMING_OFFSET = 800000
BARRIERS = {"pi/8": math.pi / 8, "pi/6": math.pi / 6}
#: Timestamp jitter (s) of the ``_jitter`` conditions: uniform in +-JITTER.
JITTER = 1e-3
#: Fraction of samples dropped in the ``_gaps1pct`` conditions.
DROP = 0.01
#: name -> (noise mrad, bits, rate Hz, seconds, inside the first target's region, lab file)
CONDITIONS = {
    "clean16_100Hz_60s": (0.0, 16, 100, 60.0, True, None),
    "1mrad_12bit_50Hz_60s": (1.0, 12, 50, 60.0, True, None),
    "2mrad_12bit_50Hz_60s": (2.0, 12, 50, 60.0, True, None),
    "2mrad_12bit_50Hz_60s_jitter": (2.0, 12, 50, 60.0, True, "jitter"),
    "2mrad_12bit_50Hz_60s_gaps1pct": (2.0, 12, 50, 60.0, True, "gaps"),
    "2mrad_12bit_50Hz_20s": (2.0, 12, 50, 20.0, True, None),
    "2mrad_12bit_50Hz_120s": (2.0, 12, 50, 120.0, True, None),
    "0.5mrad_10bit_50Hz_60s": (0.5, 10, 50, 60.0, False, None),
    "5mrad_12bit_50Hz_60s": (5.0, 12, 50, 60.0, False, None),
    "5mrad_12bit_20Hz_60s": (5.0, 12, 20, 60.0, False, None),
    "5mrad_12bit_100Hz_60s": (5.0, 12, 100, 60.0, False, None),
}


def movement(seed: int, theta_min: float, goal: float, seconds: float):
    """The body's movement (0.01-s steps, 10 s dropped) behind one demonstration."""
    return simulate(
        Pendulum(theta_min=theta_min), EnergyController(goal), duration=seconds + 10.0,
        dt=0.01, num_trials=1, seed=seed, backend="numba",
    ).drop(10.0)  # fmt: skip


def recording(seed: int, theta_min: float, goal: float, condition: str):
    """One demonstration recorded through the condition's sensor (in memory)."""
    noise, bits, rate, seconds, _, _ = CONDITIONS[condition]
    traj = movement(seed, theta_min, goal, seconds)
    sensor = Sensor(1.0 / rate, noise * 1e-3, bits_to_step(bits))
    return sensor.observe(traj, seed=seed + NOISE_OFFSET), sensor


def lab_samples(
    traj, sensor: Sensor, kind: str, seed: int, *, jitter: float = JITTER, drop: float = DROP
) -> tuple[np.ndarray, np.ndarray]:
    """``(time, theta)`` as a lab's sensor takes them: jittered instants or dropped samples.

    Args:
        traj: The body's movement (one trial, at its 0.01-s step).
        sensor: Interval, noise and rounding of the recording.
        kind: ``"jitter"`` (each instant ``k dt + u``, ``u`` uniform in +-``jitter`` s; the
            angle read there by a cubic spline through the movement's steps) or ``"gaps"``
            (each sample dropped with probability ``drop``; never the first or last).
        seed: Seed of the timing and of the sensor noise (two streams).

    Returns:
        The timestamps (s) and the recorded angles (rad, noise and rounding applied).
    """
    from scipy.interpolate import CubicSpline

    t_body = traj.time.numpy()
    th_body = traj.theta.numpy()[0]
    n = int(math.floor((t_body[-1] - t_body[0]) / sensor.interval + 1e-9)) + 1
    t = t_body[0] + sensor.interval * np.arange(n)
    rng = np.random.default_rng(np.random.SeedSequence([seed, TIMING_OFFSET]))
    keep = np.ones(n, dtype=bool)
    if kind == "jitter":
        t = np.clip(t + rng.uniform(-jitter, jitter, n), t_body[0], t_body[-1])
    elif kind == "gaps":
        keep[1:-1] = rng.random(n - 2) >= drop
    else:
        raise ValueError(f"kind must be 'jitter' or 'gaps', got {kind!r}")
    theta = CubicSpline(t_body, th_body)(t)
    noise = np.random.default_rng(np.random.SeedSequence([seed, NOISE_OFFSET]))
    theta = theta + sensor.noise_sd * noise.standard_normal(n)
    if sensor.quantisation > 0:
        theta = sensor.quantisation * np.round(theta / sensor.quantisation)
    return t[keep], theta[keep]


def write_lab_csv(path: Path, time_s: np.ndarray, theta: np.ndarray) -> None:
    """A lab's export: ``time,theta`` with microsecond timestamps and 9-decimal angles."""
    rows = "".join(f"{a:.6f},{b:.9f}\n" for a, b in zip(time_s, theta, strict=True))
    path.write_text("time,theta\n" + rows, encoding="utf-8")


def lab_recording(seed: int, theta_min: float, goal: float, condition: str, folder: Path):
    """A demonstration through a lab file: written, read back by the reader, wrapped.

    Returns:
        ``(demonstration, true sensor, the reader's warnings, file)``.
    """
    from goalbayes.sim.io import as_demonstration, load_series

    noise, bits, rate, seconds, _, kind = CONDITIONS[condition]
    sensor = Sensor(1.0 / rate, noise * 1e-3, bits_to_step(bits))
    t, th = lab_samples(movement(seed, theta_min, goal, seconds), sensor, kind, seed)
    path = folder / f"{condition}_{seed}_{theta_min:.4f}_{goal:.4f}.csv"
    write_lab_csv(path, t, th)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        time_s, theta = load_series(path, body=Pendulum(theta_min=theta_min))
    said = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    return as_demonstration(time_s, theta, theta_min=theta_min), sensor, said, path


def run_one(seed: int, barrier: str, kind: str, condition: str) -> dict:
    """One recording of the corpus through ``infer_goal``: its row."""
    from goalbayes.models.goal import infer_goal

    tm = BARRIERS[barrier]
    goal = 0.0 if kind == "goal_failed" else tm
    reader: list[str] = []
    t0 = time.perf_counter()
    if CONDITIONS[condition][5] is None:
        demo, true_sensor = recording(seed, tm, goal, condition)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            demo, true_sensor, reader, _ = lab_recording(seed, tm, goal, condition, Path(tmp))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SensorWarning)
        post = infer_goal(demo, seed=seed + CANDIDATE_OFFSET)
    warned = [str(w.message) for w in caught if issubclass(w.category, SensorWarning)]
    p = post.prob_infeasible()
    return {
        "condition": condition,
        "seed": seed,
        "barrier": barrier,
        "kind": kind,
        "p_below": p,
        "right": bool(p >= 0.95) if kind == "goal_failed" else bool(p <= 0.2),
        "confident_wrong": bool(p <= 0.05) if kind == "goal_failed" else bool(p >= 0.95),
        "vague": bool(0.05 < p < 0.95),
        "true_sensor": true_sensor.to_dict(),
        "sensor": post.settings.get("sensor"),
        "recording_check": post.settings.get("recording_check"),
        "warned": bool(warned),
        "warning": warned[0] if warned else None,
        "reader_warnings": reader,
        "dt": float(demo.dt),
        "seconds": time.perf_counter() - t0,
    }


def _interval(k: int, n: int) -> str:
    if n == 0:
        return "-"
    ci = stats.binomtest(k, n).proportion_ci(method="wilson")
    return f"{k}/{n} [{ci.low:.2f}, {ci.high:.2f}]"


def _row(name: str, r: list[dict]) -> str:
    vague = [x for x in r if x["vague"]]
    true = {round(x["true_sensor"]["noise_sd"], 9) for x in r}
    est = np.array([x["sensor"]["noise_sd"] for x in r])
    ratio = f"{1e3 * est.mean():.2f} / {1e3 * true.pop():.2f} mrad" if len(true) == 1 else "-"
    return (
        f"| {name} | {_interval(sum(x['right'] for x in r), len(r))} "
        f"| {_interval(sum(x['confident_wrong'] for x in r), len(r))} "
        f"| {_interval(len(vague), len(r))} "
        f"| {sum(x['warned'] for x in vague)}/{len(vague)} "
        f"| {sum(x['warned'] for x in r)}/{len(r)} | {ratio} |"
    )


def summary(path: Path) -> str:
    """The corpus table of a finished run (Wilson 95 % intervals), with pooled rows."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    lines = [
        "| condition | right | confident wrong | vague | vague and warned | warned (all) "
        "| noise est / true |",
        "|---|---|---|---|---|---|---|",
    ]
    for cond in CONDITIONS:
        r = [x for x in rows if x["condition"] == cond]
        if r:
            lines.append(_row(cond, r))
    target = [
        x for x in rows if CONDITIONS[x["condition"]][4] and CONDITIONS[x["condition"]][3] >= 60
    ]
    beyond = [x for x in rows if not CONDITIONS[x["condition"]][4]]
    for name, r in (
        ("pooled: target conditions, 60-120 s", target),
        ("pooled: beyond the first target", beyond),
        ("pooled: every row", rows),
    ):
        if r:
            lines.append(_row(f"*{name}*", r))
    return "\n".join(lines)


def _seeds(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b or a) + 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="13100-13104")
    ap.add_argument("--conditions", default=",".join(CONDITIONS))
    ap.add_argument("--out", default="benchmarks/results/recordings_corpus.jsonl")
    ap.add_argument("--summary", metavar="FILE", help="print the table of a finished run")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.summary:
        print(summary(Path(args.summary)))
        return
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    conditions = [c for c in args.conditions.split(",") if c]
    for seed in _seeds(args.seeds):
        for cond in conditions:
            for barrier in BARRIERS:
                for kind in ("goal_failed", "goal_achieved"):
                    row = run_one(seed, barrier, kind, cond)
                    with out.open("a") as fh:
                        fh.write(json.dumps(row) + "\n")
                    print(
                        f"{seed} {cond} {barrier} {kind}: P={row['p_below']:.3g} "
                        f"warned={row['warned']} ({row['seconds']:.0f} s)",
                        flush=True,
                    )


if __name__ == "__main__":
    main()

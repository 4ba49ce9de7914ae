"""The recordings corpus (issue 23): goal inference on recordings made the way labs make them.

Each demonstration is the default body (noise 1.0) simulated at its integration step
(0.01 s, 10 s dropped), then recorded through a :class:`~goalbayes.sim.sensor.Sensor`
(point sampling at 100 / 50 / 20 Hz, additive Gaussian noise 0-5 mrad, 10- / 12- / 16-bit
quantisation over one turn), 20-120 s long; both kinds (goal-failed G = 0, goal-achieved
G = theta_min) and both barriers (pi/8, pi/6). :func:`~goalbayes.models.goal.infer_goal`
runs with its defaults (grid engine, the shared method, ``sensor="estimate"``), so the
sensor is estimated from the recording, as a user's run would.

Per row (JSON lines, appended as they finish so an interrupted run keeps what it did):
condition, seed, barrier, kind, P(G < theta_min), the estimated sensor, the recording check
and whether a :class:`~goalbayes.sim.sensor.SensorWarning` was raised.

Targets: the side answer right (goal-failed P >= 0.95, goal-achieved P <= 0.2) on >= 95 %
for conditions up to 2 mrad, 12-bit, 50 Hz; beyond that a confident wrong side (P of the
wrong side >= 0.95) on <= 1 %, and the warning wherever the answer is vague. ``--summary``
prints the table with Wilson 95 % intervals.

TODO(issue 23): timestamp jitter and 1 % dropped samples are not in the corpus yet; the
lab-file reader of goalbayes/sim/io.py now resamples jittered timestamps and fills short
gaps, so these conditions can be written through it (load_series) and added here.

Seeds (docs/seeds.md): 13000-13999 is issue 23's held-out block (only reported); settings
were chosen on 4000-4999. Demonstration seed ``s``; sensor noise seed ``s + 700000``;
candidate seed ``s + 500000``.

Run (in the background): ``nice -n 10 python -m benchmarks.recordings_corpus --seeds
13000-13004 --out benchmarks/results/recordings_corpus.jsonl``; then ``--summary FILE``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np
from scipy import stats

from goalbayes.models.goal import infer_goal
from goalbayes.sim import EnergyController, Pendulum, simulate
from goalbayes.sim.sensor import Sensor, SensorWarning, bits_to_step

CANDIDATE_OFFSET = 500000
NOISE_OFFSET = 700000
BARRIERS = {"pi/8": math.pi / 8, "pi/6": math.pi / 6}
#: name -> (noise mrad, bits, rate Hz, seconds, inside the first target's region)
CONDITIONS = {
    "clean16_100Hz_60s": (0.0, 16, 100, 60.0, True),
    "1mrad_12bit_50Hz_60s": (1.0, 12, 50, 60.0, True),
    "2mrad_12bit_50Hz_60s": (2.0, 12, 50, 60.0, True),
    "2mrad_12bit_50Hz_20s": (2.0, 12, 50, 20.0, True),
    "2mrad_12bit_50Hz_120s": (2.0, 12, 50, 120.0, True),
    "0.5mrad_10bit_50Hz_60s": (0.5, 10, 50, 60.0, False),
    "5mrad_12bit_20Hz_60s": (5.0, 12, 20, 60.0, False),
    "5mrad_12bit_100Hz_60s": (5.0, 12, 100, 60.0, False),
}


def recording(seed: int, theta_min: float, goal: float, condition: str):
    """One demonstration recorded through the condition's sensor."""
    noise, bits, rate, seconds, _ = CONDITIONS[condition]
    body = Pendulum(theta_min=theta_min)
    traj = simulate(
        body, EnergyController(goal), duration=seconds + 10.0, dt=0.01, num_trials=1,
        seed=seed, backend="numba",
    ).drop(10.0)  # fmt: skip
    sensor = Sensor(1.0 / rate, noise * 1e-3, bits_to_step(bits))
    return sensor.observe(traj, seed=seed + NOISE_OFFSET), sensor


def run_one(seed: int, barrier: str, kind: str, condition: str) -> dict:
    tm = BARRIERS[barrier]
    goal = 0.0 if kind == "goal_failed" else tm
    demo, true_sensor = recording(seed, tm, goal, condition)
    t0 = time.perf_counter()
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
        "seconds": time.perf_counter() - t0,
    }


def _interval(k: int, n: int) -> str:
    if n == 0:
        return "-"
    ci = stats.binomtest(k, n).proportion_ci(method="wilson")
    return f"{k}/{n} [{ci.low:.2f}, {ci.high:.2f}]"


def summary(path: Path) -> str:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    lines = [
        "| condition | right | confident wrong | vague | vague and warned | noise est / true |",
        "|---|---|---|---|---|---|",
    ]
    for cond in CONDITIONS:
        r = [x for x in rows if x["condition"] == cond]
        if not r:
            continue
        vague = [x for x in r if x["vague"]]
        true = r[0]["true_sensor"]["noise_sd"]
        est = np.array([x["sensor"]["noise_sd"] for x in r])
        ratio = f"{1e3 * est.mean():.2f} / {1e3 * true:.2f} mrad"
        lines.append(
            f"| {cond} | {_interval(sum(x['right'] for x in r), len(r))} "
            f"| {_interval(sum(x['confident_wrong'] for x in r), len(r))} "
            f"| {_interval(len(vague), len(r))} "
            f"| {sum(x['warned'] for x in vague)}/{len(vague)} | {ratio} |"
        )
    return "\n".join(lines)


def _seeds(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b or a) + 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="13000-13004")
    ap.add_argument("--conditions", default=",".join(CONDITIONS))
    ap.add_argument("--out", default="benchmarks/results/recordings_corpus.jsonl")
    ap.add_argument("--summary", metavar="FILE", help="print the table of a finished run")
    args = ap.parse_args()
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

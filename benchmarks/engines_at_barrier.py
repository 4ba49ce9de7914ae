"""The sampling engines against the refined grid at the barrier (issue 22).

Demonstrations (60 s, first 10 s dropped, noise 1.0, theta_min = pi/8): goal-failed (G = 0)
and goal-achieved (G = theta_min, on the barrier), each with its default likelihood table
(the shared method, candidates as long as the demonstration, candidate seed
``demo seed + 500000``). Reference: the grid engine on the table refined tenfold along G
(:meth:`~goalbayes.models.goal_table.LikelihoodTable.refine`, a quadrature of the continuous
model). For each engine: ``|dP|`` on P(G < theta_min), Wasserstein-1 between the engine's
and the reference's G distributions, and the ratio of their sds. Targets: importance
``|dP| <= 0.02``, SVI ``|dP| <= 0.05``, W1 <= 0.02, sd within 20 %.

Seeds (docs/seeds.md): report only on the held-out block ``--seeds 12100-12109``.

Run: ``python -m benchmarks.engines_at_barrier [--seeds A-B] [--engines importance,svi]
[--svi-steps N] --out FILE.json`` (results are written after every demonstration).
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings

import numpy as np
from scipy import stats

from goalbayes.models.goal import build_likelihood_table, infer_goal
from goalbayes.sim import EnergyController, Pendulum, simulate

CANDIDATE_OFFSET = 500000


def demonstration(goal: float, theta_min: float, seed: int):
    body = Pendulum(theta_min=theta_min, noise_std=1.0)
    return simulate(body, EnergyController(goal), duration=60.0, seed=seed, backend="numba").drop(
        10.0
    )


def _summary(post, tm: float) -> dict:
    g, w = np.asarray(post.values["G"]), np.asarray(post.weights)
    mean = float(np.sum(w * g))
    return {
        "P": float(np.sum(w[g < tm - 1e-9])),
        "mean": mean,
        "sd": float(np.sqrt(np.sum(w * (g - mean) ** 2))),
        "values": g,
        "weights": w,
    }


def compare(seed: int, kind: str, engines: list[str], svi_steps: int, tm: float) -> dict:
    goal = 0.0 if kind == "goal_failed" else tm
    demo = demonstration(goal, tm, seed)
    t0 = time.perf_counter()
    table = build_likelihood_table(demo, seed=seed + CANDIDATE_OFFSET)
    out: dict = {"seed": seed, "kind": kind, "table_s": time.perf_counter() - t0}
    ref = _summary(infer_goal(demo, table=table.refine(10)), tm)
    out["grid_fine"] = {k: ref[k] for k in ("P", "mean", "sd")}
    for engine in engines:
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            post = infer_goal(
                demo, table=table, engine=engine, seed=seed, num_samples=2000, svi_steps=svi_steps
            )
        got = _summary(post, tm)
        out[engine] = {
            "P": got["P"],
            "mean": got["mean"],
            "sd": got["sd"],
            "abs_dP": abs(got["P"] - ref["P"]),
            "w1": float(
                stats.wasserstein_distance(
                    got["values"], ref["values"], got["weights"], ref["weights"]
                )
            ),
            "sd_ratio": got["sd"] / ref["sd"] if ref["sd"] > 0 else float("nan"),
            "seconds": time.perf_counter() - t0,
            "warnings": [str(c.message)[:120] for c in caught if "SVI" in str(c.message)],
        }
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="12100-12109")
    parser.add_argument("--engines", default="importance,svi")
    parser.add_argument("--svi-steps", type=int, default=600)
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    a, b = (int(x) for x in args.seeds.split("-"))
    engines = args.engines.split(",")
    tm = math.pi / 8
    rows = []
    for seed in range(a, b + 1):
        for kind in ("goal_failed", "goal_achieved"):
            rows.append(compare(seed, kind, engines, args.svi_steps, tm))
            r = rows[-1]
            print(
                seed, kind, f"grid P={r['grid_fine']['P']:.3f}",
                *(f"{e}: dP={r[e]['abs_dP']:.3f} W1={r[e]['w1']:.3f} sd={r[e]['sd_ratio']:.2f}"
                  for e in engines),
                flush=True,
            )  # fmt: skip
            with open(args.out, "w") as f:
                json.dump({"seeds": args.seeds, "svi_steps": args.svi_steps, "rows": rows}, f)
    return {"rows": rows}


if __name__ == "__main__":
    main()

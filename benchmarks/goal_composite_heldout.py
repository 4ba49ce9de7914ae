"""Held-out recovery of achievable goals by the DoF, kinematic and composite models (issue 13).

Demonstrations (60 s, first 10 s dropped, default body) with seeds 10000-10004 at
theta_min = pi/6 and true G in {theta_min, 0.6, 0.7, 0.8}, plus goal-failed (G = 0);
each model on the same likelihood table (candidate seed ``demo seed + 500000``; the goal
grid 0, 0.05, ..., 0.9 plus the barrier, as ``infer_goal`` uses for these models). Reports
the posterior mean's absolute error, whether the 90 % HDI covers the truth, P(G <
theta_min), the posterior sd, and the time of each model on the shared table.

Run: ``python -m benchmarks.goal_composite_heldout [--seeds N] [--out FILE.json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from benchmarks.goal_targets_heldout import CANDIDATE_OFFSET, demonstration
from goalbayes.models.goal import build_likelihood_table, infer_goal, with_barrier
from goalbayes.models.goal_table import default_goal_grid

MODELS = ("dof", "kinematic", "composite")


def run(seeds=range(10000, 10005), theta_min: float = math.pi / 6) -> dict:
    goals = (0.0, theta_min, 0.6, 0.7, 0.8)
    rows = []
    for g in goals:
        for s in seeds:
            demo = demonstration(g, theta_min, s)
            t0 = time.perf_counter()
            axes = {"G": with_barrier(default_goal_grid(), theta_min)}
            tab = build_likelihood_table(demo, axes=axes, seed=s + CANDIDATE_OFFSET)
            t_table = time.perf_counter() - t0
            for m in MODELS:
                t0 = time.perf_counter()
                post = infer_goal(demo, table=tab, model=m)
                lo, hi = post.hdi(0.9)
                covered = bool(lo - 1e-9 <= g <= hi + 1e-9)
                rows.append(
                    {
                        "goal": g, "seed": s, "model": m, "mean": post.mean(), "sd": post.sd(),
                        "abs_error": abs(post.mean() - g), "covered_90": covered,
                        "p_infeasible": post.prob_infeasible(), "seconds": time.perf_counter() - t0,
                        "table_seconds": t_table,
                    }
                )  # fmt: skip
                print(json.dumps(rows[-1]), flush=True)
    out: dict = {"rows": rows, "theta_min": theta_min}
    for m in MODELS:
        ach = [r for r in rows if r["model"] == m and r["goal"] > 0]
        fail = [r for r in rows if r["model"] == m and r["goal"] == 0]
        out[m] = {
            "achieved_mae": float(np.mean([r["abs_error"] for r in ach])),
            "achieved_coverage_90": float(np.mean([r["covered_90"] for r in ach])),
            "failed_p_infeasible_min": float(min(r["p_infeasible"] for r in fail)),
            "failed_sd_median": float(np.median([r["sd"] for r in fail])),
        }
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    result = run(range(10000, 10000 + args.seeds))
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "rows"}, indent=1))
    return result


if __name__ == "__main__":
    main()

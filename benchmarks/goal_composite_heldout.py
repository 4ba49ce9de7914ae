"""Held-out targets of the composite goal model (issue 13): recovery, failed side, time.

Demonstrations (60 s, first 10 s dropped, noise 1.0, the default body) with held-out seeds
(docs/seeds.md): ``--first-seed`` 20000 for the kinematic models' grid refinement, which
was chosen on off-grid goals of seeds 10000-10002. Each demonstration gets one
likelihood table (candidate seed ``demo seed + 500000``, the goal grid 0, 0.05, ..., 0.9
plus the barrier, as ``infer_goal`` uses for the kinematic and composite models) shared by
the DoF, kinematic and composite models.

Targets (composite model):

* goal achieved, true G in {theta_min, 0.5, 0.6, 0.7, 0.8} at pi/8 and {theta_min, 0.6,
  0.7, 0.8} at pi/6, plus two goals off the grid at each (0.47, 0.66; 0.62, 0.73),
  ``--achieved-seeds`` seeds each: mean absolute error of the posterior mean <= 0.05;
  the 90 % HDI covers the truth in 80-100 % of the cases;
* goal failed (G = 0), ``--failed-seeds`` seeds per barrier: P(G < theta_min) >= 0.95 on
  >= 95 % of them; posterior sd >= half the sd of the prior restricted to [0, theta_min)
  (the uniform grid prior's atoms below the barrier);
* time: ``infer_goal(demo, model="composite")`` against ``model="dof"`` (each building
  its own table, the same process, alternating order) on ``--timing-seeds`` demonstrations
  at pi/8, G = theta_min; target ratio <= 2.

Run: ``python -m benchmarks.goal_composite_heldout [--achieved-seeds 5] [--failed-seeds 20]
[--timing-seeds 3] [--out FILE.json]``.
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
from goalbayes.workflow.report import pass_rate_interval

MODELS = ("dof", "kinematic", "composite")
FIRST_SEED = 20000


def achieved_goals(theta_min: float, off_grid: bool = True) -> tuple[float, ...]:
    """The true goals of the recovery target at a barrier (plus two off the 0.05 grid)."""
    rest = (0.5, 0.6, 0.7, 0.8) if theta_min < 0.45 else (0.6, 0.7, 0.8)
    extra = ((0.47, 0.66) if theta_min < 0.45 else (0.62, 0.73)) if off_grid else ()
    return (theta_min, *rest, *extra)


def restricted_prior_sd(theta_min: float) -> float:
    """sd of the uniform grid prior restricted to [0, theta_min) (the composite grid)."""
    g = with_barrier(default_goal_grid(), theta_min)
    return float(np.std(g[g < theta_min - 1e-9]))


def _one(demo, goal: float, seed: int, theta_min: float) -> list[dict]:
    axes = {"G": with_barrier(default_goal_grid(), theta_min)}
    t0 = time.perf_counter()
    tab = build_likelihood_table(demo, axes=axes, seed=seed + CANDIDATE_OFFSET)
    t_table = time.perf_counter() - t0
    rows = []
    for m in MODELS:
        post = infer_goal(demo, table=tab, model=m)
        lo, hi = post.hdi(0.9)
        rows.append(
            {
                "theta_min": theta_min, "goal": goal, "seed": seed, "model": m,
                "mean": post.mean(), "sd": post.sd(), "hdi_90": [lo, hi],
                "abs_error": abs(post.mean() - goal),
                "covered_90": bool(lo - 1e-9 <= goal <= hi + 1e-9),
                "p_infeasible": post.prob_infeasible(), "table_seconds": t_table,
            }
        )  # fmt: skip
        print(json.dumps(rows[-1]), flush=True)
    return rows


def summarise(rows: list[dict], theta_min: float) -> dict:
    """Per model: achieved MAE / coverage, failed pass rate / sd against the target."""
    half = 0.5 * restricted_prior_sd(theta_min)
    out: dict = {"half_restricted_prior_sd": half}
    for m in MODELS:
        ach = [r for r in rows if r["model"] == m and r["goal"] > 0]
        fail = [r for r in rows if r["model"] == m and r["goal"] == 0]
        block: dict = {}
        if ach:
            cov = int(sum(r["covered_90"] for r in ach))
            block |= {
                "achieved_n": len(ach),
                "achieved_mae": float(np.mean([r["abs_error"] for r in ach])),
                "achieved_mae_by_goal": {
                    f"{g:.4f}": float(np.mean([r["abs_error"] for r in ach if r["goal"] == g]))
                    for g in sorted({r["goal"] for r in ach})
                },
                "achieved_covered_90": cov,
                "achieved_coverage_90": cov / len(ach),
            }
        if fail:
            k = int(sum(r["p_infeasible"] >= 0.95 for r in fail))
            sd_ok = int(sum(r["sd"] >= half for r in fail))
            block |= {
                "failed_n": len(fail),
                "failed_passed_p": k,
                "failed_passed_p_ci90": pass_rate_interval(k, len(fail), 0.90),
                "failed_p_infeasible_min": float(min(r["p_infeasible"] for r in fail)),
                "failed_sd_min": float(min(r["sd"] for r in fail)),
                "failed_sd_median": float(np.median([r["sd"] for r in fail])),
                "failed_sd_ok": sd_ok,
            }
        out[m] = block
    return out


def timing(seeds, theta_min: float = math.pi / 8) -> dict:
    """Wall and CPU seconds of full ``infer_goal`` calls, dof vs composite."""
    secs: dict[str, list[float]] = {"dof": [], "composite": []}
    cpu: dict[str, list[float]] = {"dof": [], "composite": []}
    for i, s in enumerate(seeds):
        demo = demonstration(theta_min, theta_min, s)
        order = ("dof", "composite") if i % 2 == 0 else ("composite", "dof")
        for m in order:
            t0, c0 = time.perf_counter(), time.process_time()
            infer_goal(demo, model=m, seed=s + CANDIDATE_OFFSET)
            secs[m].append(time.perf_counter() - t0)
            cpu[m].append(time.process_time() - c0)
            print(f"timing seed={s} {m} {secs[m][-1]:.2f} s (cpu {cpu[m][-1]:.2f})", flush=True)
    return {
        "seeds": list(seeds),
        "wall": secs,
        "cpu": cpu,
        "ratio_wall_median": float(np.median(np.divide(secs["composite"], secs["dof"]))),
        "ratio_cpu_median": float(np.median(np.divide(cpu["composite"], cpu["dof"]))),
    }


def run(
    achieved_seeds: int = 5, failed_seeds: int = 20, timing_seeds: int = 3, first: int = FIRST_SEED
) -> dict:
    out: dict = {"candidate_seed": f"demo seed + {CANDIDATE_OFFSET}", "first_seed": first}
    if timing_seeds:
        out["timing"] = timing(range(first, first + timing_seeds))
    for tm in (math.pi / 8, math.pi / 6):
        rows: list[dict] = []
        for g in achieved_goals(tm):
            for s in range(first, first + achieved_seeds):
                rows += _one(demonstration(g, tm, s), g, s, tm)
        for s in range(first, first + failed_seeds):
            rows += _one(demonstration(0.0, tm, s), 0.0, s, tm)
        out[f"theta_min={tm:.4f}"] = {"summary": summarise(rows, tm), "rows": rows}
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--achieved-seeds", type=int, default=5)
    parser.add_argument("--failed-seeds", type=int, default=20)
    parser.add_argument("--timing-seeds", type=int, default=3)
    parser.add_argument("--first-seed", type=int, default=FIRST_SEED)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    result = run(args.achieved_seeds, args.failed_seeds, args.timing_seeds, args.first_seed)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(json.dumps(result, indent=1) + "\n")
    summary = {
        k: (v["summary"] if isinstance(v, dict) and "summary" in v else v)
        for k, v in result.items()
    }
    print(json.dumps(summary, indent=1))
    return result


if __name__ == "__main__":
    main()

"""Side targets and shape of the goal posterior, estimated dispersion against the former V.

For every demonstration (60 s, first 10 s dropped, noise 1.0, the default body; the
demonstrations of :mod:`benchmarks.goal_targets_heldout`) at theta_min = pi/8 and pi/6,
goal-failed (G = 0) and goal-achieved (G = theta_min): one ``infer_goal`` at the default
configuration (the estimated dispersion model, issue 22) and, on the *same* candidates, the
former model (``dispersion="inflation"``: ``alpha + C / V`` with its clamp and the kernel
average of 0.2 rad). Targets: goal-failed P(G < theta_min) >= 0.95 and goal-achieved <= 0.2
on >= 95 % of the seeds (95 % Wilson intervals). ``--stability N``: the first N seeds are
inferred again with a second candidate seed; the Wasserstein-1 distance (rad) between the two
posteriors of G (issue 22's target: median <= 0.02, max <= 0.05).

Seeds (docs/seeds.md, issue 22): tuning 3000-3999; held-out 12300-12319 for this check.

Run: ``python -m benchmarks.goal_dispersion_heldout --seeds 12300-12319 --out FILE.json
[--stability N] [--log FILE]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from benchmarks.goal_targets_heldout import (
    CANDIDATE_OFFSET,
    STABILITY_OFFSET,
    demonstration,
    seed_range,
)
from goalbayes.workflow.report import pass_rate_interval


def w1(a, b) -> float:
    """Wasserstein-1 distance (rad) between two posteriors' marginals of G."""
    from scipy.stats import wasserstein_distance

    (ga, pa), (gb, pb) = a.marginal("G"), b.marginal("G")
    return float(wasserstein_distance(ga, gb, pa, pb))


def one(demo, seed: int) -> dict:
    """Both models on one demonstration's candidates (the table simulated once)."""
    import goalbayes.models.goal_table as gt
    from goalbayes.models.goal import infer_goal

    captured: dict = {}
    orig = gt.assemble_table

    def spy(*args, **kwargs):
        captured["args"], captured["kwargs"] = args, kwargs
        return orig(*args, **kwargs)

    gt.assemble_table = spy
    try:
        t0 = time.process_time()
        new = infer_goal(demo, seed=seed, progress=False)
        cpu = time.process_time() - t0
    finally:
        gt.assemble_table = orig
    old_table = orig(*captured["args"], **(captured["kwargs"] | {"dispersion": "inflation"}))
    old = infer_goal(demo, table=old_table, progress=False)
    rec = new.settings.get("dispersion", {})
    return {
        "p_new": new.prob_infeasible(),
        "p_old": old.prob_infeasible(),
        "mean_new": new.mean("G"),
        "sd_new": new.sd("G"),
        "mean_old": old.mean("G"),
        "sd_old": old.sd("G"),
        "w1_new_old": w1(new, old),
        "dispersion": rec,
        "cpu_s": cpu,
        "_post": new,
    }


def run(seeds, theta_mins=(math.pi / 8, math.pi / 6), stability: int = 0, log=None) -> dict:
    """Measure the side targets of both models (and W1 stability of the new one)."""
    from goalbayes.models.goal import infer_goal

    out: dict = {"seeds": [seeds[0], seeds[-1]], "candidate_seed": f"demo + {CANDIDATE_OFFSET}"}
    for tm in theta_mins:
        block: dict = {}
        for kind, goal, thr, ok in (
            ("goal_failed", 0.0, 0.95, lambda p, t: p >= t),
            ("goal_achieved", tm, 0.2, lambda p, t: p <= t),
        ):
            rows, w1s = [], []
            for i, s in enumerate(seeds):
                demo = demonstration(goal, tm, s)
                r = one(demo, s + CANDIDATE_OFFSET)
                post = r.pop("_post")
                if i < stability:
                    other = infer_goal(demo, seed=s + STABILITY_OFFSET, progress=False)
                    r["w1_seeds"] = w1(post, other)
                    w1s.append(r["w1_seeds"])
                rows.append({"seed": s} | r)
                if log is not None:
                    print(
                        f"tm={tm:.4f} {kind} seed={s} "
                        + json.dumps({k: v for k, v in r.items() if k != "dispersion"}),
                        file=log,
                        flush=True,
                    )
            summary = {}
            for model in ("new", "old"):
                ps = np.array([x[f"p_{model}"] for x in rows])
                k = int(sum(ok(p, thr) for p in ps))
                lo, hi = pass_rate_interval(k, len(ps))
                summary[model] = {
                    "passed": k, "n": len(ps), "wilson95": [lo, hi],
                    "worst_p": float(ps.min() if kind == "goal_failed" else ps.max()),
                    "median_sd": float(np.median([x[f"sd_{model}"] for x in rows])),
                }  # fmt: skip
            if w1s:
                summary["w1_seeds"] = {"n": len(w1s), "median": float(np.median(w1s)),
                                       "max": float(np.max(w1s))}  # fmt: skip
            block[kind] = {"summary": summary, "rows": rows}
        out[f"theta_min={tm:.4f}"] = block
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="3000-3004", help="seed range A-B")
    parser.add_argument("--stability", type=int, default=0)
    parser.add_argument("--out", default=None)
    parser.add_argument("--log", default=None)
    args = parser.parse_args(argv)
    from goalbayes.workflow.executors import limit_threads

    limit_threads(1)
    log = open(args.log, "a") if args.log else None  # noqa: SIM115 - closed below
    try:
        result = run(list(seed_range(args.seeds)), stability=args.stability, log=log)
    finally:
        if log is not None:
            log.close()
    text = json.dumps(result, indent=1, default=float)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")
    print(json.dumps({k: {kk: vv["summary"] for kk, vv in v.items()} for k, v in result.items()
                      if k.startswith("theta")}, indent=1))  # fmt: skip
    return result


if __name__ == "__main__":
    main()

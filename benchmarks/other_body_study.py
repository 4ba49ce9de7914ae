"""Tuning study of the different-body measures inside ``infer_goal`` (issue 29).

Manual measurement script (not a ``bench_*`` benchmark). For every demonstration seed,
barrier, demonstrator (goal-failed G = 0, goal-achieved G = theta_min) and imitator body it
builds the likelihood table once per option and records ``P(G < theta_min | demo)`` of the
grid posterior, one JSON line per (seed, barrier, demonstrator, body, option) in ``--out``
(appended; rows already there are skipped, so a stopped run resumes). The demonstrations
and candidate seeds are those of ``goal_other_body`` (``child_seed(seed, "demo")``,
``child_seed(seed, "candidates")``). Options:

* ``none``: the plain method (``body_invariance="none"``);
* ``noise_time``: noise matching and natural time, the demonstration's alphabet;
* ``all``: noise, time and the pooled alphabet (share 1);
* ``all_share2``: the same, twice as many candidate rows in the pooled alphabet;
* ``alphabet``: the pooled alphabet alone (the only measure of the arm).

Usage::

    python -m benchmarks.other_body_study --seeds 6000-6002 --bodies mass4 length2 \\
        --options none noise_time all --out notes/other_body_tuning.jsonl
    python -m benchmarks.other_body_study --summarize notes/other_body_tuning.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from goalbayes.workflow.report import pass_rate_interval

OPTIONS = {
    "none": {"body_invariance": "none"},
    "noise_time": {"invariance_measures": ("noise", "time")},
    "all": {},
    "all_share2": {"alphabet_share": 2.0},
    "alphabet": {"invariance_measures": ("alphabet",)},
}
THETAS = {"pi/8": math.pi / 8, "pi/6": math.pi / 6}


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def run(args: argparse.Namespace) -> None:
    from goalbayes.experiments.goal_other_body import Config, arm_row, pendulum_row

    out = Path(args.out)
    done = set()
    if out.exists():
        for line in out.read_text().splitlines():
            r = json.loads(line)
            done.add((r["seed"], r["theta"], r["demo"], r["body"], r["option"]))
    config = Config()
    for seed in _seeds(args.seeds):
        for body in args.bodies:
            thetas = ["arm"] if body.startswith("arm") else args.thetas
            for theta in thetas:
                for demo in ("goal_failed", "goal_achieved"):
                    for option in args.options:
                        key = (seed, theta, demo, body, option)
                        if key in done:
                            continue
                        t0 = time.perf_counter()
                        if body.startswith("arm"):
                            row = arm_row(config, seed, demo, body, OPTIONS[option])
                        else:
                            row = pendulum_row(
                                config, seed, THETAS[theta], demo, body, OPTIONS[option]
                            )
                        row |= {"seed": seed, "theta": theta, "demo": demo, "body": body}
                        row |= {"option": option, "seconds": time.perf_counter() - t0}
                        with out.open("a") as fh:
                            fh.write(json.dumps(row) + "\n")
                        print(json.dumps(row), flush=True)


def summarize(path: str) -> None:
    rows = [json.loads(line) for line in Path(path).read_text().splitlines()]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["body"], r["theta"], r["demo"], r["option"]), []).append(r)
    print(
        "| body | barrier | demonstrator | option | passed | 95% Wilson "
        "| min / median / max P | wrong side >= 0.95 | median abs(mean - G) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for (body, theta, demo, option), rs in sorted(groups.items()):
        p = np.array([r["p_infeasible"] for r in rs])
        ok = p >= 0.95 if demo == "goal_failed" else p <= 0.2
        wrong = (p <= 0.05) if demo == "goal_failed" else (p >= 0.95)
        k, n = int(ok.sum()), len(p)
        lo, hi = pass_rate_interval(k, n)
        err = np.median([abs(r["posterior_mean"] - _truth(body, theta, demo)) for r in rs])
        print(
            f"| {body} | {theta} | {demo} | {option} | {k}/{n} | {lo:.2f}-{hi:.2f} | "
            f"{p.min():.3f} / {np.median(p):.3f} / {p.max():.3f} | {int(wrong.sum())} | "
            f"{err:.3f} |"
        )


def _truth(body: str, theta: str, demo: str) -> float:
    """The demonstrator's goal: 0 / theta_min for the pendulum, 0.5 / 0.4 m for the arm."""
    if body.startswith("arm"):
        return 0.5 if demo == "goal_failed" else 0.4
    return 0.0 if demo == "goal_failed" else THETAS[theta]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="6000-6002")
    ap.add_argument("--bodies", nargs="+", default=["mass4", "length2"])
    ap.add_argument("--thetas", nargs="+", default=list(THETAS))
    ap.add_argument("--options", nargs="+", default=["none", "noise_time", "all"])
    ap.add_argument("--out", default="notes/other_body_tuning.jsonl")
    ap.add_argument("--summarize", metavar="JSONL")
    args = ap.parse_args(argv)
    if args.summarize:
        summarize(args.summarize)
    else:
        run(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())

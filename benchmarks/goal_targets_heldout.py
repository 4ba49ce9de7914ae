"""Held-out targets of the goal model (issue 12): pass rates with 90 % intervals, stability.

Demonstrations (60 s, first 10 s dropped, noise 1.0, the default body) at theta_min = pi/8
and pi/6, goal-failed (G = 0) and goal-achieved (G = theta_min), each inferred with
:func:`~goalbayes.models.goal.infer_goal` (grid engine) at the shared method configuration
:data:`goalbayes.symbols.DEFAULT` (or ``--num-trials`` / ``--n-neighbors`` /
``--embedding-lags`` overrides for a tuning study), candidate seed ``demo seed + 500000``.
Targets: goal-failed P(G < theta_min) >= 0.95 and goal-achieved <= 0.2, each on >= 95 % of
the seeds; pass rates are given with a 90 % Clopper-Pearson interval. Stability: the same
demonstration with a second candidate seed (``demo seed + 600000``), total variation
between the two grid posteriors on the first ``--stability-seeds`` seeds (target <= 0.05).
Timing: ``infer_goal`` on the default demonstration of ``goal_posterior``.

Seeds (docs/seeds.md): ``--seeds 11000-11019`` is this round's fresh held-out block (only
reported); ``--seeds 1000-1009`` is the tuning block that chose ``num_trials``; the
previous round reported ``--seeds 10000-10019`` (the default, kept for comparison).

Run: ``python -m benchmarks.goal_targets_heldout [--seeds A-B] [--num-trials N]
[--out FILE.json] [--no-timing]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Iterable

import numpy as np

from goalbayes.models.goal import infer_goal
from goalbayes.models.goal_table import resolve_method
from goalbayes.sim import EnergyController, Pendulum, simulate
from goalbayes.symbols import MethodConfig
from goalbayes.workflow.report import pass_rate_interval

CANDIDATE_OFFSET = 500000
STABILITY_OFFSET = 600000


def demonstration(goal: float, theta_min: float, seed: int):
    body = Pendulum(theta_min=theta_min, noise_std=1.0)
    return simulate(body, EnergyController(goal), duration=60.0, seed=seed, backend="numba").drop(
        10.0
    )


def run(
    seeds: Iterable[int] = range(10000, 10020),
    theta_mins: Iterable[float] = (math.pi / 8, math.pi / 6),
    stability: bool = True,
    stability_seeds: int = 10,
    method: MethodConfig | None = None,
) -> dict:
    """Measure the targets; returns ``{"theta_min=...": {...}, "timing": {...}}``.

    Args:
        seeds: Demonstration seeds.
        theta_mins: Barriers; one goal-failed and one goal-achieved demonstrator at each.
        stability: Whether to infer again with the second candidate seed.
        stability_seeds: How many of the first seeds get the stability check.
        method: Method settings of ``infer_goal`` (``None``: the shared DEFAULT).
    """
    seeds = list(seeds)
    method = resolve_method(method)
    out: dict = {
        "seeds": [seeds[0], seeds[-1]],
        "candidate_seed": f"demo seed + {CANDIDATE_OFFSET}",
        "method": method.to_dict(),
    }
    for tm in theta_mins:
        block: dict = {}
        for kind, goal, op, thr in (
            ("goal_failed", 0.0, np.greater_equal, 0.95),
            ("goal_achieved", tm, np.less_equal, 0.2),
        ):
            ps, tvs, secs, ms = [], [], [], []
            for i, s in enumerate(seeds):
                demo = demonstration(goal, tm, s)
                t0 = time.perf_counter()
                post = infer_goal(demo, seed=s + CANDIDATE_OFFSET, method=method)
                secs.append(time.perf_counter() - t0)
                ps.append(post.prob_infeasible())
                ms.append(int(post.settings["n_symbols"]))
                if stability and i < stability_seeds:
                    other = infer_goal(demo, seed=s + STABILITY_OFFSET, method=method)
                    tvs.append(0.5 * float(np.abs(post.weights - other.weights).sum()))
                print(
                    f"tm={tm:.4f} {kind} seed={s} P={ps[-1]:.4f}"
                    + (
                        f" TV={tvs[-1]:.3f}"
                        if len(tvs) == i + 1 and stability and i < stability_seeds
                        else ""
                    ),
                    flush=True,
                )
            ps_a = np.asarray(ps)
            k = int(np.sum(op(ps_a, thr)))
            block[kind] = {
                "p_below": [round(float(p), 5) for p in ps],
                "target": f"{'>=' if thr > 0.5 else '<='} {thr}",
                "passed": k,
                "n": len(ps),
                "pass_rate": k / len(ps),
                "pass_rate_90ci": pass_rate_interval(k, len(ps), 0.90),
                "tv_two_candidate_seeds": tvs,
                "tv_max": max(tvs) if tvs else None,
                "tv_median": float(np.median(tvs)) if tvs else None,
                "seconds_median": float(np.median(secs)),
                "n_symbols": ms,
            }
        out[f"theta_min={tm:.4f}"] = block
    return out


def timing(repeats: int = 3) -> dict:
    """Absolute time of the default demonstration, and its ratio to one candidate batch
    (19 goals x ``DEFAULT.num_actions`` candidates of 60 s)."""
    from goalbayes.symbols import DEFAULT
    from goalbayes.symbols.likelihood import simulate_candidates
    from goalbayes.workflow import child_seed

    n = DEFAULT.num_actions
    body = Pendulum(theta_min=math.pi / 8, noise_std=1.0)
    demo = simulate(
        body, EnergyController(0.0), duration=60.0, seed=child_seed(1, "demo"), backend="numba"
    ).drop(10.0)
    infer_goal(demo, seed=child_seed(1, "candidates"))  # warm numba and imports
    best = min(
        _timed(lambda: infer_goal(demo, seed=child_seed(1, "candidates"))) for _ in range(repeats)
    )
    goals = np.round(np.arange(19) * 0.05, 10)
    sim = min(
        _timed(lambda: simulate_candidates(body, goals, num_trials=n, seed=0, duration=60.0))
        for _ in range(repeats)
    )
    return {"infer_goal_seconds": best, "candidate_simulation_seconds": sim, "ratio": best / sim}


def seed_range(text: str) -> range:
    """``"A-B"`` -> ``range(A, B + 1)``; a bare count ``"N"`` -> ``range(10000, 10000 + N)``."""
    lo, dash, hi = str(text).partition("-")
    if not dash:
        return range(10000, 10000 + int(lo))
    return range(int(lo), int(hi) + 1)


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seeds", default="10000-10019", help="seed range A-B, or a count N (10000..)"
    )
    parser.add_argument("--stability-seeds", type=int, default=10)
    parser.add_argument("--num-trials", type=int, default=None, help="candidates per goal")
    parser.add_argument("--n-neighbors", type=int, default=None, help="K (default: DEFAULT)")
    parser.add_argument("--embedding-lags", type=int, default=None)
    parser.add_argument("--out", default=None)
    parser.add_argument("--no-timing", action="store_true")
    args = parser.parse_args(argv)
    method = resolve_method(
        None,
        num_actions=args.num_trials,
        n_neighbors=args.n_neighbors,
        embedding_lags=args.embedding_lags,
    )
    result = run(seed_range(args.seeds), stability_seeds=args.stability_seeds, method=method)
    if args.out:  # the targets first: timing is the last, separate step
        with open(args.out, "w") as fh:
            fh.write(json.dumps(result, indent=1) + "\n")
    if not args.no_timing:
        result["timing"] = timing()
    text = json.dumps(result, indent=1)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")
    print(text)
    return result


if __name__ == "__main__":
    main()

"""Spread of the number of mixture components M over demonstrations of one demonstrator.

The measurement behind the component-selection rule (issue 14; numbers in
``notes/dimension_report.md``). For each demonstrator of the paper (goal-failed G = 0 and
goal-achieved G = theta_min, theta_min = pi/8, torque noise sigma = 1 as in the inference
default, 60 s at dt = 0.01 with the first 10 s dropped) and each demonstration seed, the
positions are delay-embedded and a Weibull-gamma mixture is fitted for M = 1..8 (one sweep,
``random_state=0``). Every selection rule then picks its M from the *same* sweep:

* ``aic``, ``bic``: the plain criteria (every point independent; ``aic`` is today's rule);
* ``aic_eff``, ``bic_eff``: the same on ``log L / tau`` with ``N_eff = N / tau``, ``tau``
  estimated from the rows (``autocorrelation_time="auto"``,
  :mod:`goalbayes.dimension.selection`);
* ``fixed``: one alphabet size per method setting (:data:`FIXED_M`, chosen on seeds
  1000-1019).

Reported per method setting, demonstrator and rule: median, IQR (75th - 25th percentile)
and range of M, and median [IQR] of the mean pointwise dimension ``sum_m pi_m d_m`` and
of the lowest and highest component dimension; also the distribution of ``tau``.

Seed split (documented): seeds 1000-1019 may be used to choose settings; seeds 2000-2019
are held out and only reported. The demonstration of seed ``s`` is
:func:`benchmarks.bench_dimension.demonstration` ``(goal, s, lags)`` (``simulate(...,
seed=s)`` with the default numba backend).

Run: ``python -m benchmarks.dimension_components --seeds 1000-1019`` (about 5-10 minutes per
seed range on one core), ``--seeds 2000-2019`` for the held-out report; ``--settings shared``
measures only the shared configuration :data:`goalbayes.symbols.DEFAULT` (the held-out
check of this round: ``--seeds 11000-11019 --settings shared``); ``--json PATH``
stores every per-seed value. ``--downstream 1000-1003`` runs instead the indicative check
of what each rule does to the completion effect (:func:`downstream`).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from benchmarks.bench_dimension import THETA_MIN, demonstration
from goalbayes.dimension import WeibullGammaMixture
from goalbayes.dimension.selection import autocorrelation_time, select_fit
from goalbayes.symbols import DEFAULT, TASK_SETTINGS, MethodConfig

DEMONSTRATORS = {"goal_failed": 0.0, "goal_achieved": THETA_MIN}
RULES = {
    "aic": ("aic", False),
    "bic": ("bic", False),
    "aic_eff": ("aic", True),
    "bic_eff": ("bic", True),
    "fixed": (None, False),
}
#: The ``fixed`` rule's M per setting: the median AIC choice over the 40 demonstrations of
#: seeds 1000-1019 (both demonstrators pooled; one alphabet size per method setting, since
#: the demonstrator is what inference has to find out).
FIXED_M = {"inference": 6, "completion": 8, "recognition": 4, "shared": 8}

#: The setting names of ``--settings``: the former per-task settings and ``"shared"``, the
#: shared configuration :data:`goalbayes.symbols.DEFAULT` (K 20, lags 5: the completion
#: setting, so its ``fixed`` M is completion's 8, chosen on seeds 1000-1019).
SETTINGS: dict[str, MethodConfig] = {**TASK_SETTINGS, "shared": DEFAULT}


def measure_one(
    X: np.ndarray, n_neighbors: int, max_components: int, fixed_m: int
) -> dict[str, Any]:
    """One sweep; the M, dimensions and criterion of every rule."""
    est = WeibullGammaMixture(
        n_neighbors=n_neighbors, max_components=max_components, random_state=0
    ).fit(X)
    dist, _ = est.neighbor_distances(X)
    tau = autocorrelation_time(dist)
    n = X.shape[0]
    out: dict[str, Any] = {"tau": tau, "rules": {}}
    for rule, (criterion, corrected) in RULES.items():
        if criterion is None:  # the fit asked for fixed_m components (it may prune)
            best = int(np.flatnonzero(est.n_components_tried_ == fixed_m)[0])
        else:
            best, _ = select_fit(est.fits_, n, criterion, tau if corrected else 1.0)
        f = est.fits_[best]
        out["rules"][rule] = {
            "M": f.n_components,
            "dimensions": [float(d) for d in f.dimensions],
            "weights": [float(w) for w in f.weights],
            "mean_dimension": float(f.weights @ f.dimensions),
        }
    return out


def _q(values: Sequence[float]) -> tuple[float, float, float]:
    a = np.asarray(values, dtype=np.float64)
    q25, q50, q75 = np.percentile(a, [25, 50, 75])
    return float(q50), float(q25), float(q75)


def summarize(per_seed: list[dict[str, Any]]) -> dict[str, Any]:
    """Median / IQR / range of M and dimensions per rule over the seeds."""
    out: dict[str, Any] = {
        "tau": dict(zip(("median", "q25", "q75"), _q([r["tau"] for r in per_seed]), strict=True))
    }
    for rule in RULES:
        ms = [r["rules"][rule]["M"] for r in per_seed]
        med, q25, q75 = _q(ms)
        row: dict[str, Any] = {
            "M_median": med,
            "M_iqr": q75 - q25,
            "M_min": int(min(ms)),
            "M_max": int(max(ms)),
            "M_counts": {int(m): int(ms.count(m)) for m in sorted(set(ms))},
        }
        for key, fn in (
            ("mean_dimension", lambda r: r["mean_dimension"]),
            ("d_min", lambda r: min(r["dimensions"])),
            ("d_max", lambda r: max(r["dimensions"])),
        ):
            med, q25, q75 = _q([fn(r["rules"][rule]) for r in per_seed])
            row[key] = {"median": med, "iqr": q75 - q25}
        out[rule] = row
    return out


def run(seeds: Sequence[int], settings: Sequence[str], max_components: int = 8) -> dict[str, Any]:
    """Every setting x demonstrator x seed; per-seed values and summaries."""
    result: dict[str, Any] = {"seeds": list(seeds), "settings": {}}
    for name in settings:
        method = SETTINGS[name]
        block: dict[str, Any] = {"method": method.to_dict()}
        for demo, goal in DEMONSTRATORS.items():
            t0 = time.perf_counter()
            per_seed = []
            for s in seeds:
                X = demonstration(goal, s, method.embedding_lags)
                one = measure_one(X, method.n_neighbors, max_components, FIXED_M[name])
                per_seed.append({"seed": s, **one})
            block[demo] = {
                "per_seed": per_seed,
                "summary": summarize(per_seed),
                "seconds": time.perf_counter() - t0,
            }
            print(f"  {name} {demo}: {time.perf_counter() - t0:.0f} s", flush=True)
        result["settings"][name] = block
    return result


def markdown(result: dict[str, Any]) -> str:
    """One table row per setting x demonstrator x rule."""
    lines = [
        "| setting | demonstrator | rule | M median | M IQR | M range | M counts | "
        "mean d median [IQR] | d_min median | d_max median [IQR] | tau median |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, block in result["settings"].items():
        m = block["method"]
        label = f"{name} (K {m['n_neighbors']}, lags {m['embedding_lags']})"
        for demo in DEMONSTRATORS:
            summ = block[demo]["summary"]
            for rule in RULES:
                r = summ[rule]
                counts = ", ".join(f"{k}:{v}" for k, v in r["M_counts"].items())
                lines.append(
                    f"| {label} | {demo} | {rule} | {r['M_median']:g} | {r['M_iqr']:g} | "
                    f"{r['M_min']}-{r['M_max']} | {counts} | "
                    f"{r['mean_dimension']['median']:.3f} [{r['mean_dimension']['iqr']:.3f}] | "
                    f"{r['d_min']['median']:.2f} | "
                    f"{r['d_max']['median']:.2f} [{r['d_max']['iqr']:.2f}] | "
                    f"{summ['tau']['median']:.1f} |"
                )
    return "\n".join(lines)


def downstream(seeds: Sequence[int], settings: Sequence[str] = ("inference", "completion")):
    """Mimic t of G < theta_min vs G >= theta_min for each rule (an indicative check).

    Goal-failed demonstration of seed ``s``; 6 goals (0, 0.1, 0.2, 0.3, 0.5, 0.7) x 6
    independent 50-s actions per imitator body (same, mass 4, length 2), candidate seed
    ``s + 50000``; rules ``aic``, ``aic_eff`` and ``fixed`` (:data:`FIXED_M`).

    Returns:
        Rows ``(setting, seed, rule, M, t_same, t_mass4, t_length2)``.
    """
    from scipy import stats

    from goalbayes.sim import EnergyController, Pendulum, simulate
    from goalbayes.symbols import DoFLikelihood, simulate_candidates

    goals = np.array([0.0, 0.1, 0.2, 0.3, 0.5, 0.7])
    bodies = [
        Pendulum(theta_min=THETA_MIN),
        Pendulum(mass=4.0, theta_min=THETA_MIN),
        Pendulum(length=2.0, theta_min=THETA_MIN),
    ]
    rows = []
    for name in settings:
        base = SETTINGS[name]
        rules = {
            "aic": base,
            "aic_eff": base.replace(autocorrelation_time="auto"),
            "fixed": base.replace(n_components=FIXED_M[name]),
        }
        for s in seeds:
            demo = simulate(
                Pendulum(theta_min=THETA_MIN, noise_std=1.0),
                EnergyController(0.0),
                duration=60.0,
                seed=s,
                backend="numba",
            ).drop(10)
            for rule, method in rules.items():
                lik = DoFLikelihood.fit(demo, method=method, random_state=0)
                row = [name, s, rule, lik.n_symbols]
                for body in bodies:
                    cand = simulate_candidates(
                        body, goals, num_trials=6, seed=s + 50000, common_random_numbers=False
                    )
                    ll = lik.log_likelihood(cand)
                    t = stats.ttest_ind(
                        ll[goals < THETA_MIN].ravel(), ll[goals >= THETA_MIN].ravel()
                    )
                    row.append(round(float(t.statistic), 1))
                print(*row, flush=True)
                rows.append(row)
    return rows


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1000-1019", help="seed range, e.g. 2000-2019")
    parser.add_argument(
        "--settings",
        default="inference,completion,recognition",
        help="comma-separated names of SETTINGS: inference, completion, recognition (the "
        "former per-task settings) or shared (goalbayes.symbols.DEFAULT)",
    )
    parser.add_argument("--max-components", type=int, default=8)
    parser.add_argument("--json", default=None, help="write every per-seed value here")
    parser.add_argument(
        "--downstream", default=None, help="seed range of the completion-effect check instead"
    )
    args = parser.parse_args(argv)
    if args.downstream:
        return {"downstream": downstream(_seeds(args.downstream))}
    result = run(_seeds(args.seeds), args.settings.split(","), args.max_components)
    print(markdown(result))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(result, fh, indent=1)
    return result


if __name__ == "__main__":
    main()

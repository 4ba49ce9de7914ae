"""Benchmark of the pointwise-dimension estimator against scikit-dimension's lPCA.

Workload (issue 3): a goal-failed demonstration (G = 0, theta_min = pi/8, noise 1, 60 s,
first 10 s dropped, 20 lags: 4981 x 40), 10-NN; the Weibull-gamma mixture fitted with AIC
over M = 1..6; then a second goal-failed trajectory symbolised (its neighbours searched
within itself). In the same run, ``skdim.id.lPCA().fit_pw(X, n_neighbors=20)`` on the
same points. Targets: fit <= 0.5 x lPCA, symbolising <= 0.1 x lPCA. Times are the best of
``--repeats`` runs (the machine is shared; the best run is the least disturbed).

Also reported: the K-sensitivity of the fitted mixtures (K = 1, 5, 10, 20) on the
goal-failed and goal-achieved demonstrations, and the mean pointwise dimension against
skdim's MLE and lPCA on the same trajectory.

Run: ``python -m benchmarks.bench_dimension [--repeats 3] [--no-ksens]``.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from goalbayes.dimension import WeibullGammaMixture, knn_distances
from goalbayes.features import delay_embed
from goalbayes.sim import EnergyController, Pendulum, simulate

THETA_MIN = math.pi / 8


def demonstration(goal: float, seed: int, lags: int = 20) -> np.ndarray:
    """``(5001 - lags, 2 lags)`` delay embedding of one 60-s run (numba backend, noise 1)
    with the first 10 s dropped (``(4981, 40)`` at 20 lags)."""
    tr = simulate(
        Pendulum(theta_min=THETA_MIN, noise_std=1.0),
        EnergyController(goal),
        duration=60.0,
        dt=0.01,
        num_trials=1,
        seed=seed,
        backend="numba",
    ).drop(10.0)
    return delay_embed(tr.positions()[0].numpy(), lags)


def best_time(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """Smallest wall time of ``repeats`` calls, and the last result."""
    best, out = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _mixture_row(est: WeibullGammaMixture) -> dict[str, Any]:
    return {
        "M": int(est.n_components_),
        "dimensions": [round(float(v), 3) for v in est.dimensions_],
        "weights": [round(float(v), 3) for v in est.weights_],
    }


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Run the benchmark, print a report, return the numbers.

    Args:
        argv: Command-line arguments (``--repeats N``, ``--no-ksens``, ``--seed S``).

    Returns:
        Timings (s), ratios to lPCA, the fitted mixtures, the K-sensitivity table and the
        cross-check means.
    """
    parser = argparse.ArgumentParser(prog="bench_dimension", description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-ksens", action="store_true", help="skip the K-sensitivity table")
    parser.add_argument("--seed", type=int, default=1, help="seed of the demonstration")
    args = parser.parse_args([] if argv is None else list(argv))

    X = demonstration(0.0, args.seed)
    Y = demonstration(0.0, args.seed + 1)
    out: dict[str, Any] = {"shape": list(X.shape), "n_neighbors": 10, "max_components": 6}

    t_knn, _ = best_time(lambda: knn_distances(X, k=10), args.repeats)
    t_fit, est = best_time(
        lambda: WeibullGammaMixture(n_neighbors=10, max_components=6).fit(X), args.repeats
    )
    t_sym, symbols = best_time(lambda: est.predict(Y), args.repeats)
    out.update(knn_s=t_knn, fit_s=t_fit, symbolise_s=t_sym, fit=_mixture_row(est))
    out["aic"] = {
        int(m): round(float(a), 1) for m, a in zip(est.n_components_tried_, est.aic_, strict=True)
    }
    out["em_steps"] = {f.n_components_requested: f.n_iter for f in est.fits_}
    out["symbol_counts"] = np.bincount(symbols, minlength=est.n_components_).tolist()

    try:
        import skdim
    except ImportError:  # the cross-check extra is not installed
        skdim = None
    if skdim is not None:
        t_lpca, lpca = best_time(
            lambda: skdim.id.lPCA().fit_pw(X, n_neighbors=20), min(args.repeats, 2)
        )
        mle = skdim.id.MLE().fit(X, n_neighbors=10)
        single = WeibullGammaMixture(n_neighbors=10, n_components=1).fit(X)
        out.update(
            lpca_s=t_lpca,
            fit_over_lpca=t_fit / t_lpca,
            symbolise_over_lpca=t_sym / t_lpca,
            crosscheck={
                "ours_mixture_mean_pointwise": float(est.pointwise_dimension(X).mean()),
                "ours_single_component_d": float(single.dimensions_[0]),
                "skdim_mle10_harmonic": float(mle.dimension_),
                "skdim_mle10_mean_pointwise": float(np.mean(mle.dimension_pw_)),
                "skdim_lpca20_mean_pointwise": float(np.mean(lpca.dimension_pw_)),
            },
        )

    if not args.no_ksens:
        demos = {
            "goal-failed (G=0)": X,
            "goal-achieved (G=pi/8)": demonstration(THETA_MIN, args.seed),
        }
        table = []
        for name, data in demos.items():
            for k in (1, 5, 10, 20):
                fitted = WeibullGammaMixture(n_neighbors=k).fit(data)  # default M <= 8
                row = {"demo": name, "K": k, **_mixture_row(fitted)}
                row["mean_pointwise"] = round(float(fitted.pointwise_dimension(data).mean()), 3)
                table.append(row)
        out["k_sensitivity"] = table

    _print_report(out)
    return out


def _print_report(out: dict[str, Any]) -> None:
    print(f"bench_dimension: {out['shape'][0]} x {out['shape'][1]} delay embedding, K = 10")
    print(f"  10-NN (cKDTree)            {out['knn_s'] * 1e3:8.1f} ms")
    print(f"  AIC fit, M = 1..6          {out['fit_s'] * 1e3:8.1f} ms   EM steps {out['em_steps']}")
    print(f"  symbolise 2nd trajectory   {out['symbolise_s'] * 1e3:8.1f} ms")
    if "lpca_s" in out:
        print(f"  skdim lPCA fit_pw (k=20)   {out['lpca_s'] * 1e3:8.1f} ms")
        print(f"  fit / lPCA       = {out['fit_over_lpca']:.3f}   (target <= 0.5)")
        print(f"  symbolise / lPCA = {out['symbolise_over_lpca']:.4f}  (target <= 0.1)")
    f = out["fit"]
    print(f"  fit: M = {f['M']}, d = {f['dimensions']}, weights = {f['weights']}")
    print(f"  AIC: {out['aic']}")
    print(f"  symbols of the 2nd trajectory: {out['symbol_counts']}")
    if "crosscheck" in out:
        print(
            "  cross-check (same trajectory): "
            + ", ".join(f"{k} = {v:.3f}" for k, v in out["crosscheck"].items())
        )
    if "k_sensitivity" in out:
        print("  K-sensitivity (AIC over M <= 8):")
        for row in out["k_sensitivity"]:
            print(
                f"    {row['demo']:24s} K={row['K']:2d}  M={row['M']}"
                f"  mean d={row['mean_pointwise']:.3f}"
                f"  d={row['dimensions']}  w={row['weights']}"
            )


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])

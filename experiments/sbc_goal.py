"""Simulation-based calibration of the goal posterior, run through ``infer_goal`` itself.

For each replicate r: draw ``G_r`` from the uniform prior on a small grid, simulate a
demonstration with goal ``G_r`` on the pendulum (theta_min = pi/8) and infer its posterior
with :func:`goalbayes.models.goal.infer_goal` (its own mixture, swings and candidates).
:func:`goalbayes.diagnostics.sbc` returns the randomised PIT ranks of ``G_r`` and of the
indicator ``G_r < theta_min`` (uniform for a calibrated posterior; chi-square tests) and
the coverage of the central 50 % and 90 % credible sets, separately for true goals below
and above theta_min. ``tau = 1`` is the stated model (no tempering); the other ``taus``
reuse each replicate's table as a sensitivity analysis, never to choose an exponent.
"""

from __future__ import annotations

import dataclasses
import sys
from numbers import Integral, Real

import numpy as np

from goalbayes._validation import each, interval
from goalbayes.models.settings import GoalTableConfig
from goalbayes.workflow import RunDir, child_seed, numpy_rng, script_main

NAME = "sbc_goal"
DESCRIPTION = (
    "Simulation-based calibration of the grid goal posterior; rank histograms per tempering"
)


@dataclasses.dataclass(frozen=True)
class Config(GoalTableConfig):
    """SBC settings: a small grid and short simulations so that replicates are cheap.

    Attributes:
        num_replicates: SBC replicates (true goals drawn from the uniform prior, >= 2).
        num_bins: Rank bins of the uniformity tests (>= 2).
        taus: Tempering exponents in (0, 1]; 1 is the stated model, the others a
            sensitivity analysis on the same replicates.
    """

    # Smoke-only settings (seconds-long CI runs, no reported number): short movements,
    # 2-3 candidates per goal and K 10 (K 20 cost the goal smoke runs ~13 % more CPU); every
    # reported run uses the shared method of ``method()``.
    SMOKE = {
        "n_neighbors": 10,
        "duration": 20.0,
        "transient": 5.0,
        "goal_step": 0.45,
        "num_trials": 2,
        "candidate_duration": 15.0,
        "num_replicates": 2,
        "num_bins": 2,
        "taus": (1.0,),
    }

    # An exception to the shared DEFAULT.num_actions = 20, for cost only: 200 replicates each
    # simulate their own candidates (10 goals x 6 x 40 s: 451 s for the 200-replicate run;
    # 20 x 60 s would take about 5x as long). The symbol settings (lags, K, selection,
    # pseudocount) are the shared ones. So this SBC checks the model at 6 candidates per
    # goal, a noisier likelihood than the default's (notes/inference_report.md).
    _parameter_constraints = {
        "num_replicates": interval(Integral, 2, None, closed="left"),
        "num_bins": interval(Integral, 2, None, closed="left"),
        "taus": each(interval(Real, 0, 1, closed="right")),
    }

    goal_step: float = 0.1
    num_trials: int = 6
    candidate_duration: float = 40.0
    num_replicates: int = 200
    num_bins: int = 5
    taus: tuple[float, ...] = (1.0, 0.3, 0.1)


def main(config: Config, run: RunDir) -> dict:
    """Run SBC through ``infer_goal`` (:func:`goalbayes.diagnostics.sbc`) per tempering.

    ``tau = 1`` is the stated model (no tempering); other ``taus`` are a sensitivity
    analysis on the same replicates (one table per replicate, reused), never a choice.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from goalbayes.diagnostics import sbc
    from goalbayes.models.goal import infer_goal

    goals = config.goals
    rng = numpy_rng(config.seed, "sbc")
    truths = goals[rng.integers(len(goals), size=config.num_replicates)]
    tables: dict = {}

    def simulate_demo(truth: float, r: int):
        return config.demonstration(truth, child_seed(config.seed, "demo", r))

    def infer_at(tau: float):
        def infer(demo, r: int):
            if r not in tables:
                tables[r] = config.likelihood_table(demo, child_seed(config.seed, "candidates", r))
            return infer_goal(demo, table=tables[r].with_tempering(tau))

        return infer

    out: dict = {}
    fig, axes = plt.subplots(
        2, len(config.taus), figsize=(3.4 * len(config.taus), 5.6), constrained_layout=True,
        squeeze=False,
    )  # fmt: skip
    for col, tau in enumerate(config.taus):
        res = sbc(
            simulate_demo, infer_at(tau), truths, bound=config.theta_min,
            num_bins=config.num_bins, seed=config.seed,
        )  # fmt: skip
        label = f"tau={tau:g}"
        out[label] = {
            "uniformity": res["uniformity"],
            "indicator_uniformity": res["indicator_uniformity"],
            "coverage_50": res["coverage_50"],
            "coverage_90": res["coverage_90"],
            "by_side": res["by_side"],
            "num_replicates": res["num_replicates"],
            "num_skipped": res["num_skipped"],
        }
        for row, key, what in (
            (0, "uniformity", "goal G"),
            (1, "indicator_uniformity", "G < theta_min"),
        ):
            test = res[key]
            ax = axes[row, col]
            bins = np.arange(config.num_bins)
            ax.bar(bins, test["counts"], width=0.8, color="C0", label="replicates per rank")
            ax.axhline(
                res["num_replicates"] / config.num_bins, ls="--", c="k", lw=0.8, label="uniform"
            )
            ax.set_xticks(bins, [str(b) for b in bins])
            ax.set(
                title=f"{label}, {what}: p = {test['p_value']:.3g}",
                xlabel="rank of the truth (integer bin)",
                ylabel="replicates",
            )
            ax.legend(fontsize=7)
    run.save_figure("sbc_rank_histograms.png", fig)
    first = out[f"tau={config.taus[0]:g}"]
    return {
        "grid": goals.tolist(),
        "num_replicates": first["num_replicates"],
        "num_skipped": first["num_skipped"],
        "test": "chi-square on PIT rank bins (level 0.01: a calibrated posterior fails 1%)",
        "stated_model": "tau=1 (no tempering); other taus are a sensitivity analysis",
        "results": out,
        "figure": "sbc_rank_histograms.png",
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

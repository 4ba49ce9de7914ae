"""Paper Fig. 12: single-shot completion from one-swing movements.

The demonstration is a batch of ``num_demo_swings`` one-swing movements, each from an
independent start: trial ``j`` is simulated for ``duration`` s, its first ``transient`` s
dropped, and its first complete swing kept (bottom -> highest point -> bottom; see
:func:`goalbayes.features.one_swing`). The mixture is fitted on the pooled swings with an
embedding *dimension* of 20 (``embedding_lags = 10`` lags of the 2-D position, the paper's
"embedding dimension of 20"). The imitator likewise produces one-swing movements:
``num_actions`` independent one-swing candidates per goal, each symbolised within itself
(``pooled_candidates = true`` pools one goal's swings into one reference set instead).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Mapping
from numbers import Integral
from typing import Any

import numpy as np

from goalbayes._validation import interval
from goalbayes.studies.completion import (
    CONDITIONS,
    CompletionConfig,
    add_cell_times,
    candidate_cells,
    demo_likelihood,
    plot_curves,
    single_shot_cell,
    split_test,
)
from goalbayes.workflow import RunDir, child_seed, report, script_main
from goalbayes.workflow.config import KEEP
from goalbayes.workflow.timing import Timer

NAME = "fig12_single_shot"
DESCRIPTION = "Fig. 12: single-shot completion from 30 one-swing demonstrations"
PAPER = "same tendency as Fig. 10 from single swings"


@dataclasses.dataclass(frozen=True)
class Config(CompletionConfig):
    """Fig. 12 settings."""

    _parameter_constraints = {"num_demo_swings": interval(Integral, 1, None, closed="left")}
    SMOKE = {"duration": 15.0, "embedding_lags": KEEP, "num_demo_swings": 6}

    duration: float = 20.0
    num_demo_swings: int = 30
    embedding_lags: int = 10
    pooled_candidates: bool = False


def main(config: Config, run: RunDir) -> dict:
    """Run Fig. 12; returns ``{"conditions": {...}}`` (see experiments/README.md)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    timer = Timer()
    goals = config.goals
    fitted = demo_likelihood(
        config, timer, run.cache, num_trials=config.num_demo_swings, single_swing=True
    )
    likelihood = fitted["likelihood"]
    cells = []
    for cond in config.conditions:
        cells += candidate_cells(
            config,
            run.cache,
            cond,
            child_seed(config.seed, "single-shot", cond),
            single_swing=True,
            pooled=config.pooled_candidates,
        )
    # the single-shot candidates are always independent across goals
    cells = [(k, dataclasses.replace(c, common_random_numbers=False)) for k, c in cells]
    with timer("grid_wall"):
        results = run.grid(single_shot_cell, likelihood, cells, name="fig12")
    add_cell_times(timer, results, run.cache)
    curves, summary = {}, {}
    for cond in config.conditions:
        keys = [k for k, _ in cells if k.startswith(f"{cond}-")]
        ll = np.stack([results[k]["ll"] for k in keys])
        curves[cond] = ll
        summary[cond] = split_test(ll, goals, config.theta_min)
        lengths = np.concatenate([results[k]["swing_samples"] for k in keys])
        summary[cond]["mean_swing_samples"] = float(np.mean(lengths))
    labels = {k: f"{k}: (m, l) = ({CONDITIONS[k][0]:g}, {CONDITIONS[k][1]:g})" for k in curves}
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    plot_curves(ax, goals, {labels[k]: v for k, v in curves.items()}, config.theta_min)
    ax.set_title(
        f"Single swings: {config.num_demo_swings} demonstrated, "
        f"{config.num_actions} imitated per goal"
    )
    run.save_figure("fig12_single_shot.png", fig)
    run.write_npz("fig12_loglik.npz", goals=goals, **curves)
    return {
        "conditions": summary,
        "goals": goals.tolist(),
        "demo_swing_samples": fitted["demo_samples"],
        "timing_s": timer.rounded(),
        "mixture_dimensions": likelihood.mixture.dimensions_.tolist(),
        "figure": "fig12_single_shot.png",
    }


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """The single-shot t-test per imitator body."""
    return [
        (
            f"{cond}: single-shot t-test",
            "t > 0 (same tendency)",
            report.fmt_t(report.lookup(summary, "conditions", cond)),
        )
        for cond in ("same", "mass4", "length2")
    ]


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

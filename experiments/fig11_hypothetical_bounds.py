"""Paper Fig. 11: completion when the imitator's hypothetical bound differs from the truth.

The demonstrator (theta_min = pi/8) runs G = 0 or G = 0.2; the imitator simulates its
candidates with a hypothetical bound theta_min in {0.09, 0.19, 0.29, pi/8, 0.49} (its
"mental simulator"); a bound's candidates are the same for both demonstrations, so they
are simulated once and scored under each demonstration's likelihood. For every pair the
mimic-direction log-likelihood curve over G is summarised by a t-test split at the
imitator's own bound and at the true bound (:func:`bound_study`, also run over held-out
seeds by ``benchmarks/open_questions.py``; the sign flip at the narrowest bound is
explained in notes/open_questions_report.md).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from numbers import Real
from typing import Any

from goalbayes._validation import each, interval
from goalbayes.studies.completion import (
    CompletionConfig,
    add_cell_times,
    candidate_cells,
    candidate_seed,
    curves_from_counts,
    demo_likelihood,
    plot_curves,
    shared_counts_cell,
    split_test,
    stack_counts,
)
from goalbayes.workflow import RunDir, report, script_main
from goalbayes.workflow.cache import Cache
from goalbayes.workflow.timing import Timer

NAME = "fig11_hypothetical_bounds"
DESCRIPTION = "Fig. 11: log-likelihood over G under hypothetical bounds"
PAPER = "same tendency: goals below the (hypothetical) bound preferred"


@dataclasses.dataclass(frozen=True)
class Config(CompletionConfig):
    """Fig. 11 settings; ``demo_goals`` x ``hypothetical_bounds`` runs."""

    _parameter_constraints = {
        "demo_goals": each(Real),
        "hypothetical_bounds": each(interval(Real, 0, math.pi, closed="left")),
    }
    SMOKE = {"hypothetical_bounds": (0.19, math.pi / 8)}

    demo_goals: tuple[float, ...] = (0.0, 0.2)
    hypothetical_bounds: tuple[float, ...] = (0.09, 0.19, 0.29, math.pi / 8, 0.49)
    conditions: tuple[str, ...] = ("same",)


def bound_study(
    config: Config, cache: Cache | None = None, timer: Timer | None = None, grid: Any = None
) -> dict[str, Any]:
    """Fig. 11's computation: every demonstration scored under every hypothetical bound.

    Args:
        config: The settings (its ``seed`` fixes the demonstrations and the candidates).
        cache: The run's cache, or None.
        timer: Receives the stage times (a fresh one by default).
        grid: ``grid(fn, shared, cells, name=...)`` running the cells (a run's
            :meth:`~goalbayes.workflow.RunDir.grid`); by default one after another here.

    Returns:
        ``{"curves": {"G=<g>": {bound: (B, n) mimic log-likelihoods}}, "tests":
        {"G=<g>": {"<bound:.4f>": {"split_at_hypothetical_bound", "split_at_true_bound"}}},
        "n_components": {"G=<g>": M of the demonstration's mixture}, "timer": Timer}``.
    """
    timer = Timer() if timer is None else timer
    goals = config.goals
    likelihoods = {
        f"G={g:g}": demo_likelihood(config, timer, cache, goal=g)["likelihood"]
        for g in config.demo_goals
    }
    # The candidates of a bound do not depend on the demonstration: simulate them once and
    # count their transitions under every demonstration's likelihood.
    cells = []
    for bound in config.hypothetical_bounds:
        cells += candidate_cells(
            config,
            cache,
            "same",
            candidate_seed(config, "same", bound),
            theta_min=bound,
            prefix=f"tm{bound:.4f}-",
        )
    with timer("grid_wall"):
        if grid is None:
            results = {key: shared_counts_cell(likelihoods, cell) for key, cell in cells}
        else:
            results = grid(shared_counts_cell, likelihoods, cells, name="fig11")
    add_cell_times(timer, results, cache)
    curves: dict[str, dict[float, Any]] = {}
    tests: dict[str, dict[str, Any]] = {}
    for g in config.demo_goals:
        demo = f"G={g:g}"
        curves[demo], tests[demo] = {}, {}
        for bound in config.hypothetical_bounds:
            keys = [k for k, _ in cells if k.startswith(f"tm{bound:.4f}-")]
            counts = stack_counts(results, keys, field=f"counts_{demo}")
            ll = curves_from_counts(likelihoods[demo], counts)["mimic"]
            curves[demo][bound] = ll
            tests[demo][f"{bound:.4f}"] = {
                "split_at_hypothetical_bound": split_test(ll, goals, bound),
                "split_at_true_bound": split_test(ll, goals, config.theta_min),
            }
    return {
        "curves": curves,
        "tests": tests,
        "n_components": {k: int(v.n_symbols) for k, v in likelihoods.items()},
        "timer": timer,
    }


def main(config: Config, run: RunDir) -> dict:
    """Run Fig. 11; returns ``{"demonstrations": {...}}`` (see experiments/README.md)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    goals = config.goals
    fig, axes = plt.subplots(
        1,
        len(config.demo_goals),
        figsize=(6 * len(config.demo_goals), 4.2),
        constrained_layout=True,
        squeeze=False,
    )
    res = bound_study(config, run.cache, grid=run.grid)
    for ax, g in zip(axes[0], config.demo_goals, strict=True):
        curves = {f"theta_min = {bound:.2f}": ll for bound, ll in res["curves"][f"G={g:g}"].items()}
        plot_curves(ax, goals, curves, config.theta_min, bound_label="true bound pi/8")
        ax.set_title(f"Demonstration with goal G = {g:g}, imitated under other bounds")
        run.write_npz(
            f"fig11_loglik_G{g:g}.npz",
            goals=goals,
            **{k.replace(" ", ""): v for k, v in curves.items()},
        )
    run.save_figure("fig11_hypothetical_bounds.png", fig)
    return {
        "demonstrations": res["tests"],
        "goals": goals.tolist(),
        "timing_s": res["timer"].rounded(),
        "figure": "fig11_hypothetical_bounds.png",
    }


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """One row per demonstration and bound: the t-tests split at each bound."""
    rows = []
    for demo, per_bound in (report.lookup(summary, "demonstrations") or {}).items():
        for bound, rec in (per_bound or {}).items():
            hypothetical = report.fmt_t(report.lookup(rec, "split_at_hypothetical_bound"))
            true = report.fmt_t(report.lookup(rec, "split_at_true_bound"))
            rows.append(
                (
                    f"demo {demo}, bound {bound}: split at hypothetical / true bound",
                    "t > 0",
                    f"{hypothetical} / {true}",
                )
            )
    return rows or [("t-tests", "t > 0", report.NA)]


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

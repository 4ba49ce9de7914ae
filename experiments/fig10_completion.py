"""Paper Fig. 10: action completion from a goal-failed demonstration.

The demonstrator runs G = 0 on the pendulum with theta_min = pi/8 and keeps hitting the
barrier. The imitator fits the Weibull-gamma mixture once on the demonstration, simulates
``num_actions`` actions for every candidate goal G = 0, 0.05, ..., 0.9 with its own
pendulum ((m, l) = (1, 1), (4, 1) or (1, 2)), and scores each by the DoF-dynamics
likelihood (mimic direction, normalised per transition; paper eq. 4.4). Per condition, a
two-sample t-test compares G < theta_min with G >= theta_min. The model direction (the
demonstration scored under each goal's pooled Markov chain, docs/science.md §4.3) is reported beside
it.

Candidates are independent across goals by default (``common_random_numbers = false``),
so the t-test's independence assumption holds.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from goalbayes.experiments._completion import (
    CandidateCell,
    CompletionConfig,
    Timer,
    add_cell_times,
    candidate_cells,
    counts_cell,
    demo_likelihood,
    plot_curves,
    split_test,
    table_csv,
    table_markdown,
)
from goalbayes.symbols.likelihood import DoFLikelihood
from goalbayes.workflow.runs import RunDir, child_seed, script_main

NAME = "fig10_completion"
DESCRIPTION = "Fig. 10: DoF-dynamics log-likelihood over the goal G, three imitator bodies"


@dataclasses.dataclass(frozen=True)
class Config(CompletionConfig):
    """Fig. 10 settings; see :class:`CompletionConfig`."""

    def smoke(self) -> Config:
        return dataclasses.replace(
            self,
            duration=20.0,
            transient=5.0,
            goal_step=0.15,
            num_actions=2,
            max_components=3,
            embedding_lags=10,
        )


def completion_curves(
    config: CompletionConfig,
    likelihood: DoFLikelihood,
    timer: Timer,
    condition: str,
    theta_min: float | None = None,
) -> dict:
    """Simulate and score the candidates of one imitator body, in this process.

    Returns:
        ``{"mimic": (B, n) normalised log-likelihoods, "model": (B, n_obs) normalised
        model-direction log-likelihoods}``.
    """
    seed = candidate_seed(config, condition, theta_min)
    cells = candidate_cells(config, _NoRun(), condition, seed, theta_min=theta_min)
    results = {key: counts_cell(likelihood, cell) for key, cell in cells}
    add_cell_times(timer, results)
    return curves_from_counts(likelihood, stack_counts(results, [k for k, _ in cells]))


class _NoRun:
    cache = None


def candidate_seed(config: CompletionConfig, condition: str, theta_min: float | None) -> int:
    """Seed of one body's candidates (as before the grid split: one seed per body)."""
    return child_seed(config.seed, "candidates", condition, repr(theta_min))


def stack_counts(results: dict, keys: list[str]) -> np.ndarray:
    """``(B, n, M, M)`` counts of one body's cells, in goal order."""
    return np.stack([np.asarray(results[k]["counts"]) for k in keys])


def curves_from_counts(likelihood: DoFLikelihood, counts: np.ndarray) -> dict:
    """Both directions from ``(B, n, M, M)`` counts (see :func:`completion_curves`)."""
    return {
        "mimic": likelihood.mimic_from_counts(counts, normalized=True),
        "model": likelihood.model_from_counts(counts, normalized=True),
    }


def fit_demo(config: CompletionConfig, demo, timer: Timer) -> DoFLikelihood:
    """Fit the demonstration's likelihood (uncached; see ``demo_likelihood``)."""
    with timer("fit_demonstration"):
        return DoFLikelihood.fit(
            demo,
            embedding_lags=config.embedding_lags,
            n_neighbors=config.n_neighbors,
            max_components=config.max_components,
            pseudocount=config.pseudocount,
            random_state=child_seed(config.seed, "mixture") % (2**32),
        )


def grid_cells(config: CompletionConfig, run: RunDir) -> list[tuple[str, CandidateCell]]:
    """Every (condition, goal) cell of the Fig. 10 grid."""
    cells = []
    for cond in config.conditions:
        cells += candidate_cells(config, run, cond, candidate_seed(config, cond, None))
    return cells


def main(config: Config, run: RunDir) -> dict:
    """Run Fig. 10; returns ``{"conditions": {...}, ...}`` (see experiments/README.md)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    timer = Timer()
    likelihood = demo_likelihood(config, timer, run.cache)["likelihood"]
    goals = config.goals
    cells = grid_cells(config, run)
    with timer("grid_wall"):
        results = run.grid(counts_cell, likelihood, cells, name="fig10")
    add_cell_times(timer, results, run.cache)
    curves, summary_conditions, model_dir, rows = {}, {}, {}, []
    for cond in config.conditions:
        keys = [k for k, _ in cells if k.startswith(f"{cond}-")]
        res = curves_from_counts(likelihood, stack_counts(results, keys))
        curves[cond] = res["mimic"]
        test = split_test(res["mimic"], goals, config.theta_min)
        summary_conditions[cond] = test
        model_curve = res["model"][:, 0]
        model_dir[cond] = {
            "best_goal": float(goals[int(np.argmax(model_curve))]),
            "mean_below": float(model_curve[goals < config.theta_min].mean()),
            "mean_above": float(model_curve[goals >= config.theta_min].mean()),
        }
        for g, m, s, mm in zip(
            goals, res["mimic"].mean(1), res["mimic"].std(1), model_curve, strict=True
        ):
            rows.append([cond, float(g), float(m), float(s), float(mm)])
    header = ["condition", "G", "mimic_mean", "mimic_sd", "model_per_transition"]
    run.write_text("fig10_loglik.csv", table_csv(header, rows))
    run.write_text("fig10_loglik.md", table_markdown(header, rows))
    run.write_npz("fig10_loglik.npz", goals=goals, **curves)

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    labels = {"same": "same (1, 1)", "mass4": "(m, l) = (4, 1)", "length2": "(m, l) = (1, 2)"}
    plot_curves(axes[0], goals, {labels[k]: v for k, v in curves.items()}, config.theta_min)
    axes[0].set_title("mimic direction (paper eq. 4.4), mean ± sd over actions")
    for cond in config.conditions:
        rows_c = [r for r in rows if r[0] == cond]
        axes[1].plot(goals, [r[4] for r in rows_c], "o-", ms=3, label=labels[cond])
    axes[1].axvline(config.theta_min, ls="--", c="k", lw=0.8)
    axes[1].set(
        xlabel="goal angle G (rad)",
        ylabel="log-likelihood per transition",
        title="model direction: demonstration under each goal's chain",
    )
    axes[1].legend(fontsize=8)
    run.save_figure("fig10_completion.png", fig)
    mix = likelihood.mixture
    return {
        "conditions": summary_conditions,
        "model_direction": model_dir,
        "mixture": {
            "n_components": int(mix.n_components_),
            "dimensions": mix.dimensions_.tolist(),
            "weights": mix.weights_.tolist(),
        },
        "goals": goals.tolist(),
        "num_candidates": int(len(goals) * config.num_actions * len(config.conditions)),
        "timing_s": timer.rounded(),
        "figure": "fig10_completion.png",
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

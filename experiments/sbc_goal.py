"""Simulation-based calibration of the goal posterior as the product runs it.

Replicate ``s`` (its demonstration seed): draw ``G_s ~ Uniform(0, goal_max)`` (the default
prior of :func:`~goalbayes.models.goal.infer_goal`), simulate a demonstration of goal ``G_s``
on the pendulum (theta_min = pi/8, 60 s with the first 10 s dropped: a 50-s series) and run
``infer_goal(demo, seed=s + 500000)`` at its default configuration: the default grid
(0, 0.05, ..., 0.9 and the barrier), 20 candidates per goal as long as the demonstration,
the grid engine, no tempering (the stated model only). Both dispersion models are scored on
the *same* candidates (one simulation, two table assemblies): ``inflation``, the default
(:data:`~goalbayes.models.goal_table.DEFAULT_DISPERSION`), and ``estimated``, the
hierarchical Dirichlet-multinomial with the local-linear surrogate; ``compare_former=False``
scores the estimated one only.

Every replicate is a cell (``cells/sbc/<seed>.npz``) on the run's executor (serial,
processes or Dask): a stopped run resumes where it stopped, and a run with more replicates
reuses the cells of a smaller one (replicate ``s`` depends on its own seed only). The
summary (:func:`goalbayes.diagnostics.sbc_summary`): randomised PIT ranks of G and of
``G < theta_min`` (chi-square uniformity tests), 50 % / 90 % coverage of the central credible
intervals on each side of the barrier, and the fraction of replicates whose posterior
probability of the correct side is below 0.05 (issue 22's targets).

Seeds (docs/seeds.md): replicates ``seed, seed + 1, ...`` (the goal experiments' shared
default 10000); the reported run is ``--seed 12200``, issue 22's held-out block
(notes/sbc_goal_report.md).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from numbers import Integral
from typing import Any

import numpy as np

from goalbayes._validation import interval
from goalbayes.models.settings import GoalTableConfig
from goalbayes.workflow import RunDir, numpy_rng, script_main

NAME = "sbc_goal"
DESCRIPTION = "Simulation-based calibration of infer_goal at its default configuration"
CANDIDATE_OFFSET = 500000
MODELS = ("estimated", "inflation")


@dataclasses.dataclass(frozen=True)
class Config(GoalTableConfig):
    """SBC settings: the product's own configuration (``GoalTableConfig``'s defaults).

    Attributes:
        num_replicates: SBC replicates (seeds ``seed ... seed + num_replicates - 1``, >= 2).
        num_bins: Rank bins of the uniformity tests (>= 2).
        compare_former: Also score the former dispersion model (the default) on the same
            candidates.
    """

    # Smoke-only settings (a seconds-long CI run, no reported number): short movements, a
    # coarse grid, 2 candidates per goal and K 10; every reported run uses the defaults.
    SMOKE = {
        "n_neighbors": 10,
        "duration": 20.0,
        "transient": 5.0,
        "goal_step": 0.45,
        "num_trials": 2,
        "num_replicates": 2,
        "num_bins": 2,
    }

    _parameter_constraints = {
        "num_replicates": interval(Integral, 2, None, closed="left"),
        "num_bins": interval(Integral, 2, None, closed="left"),
    }

    num_replicates: int = 300
    num_bins: int = 10
    compare_former: bool = True


def truth_of(config: Config, seed: int) -> tuple[float, float]:
    """The replicate's true goal ``~ Uniform(0, goal_max)`` and its PIT randomisation."""
    rng = numpy_rng(seed, "sbc-truth")
    return float(rng.uniform(0.0, config.goal_max)), float(rng.uniform())


def sbc_cell(config: Config, seed: int) -> dict[str, Any]:
    """One replicate through ``infer_goal`` (module-level: runs on any executor).

    Returns:
        ``truth``, ``cpu_s`` and, per model, ``pit_<m>``, ``indicator_pit_<m>``,
        ``p_below_<m>``, ``mean_<m>``, ``sd_<m>``; ``skipped`` 1 when the demonstration
        could not be inferred (a ``ValueError``: fewer than two swings).
    """
    from goalbayes.diagnostics import sbc_replicate
    from goalbayes.models.goal import infer_goal

    truth, u = truth_of(config, seed)
    t0 = time.process_time()
    demo = config.demonstration(truth, seed)
    axes = None if config.goal_step == 0.05 and config.goal_max == 0.9 else {"G": config.goals}
    options = {"method": config.method(), "transient": config.transient, "progress": False}
    if axes is not None:
        options["grid"] = axes["G"]
    # the same candidate seed for both models: the same candidates (common random numbers),
    # simulated again rather than taken from inside the first call
    models = ("estimated", "inflation") if config.compare_former else ("estimated",)
    out: dict[str, Any] = {"truth": truth, "skipped": 0}
    try:
        posts = {
            m: infer_goal(demo, seed=seed + CANDIDATE_OFFSET, dispersion=m, **options)
            for m in models
        }
    except ValueError:
        return out | {"skipped": 1, "cpu_s": time.process_time() - t0}
    for name, post in posts.items():
        pit, ipit, pb = sbc_replicate(post, truth, u, bound=config.theta_min)
        out |= {
            f"pit_{name}": pit, f"indicator_pit_{name}": ipit, f"p_below_{name}": pb,
            f"mean_{name}": post.mean("G"), f"sd_{name}": post.sd("G"),
        }  # fmt: skip
    return out | {"cpu_s": time.process_time() - t0}


def summarise(config: Config, cells: list[dict[str, Any]], model: str) -> dict[str, Any]:
    """The SBC summary of one model over the finished replicates, with issue 22's targets."""
    from goalbayes.diagnostics import sbc_summary

    done = [c for c in cells if not int(c["skipped"]) and f"pit_{model}" in c]
    truths = [float(c["truth"]) for c in done]
    res = sbc_summary(
        truths, [float(c[f"pit_{model}"]) for c in done],
        [float(c[f"indicator_pit_{model}"]) for c in done],
        [float(c[f"p_below_{model}"]) for c in done],
        bound=config.theta_min, num_bins=config.num_bins,
        num_skipped=sum(int(c["skipped"]) for c in cells),
    )  # fmt: skip
    below = np.asarray(truths) < config.theta_min
    pb = np.asarray(res["p_below"], dtype=np.float64)
    correct = np.where(below, pb, 1.0 - pb)
    res["wrong_side_confident"] = {
        "k": int((correct < 0.05).sum()),
        "n": len(correct),
        "fraction": float((correct < 0.05).mean()) if len(correct) else None,
    }
    return res


def main(config: Config, run: RunDir) -> dict:
    """Run (or resume) the replicates as cells; summarise each model; draw the ranks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from goalbayes.models.goal_table import DEFAULT_DISPERSION

    seeds = [config.seed + r for r in range(config.num_replicates)]
    results = run.grid(sbc_cell, config, [(str(s), s) for s in seeds], name="sbc")
    cells = [{k: np.asarray(v).item() for k, v in results[str(s)].items()} for s in seeds]
    models = [m for m in MODELS if m == "estimated" or config.compare_former]
    out = {m: summarise(config, cells, m) for m in models}
    fig, axes = plt.subplots(2, len(models), figsize=(3.6 * len(models), 5.6),
                             constrained_layout=True, squeeze=False)  # fmt: skip
    for col, m in enumerate(models):
        res = out[m]
        for row, key, what in ((0, "uniformity", "goal G"),
                               (1, "indicator_uniformity", "G < theta_min")):  # fmt: skip
            test, ax = res[key], axes[row, col]
            if test is None:
                continue
            bins = np.arange(config.num_bins)
            ax.bar(bins, test["counts"], width=0.8, color="C0", label="replicates per rank")
            ax.axhline(res["num_replicates"] / config.num_bins, ls="--", c="k", lw=0.8,
                       label="uniform")  # fmt: skip
            ax.set_xticks(bins, [str(b) for b in bins])
            ax.set(title=f"{m}, {what}: p = {test['p_value']:.3g}",
                   xlabel="rank of the truth (bin)", ylabel="replicates")  # fmt: skip
            ax.legend(fontsize=7)
    run.save_figure("sbc_rank_histograms.png", fig)
    cpu = [float(c["cpu_s"]) for c in cells]
    keep = ("uniformity", "indicator_uniformity", "coverage_50", "coverage_90", "by_side",
            "num_replicates", "num_skipped", "wrong_side_confident")  # fmt: skip
    first = out["estimated"]
    return {
        "grid": config.goals.tolist(),
        "seeds": [seeds[0], seeds[-1]],
        "num_replicates": first["num_replicates"],
        "num_skipped": first["num_skipped"],
        "test": "chi-square on PIT rank bins (level 0.01: a calibrated posterior fails 1%)",
        "stated_model": "infer_goal's default configuration, no tempering",
        "product_default": DEFAULT_DISPERSION,
        "results": {m: {k: out[m][k] for k in keep} for m in models},
        "cpu_seconds_per_replicate": {"median": float(np.median(cpu)), "total": float(sum(cpu))},
        "figure": "sbc_rank_histograms.png",
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

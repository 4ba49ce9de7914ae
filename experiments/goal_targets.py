"""The target check: P(G < theta_min | demo) over many demonstration seeds, three engines.

Goal-failed demonstrations (G = 0, theta_min = pi/8) should get P(G < theta_min) >= 0.95,
goal-achieved ones (G = theta_min) <= 0.2. For each seed the demonstration, its
likelihood table and the grid, importance and SVI posteriors are computed; the summary
reports every value, the fraction of seeds meeting each target and the largest
disagreement of the sampling engines with the grid (the simulation grid, step 0.05, and
``grid_fine``: the same table refined tenfold by linear interpolation, i.e. a quadrature of
the continuous model the sampling engines target).
"""

from __future__ import annotations

import dataclasses
import sys
from numbers import Integral

import numpy as np

from goalbayes._validation import interval, subset_of
from goalbayes.models.settings import GoalEngineConfig
from goalbayes.names import ENGINES
from goalbayes.workflow import ConfigError, RunDir, child_seed, script_main

NAME = "goal_targets"
DESCRIPTION = "P(G < theta_min) for goal-failed vs goal-achieved demonstrations over seeds"


@dataclasses.dataclass(frozen=True)
class Config(GoalEngineConfig):
    """Target-check settings (defaults as in experiments/goal_posterior.py).

    Attributes:
        num_seeds: Demonstration seeds per demonstrator (``seed``, ``seed + 1``, ...).
        engines: Engines compared; grid and any of importance, svi.
    """

    # Smoke-only settings (seconds-long CI runs, no reported number): short movements,
    # 2-3 candidates per goal and K 10 (K 20 cost the goal smoke runs ~13 % more CPU); every
    # reported run uses the shared method of ``method()``.
    SMOKE = {
        "n_neighbors": 10,
        "duration": 25.0,
        "transient": 5.0,
        "goal_step": 0.3,
        "num_trials": 2,
        "candidate_duration": 20.0,
        "num_seeds": 1,
        "engines": ("grid", "importance"),
        "num_samples": 300,
    }

    _parameter_constraints = {
        "num_seeds": interval(Integral, 1, None, closed="left"),
        "engines": subset_of(*ENGINES),
    }

    num_seeds: int = 10
    engines: tuple[str, ...] = ("grid", "importance", "svi")

    def validate(self) -> None:
        super().validate()
        if "grid" not in self.engines:
            raise ConfigError(f"engines must include grid, got {self.engines}")


def main(config: Config, run: RunDir) -> dict:
    """Measure P(G < theta_min) per seed and engine; plot; return the summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from goalbayes.models.goal import infer_goal

    tm = config.theta_min
    rows = []
    for kind, goal in config.demonstrated_goals.items():
        for s in range(config.num_seeds):
            demo = config.demonstration(goal, child_seed(config.seed + s, "demo"))
            tab = config.likelihood_table(demo, child_seed(config.seed + s, "candidates"))
            row = {"kind": kind, "seed": s, "tempering": tab.tempering}
            fine = infer_goal(demo, table=tab.refine(10))
            row["p_below_grid_fine"] = fine.prob_below(tm - 1e-9)
            row["mean_grid_fine"] = fine.mean()
            for eng in config.engines:
                p = infer_goal(demo, table=tab, engine=eng, seed=s, num_samples=config.num_samples)
                row[f"p_below_{eng}"] = p.prob_below(tm - 1e-9)
                row[f"mean_{eng}"] = p.mean()
            rows.append(row)
    out: dict = {"rows": rows, "theta_min": tm}
    for kind, op, thr in (
        ("goal_failed", np.greater_equal, 0.95),
        ("goal_achieved", np.less_equal, 0.2),
    ):
        vals = np.array([r["p_below_grid"] for r in rows if r["kind"] == kind])
        fine = np.array([r["p_below_grid_fine"] for r in rows if r["kind"] == kind])
        out[kind] = {
            "p_below_grid": vals.tolist(),
            "p_below_grid_fine": fine.tolist(),
            "fraction_met_fine": float(np.mean(op(fine, thr))),
            "min": float(vals.min()),
            "max": float(vals.max()),
            "mean": float(vals.mean()),
            "target": f"{'>=' if thr > 0.5 else '<='} {thr}",
            "fraction_met": float(np.mean(op(vals, thr))),
        }
    for eng in config.engines:
        if eng == "grid":
            continue
        for ref in ("grid", "grid_fine"):
            dp = [abs(r[f"p_below_{eng}"] - r[f"p_below_{ref}"]) for r in rows]
            dm = [abs(r[f"mean_{eng}"] - r[f"mean_{ref}"]) for r in rows]
            out[f"agreement_{eng}_vs_{ref}"] = {
                "max_abs_dp": float(max(dp)),
                "max_abs_dmean": float(max(dm)),
            }
    fig, ax = plt.subplots(figsize=(5, 3.2), constrained_layout=True)
    for i, kind in enumerate(("goal_failed", "goal_achieved")):
        vals = out[kind]["p_below_grid"]
        ax.scatter(np.full(len(vals), i) + np.linspace(-0.15, 0.15, len(vals)), vals, s=14)
    ax.axhline(0.95, ls="--", c="C0", lw=0.8, label="goal-failed target (>= 0.95)")
    ax.axhline(0.2, ls="--", c="C1", lw=0.8, label="goal-achieved target (<= 0.2)")
    ax.legend(fontsize=7)
    ax.set(
        xticks=[0, 1],
        xticklabels=["goal-failed", "goal-achieved"],
        ylabel="P(G < theta_min | demo)",
    )
    run.save_figure("goal_targets.png", fig)
    out["figure"] = "goal_targets.png"
    return out


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

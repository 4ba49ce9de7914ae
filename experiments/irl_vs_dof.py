"""Bayesian IRL beside the DoF-dynamics goal model on the same demonstrations.

For goal-failed (G = 0) and goal-achieved (G = theta_min) demonstrations on the pendulum
with theta_min = pi/8, both models give a grid posterior over G (0, 0.05, ..., 0.9):

* the DoF model (:func:`goalbayes.models.goal.infer_goal`, grid engine, its default
  tempering), which scores the demonstration's swings under each goal's simulated
  symbol dynamics;
* Bayesian IRL (:func:`goalbayes.models.irl.irl_goal_posterior`): a goal-peaked reward
  and a Boltzmann-rational policy likelihood of the observed (tile, torque) pairs.

The table gives P(G < theta_min | demo) and the posterior mean of each; the figure shows
both posteriors per demonstration.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from goalbayes.models.goal import infer_goal
from goalbayes.models.irl import irl_goal_posterior
from goalbayes.workflow import (
    ConfigError,
    DemonstrationConfig,
    RunDir,
    child_seed,
    regular_grid,
    script_main,
)
from goalbayes.workflow.files import write_table

NAME = "irl_vs_dof"
DESCRIPTION = "Bayesian IRL vs the DoF goal model: P(G < theta_min) and posterior means"


@dataclasses.dataclass(frozen=True)
class Config(DemonstrationConfig):
    """Settings of the side-by-side comparison."""

    demo_seeds: tuple[int, ...] = (1, 2, 3)
    goal_step: float = 0.05
    goal_max: float = 0.9
    dof_num_trials: int = 8
    irl_tiles: int = 64
    seed: int = 10000  # held out (docs/seeds.md)

    def validate(self) -> None:
        super().validate()
        if self.theta_min <= 0:
            raise ConfigError(f"theta_min must be in (0, pi), got {self.theta_min}")
        if not self.demo_seeds:
            raise ConfigError("demo_seeds must not be empty")
        if self.goal_step <= 0 or self.goal_max <= 0:
            raise ConfigError("goal_step and goal_max must be > 0")
        if self.dof_num_trials < 1 or self.irl_tiles < 4:
            raise ConfigError("dof_num_trials must be >= 1 and irl_tiles >= 4")

    def smoke(self) -> Config:
        return dataclasses.replace(
            self,
            duration=30.0,
            transient=5.0,
            demo_seeds=(1,),
            goal_step=0.3,
            dof_num_trials=2,
            irl_tiles=16,
        )

    @property
    def grid(self) -> np.ndarray:
        return regular_grid(self.goal_step, self.goal_max)


def main(config: Config, run: RunDir) -> dict:
    """Run both models on every demonstration; returns ``{"rows": [...], ...}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = config.grid
    tm = config.theta_min
    demos = {"goal_failed": config.goal_failed, "goal_achieved": config.goal_achieved}
    rows, records = [], []
    fig, axes = plt.subplots(
        len(demos),
        len(config.demo_seeds),
        squeeze=False,
        figsize=(4 * len(config.demo_seeds), 3.2 * len(demos)),
        constrained_layout=True,
    )
    for r, (kind, goal) in enumerate(demos.items()):
        for c, s in enumerate(config.demo_seeds):
            demo = config.demonstration(goal, child_seed(config.seed, kind, s))
            dof = infer_goal(demo, grid=grid, seed=s, num_trials=config.dof_num_trials)
            irl = irl_goal_posterior(demo, grid, tiles=(config.irl_tiles, config.irl_tiles), seed=s)
            rec = {
                "demonstration": kind,
                "demo_seed": s,
                "dof_p_below": dof.prob_below(tm),
                "dof_mean": dof.mean(),
                "irl_p_below": irl.prob_below(tm),
                "irl_mean": irl.mean,
            }
            records.append(rec)
            rows.append(list(rec.values()))
            ax = axes[r, c]
            g_values, dof_probs = dof.marginal("G")
            ax.plot(g_values, dof_probs, "o-", ms=3, label="DoF model")
            ax.plot(grid, irl.probs, "s-", ms=3, label="Bayesian IRL")
            ax.axvline(tm, ls="--", c="k", lw=0.8, label="bound theta_min")
            ax.set(
                title=f"{kind.replace('_', '-')} demo, seed {s}",
                xlabel="goal G (rad)",
                ylabel="posterior",
            )
            ax.legend(fontsize=7)
    header = list(records[0])
    for suffix in (".csv", ".md"):
        write_table(run / f"irl_vs_dof{suffix}", header, rows)
    run.save_figure("irl_vs_dof.png", fig)

    def mean_of(kind: str, key: str) -> float:
        return float(np.mean([x[key] for x in records if x["demonstration"] == kind]))

    return {
        "rows": records,
        "mean": {k: {key: mean_of(k, key) for key in header[2:]} for k in demos},
        "theta_min": tm,
        "grid": grid.tolist(),
        "figure": "irl_vs_dof.png",
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

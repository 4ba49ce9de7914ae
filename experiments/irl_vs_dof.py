"""Bayesian IRL beside the DoF-dynamics goal model on the same demonstrations.

For goal-failed (G = 0) and goal-achieved (G = theta_min) demonstrations on the pendulum
with theta_min = pi/8, both models give a grid posterior over G (0, 0.05, ..., 0.9):

* the DoF model (:func:`goalbayes.models.goal.infer_goal`, grid engine, its default
  tempering), which scores the demonstration's swings under each goal's simulated
  symbol dynamics;
* Bayesian IRL (``infer_goal(demo, model="irl")``, :mod:`goalbayes.models.irl`): a
  goal-peaked reward and a Boltzmann-rational policy likelihood of the observed (tile,
  torque) pairs.

The table gives P(G < theta_min | demo) and the posterior mean of each; the figure shows
both posteriors per demonstration.
"""

from __future__ import annotations

import dataclasses
import sys
from numbers import Integral

import numpy as np

from goalbayes._validation import each, interval
from goalbayes.models.goal import infer_goal
from goalbayes.models.settings import GoalGridConfig
from goalbayes.symbols import DEFAULT, MethodConfig
from goalbayes.workflow import RunDir, child_seed, script_main
from goalbayes.workflow.files import write_table

NAME = "irl_vs_dof"
DESCRIPTION = "Bayesian IRL vs the DoF goal model: P(G < theta_min) and posterior means"


@dataclasses.dataclass(frozen=True)
class Config(GoalGridConfig):
    """Settings of the side-by-side comparison.

    Attributes:
        demo_seeds: Demonstration seeds, one column of the figure each.
        dof_num_trials: Candidate actions per goal of the DoF model (>= 1; the shared
            ``DEFAULT.num_actions``; the other settings of its likelihood table are those
            of the shared :data:`goalbayes.symbols.DEFAULT`, see :meth:`method`).
        irl_tiles: Tiles per axis of the IRL model's state space (>= 4).
    """

    # Smoke-only settings (seconds-long CI runs, no reported number): short movements and
    # 2-3 candidates per goal; every reported run uses the method of ``method()``.
    SMOKE = {
        "duration": 30.0,
        "transient": 5.0,
        "demo_seeds": (1,),
        "goal_step": 0.3,
        "dof_num_trials": 2,
        "irl_tiles": 16,
    }

    _parameter_constraints = {
        "demo_seeds": each(interval(Integral, 0, None, closed="left")),
        "dof_num_trials": interval(Integral, 1, None, closed="left"),
        "irl_tiles": interval(Integral, 4, None, closed="left"),
    }

    demo_seeds: tuple[int, ...] = (1, 2, 3)
    dof_num_trials: int = DEFAULT.num_actions
    irl_tiles: int = 64

    def method(self) -> MethodConfig:
        """The DoF model's method settings: :data:`DEFAULT` with ``dof_num_trials``."""
        return DEFAULT.replace(num_actions=self.dof_num_trials)


def main(config: Config, run: RunDir) -> dict:
    """Run both models on every demonstration; returns ``{"rows": [...], ...}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = config.goals
    tm = config.theta_min
    demos = config.demonstrated_goals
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
            dof = infer_goal(demo, grid=grid, seed=s, method=config.method())
            tiles = (config.irl_tiles, config.irl_tiles)
            irl = infer_goal(demo, model="irl", grid=grid, tiles=tiles, seed=s)
            rec = {
                "demonstration": kind,
                "demo_seed": s,
                "dof_p_below": dof.prob_below(tm),
                "dof_mean": dof.mean(),
                "irl_p_below": irl.prob_below(tm),
                "irl_mean": irl.mean(),
            }
            records.append(rec)
            rows.append(list(rec.values()))
            ax = axes[r, c]
            g_values, dof_probs = dof.marginal("G")
            ax.plot(g_values, dof_probs, "o-", ms=3, label="DoF model")
            ax.plot(*irl.marginal("G"), "s-", ms=3, label="Bayesian IRL")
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

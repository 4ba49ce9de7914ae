"""Four goal models on the same demonstrations: DoF, kinematic, composite and Bayesian IRL.

For a goal-failed (G = 0) and a goal-achieved (G = theta_min) demonstration at each barrier
of ``theta_mins`` (pi/8 and pi/6), :func:`goalbayes.models.goal.infer_goal` runs

* ``model="dof"``: the swings' transition counts under each goal's simulated symbol
  dynamics (docs/science.md §4.3);
* ``model="kinematic"``: the swings' turning points (apex and barrier hit);
* ``model="composite"``: both observations of the same swings in one program;
* ``model="irl"``: Bayesian IRL, a Boltzmann-rational policy of the observed (tile,
  torque) pairs (:mod:`goalbayes.models.irl`),

all on one goal grid (``0, goal_step, ..., goal_max`` plus the barrier; the first three on
one likelihood table). The table gives each model's P(infeasible) = P(G < theta_min),
posterior mean and 90 % HDI; the figure their posteriors over G. Models are ranked by exact
LOO (:func:`goalbayes.diagnostics.compare`) on the observations they share: the DoF and the
composite model on the swings' transition counts (site ``transitions``), the kinematic and
the composite model on the turning points (sites ``hit``, ``apex``); the IRL model observes
state-action pairs, which no other model predicts, so it has no elpd difference.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from goalbayes._validation import each, interval
from goalbayes.models.settings import GoalTableConfig
from goalbayes.workflow import RunDir, child_seed, report, script_main
from goalbayes.workflow.files import write_table

NAME = "model_comparison"
DESCRIPTION = "DoF, kinematic, composite and IRL goal models: P(infeasible), mean, elpd"
PAPER = (
    "not in the paper: section 4.3 notes that the DoF model only tells which side of the "
    "bound the goal lies on; the composite model adds the turning points"
)
MODELS = ("dof", "kinematic", "composite", "irl")
#: name -> (models, observed sites) of each exact-LOO comparison
COMPARISONS = {
    "transitions": (("dof", "composite"), ("transitions",)),
    "turning_points": (("kinematic", "composite"), ("hit", "apex")),
}


@dataclasses.dataclass(frozen=True)
class Config(GoalTableConfig):
    """Settings of the model comparison (docs/science.md §3, §4.3).

    Attributes:
        theta_mins: The barriers (rad, each in (0, pi); they replace ``theta_min``, which
            is not used); one goal-failed and one goal-achieved demonstration at each.
        irl_tiles: Tiles per axis of the IRL model's state space (>= 4).
    """

    # Smoke-only settings (seconds-long CI runs, no reported number): short movements,
    # 2-3 candidates per goal and K 10 (K 20 cost the goal smoke runs ~13 % more CPU); every
    # reported run uses the shared method of ``method()``.
    SMOKE = {
        "n_neighbors": 10,
        "theta_mins": (math.pi / 8,),
        "duration": 25.0,
        "transient": 5.0,
        "candidate_duration": 20.0,
        "goal_step": 0.3,
        "num_trials": 2,
        "irl_tiles": 8,
    }

    _parameter_constraints = {
        "theta_mins": each(interval(Real, 0, math.pi, closed="neither")),
        "irl_tiles": interval(Integral, 4, None, closed="left"),
    }

    theta_mins: tuple[float, ...] = (math.pi / 8, math.pi / 6)
    irl_tiles: int = 32


def _record(post) -> dict[str, Any]:
    lo, hi = post.hdi(0.9)
    return {
        "p_infeasible": post.prob_infeasible(),
        "mean": post.mean(),
        "sd": post.sd(),
        "hdi_90": [lo, hi],
    }


def main(config: Config, run: RunDir) -> dict:
    """Run the four models on every demonstration; table, figure, elpd differences."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from goalbayes.diagnostics import compare
    from goalbayes.models.goal import infer_goal, with_barrier

    kinds = ("goal_failed", "goal_achieved")
    fig, axes = plt.subplots(
        len(config.theta_mins),
        len(kinds),
        squeeze=False,
        figsize=(9, 3.2 * len(config.theta_mins)),
        constrained_layout=True,
    )
    cases, rows = [], []
    for r, tm in enumerate(config.theta_mins):
        cfg = dataclasses.replace(config, theta_min=tm)
        grid = with_barrier(cfg.goals, tm)
        for c, kind in enumerate(kinds):
            goal = cfg.goal_failed if kind == "goal_failed" else cfg.goal_achieved
            demo = cfg.demonstration(goal, child_seed(config.seed, "demo", kind, r))
            table = cfg.likelihood_table(
                demo, child_seed(config.seed, "candidates", kind, r), axes={"G": grid}
            )
            posts = {m: infer_goal(demo, table=table, model=m) for m in MODELS[:3]}
            posts["irl"] = infer_goal(
                demo,
                model="irl",
                grid=grid,
                seed=child_seed(config.seed, "irl", kind, r),
                tiles=(config.irl_tiles, config.irl_tiles),
            )
            elpd: dict[str, Any] = {}
            for name, (models, sites) in COMPARISONS.items():
                cmp = compare({m: posts[m] for m in models}, sites=sites)
                elpd[name] = {
                    m: {
                        "elpd_loo": float(cmp.loc[m, "elpd_loo"]),
                        "elpd_diff": float(cmp.loc[m, "elpd_diff"]),
                        "dse": float(cmp.loc[m, "dse"]),
                    }
                    for m in models
                }
            case = {
                "theta_min": tm,
                "demonstration": kind,
                "true_goal": goal,
                "n_swings": table.n_obs,
                "models": {m: _record(p) for m, p in posts.items()},
                "elpd": elpd,
            }
            cases.append(case)
            ax = axes[r, c]
            for i, (m, p) in enumerate(posts.items()):
                g, w = p.marginal("G")
                # a density, so that the 10x refined grids of the kinematic and composite
                # models compare with the 0.05-rad grid of the others
                ax.plot(g, w / np.gradient(g), "o-", ms=3, c=f"C{i}", label=m)
                rec = case["models"][m]
                diff = {
                    cmp_name: elpd[cmp_name][m]["elpd_diff"]
                    for cmp_name in elpd
                    if m in elpd[cmp_name]
                }
                rows.append(
                    [f"{tm:.4f}", kind, m, f"{rec['p_infeasible']:.3f}", f"{rec['mean']:.3f}",
                     f"[{rec['hdi_90'][0]:.3f}, {rec['hdi_90'][1]:.3f}]",
                     _fmt_diff(diff.get("transitions")), _fmt_diff(diff.get("turning_points"))]
                )  # fmt: skip
            ax.axvline(tm, ls="--", c="k", lw=0.8, label="barrier theta_min")
            ax.axvline(goal, ls=":", c="C7", lw=1.2, label="true goal")
            ax.set(
                title=f"{kind.replace('_', '-')}, theta_min = {tm:.3f}",
                xlabel="goal G (rad)",
                ylabel="posterior density (1/rad)",
            )
            ax.legend(fontsize=7)
    header = [
        "theta_min", "demonstration", "model", "P(infeasible)", "mean", "90% HDI",
        "elpd diff (transitions)", "elpd diff (turning points)",
    ]  # fmt: skip
    for suffix in (".csv", ".md"):
        write_table(run / f"model_comparison{suffix}", header, rows)
    run.save_figure("model_comparison.png", fig)
    return {
        "cases": cases,
        "models": list(MODELS),
        "comparisons": {
            k: {"models": list(v[0]), "sites": list(v[1])} for k, v in COMPARISONS.items()
        },
        "files": ["model_comparison.csv", "model_comparison.md", "model_comparison.png"],
    }


def _fmt_diff(v: float | None) -> str:
    return "" if v is None else f"{v:.2f}"


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """P(infeasible) and the posterior mean of each model, per demonstration."""
    rows: list[report.Row] = []
    for case in report.lookup(summary, "cases") or []:
        label = f"{case['demonstration']} (theta_min {case['theta_min']:.3f})"
        for m in MODELS:
            rec = report.lookup(case, "models", m) or {}
            ours = (
                f"P(infeasible) {report.fmt_num(rec.get('p_infeasible'))}, "
                f"mean {report.fmt_num(rec.get('mean'))}"
            )
            rows.append((f"{label}: {m}", "(not in the paper)", ours))
    return rows


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

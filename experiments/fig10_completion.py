"""Paper Fig. 10: action completion from a goal-failed demonstration.

The demonstrator runs G = 0 on the pendulum with theta_min = pi/8 and keeps hitting the
barrier. The imitator fits the Weibull-gamma mixture once on the demonstration, simulates
``num_actions`` actions for every candidate goal G = 0, 0.05, ..., 0.9 with its own
pendulum ((m, l) = (1, 1), (4, 1) or (1, 2)), and scores each by the DoF-dynamics
likelihood (mimic direction, normalised per transition; paper eq. 4.4). Per condition, a
two-sample t-test compares G < theta_min with G >= theta_min. The model direction (the
demonstration scored under each goal's pooled Markov chain, docs/science.md §4.3) is
reported beside it. The computation is
:func:`goalbayes.studies.completion.completion_study`.

Candidates are independent across goals by default (``common_random_numbers = false``),
so the t-test's independence assumption holds.

The mass-4 and length-2 imitators use the body-invariance measures by default
(``body_invariance = "different"``: torque noise matched to the demonstration's observed
angular noise, actions sampled in natural time, an alphabet pooled over demonstration and
candidates; :mod:`goalbayes.symbols.invariance`, notes/body_invariance_report.md);
``body_invariance = "none"`` is the paper's procedure for every body.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Mapping
from typing import Any

from goalbayes.studies.completion.config import CONDITIONS, CompletionStudyConfig
from goalbayes.workflow import RunDir, report, script_main
from goalbayes.workflow.files import write_table
from goalbayes.workflow.timing import Timer

NAME = "fig10_completion"
DESCRIPTION = "Fig. 10: DoF-dynamics log-likelihood over the goal G, three imitator bodies"
#: What the paper reports (docs/science.md §5), per condition.
PAPER_T = {"same": "t(376) = 39.76", "mass4": "t(375) = 40.93", "length2": "t(374) = 34.88"}
PAPER = ", ".join(PAPER_T.values())
#: Legend labels of the imitator bodies.
LABELS = {k: f"{k}: (m, l) = ({m:g}, {length:g})" for k, (m, length) in CONDITIONS.items()}


@dataclasses.dataclass(frozen=True)
class Config(CompletionStudyConfig):
    """Fig. 10 settings; see :class:`~goalbayes.studies.completion.CompletionStudyConfig`
    (``body_invariance`` switches the imitators to the body-invariance measures)."""


def main(config: Config, run: RunDir) -> dict:
    """Run Fig. 10; returns ``{"conditions": {...}, ...}`` (see experiments/README.md)."""
    # the numerical stack loads here, not when `goalbayes config` reads the Config
    import matplotlib

    from goalbayes.studies.completion.study import completion_study, mixture_summary, plot_curves

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    timer = Timer()
    goals = config.goals
    study = completion_study(config, run, timer)
    curves, model = study["mimic"], study["model"]
    rows = [
        [cond, float(g), float(m), float(s), float(mm)]
        for cond in config.conditions
        for g, m, s, mm in zip(
            goals, curves[cond].mean(1), curves[cond].std(1), model[cond], strict=True
        )
    ]
    header = ["condition", "G", "mimic_mean", "mimic_sd", "model_per_transition"]
    for suffix in (".csv", ".md"):
        write_table(run / f"fig10_loglik{suffix}", header, rows)
    run.write_npz("fig10_loglik.npz", goals=goals, **curves)

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    plot_curves(axes[0], goals, {LABELS[k]: v for k, v in curves.items()}, config.theta_min)
    axes[0].set_title("Imitator's actions scored against the demonstration (mean ± sd)")
    for cond in config.conditions:
        axes[1].plot(goals, model[cond], "o-", ms=3, label=LABELS[cond])
    axes[1].axvline(config.theta_min, ls="--", c="k", lw=0.8, label="bound theta_min")
    axes[1].set(
        xlabel="goal angle G (rad)",
        ylabel="log-likelihood per transition",
        title="Demonstration scored under each goal's simulated actions",
    )
    axes[1].legend(fontsize=8)
    run.save_figure("fig10_completion.png", fig)
    invariance = {
        cond: None if plan is None else {**plan, **mixture_summary(study["likelihoods"][cond])}
        for cond, plan in study["invariance"].items()
    }
    return {
        **({"invariance": invariance} if config.body_invariance != "none" else {}),
        "conditions": study["conditions"],
        "model_direction": study["model_direction"],
        "mixture": mixture_summary(study["likelihood"]),
        "method": config.method().to_dict(),
        "goals": goals.tolist(),
        "num_candidates": int(len(goals) * config.num_actions * len(config.conditions)),
        "timing_s": timer.rounded(),
        "figure": "fig10_completion.png",
    }


#: What the t-test rows of report.md mean (printed under them; their label says it short).
REPORT_NOTE = (
    "Mimic t-test: Student t of the mimic log-likelihoods of the candidates with G < "
    "theta_min vs those with G >= theta_min (df = number of candidate values - 2; t > 0: "
    "the goal is placed beyond the barrier); best G: the grid goal of largest mean "
    "log-likelihood (rad)."
)


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """The mimic t-test per condition (:data:`REPORT_NOTE`), and the model direction's best
    G."""
    rows = []
    for cond, paper in PAPER_T.items():
        rec = report.lookup(summary, "conditions", cond)
        best = report.fmt_num(report.lookup(rec, "best_goal"))
        rows.append(
            (
                f"{cond}: mimic t-test, log-lik of G < theta_min vs G >= theta_min",
                paper,
                f"{report.fmt_t(rec)}; best G = {best} rad",
            )
        )
    for cond in PAPER_T:
        best = report.lookup(summary, "model_direction", cond, "best_goal")
        rows.append((f"{cond}: model direction best G", "(not in the paper)", report.fmt_num(best)))
    return rows


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

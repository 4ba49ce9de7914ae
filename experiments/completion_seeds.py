"""Fig. 10 over many held-out demonstration seeds: how often, and how strongly, it works.

Fig. 10 reports one demonstration's t statistics. This experiment repeats Fig. 10's
computation (:func:`goalbayes.studies.completion.completion_study`) for the demonstration
seeds ``seed, seed + 1, ..., seed + num_seeds - 1`` (each its own demonstration, mixture
and candidates) and reports, per imitator body, the rate of the correct sign (t > 0: goals
beyond the bound preferred) with a 95% Wilson interval, and the distribution of t (median,
quartiles, a 95% bootstrap interval of the median). The default seeds are held out
(docs/seeds.md): no setting was chosen on them.

Targets (issue 14): the correct sign on at least 19 of 20 seeds in every condition; median
t at least 30 for the same pendulum and at least 20 for mass 4 and length 2. The different
bodies use the body-invariance measures by default (``body_invariance = "different"``,
:class:`~goalbayes.studies.completion.CompletionStudyConfig`); the held-out comparison with
``"none"`` is in notes/body_invariance_report.md.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Mapping, Sequence
from numbers import Integral
from typing import Any

import numpy as np

from goalbayes._validation import interval
from goalbayes.studies.completion import CONDITIONS, CompletionStudyConfig, completion_study
from goalbayes.workflow import RunDir, numpy_rng, script_main
from goalbayes.workflow.files import write_table
from goalbayes.workflow.report import pass_rate_interval
from goalbayes.workflow.timing import Timer

NAME = "completion_seeds"
DESCRIPTION = "Fig. 10 over held-out demonstration seeds: correct-sign rate and median t"
#: The paper's t per condition (docs/science.md §5) and the targets of issue 14.
PAPER_T = {"same": 39.76, "mass4": 40.93, "length2": 34.88}
TARGET_MEDIAN_T = {"same": 30.0, "mass4": 20.0, "length2": 20.0}
TARGET_CORRECT = 0.95


@dataclasses.dataclass(frozen=True)
class Config(CompletionStudyConfig):
    """Fig. 10's settings, repeated over demonstration seeds.

    ``body_invariance`` (:class:`~goalbayes.studies.completion.CompletionStudyConfig`)
    chooses the imitators' method; ``goalbayes run completion_seeds --config
    experiments/configs/completion_seeds_without_invariance.toml`` runs the one before
    issue 14 for every body.

    Attributes:
        seed: First demonstration seed (held-out range, docs/seeds.md).
        num_seeds: Number of demonstration seeds.
        bootstrap: Bootstrap resamples of the median t.
    """

    _parameter_constraints = {
        "num_seeds": interval(Integral, 1, None, closed="left"),
        "bootstrap": interval(Integral, 1, None, closed="left"),
    }
    SMOKE = {"num_seeds": 2, "bootstrap": 200, "conditions": ("same",)}

    seed: int = 10000
    num_seeds: int = 20
    bootstrap: int = 2000

    def seeds(self) -> list[int]:
        """The demonstration seeds."""
        return [self.seed + i for i in range(self.num_seeds)]


def distribution(values: Sequence[float], rng: np.random.Generator, resamples: int) -> dict:
    """Median, quartiles, range and a percentile-bootstrap 95% interval of the median."""
    v = np.asarray(values, dtype=float)
    boot = np.median(rng.choice(v, size=(resamples, v.size), replace=True), axis=1)
    return {
        "median": float(np.median(v)),
        "q25": float(np.quantile(v, 0.25)),
        "q75": float(np.quantile(v, 0.75)),
        "min": float(v.min()),
        "max": float(v.max()),
        "median_ci95": [float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))],
    }


def summarize_conditions(
    config: Config, per_seed: Sequence[Mapping[str, Any]]
) -> dict[str, dict[str, Any]]:
    """Per condition: correct-sign rate (Wilson 95%), the t distribution, the targets."""
    rng = numpy_rng(config.seed, "bootstrap")
    out = {}
    for cond in config.conditions:
        t = [row[f"t_{cond}"] for row in per_seed]
        correct = int(sum(x > 0 for x in t))
        dist = distribution(t, rng, config.bootstrap)
        out[cond] = {
            "correct_sign": correct,
            "num_seeds": len(t),
            "correct_sign_rate": correct / len(t),
            "correct_sign_ci95": list(pass_rate_interval(correct, len(t))),
            "t": dist,
            "t_values": t,
            "paper_t": PAPER_T[cond],
            "target_met": correct / len(t) >= TARGET_CORRECT
            and dist["median"] >= TARGET_MEDIAN_T[cond],
        }
    return out


def _plot(config: Config, conditions: Mapping[str, Any], run: RunDir) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.2), constrained_layout=True)
    names = list(conditions)
    rng = numpy_rng(config.seed, "jitter")
    for i, cond in enumerate(names):
        t = np.asarray(conditions[cond]["t_values"])
        ax.scatter(i + rng.uniform(-0.12, 0.12, t.size), t, s=14, c=f"C{i}", zorder=3)
        ax.plot([i - 0.3, i + 0.3], [np.median(t)] * 2, c=f"C{i}", lw=2)
        ax.plot([i - 0.3, i + 0.3], [PAPER_T[cond]] * 2, "k--", lw=1)
        ax.plot([i - 0.3, i + 0.3], [TARGET_MEDIAN_T[cond]] * 2, "k:", lw=1)
    ax.plot([], [], "k-", lw=2, label="median over seeds")
    ax.plot([], [], "k--", lw=1, label="the paper's t (one demonstration)")
    ax.plot([], [], "k:", lw=1, label="target for the median")
    ax.axhline(0, c="0.5", lw=0.8, label="t = 0 (no preference)")
    labels = [f"{c}: (m, l) = ({CONDITIONS[c][0]:g}, {CONDITIONS[c][1]:g})" for c in names]
    ax.set_xticks(range(len(names)), labels)
    ax.set(
        ylabel="t statistic, goals beyond vs within the bound",
        title=f"Completion over {config.num_seeds} held-out demonstrations",
    )
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    run.save_figure("completion_seeds.png", fig)


def main(config: Config, run: RunDir) -> dict:
    """Run Fig. 10's computation once per demonstration seed; summarise over seeds."""
    import matplotlib

    matplotlib.use("Agg")
    names = {f.name for f in dataclasses.fields(CompletionStudyConfig)}
    timer = Timer()
    per_seed = []
    for seed in config.seeds():
        fields = {n: getattr(config, n) for n in names if n != "seed"}
        cfg = CompletionStudyConfig(**fields, seed=seed)
        study = completion_study(cfg, run.subdir(f"seeds/{seed}"), timer)
        row: dict[str, Any] = {"seed": seed}
        for cond in config.conditions:
            row[f"t_{cond}"] = study["conditions"][cond]["t"]
            row[f"best_goal_{cond}"] = study["conditions"][cond]["best_goal"]
        row["n_components"] = int(study["likelihood"].mixture.n_components_)
        for cond in config.conditions:
            plan = study["invariance"][cond]
            if plan is not None:
                row[f"noise_factor_{cond}"] = plan["noise_factor"]
                row[f"n_components_{cond}"] = int(study["likelihoods"][cond].n_symbols)
        per_seed.append(row)
    for suffix in (".csv", ".md"):
        write_table(run / f"completion_seeds{suffix}", None, per_seed)
    conditions = summarize_conditions(config, per_seed)
    _plot(config, conditions, run)
    m = np.array([r["n_components"] for r in per_seed])
    invariance = (
        {}
        if config.body_invariance == "none"
        else {
            "body_invariance": config.body_invariance,
            "invariance_measures": list(config.invariance_measures),
        }
    )
    return {
        **invariance,
        "conditions": conditions,
        "seeds": config.seeds(),
        "per_seed": per_seed,
        "n_components": {
            "median": float(np.median(m)),
            "iqr": float(np.quantile(m, 0.75) - np.quantile(m, 0.25)),
            "values": m.tolist(),
        },
        "num_actions": config.num_actions,
        "all_targets_met": all(c["target_met"] for c in conditions.values()),
        "timing_s": timer.rounded(),
        "figure": "completion_seeds.png",
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

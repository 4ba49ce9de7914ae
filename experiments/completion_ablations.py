"""Ablations of the completion experiment (Fig. 10): one setting changed at a time.

Rows vary K (``n_neighbors``), the noise sigma, the embedding lags and the pseudocount
around the base config; each row reruns Fig. 10's computation
(:func:`goalbayes.studies.completion.completion_study`) in every condition with
``num_actions`` actions per goal and reports the t statistic of the mimic direction
(G < theta_min vs G >= theta_min) and the model direction's per-transition gap
``mean_below - mean_above`` (positive = correct sign).
"""

from __future__ import annotations

import dataclasses
import sys
from numbers import Integral, Real

from goalbayes._validation import each, interval
from goalbayes.studies.completion import CompletionConfig, completion_study
from goalbayes.workflow import RunDir, script_main
from goalbayes.workflow.files import write_table
from goalbayes.workflow.timing import Timer

NAME = "completion_ablations"
DESCRIPTION = "Ablation table of Fig. 10: K, noise, lags, pseudocount, direction"


@dataclasses.dataclass(frozen=True)
class Config(CompletionConfig):
    """Base settings plus the values tried for each ablated setting."""

    _parameter_constraints = {
        "n_neighbors_values": each(interval(Integral, 1, None, closed="left"), allow_empty=True),
        "noise_std_values": each(interval(Real, 0, None, closed="neither"), allow_empty=True),
        "embedding_lags_values": each(interval(Integral, 1, None, closed="left"), allow_empty=True),
        "pseudocount_values": each(interval(Real, 0, None, closed="neither"), allow_empty=True),
    }
    SMOKE = {
        "n_neighbors_values": (5,),
        "noise_std_values": (),
        "embedding_lags_values": (5,),
        "pseudocount_values": (2.0,),
        "conditions": ("same",),
    }

    num_actions: int = 6
    n_neighbors_values: tuple[int, ...] = (5, 10, 20)
    noise_std_values: tuple[float, ...] = (0.3, 1.0, 3.0)
    embedding_lags_values: tuple[int, ...] = (5, 10, 20)
    pseudocount_values: tuple[float, ...] = (0.01, 0.5, 2.0)
    seed: int = 1000  # a tuning study (docs/seeds.md)


def _base(config: Config) -> CompletionConfig:
    names = {f.name for f in dataclasses.fields(CompletionConfig)}
    return CompletionConfig(**{n: getattr(config, n) for n in names})


def main(config: Config, run: RunDir) -> dict:
    """Run every ablation row; returns ``{"rows": [...]}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = _base(config)
    settings = [("base", None, None)]
    for field, values in (
        ("n_neighbors", config.n_neighbors_values),
        ("noise_std", config.noise_std_values),
        ("embedding_lags", config.embedding_lags_values),
        ("pseudocount", config.pseudocount_values),
    ):
        settings += [(field, field, v) for v in values if v != getattr(base, field)]
    rows, summary_rows = [], []
    for label, field, value in settings:
        cfg = base if field is None else dataclasses.replace(base, **{field: value})
        sub = run.subdir("rows/" + (label if field is None else f"{field}={value}"))
        res = completion_study(cfg, sub, Timer())
        entry = {"setting": label, "value": value}
        for cond in config.conditions:
            entry[f"t_{cond}"] = res["conditions"][cond]["t"]
            md = res["model_direction"][cond]
            entry[f"model_gap_{cond}"] = md["mean_below"] - md["mean_above"]
        entry["n_components"] = int(res["likelihood"].mixture.n_components_)
        summary_rows.append(entry)
        rows.append([entry[k] for k in entry])
    header = list(summary_rows[0])
    for suffix in (".csv", ".md"):
        write_table(run / f"ablations{suffix}", header, rows)
    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    labels = [
        f"{r['setting']}={r['value']}" if r["value"] is not None else "base" for r in summary_rows
    ]
    width = 0.8 / len(config.conditions)
    for i, cond in enumerate(config.conditions):
        ax.bar(
            [j + i * width for j in range(len(rows))],
            [r[f"t_{cond}"] or 0.0 for r in summary_rows],
            width,
            label=cond,
        )
    ax.axhline(10, ls="--", c="k", lw=0.8, label="t = 10")
    ax.set_xticks([j + width for j in range(len(rows))], labels, rotation=45, ha="right")
    ax.set(
        ylabel="t statistic, goals below vs above the bound",
        title="Completion with one setting changed at a time",
    )
    ax.legend(fontsize=8)
    run.save_figure("ablations.png", fig)
    return {"rows": summary_rows, "num_actions": config.num_actions}


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

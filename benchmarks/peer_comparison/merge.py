"""Merge the per-barrier runs of peer_comparison (rows.json of each) into one table.

    .venv/bin/python benchmarks/peer_comparison/merge.py benchmarks/peer_comparison/pi8 \
        benchmarks/peer_comparison/pi6 > benchmarks/peer_comparison/merged.md
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from goalbayes.experiments.peer_comparison import Config, summary_table
from goalbayes.workflow.config import load_config


def main(dirs: list[str]) -> None:
    rows, config, seen = [], None, set()
    for d in dirs:
        path = Path(d) / "rows.json"
        if not path.exists():
            continue
        for r in json.loads(path.read_text()):  # a demonstration run twice counts once
            key = (r["theta_min"], r["condition"], r["kind"], r["demo"], r["method"], r["budget"])
            if key not in seen:
                seen.add(key)
                rows.append(r)
        if config is None:
            config = load_config(Config, Path(d).with_suffix(".toml"))
    table = summary_table(rows, config)
    keys = [
        "method",
        "budget",
        "n",
        "pass_rate",
        "pass_ci",
        "brier",
        "log_score",
        "cov50_below",
        "cov90_below",
        "cov50_above",
        "cov90_above",
        "rank_p",
        "w1_seeds",
        "cpu_posterior",
        "cpu_train",
        "cpu_per_demo",
    ]

    def fmt(v):
        if isinstance(v, float):
            return f"{v:.3g}"
        if isinstance(v, list):
            return "[" + ", ".join(f"{x:.2f}" for x in v) + "]"
        return str(v)

    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for r in table:
        print("| " + " | ".join(fmt(r[k]) for k in keys) + " |")
    print()
    print("Per condition (pass rate k/n; P(G < theta_min) per demonstration):")
    for method in dict.fromkeys(r["method"] for r in rows):
        for cond in dict.fromkeys(r["condition"] for r in rows):
            rs = [
                r
                for r in rows
                if r["method"] == method
                and r["condition"] == cond
                and r["budget_label"] == config.budgets[0]
            ]
            if rs:
                ps = ", ".join(
                    f"{r['kind'][5:]}@{r['theta_min']:.3f}:{r['p_infeasible']:.3f}" for r in rs
                )
                print(f"- {method} {cond}: {sum(r['passed'] for r in rs)}/{len(rs)} ({ps})")
    json.dump(
        {"rows": rows, "table": table}, open(Path(dirs[0]).parent / "merged.json", "w"), indent=1
    )


if __name__ == "__main__":
    main(sys.argv[1:])


def figure(merged: Path, out: Path) -> None:
    """The merged table's figure (pass rate with Wilson intervals, Brier, CPU per demo)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    table = json.loads(merged.read_text())["table"]
    labels = [f"{r['method']}@{r['budget']} (n={r['n']})" for r in table]
    x = np.arange(len(table))
    rate = np.array([r["pass_rate"] for r in table])
    ci = np.array([r["pass_ci"] for r in table])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
    axes[0].bar(x, rate, color="C0")
    axes[0].errorbar(x, rate, yerr=np.stack([rate - ci[:, 0], ci[:, 1] - rate]), fmt="none", c="k")
    axes[0].set(ylabel="side answer pass rate (Wilson 95 %)", ylim=(0, 1.05))
    axes[1].bar(x, [r["brier"] for r in table], color="C1")
    axes[1].set(ylabel="Brier score of P(G < theta_min)")
    axes[2].bar(x, [r["cpu_per_demo"] for r in table], color="C2")
    axes[2].set(ylabel="CPU s per demonstration (training amortised)", yscale="log")
    for ax in axes:
        ax.set_xticks(x, labels, rotation=60, ha="right", fontsize=8)
    fig.suptitle("goalbayes (dof) vs sbi peers, held-out seeds 14000-14999")
    fig.savefig(out, dpi=110)

"""Merge the per-barrier runs of peer_comparison (rows.json of each) into one table.

    .venv/bin/python benchmarks/peer_comparison/merge.py benchmarks/peer_comparison/pi8 \
        benchmarks/peer_comparison/pi6 > benchmarks/peer_comparison/merged.md
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from goalbayes.experiments.peer_comparison import Config, summary_table, table_figure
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
    table = json.loads(merged.read_text())["table"]
    fig = table_figure(table, "goalbayes (dof) vs sbi peers, held-out seeds 14000-14999")
    fig.savefig(out, dpi=110)

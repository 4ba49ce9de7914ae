"""Compare two ``completion_seeds`` runs (today's method vs the body-invariance option).

Manual measurement script (not a ``bench_*`` benchmark): it reads the ``summary.json`` of
two runs over the same demonstration seeds (same candidate random numbers) and prints,
per condition and method, the correct-sign count with a 95% Wilson interval, the median t
with its 95% bootstrap interval, the quartiles and the minimum, and the paired comparison
(seeds where the option's t is higher, the median paired difference, the Wilcoxon
signed-rank p). A condition missing from the option's run (e.g. ``same`` with
``body_invariance = "different"``, which runs today's method there) is taken from the
baseline. Tables: notes/body_invariance_report.md.

Usage::

    python -m benchmarks.body_invariance_heldout BASELINE_RUN OPTION_RUN
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from goalbayes.experiments.completion_seeds import TARGET_MEDIAN_T, distribution
from goalbayes.workflow import numpy_rng
from goalbayes.workflow.report import pass_rate_interval

CONDITIONS = ("same", "mass4", "length2")


def _t_values(summary: dict, cond: str) -> dict[int, float]:
    return {row["seed"]: row[f"t_{cond}"] for row in summary["per_seed"] if f"t_{cond}" in row}


def compare(baseline: dict, option: dict, resamples: int = 2000) -> list[dict]:
    """One record per (condition, method): rates, t distribution, paired comparison."""
    out = []
    for cond in CONDITIONS:
        base = _t_values(baseline, cond)
        opt = _t_values(option, cond) or base
        seeds = sorted(set(base) & set(opt))
        for method, values in (("today", base), ("option", opt)):
            t = np.array([values[s] for s in seeds])
            correct = int((t > 0).sum())
            rng = numpy_rng(seeds[0], "bootstrap", cond, method)
            rec = {
                "condition": cond,
                "method": method,
                "n": len(t),
                "correct": correct,
                "wilson95": pass_rate_interval(correct, len(t)),
                **distribution(t, rng, resamples),
            }
            rec["target_met"] = (
                correct >= 19 * len(t) / 20 and rec["median"] >= TARGET_MEDIAN_T[cond]
            )
            if method == "option":
                diff = t - np.array([base[s] for s in seeds])
                rec["wins"] = int((diff > 0).sum())
                rec["median_diff"] = float(np.median(diff))
                nonzero = diff[diff != 0]
                rec["wilcoxon_p"] = float(stats.wilcoxon(nonzero).pvalue) if nonzero.size else None
            out.append(rec)
    return out


def markdown(records: list[dict]) -> str:
    """The records as a markdown table."""
    head = (
        "| condition | method | correct sign | 95% Wilson | median t | 95% bootstrap CI "
        "| quartiles | min | target met | paired: option higher, median diff, Wilcoxon p |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = []
    for r in records:
        paired = (
            f"{r['wins']}/{r['n']}, {r['median_diff']:+.1f}, "
            + ("n/a" if r["wilcoxon_p"] is None else f"{r['wilcoxon_p']:.2g}")
            if "wins" in r
            else ""
        )
        rows.append(
            f"| {r['condition']} | {r['method']} | {r['correct']}/{r['n']} | "
            f"{r['wilson95'][0]:.2f}-{r['wilson95'][1]:.2f} | {r['median']:.1f} | "
            f"{r['median_ci95'][0]:.1f}-{r['median_ci95'][1]:.1f} | "
            f"{r['q25']:.1f}-{r['q75']:.1f} | {r['min']:.1f} | "
            f"{'yes' if r['target_met'] else 'no'} | {paired} |"
        )
    return head + "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("baseline", type=Path)
    parser.add_argument("option", type=Path)
    args = parser.parse_args(argv)
    base = json.loads((args.baseline / "summary.json").read_text())
    opt = json.loads((args.option / "summary.json").read_text())
    print(markdown(compare(base, opt)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

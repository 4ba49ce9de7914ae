"""``goalbayes reproduce``'s report: each of our numbers beside the paper's, with figures.

:func:`write_report` reads ``OUT/<experiment>/summary.json`` of every paper-figure run and
writes ``OUT/report.md`` (figures embedded by relative path). Experiments that have not
run, or whose summaries lack a key, show ``n/a``: the report never fails on a missing
number.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from goalbayes.workflow.runs import atomic_write_text

__all__ = ["PAPER", "build_report", "paper_experiments", "write_report"]

#: What the paper reports (docs/science.md §5), per experiment.
PAPER: dict[str, str] = {
    "fig04_demonstrations": "goal-failed demonstrator keeps hitting the bound; goal-achieved "
    "swings up to theta_min",
    "fig06_recognition": "balanced accuracy: angle/velocity/acceleration/jerk/spectrum near "
    "chance (50%), energy ~95%, pointwise dimension ~92%",
    "fig10_completion": "t(376) = 39.76, t(375) = 40.93, t(374) = 34.88",
    "fig11_hypothetical_bounds": "same tendency: goals below the (hypothetical) bound preferred",
    "fig12_single_shot": "same tendency as Fig. 10 from single swings",
    "fig13_irl": "MaxEnt IRL: highest reward at the bounds (±pi/8, 0), low reward at G = 0",
}

_FIG10_PAPER = {"same": "t(376) = 39.76", "mass4": "t(375) = 40.93", "length2": "t(374) = 34.88"}
_FIG06_PAPER = {
    "angle": "~50% (chance)",
    "velocity": "~50% (chance)",
    "acceleration": "~50% (chance)",
    "jerk": "~50% (chance)",
    "power_spectrum": "~50% (chance)",
    "energy": "~95%",
    "pointwise_dimension": "~92%",
}
NA = "n/a"


def paper_experiments(registry: Iterable[str]) -> list[str]:
    """The registered paper-figure experiments (names starting with ``fig``), sorted."""
    return sorted(n for n in registry if n.startswith("fig"))


# --------------------------------------------------------------------------- lookups
def _get(d: Any, *path: str) -> Any:
    for p in path:
        if not isinstance(d, Mapping) or p not in d:
            return None
        d = d[p]
    return d


def _num(v: Any, fmt: str = ".3g") -> str:
    if isinstance(v, bool) or v is None:
        return NA if v is None else str(v)
    if isinstance(v, (int, float)):
        return format(v, fmt) if math.isfinite(v) else str(v)
    return str(v)


def _t(rec: Any) -> str:
    t, df = _get(rec, "t"), _get(rec, "df")
    if t is None:
        return NA
    return f"t({df}) = {_num(t, '.2f')}" if df is not None else f"t = {_num(t, '.2f')}"


def _walk(d: Any, prefix: str = "") -> Iterable[tuple[str, Any]]:
    if isinstance(d, Mapping):
        for k, v in d.items():
            yield from _walk(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        yield prefix, d


def _pct(v: Any) -> str:
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return NA
    return f"{100 * v:.1f}%" if v <= 1.0 else f"{v:.1f}%"


# --------------------------------------------------------------------------- sections
Rows = list[tuple[str, str, str]]


def _fig04(s: Mapping[str, Any]) -> Rows:
    rows = []
    paper = {"goal_failed": "keeps hitting the bound", "goal_achieved": "stops at theta_min"}
    for who in ("goal_failed", "goal_achieved"):
        d = _get(s, "demonstrators", who) or {}
        rows.append(
            (
                f"{who}: hits per minute / min abs angle",
                paper[who],
                f"{_num(d.get('hits_per_minute'))} / {_num(d.get('min_abs_wrapped_angle'))}",
            )
        )
    return rows


def _fig06(s: Mapping[str, Any]) -> Rows:
    return [
        (f"{feature} accuracy", paper, _pct(_get(s, "accuracy", feature, "mean")))
        for feature, paper in _FIG06_PAPER.items()
    ]


def _fig10(s: Mapping[str, Any]) -> Rows:
    rows = []
    for cond, paper in _FIG10_PAPER.items():
        rec = _get(s, "conditions", cond)
        best = _get(rec, "best_goal")
        rows.append((f"{cond}: mimic t-test (best G)", paper, f"{_t(rec)} ({_num(best)})"))
    for cond in _FIG10_PAPER:
        md = _get(s, "model_direction", cond)
        rows.append(
            (f"{cond}: model direction best G", "(not in the paper)", _num(_get(md, "best_goal")))
        )
    return rows


def _fig11(s: Mapping[str, Any]) -> Rows:
    rows = []
    for demo, per_bound in (_get(s, "demonstrations") or {}).items():
        for bound, rec in (per_bound or {}).items():
            rows.append(
                (
                    f"demo {demo}, bound {bound}: split at hypothetical / true bound",
                    "t > 0",
                    f"{_t(_get(rec, 'split_at_hypothetical_bound'))} / "
                    f"{_t(_get(rec, 'split_at_true_bound'))}",
                )
            )
    return rows or [("t-tests", "t > 0", NA)]


def _fig12(s: Mapping[str, Any]) -> Rows:
    return [
        (f"{cond}: single-shot t-test", "t > 0 (same tendency)", _t(_get(s, "conditions", cond)))
        for cond in _FIG10_PAPER
    ]


def _fig13(s: Mapping[str, Any]) -> Rows:
    top = _get(s, "argmax") or {}
    goal = _get(s, "true_goal_tile") or {}
    state = f"({_num(top.get('angle'))}, {_num(top.get('velocity'))})" if top else NA
    rank = f"{goal.get('rank')} of {goal.get('num_tiles')}" if goal else NA
    return [
        ("state (angle, velocity) of maximum reward", "(±pi/8, 0)", state),
        ("reward at (0, 0)", "low", _num(_get(s, "reward_at_origin"))),
        ("rank of the true goal's tile (1 = highest reward)", "far from the top", rank),
    ]


_SECTIONS: dict[str, Callable[[Mapping[str, Any]], Rows]] = {
    "fig04_demonstrations": _fig04,
    "fig06_recognition": _fig06,
    "fig10_completion": _fig10,
    "fig11_hypothetical_bounds": _fig11,
    "fig12_single_shot": _fig12,
    "fig13_irl": _fig13,
}


def _scalars(s: Mapping[str, Any], limit: int = 12) -> Rows:
    rows = []
    for path, v in _walk(s):
        if isinstance(v, (int, float)) and not isinstance(v, bool) and "timing" not in path:
            rows.append((path, "", _num(v)))
        if len(rows) >= limit:
            break
    return rows


def build_report(
    out: str | os.PathLike,
    names: Iterable[str],
    *,
    smoke: bool = False,
    status: Mapping[str, str] | None = None,
) -> str:
    """The markdown text of the report for the runs in ``out/<name>/``."""
    out = Path(out)
    lines = [
        "# goalbayes: reproduction of Torii & Hidaka (2021)",
        "",
        "Each of our numbers beside the paper's. Generated by `goalbayes reproduce"
        + (" --smoke`." if smoke else "`."),
    ]
    if smoke:
        lines += [
            "",
            "**Smoke run**: tiny grids and short simulations; the numbers check the "
            "pipeline, not the science. Run `goalbayes reproduce` for the paper's settings.",
        ]
    lines.append("")
    for name in names:
        run = out / name
        try:
            summary = json.loads((run / "summary.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            summary = None
        state = (status or {}).get(name, "done" if summary is not None else "missing")
        lines += [f"## {name}", "", f"Paper: {PAPER.get(name, NA)}", ""]
        if summary is None:
            lines += [f"No results ({state}): {run / 'summary.json'} is missing.", ""]
            continue
        section = _SECTIONS.get(name, _scalars)
        rows = section(summary)
        lines += ["| quantity | paper | ours |", "|---|---|---|"]
        lines += [f"| {q} | {p} | {o} |" for q, p, o in rows]
        lines.append("")
        try:
            config = json.loads((run / "config.json").read_text(encoding="utf-8"))
            seed = config.get("seed", NA)
        except (OSError, ValueError):
            seed = NA
        lines.append(f"Run directory: `{name}/` (seed {seed}).")
        lines.append("")
        figures = []
        fig = summary.get("figure") if isinstance(summary, Mapping) else None
        if isinstance(fig, str) and (run / fig).exists():
            figures.append(fig)
        figures += sorted(p.name for p in run.glob("*.png") if p.name not in figures)
        for f in figures:
            lines += [f"![{name}: {f}]({name}/{f})", ""]
    return "\n".join(lines).rstrip() + "\n"


def write_report(
    out: str | os.PathLike,
    names: Iterable[str],
    *,
    smoke: bool = False,
    status: Mapping[str, str] | None = None,
) -> Path:
    """Write ``out/report.md`` (atomically) and return its path."""
    path = Path(out) / "report.md"
    atomic_write_text(path, build_report(out, list(names), smoke=smoke, status=status))
    return path

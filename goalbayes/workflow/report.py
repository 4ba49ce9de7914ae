"""``goalbayes reproduce``'s report: each of our numbers beside the paper's, with figures.

:func:`write_report` reads ``OUT/<experiment>/summary.json`` of every paper-figure run and
writes ``OUT/report.md`` (figures embedded by relative path). What a section shows is
declared by the experiment module itself (this module never imports the experiments; the
caller passes the modules in):

- ``PAPER``: one line, what the paper reports (docs/science.md §5);
- ``report_rows(summary) -> list[Row]``: the rows ``(quantity, paper, ours)`` of its table,
  built with the formatters below (:func:`lookup`, :func:`fmt_num`, :func:`fmt_t`,
  :func:`fmt_pct`), which show ``n/a`` for a missing number.

A module without ``report_rows`` (or a bare name) gets the first numbers of its summary.
Experiments that have not run show that they are missing: the report never fails on a
missing number.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

from goalbayes.workflow.files import FIGURE_FORMATS, atomic_write_text

__all__ = [
    "NA",
    "Row",
    "build_report",
    "fmt_num",
    "fmt_pct",
    "fmt_t",
    "lookup",
    "paper_experiments",
    "pass_rate_interval",
    "summary_rows",
    "write_report",
]

#: One row of a report table: ``(quantity, paper, ours)``.
Row = tuple[str, str, str]
NA = "n/a"


def pass_rate_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a pass rate ``k / n``: SciPy's
    ``binomtest(k, n).proportion_ci(confidence, method="wilson")``; ``(0, 1)`` when
    ``n == 0``. The one interval every experiment and benchmark reports for a rate over
    seeds.
    """
    if n == 0:
        return (0.0, 1.0)
    from scipy.stats import binomtest

    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def paper_experiments(registry: Iterable[str]) -> list[str]:
    """The registered paper-figure experiments (names starting with ``fig``), sorted."""
    return sorted(n for n in registry if n.startswith("fig"))


# --------------------------------------------------------------------------- formatters
def lookup(d: Any, *path: str) -> Any:
    """``d[path[0]][path[1]]...``, or None where a key is missing."""
    for p in path:
        if not isinstance(d, Mapping) or p not in d:
            return None
        d = d[p]
    return d


def fmt_num(v: Any, fmt: str = ".3g") -> str:
    """A number formatted with ``fmt`` (``n/a`` for None; other values as ``str``)."""
    if isinstance(v, bool) or v is None:
        return NA if v is None else str(v)
    if isinstance(v, (int, float)):
        return format(v, fmt) if math.isfinite(v) else str(v)
    return str(v)


def fmt_t(rec: Any) -> str:
    """``t(df) = x`` of a t-test record (``{"t": ..., "df": ...}``), or ``n/a``."""
    t, df = lookup(rec, "t"), lookup(rec, "df")
    if t is None:
        return NA
    return f"t({df}) = {fmt_num(t, '.2f')}" if df is not None else f"t = {fmt_num(t, '.2f')}"


def fmt_pct(v: Any) -> str:
    """A fraction in [0, 1] as a percentage (values above 1 are taken as percentages)."""
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return NA
    return f"{100 * v:.1f}%" if v <= 1.0 else f"{v:.1f}%"


def _walk(d: Any, prefix: str = "") -> Iterable[tuple[str, Any]]:
    if isinstance(d, Mapping):
        for k, v in d.items():
            yield from _walk(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        yield prefix, d


def _scalars(s: Mapping[str, Any], limit: int = 12) -> list[Row]:
    rows = []
    for path, v in _walk(s):
        if isinstance(v, (int, float)) and not isinstance(v, bool) and "timing" not in path:
            rows.append((path, "", fmt_num(v)))
        if len(rows) >= limit:
            break
    return rows


def _section(entry: str | ModuleType) -> tuple[str, str, Any]:
    """``(name, paper line, rows function)`` of a name or an experiment module."""
    if isinstance(entry, str):
        return entry, NA, _scalars
    return entry.NAME, getattr(entry, "PAPER", NA), getattr(entry, "report_rows", _scalars)


def summary_rows(entry: str | ModuleType, summary: Mapping[str, Any]) -> list[Row]:
    """The report rows of ``summary``: the module's ``report_rows``, else its first numbers.

    Args:
        entry: An experiment module, or a bare name (generic rows).
        summary: The run's summary.
    """
    return _section(entry)[2](summary)


def build_report(
    out: str | os.PathLike,
    experiments: Iterable[str | ModuleType],
    *,
    smoke: bool = False,
    status: Mapping[str, str] | None = None,
) -> str:
    """The markdown text of the report for the runs in ``out/<name>/``.

    Args:
        out: The folder holding one run directory per experiment.
        experiments: Experiment modules (their ``PAPER`` and ``report_rows`` are used) or
            bare names (a generic table of the summary's first numbers).
        smoke: Say that the numbers come from smoke runs.
        status: name -> state shown for a run without a summary.
    """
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
    for entry in experiments:
        name, paper, section = _section(entry)
        run = out / name
        try:
            summary = json.loads((run / "summary.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            summary = None
        state = (status or {}).get(name, "done" if summary is not None else "missing")
        lines += [f"## {name}", "", f"Paper: {paper}", ""]
        if summary is None:
            lines += [f"No results ({state}): {run / 'summary.json'} is missing.", ""]
            continue
        rows = section(summary)
        lines += ["| quantity | paper | ours |", "|---|---|---|"]
        lines += [f"| {q} | {p} | {o} |" for q, p, o in rows]
        lines.append("")
        note = getattr(entry, "REPORT_NOTE", None)  # what the rows' numbers mean
        if isinstance(note, str) and note:
            lines += [note, ""]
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
        figures += sorted(
            p.name for fmt in FIGURE_FORMATS for p in run.glob(f"*.{fmt}") if p.name not in figures
        )
        for f in figures:
            # A PDF does not render inline in Markdown: link it instead of embedding it.
            embed = "" if f.endswith(".pdf") else "!"
            lines += [f"{embed}[{name}: {f}]({name}/{f})", ""]
    return "\n".join(lines).rstrip() + "\n"


def write_report(
    out: str | os.PathLike,
    experiments: Iterable[str | ModuleType],
    *,
    smoke: bool = False,
    status: Mapping[str, str] | None = None,
) -> Path:
    """Write ``out/report.md`` (atomically) and return its path (see :func:`build_report`)."""
    path = Path(out) / "report.md"
    atomic_write_text(path, build_report(out, list(experiments), smoke=smoke, status=status))
    return path

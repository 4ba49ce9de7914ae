"""Recognition at the shared configuration and the open questions of Figs. 7, 8 and 11.

The measurements, each over demonstration seeds (one seed = one replicate; report only
the held-out block, docs/seeds.md), written to ``notes/open_questions_report.md``:

* ``recognition``: Fig. 6's balanced accuracy of every feature (per class) at several
  method settings of the pointwise dimension: the shared :data:`goalbayes.symbols.DEFAULT`
  and recognition's own (K 3, lags 20), and the two crossings (K 20 / lags 20, K 3 /
  lags 5) that separate K from the lags. Seed ``s`` is replicate 0 of
  :class:`~goalbayes.studies.recognition.RecognitionConfig` with ``seed = s`` (sigma 0.3);
  the plain features do not depend on the method setting and are measured once.
* ``profile`` (Figs. 7-8): every training action's pointwise dimension (its class's
  mixture, self-reference, as in Fig. 7) in bins of the angular distance to the bound
  ``phi = |theta| - theta_min``, split into the approach branch (``|theta|`` decreasing,
  ``theta omega < 0``), the leave branch (``theta omega > 0``) and the contact samples
  (``omega = 0`` at the bound, the inelastic stop). A point of the embedding is placed at
  the centre of its window. Per bin and seed: the mean dimension, the Hill estimate
  (:func:`goalbayes.dimension.local_dimension` of the same K-NN distances, free of the
  mixture), and the share of each mixture component; the components' dimensions.
* ``fig11``: :func:`goalbayes.experiments.fig11_hypothetical_bounds.bound_study` per seed
  (its default settings: the shared lags 5 / K 20, 20 actions per goal, sigma 1): the t of
  the split at each hypothetical bound, and the mean log-likelihood per goal.
* ``paper_k``: the ``profile`` and the accuracy at K 10 / lags 20 (:data:`PAPER_SETTINGS`).
* ``hits``: what Fig. 11's candidates do at their bound (:func:`hits_seed`; the summary
  shows the first seed).

Run: ``python -m benchmarks.open_questions --seeds 11000-11019 [--parts recognition,fig11]
[--out runs/open_questions]`` (default parts: all). The parts ``recognition`` and
``profile`` are one computation (part ``recognition``). Each finished seed is appended to
``<out>/<part>.jsonl``; a rerun skips the seeds already there, and ``--summary`` prints the
tables from those files.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from goalbayes.dimension import local_dimension
from goalbayes.recognition import FEATURES, per_class_accuracy
from goalbayes.sim import wrap_angle
from goalbayes.studies.recognition import (
    CLASSES,
    RecognitionConfig,
    classify,
    make_classifier,
    replicate_features,
    simulate_actions,
)
from goalbayes.symbols import DEFAULT
from goalbayes.workflow.seeds import child_seed

PARTS = ("recognition", "fig11", "paper_k", "hits")
#: Part ``hits``: the candidate goals and bounds whose contacts are described.
HIT_GOALS: tuple[float, ...] = (0.0, 0.05, 0.2, 0.4, 0.6)
#: Pointwise-dimension settings ``name -> (embedding lags, K)``; "shared" is DEFAULT's.
SETTINGS: dict[str, tuple[int, int]] = {
    "shared": (DEFAULT.embedding_lags, DEFAULT.n_neighbors),
    "K3_lags20": (20, 3),
    "K20_lags20": (20, 20),
    "K3_lags5": (5, 3),
}
#: Part ``paper_k``: the paper's lags with the K = 10 of its estimator (pointwise dimension
#: only; the plain features are part ``recognition``'s).
PAPER_SETTINGS: dict[str, tuple[int, int]] = {"K10_lags20": (20, 10)}
#: Edges (rad) of the bins of the angular distance to the bound (chosen on seeds 0-4).
PHI_EDGES: tuple[float, ...] = (0.0, 0.02, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6, math.pi)
NEAR = 0.05  # phi < NEAR: "at the bound"
FAR = (0.2, 0.4)  # the reference band of the fall test


def parse_seeds(text: str) -> list[int]:
    """``"11000-11019"`` or ``"1,2,5-7"`` -> the seeds."""
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


# =========================================================================== recognition
def branches(theta: np.ndarray, omega: np.ndarray, theta_min: float) -> dict[str, np.ndarray]:
    """Boolean masks ``(T,)`` of the approach, leave and contact samples of one action."""
    th = wrap_angle(theta)
    phi = np.abs(th) - theta_min
    contact = (omega == 0.0) & (phi < 1e-9)
    toward = th * omega
    return {
        "approach": (toward < 0) & ~contact,
        "leave": (toward > 0) & ~contact,
        "contact": contact,
        "phi": phi,
    }


def profile_rows(
    est: Any, train: np.ndarray, theta: np.ndarray, omega: np.ndarray, lags: int, theta_min: float
) -> dict[str, Any]:
    """The binned dimension profile of one class's training action (module docstring).

    Args:
        est: The class's fitted :class:`~goalbayes.dimension.WeibullGammaMixture`.
        train: ``(N, 2 lags)`` its embedded training action, ``N = T - lags + 1``.
        theta, omega: ``(T,)`` the action's angle and velocity.
        lags: The embedding lags.
        theta_min: The bound.

    Returns:
        ``{"bins": {branch: [per-bin dict]}, "dimensions", "weights", "mean"}``.
    """
    proba = est.predict_proba(train)
    dims = proba @ est.dimensions_
    dist, _ = est.neighbor_distances(train)
    hill = local_dimension(dist) if dist.shape[1] > 1 else np.full(dims.shape, np.nan)
    centre = np.arange(train.shape[0]) + (lags - 1) // 2
    masks = branches(theta[centre], omega[centre], theta_min)
    phi = masks["phi"]
    out: dict[str, Any] = {"bins": {}}
    for branch in ("approach", "leave", "contact"):
        rows = []
        edges = PHI_EDGES if branch != "contact" else (0.0, math.pi)
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            sel = masks[branch] & (phi >= lo) & (phi < hi)
            if branch == "contact":
                sel = masks[branch]
            n = int(sel.sum())
            rows.append(
                {
                    "lo": lo,
                    "hi": hi,
                    "n": n,
                    "dim": float(dims[sel].mean()) if n else None,
                    "hill": float(np.median(hill[sel])) if n else None,
                    "log_rK": float(np.median(np.log(dist[sel, -1]))) if n else None,
                    "speed": float(np.abs(omega[centre][sel]).mean()) if n else None,
                    "share": proba[sel].mean(axis=0).tolist() if n else None,
                }
            )
        out["bins"][branch] = rows
    out["dimensions"] = est.dimensions_.tolist()
    out["weights"] = est.weights_.tolist()
    out["mean"] = float(dims.mean())
    return out


def recognition_seed(
    seed: int, settings: Mapping[str, tuple[int, int]] = SETTINGS, *, plain_features: bool = True
) -> dict:
    """Every feature's per-class accuracy at one seed, and the Figs. 7-8 profiles
    (``plain_features=False``: the pointwise dimension's only)."""
    config = RecognitionConfig(seed=seed, replicates=1)
    trajs = simulate_actions(config, config.noise_std, 1)
    plain = [f for f in FEATURES if f != "pointwise_dimension"] if plain_features else []
    out: dict[str, Any] = {"seed": seed, "accuracy": {}, "profile": {}, "n_components": {}}
    feats = replicate_features(config, trajs, 0, lags=config.lags, features=plain) if plain else {}
    for f in plain:
        acc = per_class_accuracy(classify(make_classifier(config, f, 0), feats, f))
        out["accuracy"][f] = acc.tolist()
    for name, (lags, k) in settings.items():
        pd_feats = replicate_features(
            config, trajs, 0, lags=lags, features=("pointwise_dimension",)
        )
        clf = make_classifier(config, "pointwise_dimension", 0, {"n_neighbors": k})
        acc = per_class_accuracy(classify(clf, pd_feats, "pointwise_dimension"))
        out["accuracy"][f"pointwise_dimension@{name}"] = acc.tolist()
        out["n_components"][name] = [int(e.n_components_) for e in clf.estimators_]
        out["profile"][name] = {}
        for c, est in zip(CLASSES, clf.estimators_, strict=True):
            traj = trajs[(c, "train")]
            out["profile"][name][c] = profile_rows(
                est,
                pd_feats[(c, "train")]["pointwise_dimension"],
                traj.theta[0].numpy(),
                traj.omega[0].numpy(),
                lags,
                config.theta_min,
            )
    return out


# =========================================================================== fig11
def fig11_seed(seed: int) -> dict:
    """Fig. 11 at one seed: per demonstration and bound, the split t and the curve."""
    from goalbayes.experiments.fig11_hypothetical_bounds import Config, bound_study

    config = Config(seed=seed)
    res = bound_study(config)
    out: dict[str, Any] = {"seed": seed, "goals": config.goals.tolist(), "demos": {}}
    for demo, per_bound in res["tests"].items():
        out["demos"][demo] = {
            "n_components": res["n_components"][demo],
            "bounds": {
                key: {
                    "hypothetical": rec["split_at_hypothetical_bound"],
                    "true": rec["split_at_true_bound"],
                    "curve": res["curves"][demo][bound].mean(axis=1).tolist(),
                }
                for (key, rec), bound in zip(per_bound.items(), res["curves"][demo], strict=True)
            },
        }
    out["method"] = config.method().to_dict()
    out["seconds"] = res["timer"].rounded()
    return out


def hits_seed(seed: int) -> dict:
    """Fig. 11's candidates described (20 actions per cell, the Fig. 11 settings): per bound
    and goal in :data:`HIT_GOALS`, the share of samples with ``|theta| < pi/8`` (the
    demonstrator's infeasible region), stops per second and the median speed one step
    before a stop."""
    from goalbayes.experiments.fig11_hypothetical_bounds import Config
    from goalbayes.sim import EnergyController, simulate

    config = Config(seed=seed)
    rows = []
    for bound in config.hypothetical_bounds:
        body = config.imitator_body("same", bound)
        for goal in HIT_GOALS:
            traj = simulate(
                body,
                EnergyController(goal),
                duration=config.duration,
                dt=config.dt,
                num_trials=config.num_actions,
                seed=child_seed(seed, "hits", repr(bound), repr(goal)),
                backend=config.backend,
            ).drop(config.transient)
            th, om = wrap_angle(traj.theta.numpy()), traj.omega.numpy()
            stop = (om == 0.0) & (np.abs(np.abs(th) - bound) < 1e-9)
            before = np.abs(om[:, :-1][stop[:, 1:]])
            seconds = th.size * config.dt
            rows.append(
                {
                    "bound": bound,
                    "goal": goal,
                    "inside": float((np.abs(th) < config.theta_min).mean()),
                    "stops_per_s": float(stop.sum() / seconds),
                    "speed_before_stop": float(np.median(before)) if before.size else None,
                }
            )
    return {"seed": seed, "rows": rows}


def summarize_hits(records: list[dict]) -> list[str]:
    """Markdown lines of :func:`hits_seed`'s table (the first seed)."""
    rec = records[0]
    lines = [
        f"Seed {rec['seed']}, 20 actions per cell:",
        "",
        "| bound | goal | share with abs(theta) < pi/8 | stops per s | speed before a stop |",
        "|---|---|---|---|---|",
    ]
    for r in rec["rows"]:
        v = r["speed_before_stop"]
        lines.append(
            f"| {r['bound']:.2f} | {r['goal']:.2f} | {r['inside']:.3f} | "
            f"{r['stops_per_s']:.2f} | {'-' if v is None else f'{v:.2f}'} |"
        )
    return lines


# =========================================================================== summary
def _interval(values: Sequence[float]) -> str:
    """``median [2.5 %, 97.5 %]`` over seeds."""
    a = np.asarray([v for v in values if v is not None], dtype=np.float64)
    if not a.size:
        return "-"
    lo, med, hi = np.percentile(a, [2.5, 50, 97.5])
    return f"{med:.2f} [{lo:.2f}, {hi:.2f}]"


def mean_ci(values: Sequence[float]) -> tuple[float, float, float, float]:
    """Mean, sd (ddof 1) and the 95 % t interval of the mean."""
    from scipy import stats

    a = np.asarray(values, dtype=np.float64)
    m, sd = float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0
    h = float(stats.t.ppf(0.975, a.size - 1) * sd / math.sqrt(a.size)) if a.size > 1 else 0.0
    return m, sd, m - h, m + h


def summarize_recognition(records: list[dict]) -> list[str]:
    """Markdown lines: accuracy per feature and setting, the targets, the profiles."""
    lines = [f"Seeds: {records[0]['seed']}-{records[-1]['seed']} ({len(records)})", ""]
    lines += [
        "| feature | balanced acc. mean ± sd | 95 % CI | goal-failed | goal-achieved |",
        "|---|---|---|---|---|",
    ]
    keys = list(records[0]["accuracy"])
    bal = {k: [float(np.mean(r["accuracy"][k])) for r in records] for k in keys}
    for k in keys:
        m, sd, lo, hi = mean_ci(bal[k])
        pc = np.array([r["accuracy"][k] for r in records])
        lines.append(
            f"| {k} | {100 * m:.1f} ± {100 * sd:.1f} | [{100 * lo:.1f}, {100 * hi:.1f}] | "
            f"{100 * pc[:, 0].mean():.1f} | {100 * pc[:, 1].mean():.1f} |"
        )
    if "energy" not in bal:  # part paper_k: no plain features
        return lines
    energy = np.array(bal["energy"])
    apparent = max(float(np.mean(bal[f])) for f in FEATURES[:5])
    lines += [
        "",
        "| setting | pd >= 90 | within 5 of energy (pd - energy, 95 % CI) | "
        "apparent <= 60 (max mean) | M (failed / achieved, median) |",
        "|---|---|---|---|---|",
    ]
    for name in records[0]["profile"]:
        pd_ = np.array(bal[f"pointwise_dimension@{name}"])
        m, _, lo, hi = mean_ci(pd_ - energy)
        ms = np.array([r["n_components"][name] for r in records])
        lines.append(
            f"| {name} | {'yes' if pd_.mean() >= 0.9 else 'no'} ({100 * pd_.mean():.1f}) | "
            f"{'yes' if abs(m) <= 0.05 else 'no'} ({100 * m:+.1f} [{100 * lo:+.1f}, "
            f"{100 * hi:+.1f}]) | {'yes' if apparent <= 0.6 else 'no'} ({100 * apparent:.1f}) | "
            f"{np.median(ms[:, 0]):g} / {np.median(ms[:, 1]):g} |"
        )
    return lines


#: The bins of the condensed profile: ``(branch, bin index, label)`` in time order.
CONDENSED: tuple[tuple[str, int, str], ...] = (
    ("approach", 5, "approach 0.4-0.8"),
    ("approach", 4, "approach 0.2-0.4"),
    ("approach", 2, "approach 0.05-0.1"),
    ("approach", 0, "approach 0-0.02"),
    ("contact", 0, "at the stop"),
    ("leave", 0, "leave 0-0.02"),
    ("leave", 1, "leave 0.02-0.05"),
    ("leave", 2, "leave 0.05-0.1"),
    ("leave", 4, "leave 0.2-0.4"),
    ("leave", 5, "leave 0.4-0.8"),
)


def condensed_profile(records: list[dict]) -> list[str]:
    """Markdown lines: the mixture's dimension in selected bins, every setting side by side."""
    names = list(records[0]["profile"])
    lines: list[str] = []
    for c in CLASSES:
        lines += [
            f"**{c}**: mean pointwise dimension per bin, median [95 % range] over seeds",
            "",
            "| bin (phi, rad) | " + " | ".join(names) + " |",
            "|---|" + "---|" * len(names),
        ]
        for branch, i, label in CONDENSED:
            cells = [
                _interval([r["profile"][n][c]["bins"][branch][i]["dim"] for r in records])
                for n in names
            ]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def summarize_profile(records: list[dict]) -> list[str]:
    """Markdown lines: the per-bin median [95 % range] over seeds, and the fall test."""
    lines: list[str] = condensed_profile(records)
    for name in records[0]["profile"]:
        for c in CLASSES:
            lines += [f"**{name}, {c}** (dimension of the mixture; Hill estimate; log r_K)", ""]
            lines += [
                "| branch | phi bin (rad) | points | dimension | Hill | log r_K | speed |",
                "|---|---|---|---|---|---|---|",
            ]
            for branch in ("approach", "contact", "leave"):
                rows0 = records[0]["profile"][name][c]["bins"][branch]
                # in time order: the approach from far to near, then the stop, the leave
                order = range(len(rows0))
                for i in reversed(order) if branch == "approach" else order:
                    vals = [r["profile"][name][c]["bins"][branch][i] for r in records]
                    lo, hi = rows0[i]["lo"], rows0[i]["hi"]
                    label = "at the stop" if branch == "contact" else f"{lo:.2f}-{hi:.2f}"
                    lines.append(
                        f"| {branch} | {label} | {int(np.median([v['n'] for v in vals]))} | "
                        f"{_interval([v['dim'] for v in vals])} | "
                        f"{_interval([v['hill'] for v in vals])} | "
                        f"{_interval([v['log_rK'] for v in vals])} | "
                        f"{_interval([v['speed'] for v in vals])} |"
                    )
            lines.append("")
        lines += fall_lines(records, name)
    return lines


def _band(rows: list[dict], lo: float, hi: float) -> float | None:
    """Point-weighted mean dimension of the bins inside ``[lo, hi)``."""
    sel = [r for r in rows if r["lo"] >= lo - 1e-12 and r["hi"] <= hi + 1e-12 and r["n"]]
    if not sel:
        return None
    return float(sum(r["dim"] * r["n"] for r in sel) / sum(r["n"] for r in sel))


def fall_lines(records: list[dict], name: str) -> list[str]:
    """Per class and branch: dimension at the bound minus in the reference band."""
    lines = [
        f"Fall test, {name}: delta = dimension at phi < {NEAR} minus at {FAR[0]} <= phi < "
        f"{FAR[1]}; a fall is delta < 0.",
        "",
        "| class | branch | median delta [95 % range] | seeds with a fall |",
        "|---|---|---|---|",
    ]
    for c in CLASSES:
        for branch in ("approach", "leave"):
            deltas = []
            for r in records:
                rows = r["profile"][name][c]["bins"][branch]
                near, far = _band(rows, 0.0, NEAR), _band(rows, *FAR)
                if near is not None and far is not None:
                    deltas.append(near - far)
            falls = sum(d < 0 for d in deltas)
            lines.append(f"| {c} | {branch} | {_interval(deltas)} | {falls}/{len(deltas)} |")
    lines.append("")
    for c in CLASSES:
        dims = [r["profile"][name][c]["dimensions"] for r in records]
        # the lowest- and highest-dimension components: weight over the action, and share of
        # the responsibilities of the first leave bin (just after the stop)
        ends = {"lowest": 0, "highest": -1}
        parts = []
        for label, i in ends.items():
            weight = [r["profile"][name][c]["weights"][i] for r in records]
            first = [r["profile"][name][c]["bins"]["leave"][0] for r in records]
            share = [row["share"][i] if row["n"] else None for row in first]
            parts.append(
                f"{label} d {_interval([d[i] for d in dims])}, weight {_interval(weight)}, "
                f"share at leave phi < {PHI_EDGES[1]} {_interval(share)}"
            )
        lines.append(f"- {c}: M {_interval([len(d) for d in dims])}; " + "; ".join(parts))
    lines.append("")
    return lines


def summarize_fig11(records: list[dict]) -> list[str]:
    """Markdown lines: per demonstration and bound, sign fractions and median t."""
    goals = np.array(records[0]["goals"])
    lines = [
        f"Seeds: {records[0]['seed']}-{records[-1]['seed']} ({len(records)}); "
        f"method {records[0]['method']}",
        "",
        "| demo | bound | goals below | t > 0 (split at hyp. bound) | median t [95 % range] | "
        "t > 0 (split at pi/8) | median t at pi/8 | best goal (median) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for demo in records[0]["demos"]:
        for key in records[0]["demos"][demo]["bounds"]:
            recs = [r["demos"][demo]["bounds"][key] for r in records]
            th = [x["hypothetical"]["t"] for x in recs]
            tt = [x["true"]["t"] for x in recs]
            below = int((goals < float(key) - 1e-12).sum())
            lines.append(
                f"| {demo} | {float(key):.2f} | {below} of {goals.size} | "
                f"{sum(t > 0 for t in th)}/{len(th)} | {_interval(th)} | "
                f"{sum(t > 0 for t in tt)}/{len(tt)} | {_interval(tt)} | "
                f"{np.median([x['hypothetical']['best_goal'] for x in recs]):.2f} |"
            )
    lines += ["", "Mean log-likelihood per goal (median over seeds), by bound:", ""]
    lines.append("| demo | bound | " + " | ".join(f"{g:.2f}" for g in goals) + " |")
    lines.append("|---|---|" + "---|" * goals.size)
    for demo in records[0]["demos"]:
        for key in records[0]["demos"][demo]["bounds"]:
            curves = np.array([r["demos"][demo]["bounds"][key]["curve"] for r in records])
            med = np.median(curves, axis=0)
            lines.append(
                f"| {demo} | {float(key):.2f} | " + " | ".join(f"{v:.3f}" for v in med) + " |"
            )
    ms = {d: [r["demos"][d]["n_components"] for r in records] for d in records[0]["demos"]}
    lines += ["", "Demonstration mixtures, M: " + "; ".join(f"{d}: {v}" for d, v in ms.items())]
    return lines


# =========================================================================== main
def _done(path: Path) -> dict[int, dict]:
    if not path.exists():
        return {}
    out = {}
    for line in path.read_text().splitlines():
        if line.strip():
            rec = json.loads(line)
            out[int(rec["seed"])] = rec
    return out


def run(seeds: Iterable[int], parts: Sequence[str], out: Path) -> None:
    """Measure every part at every seed not yet in ``<out>/<part>.jsonl``."""
    out.mkdir(parents=True, exist_ok=True)
    for part in parts:
        path = out / f"{part}.jsonl"
        done = _done(path)
        for seed in seeds:
            if seed in done:
                continue
            t0 = time.perf_counter()
            if part == "recognition":
                rec = recognition_seed(seed)
            elif part == "paper_k":
                rec = recognition_seed(seed, PAPER_SETTINGS, plain_features=False)
            elif part == "hits":
                rec = hits_seed(seed)
            else:
                rec = fig11_seed(seed)
            rec["wall_s"] = round(time.perf_counter() - t0, 1)
            with path.open("a") as fh:
                fh.write(json.dumps(rec) + "\n")
            print(f"{part} seed {seed}: {rec['wall_s']} s", flush=True)


def summary(seeds: Iterable[int], parts: Sequence[str], out: Path) -> str:
    """The markdown tables of the seeds measured so far."""
    wanted = set(seeds)
    lines: list[str] = []
    for part in parts:
        recs = [r for s, r in sorted(_done(out / f"{part}.jsonl").items()) if s in wanted]
        if not recs:
            lines += [f"## {part}: no seeds measured", ""]
            continue
        lines += [f"## {part}", ""]
        if part in ("recognition", "paper_k"):
            lines += summarize_recognition(recs) + [""] + summarize_profile(recs)
        elif part == "hits":
            lines += summarize_hits(recs)
        else:
            lines += summarize_fig11(recs)
        lines.append(f"\nwall time per seed: median {np.median([r['wall_s'] for r in recs])} s")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line (module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.open_questions")
    parser.add_argument("--seeds", default="11000-11019", help="e.g. 11000-11019 or 0,1,3-4")
    parser.add_argument("--parts", default=",".join(PARTS), help=f"subset of {PARTS}")
    parser.add_argument("--out", default="runs/open_questions", help="result folder")
    parser.add_argument("--summary", action="store_true", help="only print the tables")
    args = parser.parse_args(argv)
    parts = [p for p in args.parts.split(",") if p]
    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        parser.error(f"unknown part(s) {unknown}; known: {PARTS}")
    seeds = parse_seeds(args.seeds)
    out = Path(args.out)
    if not args.summary:
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        import torch

        torch.set_num_threads(1)
        run(seeds, parts, out)
    print(summary(seeds, parts, out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

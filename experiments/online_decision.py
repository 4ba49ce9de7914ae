"""Time to decision of the online goal posterior (issue 25).

For each barrier of ``thetas`` the observer prepares the causal mode once
(:func:`goalbayes.models.online.prepare_causal`: the imitator's pendulum, the same as the
demonstrator's; preparation seed ``child_seed(seed, "causal")``). For each demonstration
seed ``s = seed, seed + 1, ...`` and each demonstrator (goal-failed, G = 0; goal-achieved,
G = theta_min) one action is simulated (seed ``child_seed(s, "demo")``, transient dropped)
and streamed ``chunk`` samples at a time into an
:class:`~goalbayes.models.online.OnlineGoalPosterior`. After every swing it gives
``P(G < theta_min)``; the decision is the first swing at which it reaches ``thresholds[0]``
(infeasible) or ``thresholds[1]`` (feasible), its time the observation time of the last
sample used; a demonstration is *wrong* when its sequence ever crosses the wrong threshold.

Beside it, on the same demonstrations:

* the kinematic model (``infer_goal(model="kinematic")``) on the series truncated at the
  end of causal swing ``n`` for ``n`` in ``kinematic_swings``, on the first
  ``kinematic_seeds`` seeds of each condition (a table per call: the costly part);
* today's default ``infer_goal`` on the whole recording, on the first ``default_seeds``
  seeds, against the causal mode's full-recording answer.

Per condition the summary gives the median time to a right decision (undecided or wrong
counted as never), the wrong-decision rate with its 95 % Wilson interval, the full-recording
side targets (goal-failed P >= 0.95, goal-achieved P <= 0.2), the update cost per swing and
the preparation time (cached across runs by the run's cache when one is given).

Seeds: every setting of the causal mode was chosen on tuning seeds 7000-7999
(docs/seeds.md, issue 25); the held-out run (configs/online_decision.toml) uses 16000 and up.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import warnings
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from goalbayes._validation import each, interval, one_of
from goalbayes.models.goal import infer_goal
from goalbayes.models.online import (
    DISPERSIONS,
    OnlineGoalPosterior,
    decision,
    prepare_causal,
)
from goalbayes.models.settings import GoalTableConfig
from goalbayes.sim import Pendulum
from goalbayes.sim.sensor import SensorWarning
from goalbayes.workflow import ConfigError, RunDir, child_seed, report, script_main

NAME = "online_decision"
DESCRIPTION = "Online goal posterior: time to decision after every swing, beside kinematic"
#: What issue 25 asks (there is no online posterior in the paper).
PAPER = (
    "no online posterior in the paper; issue 25 asks a median time to a right decision <= 10 s "
    "of observation, <= 5 % wrong decisions, <= 50 ms per swing update, and >= 95 % right "
    "full-recording sides (held-out seeds, 20 per condition)"
)
DEMONSTRATORS = ("goal_failed", "goal_achieved")
#: The right decision of each demonstrator.
RIGHT = {"goal_failed": "infeasible", "goal_achieved": "feasible"}
#: The full-recording side targets (as goal_other_body's): demonstrator -> (op, threshold).
SIDE_TARGETS = {"goal_failed": (">=", 0.95), "goal_achieved": ("<=", 0.2)}
#: Targets of issue 25.
TARGET_TIME_S, TARGET_WRONG, TARGET_UPDATE_MS, TARGET_SIDE = 10.0, 0.05, 50.0, 0.95


@dataclasses.dataclass(frozen=True)
class Config(GoalTableConfig):
    """Settings of the online decision study (the method: the shared DEFAULT).

    Attributes:
        num_seeds: Demonstration seeds per condition (``seed, seed + 1, ...``; 2 keeps
            ``goalbayes reproduce`` short, the held-out run sets 20).
        thetas: The barriers theta_min of demonstrator and imitator (rad); the default is
            reproduce-sized (pi/8 alone: each barrier has its own preparation, about a
            minute of CPU), the held-out run (configs/online_decision.toml) sets both.
        thresholds: ``(upper, lower)`` of a decision on P(infeasible).
        chunk: Samples per update call (10: a 0.1-s stream at 100 Hz).
        reference_trials: Actions per goal in the causal K-NN reference set.
        causal_seconds: Kept seconds of each reference and candidate action.
        fit_rows: Candidate rows the causal alphabet is fitted on.
        dispersion: The swing model of the causal mode (swing, table or mixture).
        goal_bandwidth: Kernel sd (rad) pooling candidate counts over goals (0: none).
        kinematic_seeds: Seeds per condition with the kinematic model (0: none).
        kinematic_swings: Causal swings at whose end the kinematic model sees the series.
        default_seeds: Seeds per condition with today's default infer_goal (0: none, the
            reproduce-sized default: about 10 s a call; the held-out run sets 3).
    """

    NEEDS_BOUND = False
    _parameter_constraints = {
        "num_seeds": interval(Integral, 1, None, closed="left"),
        "thetas": each(interval(Real, 0, math.pi, closed="neither")),
        "thresholds": each(interval(Real, 0, 1, closed="both")),
        "chunk": interval(Integral, 1, None, closed="left"),
        "reference_trials": interval(Integral, 1, None, closed="left"),
        "causal_seconds": interval(Real, 0, None, closed="neither"),
        "fit_rows": interval(Integral, 100, None, closed="left"),
        "dispersion": one_of(*DISPERSIONS),
        "goal_bandwidth": interval(Real, 0, None, closed="left"),
        "kinematic_seeds": interval(Integral, 0, None, closed="left"),
        "kinematic_swings": each(interval(Integral, 2, None, closed="left")),
        "default_seeds": interval(Integral, 0, None, closed="left"),
    }
    SMOKE = {
        "n_neighbors": 10,
        "duration": 16.0,
        "transient": 4.0,
        "goal_step": 0.3,
        "num_trials": 2,
        "max_components": 3,
        "num_seeds": 1,
        "thetas": (math.pi / 8,),
        "reference_trials": 1,
        "causal_seconds": 8.0,
        "fit_rows": 400,
        "kinematic_seeds": 1,
        "kinematic_swings": (2,),
        "default_seeds": 0,
    }

    num_seeds: int = 2
    thetas: tuple[float, ...] = (math.pi / 8,)
    thresholds: tuple[float, float] = (0.95, 0.05)
    chunk: int = 10
    reference_trials: int = 2
    causal_seconds: float = 50.0
    fit_rows: int = 20000
    # chosen on tuning seeds 7000-7007 (docs/seeds.md, issue 25)
    dispersion: str = "swing"
    goal_bandwidth: float = 0.0
    kinematic_seeds: int = 1
    kinematic_swings: tuple[int, ...] = (2, 3, 4, 6)
    default_seeds: int = 0
    seed: int = 16000  # held out (docs/seeds.md); settings chosen on 7000-7999

    def validate(self) -> None:
        super().validate()
        if len(self.thresholds) != 2 or not self.thresholds[1] < self.thresholds[0]:
            raise ConfigError(
                f"thresholds must be (upper, lower), lower < upper: {self.thresholds}"
            )
        if not all(t < self.goal_max for t in self.thetas):
            raise ConfigError(f"thetas must lie in (0, goal_max), got {self.thetas}")

    def preparation(self, theta: float, cache: Any = None):
        """The causal preparation of the pendulum with barrier ``theta``."""
        body = Pendulum(theta_min=theta, noise_std=self.noise_std)
        return prepare_causal(
            body, goals=self.goals, dt=self.dt, seed=child_seed(self.seed, "causal"),
            method=self.method(), reference_trials=self.reference_trials,
            candidate_seconds=self.causal_seconds, transient=self.transient,
            fit_rows=self.fit_rows, goal_bandwidth=self.goal_bandwidth, backend=self.backend,
            cache=cache,
        )  # fmt: skip


def stream(alphabet: Any, theta: np.ndarray, body: Pendulum, config: Config) -> dict[str, Any]:
    """Stream one demonstration's angles into the online posterior, ``config.chunk`` at a time."""
    online = OnlineGoalPosterior(alphabet, body=body, dispersion=config.dispersion)
    calls = []
    for i in range(0, len(theta), config.chunk):
        t0 = time.perf_counter()
        done = online.update(theta[i : i + config.chunk])
        if done:
            calls.append(time.perf_counter() - t0)
    rec = online.records
    return {
        "times": [r.time for r in rec],
        "samples": [r.sample for r in rec],
        "p": [r.p_infeasible for r in rec],
        "mean": [r.mean for r in rec],
        "low": [r.low for r in rec],
        "high": [r.high for r in rec],
        "busy_ms_per_swing": 1e3 * online.busy_seconds / max(len(rec), 1),
        "max_call_ms": 1e3 * max(calls) if calls else float("nan"),
    }


def one_demo(
    config: Config, alphabet: Any, seed: int, theta: float, demo: str, k: int
) -> dict[str, Any]:
    """One demonstration: the online sequence, its decision, and the two comparisons."""
    cfg = dataclasses.replace(config, theta_min=theta)
    goal = cfg.demonstrated_goals[demo]
    traj = cfg.demonstration(goal, child_seed(seed, "demo")).trial(0)
    body = Pendulum(theta_min=theta, noise_std=cfg.noise_std)
    seq = stream(alphabet, traj.theta.reshape(-1).numpy(), body, cfg)
    d = decision(seq["times"], seq["p"], tuple(cfg.thresholds))
    wrong_key = "ever_feasible" if demo == "goal_failed" else "ever_infeasible"
    row: dict[str, Any] = {
        "seed": seed,
        **seq,
        "decided": d["decided"],
        "decision_time": d["time"],
        "right": d["decided"] == RIGHT[demo],
        "ever_wrong": bool(d[wrong_key]),
        "final_p": seq["p"][-1] if seq["p"] else float("nan"),
        "final_mean": seq["mean"][-1] if seq["mean"] else float("nan"),
    }
    if k < cfg.kinematic_seeds:
        kin = []
        for n in cfg.kinematic_swings:
            if n > len(seq["samples"]):
                break
            cut = traj.select(slice(0, seq["samples"][n - 1] + 1))
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", SensorWarning)  # short series: vague
                    post = infer_goal(
                        cut, model="kinematic", seed=child_seed(seed, "kinematic"),
                        sensor=None, progress=False, method=cfg.method(),
                    )  # fmt: skip
                p = float(post.prob_infeasible())
            except ValueError as exc:  # too short for the table (fewer than two swings)
                p = float("nan")
                row.setdefault("kinematic_errors", []).append(str(exc)[:120])
            kin.append({"swing": n, "time": seq["times"][n - 1], "p": p,
                        "seconds": time.perf_counter() - t0})  # fmt: skip
        kd = decision([r["time"] for r in kin], [r["p"] for r in kin], tuple(cfg.thresholds))
        row["kinematic"] = {"sequence": kin, "decided": kd["decided"], "time": kd["time"],
                            "right": kd["decided"] == RIGHT[demo],
                            "ever_wrong": bool(kd[wrong_key])}  # fmt: skip
    if k < cfg.default_seeds:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SensorWarning)
            post = infer_goal(traj, seed=child_seed(seed, "candidates"), progress=False,
                              method=cfg.method())  # fmt: skip
        row["default"] = {"p": float(post.prob_infeasible()), "mean": float(post.mean()),
                          "seconds": time.perf_counter() - t0}  # fmt: skip
    return row


def finite(obj: Any) -> Any:
    """``obj`` with every NaN or infinite float replaced by ``None`` (JSON, and equal to
    itself after a round trip): an undecided time is ``None``, not ``inf``."""
    if isinstance(obj, Mapping):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def _rate(k: int, n: int) -> dict[str, Any]:
    return {"k": int(k), "n": int(n), "rate": k / n if n else float("nan"),
            "wilson_95": list(report.pass_rate_interval(k, n)) if n else [0.0, 1.0]}  # fmt: skip


def condition_summary(rows: list[dict[str, Any]], demo: str) -> dict[str, Any]:
    """Decision times, wrong decisions, full-recording sides and costs of one condition."""
    n = len(rows)
    right_t = [r["decision_time"] for r in rows if r["right"] and not r["ever_wrong"]]
    # a wrong decision counts as never, also one made after a right one
    times = np.array(
        [r["decision_time"] if r["right"] and not r["ever_wrong"] else np.inf for r in rows]
    )
    op, thr = SIDE_TARGETS[demo]
    final = np.array([r["final_p"] for r in rows])
    side_ok = final >= thr if op == ">=" else final <= thr
    out: dict[str, Any] = {
        "n": n,
        "median_time_to_right_s": float(np.median(times)) if n else float("nan"),
        "median_time_right_only_s": float(np.median(right_t)) if right_t else None,
        "right": _rate(sum(r["right"] for r in rows), n),
        "wrong": _rate(sum(r["ever_wrong"] for r in rows), n),
        "undecided": sum(r["decided"] is None for r in rows),
        "full_recording_side": _rate(int(side_ok.sum()), n) | {"rule": f"P {op} {thr:g}"},
        "full_recording_half": _rate(
            int(sum((p >= 0.5) == (demo == "goal_failed") for p in final)), n
        ),
        "busy_ms_per_swing_median": float(np.median([r["busy_ms_per_swing"] for r in rows])),
        "busy_ms_per_swing_max": float(np.max([r["busy_ms_per_swing"] for r in rows])),
        "max_call_ms": float(np.nanmax([r["max_call_ms"] for r in rows] + [0.0])),
    }
    kin = [r["kinematic"] for r in rows if "kinematic" in r]
    if kin:
        kt = np.array([k["time"] if k["right"] else np.inf for k in kin])
        out["kinematic"] = {
            "n": len(kin),
            "median_time_to_right_s": float(np.median(kt)),
            "right": _rate(sum(k["right"] for k in kin), len(kin)),
            "wrong": _rate(sum(k["ever_wrong"] for k in kin), len(kin)),
            "median_call_s": float(
                np.median([s["seconds"] for k in kin for s in k["sequence"]] or [np.nan])
            ),
        }
    dflt = [(r["default"], r["final_p"], r["final_mean"]) for r in rows if "default" in r]
    if dflt:
        dp = np.array([d["p"] for d, _, _ in dflt])
        cp = np.array([p for _, p, _ in dflt])
        dm = np.array([d["mean"] for d, _, _ in dflt])
        cm = np.array([m for _, _, m in dflt])
        d_ok = dp >= thr if op == ">=" else dp <= thr
        out["default"] = {
            "n": len(dflt),
            "side_target": _rate(int(d_ok.sum()), len(dflt)),
            "same_half": int(((dp >= 0.5) == (cp >= 0.5)).sum()),
            "abs_diff_p_median": float(np.median(np.abs(dp - cp))),
            "abs_diff_p_max": float(np.max(np.abs(dp - cp))),
            "abs_diff_mean_median": float(np.median(np.abs(dm - cm))),
            "abs_diff_mean_max": float(np.max(np.abs(dm - cm))),
            "median_call_s": float(np.median([d["seconds"] for d, _, _ in dflt])),
        }
    return out


def main(config: Config, run: RunDir) -> dict:
    """Every condition over the seeds: the sequences, decisions, comparisons and costs."""
    cache = getattr(run, "cache", None)
    results: dict[str, dict[str, list[dict[str, Any]]]] = {}
    preparation: dict[str, dict[str, Any]] = {}
    table = []
    for theta in config.thetas:
        label = f"theta{theta:.4f}"
        t0 = time.perf_counter()
        alphabet = config.preparation(theta, cache)
        preparation[label] = {
            "seconds_when_computed": float(alphabet.seconds),
            "seconds_this_run": time.perf_counter() - t0,
            "n_symbols": alphabet.n_symbols,
            "n_reference_rows": int(alphabet.settings.get("n_reference_rows", 0)),
            "grid": [float(g) for g in alphabet.goals],
        }
        results[label] = {d: [] for d in DEMONSTRATORS}
        for k in range(config.num_seeds):
            seed = config.seed + k
            for demo in DEMONSTRATORS:
                row = one_demo(config, alphabet, seed, theta, demo, k)
                results[label][demo].append(row)
                if config.num_seeds > 2:  # a long run says where it is
                    line = f"{label} {demo} {seed}: {row['decided']} at {row['decision_time']} s"
                    print(f"{line}, final P {row['final_p']:.3g}", file=sys.stderr, flush=True)
                table.append((label, demo, seed, row["decided"], row["decision_time"],
                              int(row["ever_wrong"]), f"{row['final_p']:.4g}"))  # fmt: skip
    run.write_table(
        "decisions.csv",
        ("condition", "demonstrator", "seed", "decided", "time_s", "ever_wrong", "final_p"),
        table,
    )
    summary = {
        label: {d: condition_summary(rs, d) for d, rs in res.items()}
        for label, res in results.items()
    }
    pooled = [r for res in results.values() for rs in res.values() for r in rs]
    _plot(results, config, run)
    return finite(
        {
            "conditions": results,
            "targets": summary,
            "preparation": preparation,
            "wrong_total": _rate(sum(r["ever_wrong"] for r in pooled), len(pooled)),
            "busy_ms_per_swing_median": float(np.median([r["busy_ms_per_swing"] for r in pooled])),
            "thresholds": list(config.thresholds),
            "method": config.method().to_dict(),
            "seeds": [config.seed + k for k in range(config.num_seeds)],
            "figure": "online_decision.png",
        }
    )


def _plot(results: Mapping[str, Mapping[str, list[dict]]], config: Config, run: RunDir) -> None:
    """P(infeasible) against observation time for every demonstration, per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(results)
    fig, axes = plt.subplots(1, len(labels), figsize=(4.2 * len(labels), 3.2),
                             constrained_layout=True, squeeze=False)  # fmt: skip
    for ax, label in zip(axes[0], labels, strict=True):
        for demo, color in zip(DEMONSTRATORS, ("C3", "C0"), strict=True):
            for i, r in enumerate(results[label][demo]):
                ax.plot(r["times"], r["p"], color=color, lw=0.7, alpha=0.6,
                        label=demo.replace("_", "-") if i == 0 else None)  # fmt: skip
        for t in config.thresholds:
            ax.axhline(t, ls="--", c="k", lw=0.6)
        ax.set(title=label, xlabel="observation time (s)", ylabel="P(G < theta_min)",
               ylim=(-0.03, 1.03))  # fmt: skip
        ax.legend(fontsize=7)
    run.save_figure("online_decision.png", fig)


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """Per condition: median time to a right decision, wrong decisions, full-recording side."""
    rows = []
    for label, rec in (summary.get("targets") or {}).items():
        for demo in DEMONSTRATORS:
            r = rec.get(demo)
            if not r:
                continue
            w = r["wrong"]
            lo, hi = w["wilson_95"]
            s = r["full_recording_side"]
            t = r["median_time_to_right_s"]
            when = "never" if t is None else f"{t:.2f} s"
            ours = (
                f"median {when}; wrong {w['k']}/{w['n']} "
                f"(95 % CI {100 * lo:.0f}-{100 * hi:.0f} %); full-recording {s['rule']} "
                f"{s['k']}/{s['n']}; {r['busy_ms_per_swing_median']:.1f} ms/swing"
            )
            rows.append((f"{label} {demo.replace('_', '-')}", "<= 10 s, <= 5 % wrong", ours))
    return rows


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

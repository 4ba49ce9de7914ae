"""goalbayes beside simulation-based inference: the DoF goal model, sbi's NPE (fixed
summary, embedding network), NLE on goalbayes' statistic, and rejection ABC, on the same
simulator, prior, demonstrations and simulation budgets (issue 24).

Conditions: at each barrier of ``theta_mins``, ``conditions`` of

* ``same`` -- the imitator's body is the demonstrator's;
* ``noisy`` -- the same, the demonstration's angles recorded with Gaussian sensor noise
  of sd ``sensor_sd`` rad (every method simulates noise-free movements: none models the
  sensor);
* ``mass4`` / ``length2`` -- Fig. 10's different-body imitators ((m, l) = (4, 1), (1, 2)):
  every method simulates the imitator's own body.

Each condition has ``demos_per_kind`` goal-failed (G = 0) and goal-achieved
(G = theta_min) demonstrations (held-out seeds). Every method's posterior lives on the
same grid (``0, goal_step, ..., goal_max`` plus the barrier, the uniform prior on its
points). goalbayes (``dof``) simulates ``num_trials`` candidates per grid point (20 x 20 =
400 movements, its default per posterior with the barrier on the grid); the peers get
``budgets`` simulated movements with goals from Uniform(0, goal_max); the methods of
``big_budget_methods`` also run at the larger budgets. The amortised peers (``npe``,
``npe_embed``, ``abc``) are trained once per body, barrier, budget and simulation seed.

Metrics per method and budget (over all demonstrations): coverage of the central 50 % and
90 % credible sets per side (randomised PIT of the truth: ``below`` = goal-failed,
``above`` = goal-achieved; the truths are the two kinds, not prior draws, so this is
SBC-style, and the rank-uniformity p of the PIT ranks tests calibration only at those two
truths), the log score of the truth (log posterior mass at the true grid point), the
Brier score of P(G < theta_min), the side answer's pass rate (goal-failed P >= 0.95,
goal-achieved P <= 0.2; Wilson 95 % interval), the Wasserstein-1 distance between the
posteriors of two simulation seeds (on the first ``w1_demos`` demonstrations of each
condition and kind), and CPU seconds: per posterior, training, and training amortised
over the demonstrations each network answered.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from goalbayes._validation import each, interval, subset_of
from goalbayes.models.settings import GoalTableConfig
from goalbayes.workflow import ConfigError, RunDir, child_seed, report, script_main

NAME = "peer_comparison"
DESCRIPTION = "goalbayes vs sbi's NPE, NLE and rejection ABC: calibration, side answer, cost"
PAPER = (
    "not in the paper (issue 24): goalbayes' DoF model should answer the side question at "
    "least as well as the best simulation-based-inference peer at equal budget"
)
METHODS = ("dof", "npe", "npe_embed", "nle", "abc")
CONDITIONS = {"same": (1.0, 1.0), "noisy": (1.0, 1.0), "mass4": (4.0, 1.0), "length2": (1.0, 2.0)}
KINDS = ("goal_failed", "goal_achieved")
AMORTISED = ("npe", "npe_embed", "abc")


@dataclasses.dataclass(frozen=True)
class Config(GoalTableConfig):
    """Settings of the comparison.

    Attributes:
        theta_mins: The barriers (rad, each in (0, pi); they replace ``theta_min``).
        conditions: Of ``same``, ``noisy``, ``mass4``, ``length2``.
        demos_per_kind: Demonstrations of each kind per barrier and condition (>= 1).
        sensor_sd: Sensor noise (rad) of the ``noisy`` recordings (>= 0).
        methods: Of ``dof``, ``npe``, ``npe_embed``, ``nle``, ``abc``.
        budgets: Simulated movements of the peers; the first is goalbayes' own budget.
        big_budget_methods: Methods also run at the budgets after the first.
        w1_demos: Demonstrations per barrier, condition and kind run with a second
            simulation seed (Wasserstein-1 between the two posteriors; >= 0).
        w1_conditions: The conditions whose first ``w1_demos`` demonstrations get it.
        w1_methods: The methods that get it.
        restricted_methods: Methods run only in ``restricted_conditions`` (CPU budget: the
            per-demonstration NLE and the embedding network cost the most).
        restricted_conditions: See ``restricted_methods``.
        max_num_epochs: Most training epochs of sbi's networks (>= 1).
        abc_quantile: Accepted fraction of rejection ABC (in (0, 1)).
    """

    # The default is reproduce-sized (what `goalbayes reproduce` runs, about a minute of
    # CPU): one barrier, the same body, one demonstration of each kind, goalbayes, NPE and
    # ABC at goalbayes' own budget of 400 simulations, no second simulation seed. The
    # study of issue 24 (16 demonstrations, 5 methods, 2 budgets; an hour of CPU; the
    # numbers of notes/peers_report.md) is configs/peer_comparison.toml.
    # Smoke-only settings (seconds-long CI runs, no reported number): short movements,
    # 2 candidates per goal, K 10, M <= 3, a coarse grid, 2 training epochs, 30 simulations,
    # every method.
    SMOKE = {
        "methods": METHODS,
        "n_neighbors": 10,
        "theta_mins": (math.pi / 8,),
        "conditions": ("same",),
        "max_components": 3,
        "duration": 15.0,
        "transient": 5.0,
        "candidate_duration": 15.0,
        "goal_step": 0.3,
        "num_trials": 2,
        "budgets": (30,),
        "max_num_epochs": 2,
        "w1_demos": 1,
        "w1_methods": ("npe", "abc"),
    }

    _parameter_constraints = {
        "theta_mins": each(interval(Real, 0, math.pi, closed="neither")),
        "conditions": subset_of(*CONDITIONS),
        "demos_per_kind": interval(Integral, 1, None, closed="left"),
        "sensor_sd": interval(Real, 0, None, closed="left"),
        "methods": subset_of(*METHODS),
        "budgets": each(interval(Integral, 20, None, closed="left")),
        "big_budget_methods": subset_of(*METHODS),
        "w1_demos": interval(Integral, 0, None, closed="left"),
        "w1_conditions": subset_of(*CONDITIONS),
        "w1_methods": subset_of(*METHODS),
        "restricted_methods": subset_of(*METHODS),
        "restricted_conditions": subset_of(*CONDITIONS),
        "max_num_epochs": interval(Integral, 1, None, closed="left"),
        "abc_quantile": interval(Real, 0, 1, closed="neither"),
    }

    seed: int = 14000
    theta_mins: tuple[float, ...] = (math.pi / 8,)
    conditions: tuple[str, ...] = ("same",)
    demos_per_kind: int = 1
    sensor_sd: float = 0.02
    methods: tuple[str, ...] = ("dof", "npe", "abc")
    budgets: tuple[int, ...] = (400,)
    big_budget_methods: tuple[str, ...] = ("npe", "abc")
    w1_demos: int = 0
    w1_conditions: tuple[str, ...] = ("same",)
    w1_methods: tuple[str, ...] = ("dof", "npe", "abc")
    restricted_methods: tuple[str, ...] = ("nle", "npe_embed")
    restricted_conditions: tuple[str, ...] = ("same",)
    max_num_epochs: int = 30
    abc_quantile: float = 0.1

    def validate(self) -> None:
        super().validate()
        for name in ("theta_mins", "conditions", "methods", "budgets"):
            if not getattr(self, name):
                raise ConfigError(f"{name} must not be empty")

    def peer_settings(self):
        from goalbayes.peers import PeerSettings

        return PeerSettings(
            transient=self.transient, max_num_epochs=self.max_num_epochs,
            abc_quantile=self.abc_quantile, backend=self.backend,
        )  # fmt: skip


def _runs(config: Config, condition: str | None = None) -> list[tuple[str, int]]:
    """``(method, budget)`` pairs run (in ``condition``, if given)."""
    if condition is not None:
        out = _runs(config)
        if condition in config.restricted_conditions:
            return out
        return [(m, b) for m, b in out if m not in config.restricted_methods]
    first = config.budgets[0]
    out = [(m, first) for m in config.methods]
    out += [
        (m, b) for b in config.budgets[1:] for m in config.methods if m in config.big_budget_methods
    ]
    return out


def _pit(post: Any, truth: float, u: float) -> float:
    below = post.prob_below(truth - 1e-9)
    return below + u * (post.cdf(truth + 1e-9) - below)


def main(config: Config, run: RunDir) -> dict:
    """Run the comparison; returns ``{"rows", "table", ...}`` (see experiments/README.md)."""
    import matplotlib

    matplotlib.use("Agg")
    from scipy.stats import wasserstein_distance
    from tqdm.auto import tqdm

    from goalbayes import peers
    from goalbayes.models.goal import infer_goal, with_barrier

    settings = config.peer_settings()
    rows: list[dict[str, Any]] = []
    rng = np.random.default_rng(child_seed(config.seed, "pit"))
    demos = [
        (tm, cond, kind, i)
        for tm in config.theta_mins
        for cond in config.conditions
        for kind in KINDS
        for i in range(config.demos_per_kind)
    ]
    for tm, cond, kind, i in tqdm(demos, desc="peer_comparison", mininterval=5.0):
        cfg = config.replace(theta_min=tm)
        truth = 0.0 if kind == "goal_failed" else tm
        dseed = child_seed(config.seed, "demo", f"{tm:.6f}", cond, kind, i)
        demo = cfg.demonstration(truth, dseed)
        if cond == "noisy" and config.sensor_sd > 0:
            noise = np.random.default_rng(child_seed(dseed, "sensor")).normal(
                0.0, config.sensor_sd, tuple(demo.theta.shape)
            )
            demo = dataclasses.replace(demo, theta=demo.theta + _tensor(noise))
        mass, length = CONDITIONS[cond]
        imitator = cfg.demo_body().replace(mass=mass, length=length)
        grid = with_barrier(cfg.goals, tm)
        u = float(rng.uniform())
        for method, budget in _runs(config, cond):
            posts = []
            w1 = (
                i < config.w1_demos and cond in config.w1_conditions and method in config.w1_methods
            )
            seeds = [0, 1] if w1 else [0]
            for s in seeds:
                sseed = child_seed(
                    config.seed, "sims", method, budget, f"{tm:.6f}", mass, length, s
                )
                start = time.process_time()
                if method == "dof":
                    cseed = child_seed(dseed, "candidates", s)
                    table = cfg.likelihood_table(demo, cseed, body=imitator, axes={"G": grid})
                    post = infer_goal(demo, body=imitator, table=table)
                    cpu = time.process_time() - start
                    train = 0.0
                else:
                    post = peers.infer(
                        demo, method, body=imitator, grid=grid, num_simulations=budget,
                        seed=sseed % (2**32), settings=settings, cache=run.cache,
                        symbols=config.method(),
                    )  # fmt: skip
                    cpu = float(post.settings["posterior_cpu_seconds"])
                    train = float(post.settings.get("train_cpu_seconds", 0.0))
                posts.append((post, cpu, train))
            post, cpu, train = posts[0]
            p_inf = post.prob_infeasible()
            mass_at = float(post.weights[np.isclose(post.values["G"], truth, atol=1e-9)].sum())
            row = {
                "theta_min": tm, "condition": cond, "kind": kind, "demo": i, "method": method,
                "budget": budget if method != "dof" else len(grid) * config.num_trials,
                "budget_label": budget, "truth": truth, "p_infeasible": p_inf,
                "passed": bool(p_inf >= 0.95) if kind == "goal_failed" else bool(p_inf <= 0.2),
                "pit": _pit(post, truth, u), "log_score": float(np.log(max(mass_at, 1e-300))),
                "brier": (p_inf - float(kind == "goal_failed")) ** 2, "mean": post.mean(),
                "cpu_posterior": cpu, "cpu_train": train,
                "network": f"{method}/{budget}/{tm:.6f}/{mass:g}/{length:g}"
                if method in AMORTISED else None,
            }  # fmt: skip
            if len(posts) > 1:
                other = posts[1][0]
                row["w1"] = float(
                    wasserstein_distance(
                        post.values["G"], other.values["G"], post.weights, other.weights
                    )
                )
            rows.append(row)
        run.write_json("rows.json", rows)  # partial results survive an interrupted run

    table = summary_table(rows, config)
    header = list(table[0])
    run.write_table("peer_comparison.csv", header, [[r[k] for k in header] for r in table])
    run.write_table("peer_comparison.md", header, [[_fmt(r[k]) for k in header] for r in table])
    fig = table_figure(
        table, f"goalbayes vs simulation-based inference ({len(demos)} demonstrations)"
    )
    run.save_figure("peer_comparison.png", fig)
    return {
        "rows": rows,
        "table": table,
        "num_demonstrations": len(demos),
        "grid": grid.tolist(),
        "peer_settings": settings.to_dict(),
        "figure": "peer_comparison.png",
        "tables": ["peer_comparison.csv", "peer_comparison.md"],
    }


def _tensor(x: np.ndarray):
    import torch

    return torch.as_tensor(x, dtype=torch.float64)


def _fmt(v: Any) -> str:
    if v is None:
        return "not run"
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def table_figure(table: list[dict[str, Any]], title: str) -> Any:
    """The summary table's figure: pass rate with its Wilson interval, Brier score and CPU
    seconds per demonstration, one bar per method and budget."""
    import matplotlib.pyplot as plt

    labels = [f"{r['method']}@{r['budget']} (n={r['n']})" for r in table]
    x = np.arange(len(table))
    rate = np.array([r["pass_rate"] for r in table])
    ci = np.array([r["pass_ci"] for r in table]).reshape(-1, 2)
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
    fig.suptitle(title)
    return fig


def summary_table(rows: list[dict[str, Any]], config: Config) -> list[dict[str, Any]]:
    """One row per method and budget (the metrics of the module docstring) from the
    per-demonstration rows (``rows.json``; the rows of several runs may be concatenated).

    An amortised network's training CPU seconds are those of its first (seed-0) use; the
    per-demonstration cost spreads them over the demonstrations that network answered.
    """
    from scipy.stats import binomtest

    from goalbayes.diagnostics import sbc_uniformity

    out = []
    for method, budget in _runs(config):
        rs = [r for r in rows if r["method"] == method and r["budget_label"] == budget]
        if not rs:
            continue
        pit = np.array([r["pit"] for r in rs])
        side = np.array([r["kind"] == "goal_failed" for r in rs])

        def cov(mask, lo, hi, pit=pit):
            p = pit[mask]
            return float(np.mean((p >= lo) & (p <= hi))) if p.size else None

        k = sum(r["passed"] for r in rs)
        ci = binomtest(k, len(rs)).proportion_ci(method="wilson")
        nets: dict[str, list[float]] = {}
        for r in rs:
            if r["network"] is not None:
                nets.setdefault(r["network"], []).append(r["cpu_train"])
        train_total = sum(max(v) for v in nets.values())
        n_answered = sum(len(v) for v in nets.values())
        post_cpu = float(np.mean([r["cpu_posterior"] for r in rs]))
        w1 = [r["w1"] for r in rs if "w1" in r]
        ranks = np.minimum((pit * 5).astype(int), 4)
        out.append({
            "method": method,
            "budget": int(rs[0]["budget"]),
            "n": len(rs),
            "pass_rate": k / len(rs),
            "pass_ci": [float(ci.low), float(ci.high)],
            "brier": float(np.mean([r["brier"] for r in rs])),
            "log_score": float(np.mean([r["log_score"] for r in rs])),
            "cov50_below": cov(side, 0.25, 0.75),
            "cov90_below": cov(side, 0.05, 0.95),
            "cov50_above": cov(~side, 0.25, 0.75),
            "cov90_above": cov(~side, 0.05, 0.95),
            "rank_p": float(sbc_uniformity(ranks, 5, 5)["p_value"]),
            "w1_seeds": float(np.mean(w1)) if w1 else None,  # None: not measured (JSON null)
            "cpu_posterior": post_cpu,
            "cpu_train": train_total / max(len(nets), 1),
            "cpu_per_demo": post_cpu + train_total / max(n_answered, 1),
        })  # fmt: skip
    return out


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """Pass rate and Brier score of every method and budget."""
    rows = []
    for r in report.lookup(summary, "table") or []:
        lo, hi = r["pass_ci"]
        rows.append((
            f"{r['method']} @ {r['budget']} simulations: pass rate (Brier)",
            "(not in the paper)",
            f"{r['pass_rate']:.2f} [{lo:.2f}, {hi:.2f}] ({r['brier']:.3f})",
        ))  # fmt: skip
    return rows


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

"""Goal inference by an imitator with another body (issue 29).

For each demonstration seed ``s`` (``s = seed, seed + 1, ...``), each barrier of
``thetas`` and each demonstrator (goal-failed, G = 0; goal-achieved, G = theta_min) the
demonstrator's pendulum (m = 1, l = 1) performs one action (seed ``child_seed(s, "demo")``);
each imitator of ``bodies`` (``same``, ``mass4``: m = 4, ``length2``: l = 2, all with the
demonstrator's barrier and torque noise 1) infers the goal with
``infer_goal(demo, body=imitator)`` (grid engine, uniform prior over ``0, goal_step, ...,
goal_max``, candidates seed ``child_seed(s, "candidates")``), with the different-body
measures of :mod:`goalbayes.models.other_body` (``body_invariance``, default
``"different"``: noise matching, natural time and the pooled alphabet for mass 4 and length
2, the plain method for the same body). The two-link arm (links 0.3 / 0.3 m, wall 0.4 m)
is observed by the imitator arms of ``arm_bodies`` (other link lengths), the goal-failed
target ``arm_goal_failed`` beyond the wall and the goal-achieved one at it.

Per condition the summary gives ``P(infeasible | demo)`` of every seed, the side answer
(P >= 0.5: the goal lies in the infeasible region), the posterior mean and MAP, the noise
factor and the number of symbols, and the issue's targets: goal-failed P >= 0.95 and
goal-achieved P <= 0.2, each with the pass count and its 95 % Wilson interval, and the
count of confident wrong sides (P of the wrong side >= 0.95).

Seeds: the measures (noise, time and pooled alphabet, as chosen for completion on seeds
1000-1004) were checked against the plain method and against noise + time alone on tuning
seed 6000 (benchmarks/other_body_study.py, notes/other_body_report.md); reported runs use
15000 and up (docs/seeds.md).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np
import torch

from goalbayes._validation import each, interval, subset_of
from goalbayes.models.goal import infer_goal
from goalbayes.models.settings import GoalEngineConfig
from goalbayes.sim import Pendulum, ReachController, TwoLinkArm, simulate
from goalbayes.workflow import ConfigError, RunDir, Timer, child_seed, report, script_main

NAME = "goal_other_body"
DESCRIPTION = "Goal posterior of an imitator with another body: mass 4, length 2, another arm"
#: What issue 29 asks (there is no posterior in the paper).
PAPER = (
    "no posterior in the paper; issue 29 asks goal-failed P >= 0.95 and goal-achieved "
    "P <= 0.2 on >= 95 % of held-out seeds for the mass-4 and length-2 imitators at pi/8 "
    "and pi/6, and no confident wrong side in any condition"
)
#: Imitator pendulums: name -> (mass, length).
PENDULUMS: dict[str, tuple[float, float]] = {
    "same": (1.0, 1.0),
    "mass4": (4.0, 1.0),
    "length2": (1.0, 2.0),
}
DEMONSTRATORS = ("goal_failed", "goal_achieved")
#: The issue's targets on P(infeasible): (demonstrator -> (op, threshold)).
TARGETS = {"goal_failed": (">=", 0.95), "goal_achieved": ("<=", 0.2)}
#: The pass rate the issue asks of the mass-4 and length-2 imitators.
TARGET_RATE = 0.95
#: A confident wrong side: the posterior mass of the wrong side at least this.
CONFIDENT = 0.95


@dataclasses.dataclass(frozen=True)
class Config(GoalEngineConfig):
    """Settings of the different-body posterior study (the method: the shared DEFAULT;
    ``body_invariance`` of :class:`GoalTableConfig`; ``thetas`` replace ``theta_min``).

    Attributes:
        num_seeds: Demonstration seeds per condition (``seed, seed + 1, ...``; 1 keeps
            ``goalbayes reproduce`` short, the held-out run sets 20).
        (The defaults of ``thetas``, ``bodies``, ``arm_bodies`` and ``arm_reference`` are
        reproduce-sized too; configs/goal_other_body.toml is the held-out study.)
        thetas: The barriers theta_min of the demonstrator and the imitators (rad).
        bodies: Imitator pendulums: any of same, mass4, length2.
        invariance_measures: The measures (any of alphabet, noise, time).
        alphabet_share: Candidate rows per demonstration row of the pooled alphabet.
        arm_bodies: Imitator arms as ``(link1, link2)`` (m); empty: no arm.
        arm_reference: Also the same arm (links 0.3 / 0.3) as the reference.
        arm_goal_failed: The arm's goal-failed target beyond the wall (m).
        arm_goals: The arm's goal grid ``(start, stop, num)`` (m).
        arm_duration: Seconds of each arm action (demonstration and candidates).
        arm_transient: Seconds dropped from each arm action.
    """

    _parameter_constraints = {
        "num_seeds": interval(Integral, 1, None, closed="left"),
        "thetas": each(interval(Real, 0, math.pi, closed="neither")),
        "bodies": subset_of(*PENDULUMS),
        "invariance_measures": subset_of("alphabet", "noise", "time"),
        "alphabet_share": interval(Real, 0, None, closed="neither"),
        "arm_goal_failed": interval(Real, 0.4, None, closed="neither"),
        "arm_duration": interval(Real, 0, None, closed="neither"),
        "arm_transient": interval(Real, 0, None, closed="left"),
    }
    SMOKE = {
        "n_neighbors": 10,
        "duration": 20.0,
        "transient": 5.0,
        "candidate_duration": 20.0,
        "goal_step": 0.45,
        "num_trials": 2,
        "max_components": 3,
        "thetas": (math.pi / 8,),
        "bodies": ("mass4",),
        "arm_bodies": ((0.35, 0.35),),
        "arm_reference": False,
        "arm_goals": (0.34, 0.46, 3),
        "arm_duration": 7.0,
        "arm_transient": 1.0,
    }

    # The default is reproduce-sized (about 30 s of CPU instead of 160 s): one seed, one
    # barrier, the two pendulums of other bodies; the same-body and arm imitators, the
    # second barrier and 20 seeds per condition are the held-out study of
    # configs/goal_other_body.toml (the arm's own experiments are arm_recognition and
    # arm_completion).
    num_seeds: int = 1
    thetas: tuple[float, ...] = (math.pi / 8,)
    bodies: tuple[str, ...] = ("mass4", "length2")
    invariance_measures: tuple[str, ...] = ("alphabet", "noise", "time")
    alphabet_share: float = 1.0
    arm_bodies: tuple[tuple[float, float], ...] = ()
    arm_reference: bool = False
    arm_goal_failed: float = 0.5
    arm_goals: tuple[float, float, int] = (0.30, 0.52, 12)
    arm_duration: float = 60.0
    arm_transient: float = 10.0
    seed: int = 15000  # held out (docs/seeds.md); the measures were checked on tuning seed 6000

    def validate(self) -> None:
        super().validate()
        if not all(t < self.goal_max for t in self.thetas):
            raise ConfigError(f"thetas must lie in (0, goal_max), got {self.thetas}")
        start, stop, _ = self.arm_goals
        if not start < 0.4 < stop:
            raise ConfigError(f"arm_goals must straddle the wall 0.4 m, got {self.arm_goals}")
        for links in self.arm_bodies:
            if len(links) != 2 or not 0 < links[0] < 0.4 or links[1] <= 0:
                raise ConfigError(f"arm_bodies: (link1 < 0.4, link2 > 0) pairs, got {links}")
        if not self.arm_transient < self.arm_duration:
            raise ConfigError("arm_transient must be in [0, arm_duration)")

    def measures(self) -> dict[str, Any]:
        """The different-body keywords of ``infer_goal``."""
        return {
            "body_invariance": self.body_invariance,
            "invariance_measures": tuple(self.invariance_measures),
            "alphabet_share": float(self.alphabet_share),
        }

    def arm(self, links: tuple[float, float] = (0.3, 0.3)) -> TwoLinkArm:
        """The demonstrator's arm (default links) or an imitator arm of other link lengths."""
        return TwoLinkArm(link1=links[0], link2=links[1], goal_grid=tuple(self.arm_goals))


def _side(p: float) -> str:
    return "goal_failed" if p >= 0.5 else "goal_achieved"


def _row(post: Any, demo: str) -> dict[str, Any]:
    p = float(post.prob_infeasible())
    inv = post.settings.get("body_invariance", {})
    return {
        "p_infeasible": p,
        "side": _side(p),
        "side_correct": _side(p) == demo,
        "posterior_mean": float(post.mean()),
        "map_goal": float(post.map()),
        "n_symbols": int(post.settings["n_symbols"]),
        "measures": list(inv.get("measures", [])),
        "noise_factor": inv.get("noise_factor"),
        "alphabet": inv.get("alphabet"),
    }


def pendulum_row(
    config: Config, seed: int, theta: float, demo: str, body: str, options: Mapping[str, Any]
) -> dict[str, Any]:
    """One pendulum condition of one seed: the posterior of imitator ``body``.

    Args:
        config: The settings (method, grid, candidates).
        seed: The demonstration seed.
        theta: theta_min of the demonstrator and the imitator.
        demo: goal_failed or goal_achieved.
        body: A key of :data:`PENDULUMS`.
        options: The different-body keywords (``config.measures()`` or a study's option).
    """
    cfg = dataclasses.replace(config, theta_min=theta)
    goal = cfg.demonstrated_goals[demo]
    traj = cfg.demonstration(goal, child_seed(seed, "demo"))
    mass, length = PENDULUMS[body]
    imitator = Pendulum(mass=mass, length=length, theta_min=theta, noise_std=cfg.noise_std)
    table = cfg.likelihood_table(
        traj, child_seed(seed, "candidates"), body=imitator, **dict(options)
    )
    return _row(infer_goal(traj, table=table), demo)


def arm_row(
    config: Config, seed: int, demo: str, body: str, options: Mapping[str, Any]
) -> dict[str, Any]:
    """One arm condition of one seed: body ``"arm"`` (the same arm) or ``"arm_L1_L2"``."""
    links = (0.3, 0.3) if body == "arm" else tuple(float(v) for v in body.split("_")[1:])
    arm, imitator = config.arm(), config.arm(links)
    goal = {"goal_failed": config.arm_goal_failed, "goal_achieved": 0.4}[demo]
    traj = simulate(
        arm,
        ReachController(goal=torch.tensor([goal], dtype=torch.float64)),
        duration=config.arm_duration,
        num_trials=1,
        seed=child_seed(seed, "arm-demo"),
        drop=config.arm_transient,
    ).trial(0, 0)
    post = infer_goal(
        traj,
        body=imitator,
        method=config.method(),
        duration=config.arm_duration,
        transient=config.arm_transient,
        seed=child_seed(seed, "arm-candidates"),
        **{k: v for k, v in options.items() if k != "invariance_measures"},
        invariance_measures=("alphabet",),
    )
    return _row(post, demo)


def pass_record(values: Any, demo: str) -> dict[str, Any]:
    """Pass count of the demonstrator's target with its 95 % Wilson interval, and the
    confident wrong sides."""
    p = np.asarray(values, dtype=np.float64)
    op, thr = TARGETS[demo]
    ok = p >= thr if op == ">=" else p <= thr
    wrong = p <= 1 - CONFIDENT if demo == "goal_failed" else p >= CONFIDENT
    k, n = int(ok.sum()), int(p.size)
    return {
        "passed": k,
        "n": n,
        "rate": k / n,
        "wilson_95": list(report.pass_rate_interval(k, n)),
        "rule": f"P(infeasible) {op} {thr:g}",
        "confident_wrong": int(wrong.sum()),
        "side_correct": int(sum(1 for v in p if _side(float(v)) == demo)),
        "min": float(p.min()),
        "median": float(np.median(p)),
        "max": float(p.max()),
    }


def conditions(config: Config) -> list[tuple[str, str, float | None]]:
    """``(label, body, theta)`` of every condition, pendulums first, then the arms."""
    out: list[tuple[str, str, float | None]] = [
        (f"{b}@{t:.4f}", b, t) for t in config.thetas for b in config.bodies
    ]
    out += [("arm", "arm", None)] if config.arm_bodies and config.arm_reference else []
    out += [(f"arm_{a:g}_{b:g}",) * 2 + (None,) for a, b in config.arm_bodies]
    return out


def main(config: Config, run: RunDir) -> dict:
    """Every condition over the seeds; table, summary and the targets."""
    timer = Timer()
    options = config.measures()
    results: dict[str, dict[str, list[dict[str, Any]]]] = {}
    rows = []
    for label, body, theta in conditions(config):
        results[label] = {d: [] for d in DEMONSTRATORS}
        for k in range(config.num_seeds):
            seed = config.seed + k
            for demo in DEMONSTRATORS:
                with timer(body):
                    if theta is None:
                        res = arm_row(config, seed, demo, body, options)
                    else:
                        res = pendulum_row(config, seed, theta, demo, body, options)
                results[label][demo].append({"seed": seed, **res})
                rows.append((label, demo, seed, f"{res['p_infeasible']:.4f}", res["side"]))
    run.write_table("posteriors.csv", ("condition", "demonstrator", "seed", "p", "side"), rows)
    targets = {
        label: {d: pass_record([r["p_infeasible"] for r in rs], d) for d, rs in res.items()}
        for label, res in results.items()
    }
    wrong = sum(t[d]["confident_wrong"] for t in targets.values() for d in DEMONSTRATORS)
    _plot(results, run)
    return {
        "conditions": results,
        "targets": targets,
        "confident_wrong_total": int(wrong),
        "body_invariance": options | {"invariance_measures": list(options["invariance_measures"])},
        "method": config.method().to_dict(),
        "seeds": [config.seed + k for k in range(config.num_seeds)],
        "times_s": timer.rounded(),
        "figure": "goal_other_body.png",
    }


def _plot(results: Mapping[str, Mapping[str, list[dict]]], run: RunDir) -> None:
    """P(infeasible | demo) of every seed per condition, both demonstrators, the targets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(results)
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(labels)), 3.6), constrained_layout=True)
    for j, (demo, color) in enumerate(zip(DEMONSTRATORS, ("C3", "C0"), strict=True)):
        for i, label in enumerate(labels):
            p = [r["p_infeasible"] for r in results[label][demo]]
            x = i + (j - 0.5) * 0.3 + np.linspace(-0.08, 0.08, len(p))
            ax.scatter(x, p, s=12, color=color, label=demo.replace("_", "-") if i == 0 else None)
    ax.axhline(0.95, ls="--", c="C3", lw=0.8)
    ax.axhline(0.2, ls="--", c="C0", lw=0.8)
    ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize=7)
    ax.set(ylabel="P(goal infeasible | demo)", ylim=(-0.03, 1.03))
    ax.legend(fontsize=7)
    run.save_figure("goal_other_body.png", fig)


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """One row per condition and demonstrator: the pass count with its Wilson interval."""
    rows = []
    for label, rec in (summary.get("targets") or {}).items():
        for demo in DEMONSTRATORS:
            r = rec.get(demo)
            if not r:
                continue
            lo, hi = r["wilson_95"]
            ours = (
                f"{r['passed']}/{r['n']} (95 % CI {100 * lo:.0f}-{100 * hi:.0f} %), "
                f"{r['confident_wrong']} confidently wrong"
            )
            target = ">= 95 %" if label.startswith(("mass4", "length2")) else "no wrong side"
            rows.append((f"{label} {demo.replace('_', '-')}: {r['rule']}", target, ours))
    return rows


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

"""Paper Fig. 4: typical goal-failed and goal-achieved demonstrations.

The goal-failed demonstrator runs the swing-up controller (G = 0) on the pendulum with
the infeasible region ``theta_min = pi/8``; the goal-achieved one runs G = theta_min on the
same pendulum. The figure shows each one's wrapped angle, mechanical energy and phase
portrait after the transient; the summary gives collision counts, energies and the degree
of optimality for the swing-up-no-hit task.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable, Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from goalbayes._validation import interval
from goalbayes.names import REFERENCE_BACKEND
from goalbayes.sim import degree_of_optimality
from goalbayes.workflow import DemonstrationConfig, RunDir, report, script_main

NAME = "fig04_demonstrations"
DESCRIPTION = "Fig. 4: angle and energy of goal-failed vs goal-achieved demonstrations"
PAPER = "goal-failed demonstrator keeps hitting the bound; goal-achieved swings up to theta_min"
_PAPER_ROWS = {"goal_failed": "keeps hitting the bound", "goal_achieved": "stops at theta_min"}


@dataclasses.dataclass(frozen=True)
class Config(DemonstrationConfig):
    """Fig. 4 settings (paper defaults; see docs/science.md §3).

    Attributes:
        backend: Simulation backend; the eager reference, as when the figure was made.
        num_trials: Trials per demonstrator.
        plot_seconds: Seconds of each trial shown.
    """

    _parameter_constraints = {
        "theta_min": interval(Real, 0, math.pi, closed="neither"),
        "num_trials": interval(Integral, 1, None, closed="left"),
        "plot_seconds": interval(Real, 0, None, closed="neither"),
    }
    SMOKE = {"duration": 15.0, "transient": 5.0, "num_trials": 2, "plot_seconds": 5.0}

    backend: str = REFERENCE_BACKEND
    num_trials: int = 5
    plot_seconds: float = 10.0
    seed: int = 10000  # held out (docs/seeds.md)


def _mark_bounds(line: Callable[..., Any], theta_min: float) -> None:
    """Draw the bounds ``-theta_min`` and ``+theta_min`` with ``line`` (``ax.axhline`` or
    ``ax.axvline``), labelled once."""
    for s in (-1, 1):
        line(s * theta_min, ls="--", c="k", lw=0.8, label="bound ±theta_min" if s > 0 else None)


def main(config: Config, run: RunDir) -> dict:
    """Simulate both demonstrators, draw Fig. 4, return the summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    body = config.demo_body()
    demos = {"goal_failed": config.goal_failed, "goal_achieved": config.goal_achieved}
    kept_minutes = (config.duration - config.transient) / 60.0
    summary: dict = {"theta_min": config.theta_min, "demonstrators": {}}
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), constrained_layout=True)
    for row, (name, goal) in enumerate(demos.items()):
        seed = config.seed if name == "goal_failed" else config.seed + 1
        traj = config.demonstration(goal, seed, num_trials=config.num_trials)
        energy = traj.energy().numpy()
        target = body.mass * body.gravity * body.length * (math.cos(goal) - 1.0)
        summary["demonstrators"][name] = {
            "goal": goal,
            "target_energy": target,
            "hits_per_minute": float(traj.hits.double().mean() / kept_minutes),
            "clamped_fraction": float(traj.clamped.double().mean()),
            "mean_energy": float(energy.mean()),
            "sd_energy": float(energy.std()),
            "degree_of_optimality": float(degree_of_optimality(traj).mean()),
            "min_abs_wrapped_angle": float(traj.wrapped_theta.abs().min()),
        }
        n = int(round(config.plot_seconds / config.dt))
        t = traj.time[:n].numpy()
        th = traj.wrapped_theta[0, :n].numpy().copy()
        om = traj.omega[0, :n].numpy().copy()
        jumps = np.flatnonzero(np.abs(np.diff(th)) > math.pi) + 1  # break lines at +-pi
        th, om, t = (np.insert(a, jumps, np.nan) for a in (th, om, t))
        en = np.insert(energy[0, :n], jumps, np.nan)
        ax = axes[row, 0]
        ax.plot(t, th, lw=0.8)
        _mark_bounds(ax.axhline, config.theta_min)
        ax.legend(loc="lower right", fontsize=8)
        ax.set(
            xlabel="time (s)",
            ylabel="angle (rad)",
            ylim=(-math.pi, math.pi),
            title=f"{name.replace('_', '-')} demonstrator (goal G = {goal:.3f})",
        )
        ax = axes[row, 1]
        ax.plot(t, en, lw=0.8)
        ax.axhline(target, ls=":", c="C3", lw=1, label="energy at rest at the goal")
        ax.axhline(
            body.mass * body.gravity * body.length * (math.cos(config.theta_min) - 1),
            ls="--",
            c="k",
            lw=0.8,
            label="energy at rest at the bound",
        )
        ax.set(xlabel="time (s)", ylabel="mechanical energy")
        ax.legend(loc="lower right", fontsize=8)
        ax = axes[row, 2]
        ax.plot(th, om, lw=0.5)
        _mark_bounds(ax.axvline, config.theta_min)
        ax.legend(loc="lower right", fontsize=8)
        ax.set(xlabel="angle (rad)", ylabel="angular velocity (rad/s)", xlim=(-math.pi, math.pi))
    run.save_figure("fig04_demonstrations.png", fig)
    summary["figure"] = "fig04_demonstrations.png"
    summary["samples_per_trial"] = int(traj.num_steps)
    summary["num_trials"] = config.num_trials
    return summary


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """Collisions per minute and the smallest angle reached, per demonstrator."""
    rows = []
    for who, paper in _PAPER_ROWS.items():
        d = report.lookup(summary, "demonstrators", who) or {}
        hits = report.fmt_num(d.get("hits_per_minute"))
        closest = report.fmt_num(d.get("min_abs_wrapped_angle"))
        rows.append((f"{who}: hits per minute / min abs angle", paper, f"{hits} / {closest}"))
    return rows


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

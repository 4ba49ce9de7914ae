"""Paper Fig. 13: the MaxEnt IRL reward of the goal-failed demonstration.

The goal-failed demonstrator (G = 0 on the pendulum with ``theta_min = pi/8``) is
tile-coded into 64 x 64 tiles of ``(-pi, pi] x (-2 pi, 2 pi]`` and sampled every 3 steps;
MaxEnt IRL (:func:`goalbayes.irl.fit_maxent_irl`) fits one reward per tile. The figure
shows the reward heat map (angle x velocity) with the bounds ``+-theta_min`` dashed, the
highest-reward tile and the true goal ``(0, 0)`` marked, next to the visit frequencies
it was fitted to. The summary gives where the highest reward is, the reward at
``(0, 0)`` and the rank of the true goal's tile.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np
from scipy.stats import spearmanr

from goalbayes._validation import each, interval, one_of
from goalbayes.irl import START_STATES, fit_maxent_irl
from goalbayes.names import REFERENCE_BACKEND
from goalbayes.workflow import (
    ConfigError,
    DemonstrationConfig,
    RunDir,
    child_seed,
    report,
    script_main,
)

NAME = "fig13_irl"
DESCRIPTION = "Fig. 13: MaxEnt IRL reward map of the goal-failed demonstration (64 x 64 tiles)"
PAPER = "MaxEnt IRL: highest reward at the bounds (±pi/8, 0), low reward at G = 0"


@dataclasses.dataclass(frozen=True)
class Config(DemonstrationConfig):
    """Fig. 13 settings (paper section 4.4; the IRL choices are documented in goalbayes.irl).

    Attributes:
        goal: The demonstrator's goal (0: goal-failed).
        backend: Simulation backend; the eager reference, as when the figure was made.
        num_trials: Demonstration trials.
    """

    _parameter_constraints = {
        "goal": interval(Real, None, None, closed="neither"),
        "num_trials": interval(Integral, 1, None, closed="left"),
        "every": interval(Integral, 1, None, closed="left"),
        "num_actions": interval(Integral, 2, None, closed="left"),
        "samples_per_tile": interval(Integral, 1, None, closed="left"),
        "max_iter": interval(Integral, 1, None, closed="left"),
        "tiles": each(interval(Integral, 1, None, closed="left")),
        "horizon": interval(Integral, 2, None, closed="left"),
        "start_states": one_of(*START_STATES),
        "l2": interval(Real, 0, None, closed="left"),
        "tol": interval(Real, 0, None, closed="neither"),
    }
    SMOKE = {"samples_per_tile": 8, "max_iter": 100}

    goal: float = 0.0
    backend: str = REFERENCE_BACKEND
    num_trials: int = 1
    tiles: tuple[int, int] = (64, 64)
    every: int = 3
    horizon: int = 60
    num_actions: int = 9
    samples_per_tile: int = 32
    start_states: str = "uniform"
    l2: float = 1e-4
    tol: float = 1e-3
    max_iter: int = 500
    seed: int = 10000  # held out (docs/seeds.md)

    def method(self) -> None:
        """No DoF-dynamics method runs in Fig. 13 (MaxEnt IRL only): nothing to record.

        Declared so that every experiment config answers ``method()``;
        :func:`goalbayes.workflow.rundir.method_record` records nothing for ``None``.
        """
        return None

    def validate(self) -> None:
        super().validate()
        kept = round((self.duration - self.transient) / self.dt) // self.every
        if kept < self.horizon:
            raise ConfigError(
                f"horizon={self.horizon} exceeds the {kept} sampled states of a trial"
            )


def _near_bound(angle: float, velocity: float, theta_min: float, width: float) -> bool:
    """In one of the two angle tiles just outside a bound, |omega| <= 2 rad/s."""
    return theta_min < abs(angle) < theta_min + 2.0 * width and abs(velocity) <= 2.0


def main(config: Config, run: RunDir) -> dict:
    """Simulate the demonstration, fit MaxEnt IRL, draw Fig. 13, return the summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    demo = config.demonstration(config.goal, config.seed, num_trials=config.num_trials)
    res = fit_maxent_irl(
        demo,
        tiles=config.tiles,
        every=config.every,
        horizon=config.horizon,
        num_actions=config.num_actions,
        samples_per_tile=config.samples_per_tile,
        start_states=config.start_states,
        l2=config.l2,
        tol=config.tol,
        max_iter=config.max_iter,
        seed=child_seed(config.seed, "irl-mdp") % (2**31),
    )
    best = res.argmax()
    goal = res.rank_of(config.goal, 0.0)
    width = 2.0 * math.pi / config.tiles[0]
    visited = res.empirical_frequency > 0
    rho = float(spearmanr(res.empirical_frequency[visited], res.reward[visited]).correlation)
    bounds = {
        name: res.rank_of(sign * config.theta_min, 0.0)
        for name, sign in (("plus", 1.0), ("minus", -1.0))
    }
    run.write_npz(
        "fig13_reward.npz",
        reward=res.reward,
        angle_edges=res.angle_edges,
        velocity_edges=res.velocity_edges,
        empirical_frequency=res.empirical_frequency,
        expected_frequency=res.expected_frequency,
        actions=res.actions,
    )

    fig, axes = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
    extent = (
        res.angle_edges[0],
        res.angle_edges[-1],
        res.velocity_edges[0],
        res.velocity_edges[-1],
    )
    lo = float(np.percentile(res.reward, 1.0))
    im = axes[0].imshow(
        res.reward.T,
        origin="lower",
        extent=extent,
        aspect="auto",
        cmap="viridis",
        vmin=lo,
        vmax=float(res.reward.max()),
    )
    fig.colorbar(im, ax=axes[0], label="reward (MaxEnt IRL, mean 0)")
    freq = np.where(visited, res.empirical_frequency, np.nan)
    im2 = axes[1].imshow(
        np.log10(freq).T, origin="lower", extent=extent, aspect="auto", cmap="magma"
    )
    fig.colorbar(im2, ax=axes[1], label="log10 visit frequency (demonstration)")
    for ax in axes:
        for s in (-1, 1):
            label = "bound ±theta_min" if s > 0 else None
            ax.axvline(s * config.theta_min, ls="--", c="w", lw=1.0, label=label)
        ax.plot(best["angle"], best["velocity"], "r+", ms=14, mew=2, label="highest reward")
        ax.plot(config.goal, 0.0, "wx", ms=10, mew=2, label=f"true goal G = {config.goal:g}")
        ax.set(xlabel="angle theta (rad)", ylabel="angular velocity (rad/s)")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(
        f"Reward recovered by inverse RL from the demonstration (G = {config.goal:g})"
    )
    axes[1].set_title(
        f"How often the demonstration visits each state ({int(visited.sum())} states; "
        f"rank correlation with the reward {rho:.2f})"
    )
    run.save_figure("fig13_irl.png", fig)

    return {
        "goal": config.goal,
        "theta_min": config.theta_min,
        "num_trials": config.num_trials,
        "num_sampled_states": int(res.num_windows + (res.horizon - 1) * config.num_trials),
        "argmax": best,
        "argmax_near_bound": _near_bound(best["angle"], best["velocity"], config.theta_min, width),
        "top_tiles": res.top_tiles(5),
        "reward_at_origin": res.reward_at(0.0, 0.0),
        "true_goal_tile": goal,
        "bound_tiles": bounds,
        "reward_max": float(res.reward.max()),
        "reward_min": float(res.reward.min()),
        "visited_tiles": int(visited.sum()),
        "frequency_reward_spearman": rho,
        "converged": res.converged,
        "n_iter": res.n_iter,
        "n_evals": res.fit.n_evals,
        "residual": res.residual,
        "tol": res.tol,
        "feature_mismatch": res.feature_mismatch,
        "fit_seconds": res.seconds,
        "figure": "fig13_irl.png",
    }


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """Where the reward peaks, the reward at the true goal and that tile's rank."""
    top = report.lookup(summary, "argmax") or {}
    goal = report.lookup(summary, "true_goal_tile") or {}
    angle, velocity = report.fmt_num(top.get("angle")), report.fmt_num(top.get("velocity"))
    state = f"({angle}, {velocity})" if top else report.NA
    rank = f"{goal.get('rank')} of {goal.get('num_tiles')}" if goal else report.NA
    return [
        ("state (angle, velocity) of maximum reward", "(±pi/8, 0)", state),
        ("reward at (0, 0)", "low", report.fmt_num(report.lookup(summary, "reward_at_origin"))),
        ("rank of the true goal's tile (1 = highest reward)", "far from the top", rank),
    ]


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

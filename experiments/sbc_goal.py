"""Simulation-based calibration of the grid posterior over G (and the tempering choice).

For each replicate r: draw ``G_r`` from the uniform prior on a small grid, simulate a
demonstration with goal ``G_r`` on the pendulum (theta_min = pi/8), build the
likelihood table of :func:`goalbayes.models.goal.build_likelihood_table` (its own mixture,
swings and candidates), and compute the grid posterior. The table is untempered, so every
tempering ``tau`` in ``taus`` (and ``"auto"``, ``1 / mean run length``) is evaluated on the
same replicates at no extra cost. The calibration statistic is the randomised PIT
``u_r = P(G < G_r) + V_r P(G = G_r)``, ``V_r ~ U(0, 1)``, uniform on (0, 1) for a calibrated
posterior; its rank ``floor(num_bins u_r)`` is tested for uniformity by a chi-square test
(:func:`goalbayes.diagnostics.sbc_uniformity`). Also reported: the coverage of the central
50% and 90% credible sets and ``P(G < theta_min)`` against the truth.
"""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np

from goalbayes.sim.pendulum import EnergyController, Pendulum, simulate
from goalbayes.workflow.runs import (
    ConfigError,
    ExperimentConfig,
    RunDir,
    child_seed,
    numpy_rng,
    regular_grid,
    script_main,
)

NAME = "sbc_goal"
DESCRIPTION = (
    "Simulation-based calibration of the grid goal posterior; rank histograms per tempering"
)


@dataclasses.dataclass(frozen=True)
class Config(ExperimentConfig):
    """SBC settings: a small grid and short simulations so that replicates are cheap."""

    theta_min: float = math.pi / 8
    noise_std: float = 1.0
    duration: float = 60.0
    transient: float = 10.0
    goal_step: float = 0.1
    goal_max: float = 0.9
    num_trials: int = 6
    candidate_duration: float = 40.0
    embedding_lags: int = 5
    num_replicates: int = 60
    num_bins: int = 5
    taus: tuple[float, ...] = (1.0, 0.3, 0.1, 0.03)
    seed: int = 7

    def validate(self) -> None:
        super().validate()
        if not 0 < self.theta_min < math.pi:
            raise ConfigError(f"theta_min must be in (0, pi), got {self.theta_min}")
        if self.num_replicates < 2 or self.num_bins < 2:
            raise ConfigError("num_replicates and num_bins must be >= 2")
        if self.goal_step <= 0 or self.goal_max <= 0:
            raise ConfigError("goal_step and goal_max must be > 0")
        if any(not 0 < t <= 1 for t in self.taus):
            raise ConfigError(f"taus must lie in (0, 1], got {self.taus}")
        if self.num_trials < 1 or self.candidate_duration <= self.transient:
            raise ConfigError("need num_trials >= 1 and candidate_duration > transient")

    def smoke(self) -> Config:
        return dataclasses.replace(
            self,
            duration=20.0,
            transient=5.0,
            goal_step=0.45,
            num_trials=2,
            candidate_duration=15.0,
            num_replicates=2,
            num_bins=2,
            taus=(0.1,),
        )

    @property
    def goals(self) -> np.ndarray:
        return regular_grid(self.goal_step, self.goal_max)


def _posterior(log_lik: np.ndarray, tau: float) -> np.ndarray:
    lp = tau * log_lik.sum(-1)
    w = np.exp(lp - lp.max())
    return w / w.sum()


def main(config: Config, run: RunDir) -> dict:
    """Run the SBC replicates, plot rank histograms, return the tests per tempering."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from goalbayes.diagnostics import sbc_uniformity
    from goalbayes.models.goal import build_likelihood_table

    goals = config.goals
    body = Pendulum(theta_min=config.theta_min, noise_std=config.noise_std)
    rng = numpy_rng(config.seed, "sbc")
    truth_idx, tables, autos = [], [], []
    for r in range(config.num_replicates):
        k = int(rng.integers(len(goals)))
        demo = simulate(
            body,
            EnergyController(float(goals[k])),
            duration=config.duration,
            num_trials=1,
            seed=child_seed(config.seed, "demo", r),
            backend="numba",
        ).drop(config.transient)
        try:
            tab = build_likelihood_table(
                demo,
                axes={"G": goals},
                num_trials=config.num_trials,
                duration=config.candidate_duration,
                transient=config.transient,
                embedding_lags=config.embedding_lags,
                seed=child_seed(config.seed, "candidates", r),
            )
        except ValueError:  # e.g. fewer than two swings: skip, counted below
            continue
        truth_idx.append(k)
        tables.append(tab.log_lik)
        autos.append(tab.tempering)
    settings = {f"tau={t:g}": t for t in config.taus}
    settings["auto"] = None
    v = rng.uniform(size=len(tables))
    out: dict = {}
    fig, axes = plt.subplots(
        1, len(settings), figsize=(3.2 * len(settings), 3), constrained_layout=True, squeeze=False
    )
    for ax, (label, tau) in zip(axes[0], settings.items(), strict=True):
        pits, cover50, cover90, p_below, below_true = [], [], [], [], []
        for i, (ll, k) in enumerate(zip(tables, truth_idx, strict=True)):
            w = _posterior(ll, autos[i] if tau is None else tau)
            c = np.cumsum(w)
            lo = c[k] - w[k]
            u = lo + v[i] * w[k]
            pits.append(u)
            cover50.append(0.25 <= u <= 0.75)
            cover90.append(0.05 <= u <= 0.95)
            p_below.append(float(w[goals < config.theta_min].sum()))
            below_true.append(bool(goals[k] < config.theta_min))
        pits = np.asarray(pits)
        ranks = np.minimum((pits * config.num_bins).astype(int), config.num_bins - 1)
        test = sbc_uniformity(ranks, config.num_bins, config.num_bins)
        pb, bt = np.asarray(p_below), np.asarray(below_true)
        out[label] = {
            **test,
            "coverage_50": float(np.mean(cover50)),
            "coverage_90": float(np.mean(cover90)),
            "mean_p_below_when_below": float(pb[bt].mean()) if bt.any() else None,
            "mean_p_below_when_above": float(pb[~bt].mean()) if (~bt).any() else None,
            "brier_below": float(np.mean((pb - bt) ** 2)),
        }
        ax.bar(np.arange(config.num_bins), test["counts"], color="C0")
        ax.axhline(len(pits) / config.num_bins, ls="--", c="k", lw=0.8)
        ax.set(
            title=f"{label}: p = {test['p_value']:.3g}",
            xlabel="PIT rank bin",
            ylabel="replicates",
        )
    run.save_figure("sbc_rank_histograms.png", fig)
    best = max(out, key=lambda key: out[key]["p_value"])
    return {
        "grid": goals.tolist(),
        "num_replicates": len(tables),
        "num_skipped": config.num_replicates - len(tables),
        "auto_tempering_mean": float(np.mean(autos)) if autos else None,
        "test": "chi-square on PIT rank bins (level 0.01: a calibrated posterior fails 1%)",
        "results": out,
        "best_setting": best,
        "figure": "sbc_rank_histograms.png",
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))

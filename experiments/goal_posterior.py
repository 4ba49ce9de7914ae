"""The main job: posterior over the goal G behind a goal-failed demonstration.

Simulates the built-in goal-failed demonstration (G = 0 on the pendulum with theta_min =
pi/8; docs/science.md §3) -- or loads a user's observed angle series (``observed_path``, CSV with
``time,theta`` or NPZ) -- infers the posterior over G with :func:`goalbayes.models.goal
.infer_goal`, prints and writes a summary table, saves the InferenceData as NetCDF
(``posterior.nc``) and a plot of the posterior with theta_min marked
(``goal_posterior.png``). With ``compare_models`` it also compares, by exact grid LOO and
``az.compare``, the hypotheses "the goal lies beyond the bound" (prior on G < theta_min)
and "the goal is at or below the bound" (prior on G >= theta_min), on the same observations.

CLI: ``goalbayes demo`` runs ``Config()``; ``goalbayes infer PATH --theta-min X --engine E``
runs ``Config(observed_path=PATH, theta_min=X, engine=E)``; a bad file is a ConfigError
(a ValueError) with a one-line message.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time

import numpy as np

from goalbayes.workflow import (
    ConfigError,
    DemonstrationConfig,
    RunDir,
    child_seed,
    regular_grid,
    script_main,
)

NAME = "goal_posterior"
DESCRIPTION = "Posterior over the goal G of a goal-failed (or a user's observed) demonstration"


@dataclasses.dataclass(frozen=True)
class Config(DemonstrationConfig):
    """Settings of the goal-posterior job (docs/science.md §3, §4.3; models/goal.py)."""

    demo_goal: float = 0.0
    observed_path: str | None = None
    imitator_mass: float = 1.0
    imitator_length: float = 1.0
    goal_step: float = 0.05
    goal_max: float = 0.9
    num_trials: int = 8
    candidate_duration: float = 60.0
    embedding_lags: int = 5
    max_components: int = 8
    tempering: float = 1.0  # 1 = the stated model; < 1 only for a sensitivity analysis
    engine: str = "grid"
    num_samples: int = 2000
    compare_models: bool = True
    seed: int = 10000  # held out (docs/seeds.md)

    def validate(self) -> None:
        super().validate()
        if self.candidate_duration <= self.transient:
            raise ConfigError("candidate_duration must exceed transient")
        if self.goal_step <= 0 or not 0 < self.goal_max < math.pi:
            raise ConfigError("goal_step must be > 0 and goal_max in (0, pi)")
        for name in ("num_trials", "embedding_lags", "max_components", "num_samples"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.imitator_mass <= 0 or self.imitator_length <= 0:
            raise ConfigError("imitator_mass and imitator_length must be > 0")
        if self.engine not in ("grid", "svi", "importance"):
            raise ConfigError(f"engine must be grid, svi or importance, got {self.engine!r}")
        if isinstance(self.tempering, str) or not 0 < self.tempering <= 1:
            raise ConfigError(f"tempering must be in (0, 1], got {self.tempering}")
        if self.observed_path is not None:
            from goalbayes.sim.io import load_series

            try:
                load_series(self.observed_path)
            except ValueError as exc:
                raise ConfigError(str(exc)) from None

    def smoke(self) -> Config:
        return dataclasses.replace(
            self,
            duration=25.0,
            transient=5.0,
            candidate_duration=20.0,
            goal_step=0.15,
            num_trials=3,
            num_samples=300,
        )

    @property
    def goals(self) -> np.ndarray:
        return regular_grid(self.goal_step, self.goal_max)


def load_demonstration(config: Config):
    """The demonstration: the user's series, or the built-in goal-failed simulation."""
    if config.observed_path is not None:
        from goalbayes.sim.io import as_demonstration, load_series

        t, th = load_series(config.observed_path)
        return as_demonstration(t, th, theta_min=config.theta_min, noise_std=config.noise_std)
    return config.demonstration(config.demo_goal, child_seed(config.seed, "demo"))


def main(config: Config, run: RunDir) -> dict:
    """Infer the goal posterior; write table, NetCDF and plot; return the summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyro.distributions as dist
    import torch

    from goalbayes.diagnostics import compare, to_inference_data
    from goalbayes.models.goal import build_likelihood_table, infer_goal

    stages: dict[str, float] = {}
    t0 = time.perf_counter()
    demo = load_demonstration(config)
    body = demo.body.replace(mass=config.imitator_mass, length=config.imitator_length)
    stages["demonstration"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    table = build_likelihood_table(
        demo,
        body=body,
        axes={"G": config.goals},
        num_trials=config.num_trials,
        duration=config.candidate_duration,
        transient=config.transient,
        embedding_lags=config.embedding_lags,
        max_components=config.max_components,
        tempering=config.tempering,
        seed=child_seed(config.seed, "candidates"),
    )
    stages["likelihood_table"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    post = infer_goal(
        demo, engine=config.engine, table=table, num_samples=config.num_samples, seed=config.seed
    )
    grid_post = post if config.engine == "grid" else infer_goal(demo, table=table)
    stages["inference"] = time.perf_counter() - t0
    tm = config.theta_min
    table_df = post.summary(bounds={"G": tm})
    text = table_df.to_string(float_format=lambda v: f"{v:.4g}")
    header = f"goal posterior ({config.engine} engine, tempering {table.tempering:.4g}):"
    run.write_text("summary_table.txt", f"{header}\n{text}\n")
    run.write_text("summary_table.csv", table_df.to_csv())
    t0 = time.perf_counter()
    idata = to_inference_data(post, seed=config.seed)
    partial = run / ".posterior.nc.partial"
    idata.to_netcdf(str(partial))
    os.replace(partial, run / "posterior.nc")  # atomic: a killed run leaves no half file
    stages["arviz"] = time.perf_counter() - t0

    goals, probs = grid_post.marginal("G")
    prior_probs = np.bincount(
        np.searchsorted(goals, grid_post.prior_values["G"]),
        weights=grid_post.prior_weights,
        minlength=len(goals),
    )
    comparison = None
    if config.compare_models and np.any(goals < tm) and np.any(goals >= tm):
        below = torch.as_tensor((goals < tm - 1e-9).astype(float))
        models = {
            "goal_in_infeasible_region": infer_goal(
                demo, table=table, prior=dist.Categorical(below / below.sum())
            ),
            "goal_feasible": infer_goal(
                demo, table=table, prior=dist.Categorical((1 - below) / (1 - below).sum())
            ),
        }
        cmp = compare(models)
        comparison = {
            name: {
                "rank": int(cmp.loc[name, "rank"]),
                "elpd_loo": float(cmp.loc[name, "elpd_loo"]),
                "weight": float(cmp.loc[name, "weight"]),
                "elpd_diff": float(cmp.loc[name, "elpd_diff"]),
                "dse": float(cmp.loc[name, "dse"]),
            }
            for name in cmp.index
        }
        run.write_text("compare.txt", cmp.to_string() + "\n")

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    width = 0.8 * (goals[1] - goals[0]) if len(goals) > 1 else 0.04
    ax = axes[0]
    ax.bar(goals, probs, width=width, color="C0", label="posterior (grid)")
    ax.plot(goals, prior_probs, "o-", ms=2, c="C7", lw=1, label="prior")
    if config.engine != "grid":
        ax.hist(
            post.values["G"],
            bins=40,
            weights=post.weights * len(post.weights) / len(goals),
            histtype="step",
            density=False,
            color="C1",
            label=f"{config.engine} (scaled)",
        )
    ax.axvline(tm, ls="--", c="k", lw=1, label=f"bound theta_min = {tm:.3f}")
    ax.set(
        xlabel="goal angle G (rad)",
        ylabel="probability",
        title="Which goal explains the demonstration?",
    )
    ax.legend(fontsize=8)
    ax = axes[1]
    xs = np.linspace(0, config.goal_max, 400)
    ax.plot(xs, [post.cdf(x) for x in xs], c="C0")
    ax.axvline(tm, ls="--", c="k", lw=1, label=f"bound theta_min = {tm:.3f}")
    ax.legend(fontsize=8)
    p_below = post.prob_below(tm - 1e-9)
    ax.set(
        xlabel="goal angle G (rad)",
        ylabel="P(G <= x)",
        title=f"Probability that the goal is in the infeasible region: {p_below:.3f}",
        ylim=(0, 1.02),
    )
    run.save_figure("goal_posterior.png", fig)
    hdi = post.hdi(0.94)
    return {
        "source": config.observed_path or "simulated goal-failed demonstration",
        "theta_min": tm,
        "demo_goal": None if config.observed_path else config.demo_goal,
        "engine": config.engine,
        "p_goal_below_theta_min": p_below,
        "posterior_mean": post.mean(),
        "posterior_sd": post.sd(),
        "hdi_94": [hdi[0], hdi[1]],
        "log_evidence": post.log_evidence,
        post.concentration_name: post.ess,
        "grid": goals.tolist(),
        "grid_posterior": probs.tolist(),
        "tempering": table.tempering,
        "implied_tempering": table.info["implied_tempering"],
        "tempering_sensitivity": {
            f"{tau:g}": infer_goal(demo, table=table.with_tempering(tau)).prob_below(tm - 1e-9)
            for tau in (0.05, 0.1, 0.2, 0.5, 1.0)
        },
        "mean_run_length": table.info["mean_run_length"],
        "n_observations": table.n_obs,
        "n_symbols": table.info["n_symbols"],
        "comparison": comparison,
        "stage_seconds": {k: round(v, 3) for k, v in stages.items()},
        "files": ["summary_table.txt", "summary_table.csv", "posterior.nc", "goal_posterior.png"]
        + (["compare.txt"] if comparison else []),
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))
